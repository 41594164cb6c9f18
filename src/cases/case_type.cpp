#include "cases/case_type.hpp"

#include <fmt/format.h>

#include "cases/lattice.hpp"
#include "config/registry.hpp"

namespace granmps {

#define GRANMPS_CASE_TYPE(type) const CaseType& type##_case();
#include "cases/case_types.def"
#undef GRANMPS_CASE_TYPE

const std::vector<const CaseType*>& case_types() {
  static const std::vector<const CaseType*> types = {
#define GRANMPS_CASE_TYPE(type) &type##_case(),
#include "cases/case_types.def"
#undef GRANMPS_CASE_TYPE
  };
  return types;
}

const CaseType& case_type(const std::string& name) {
  return find_named(case_types(), name, "case type");
}

bool CaseType::reads(const std::string& key) const {
  return reads_key(keys, shared_keys, key);
}

// 0.05 L0: 2.5 mm, five grain diameters, for the shipped glass-bead columns (L0 = 5 cm), which is
// one spacing at 20 across L0, so that the thickness is resolved at every level of a refinement
// from there, and equal to the 2 l0 of the shipped 40 across.
constexpr double default_front_fraction = 0.05;

KeySpec front_thickness_key(const std::string& table, const std::string& what_L0) {
  return positive_key(table + ".front_thickness", "m", std::nullopt,
                      "h_f: the front x_f is the furthest point where the deposit's surface "
                      "h(x) is at least this high (a physical thickness, the same at every "
                      "spacing; below one spacing it is interpolated towards the tip)",
                      fmt::format("{} {}", default_front_fraction, what_L0));
}

void read_front_thickness(const CaseParams& p, const std::string& table, CaseInfo& info) {
  const std::string key = table + ".front_thickness";
  info.front_thickness = p.given(key) ? p.number(key) : default_front_fraction * info.L0;
  if (info.front_thickness >= info.H0)
    p.fail(key, fmt::format("must be below the height of the material, {} m", info.H0));
}

std::vector<KeySpec> channel_keys() {
  return {positive_key("channel.width", "m", std::nullopt,
                       "W: the distance between the channel's two side walls; in 2D their "
                       "friction acts as the drag 2 mu_w p / W against the velocity, in 3D they "
                       "are Coulomb walls W apart (tank.width follows it)",
                       "no side walls"),
          number_key("channel.wall_friction", "", std::nullopt, 0.0, 2.0,
                     "mu_w: friction coefficient of the material on the side walls", false,
                     "no side walls")};
}

void check_channel(const CaseParams& p) {
  const bool width = p.given("channel.width"), friction = p.given("channel.wall_friction");
  if (width != friction)
    p.fail(width ? "channel.wall_friction" : "channel.width",
           "a channel needs both channel.width and channel.wall_friction");
}

template <int D>
void read_channel(const CaseParams& p, SolverSettings<D>& s) {
  if (!p.given("channel.width")) return;
  s.channel_width = p.number("channel.width");
  s.channel_wall_friction = p.number("channel.wall_friction");
  if constexpr (D == 3)  // the side walls are the tank's z faces
    for (const int sign : {+1, -1})
      s.face_friction[wall_face_index(2, sign)] = s.channel_wall_friction;
}

template void read_channel(const CaseParams&, SolverSettings<2>&);
template void read_channel(const CaseParams&, SolverSettings<3>&);

template <int D>
int width_spacings(const CaseParams& p, double l0, const char* missing) {
  if constexpr (D == 3) {
    // A channel's side walls are the tank's: its width is the channel's.
    if (p.given("channel.width")) {
      if (p.given("tank.width") && p.number("tank.width") != p.number("channel.width"))
        p.fail("tank.width",
               fmt::format("a 3D channel's tank is channel.width = {} m wide; leave tank.width "
                           "out or give the same",
                           p.number("channel.width")));
      return whole_spacings(p, "channel.width", p.number("channel.width"), l0);
    }
    if (!p.given("tank.width")) p.fail("tank.width", missing);
    return whole_spacings(p, "tank.width", p.number("tank.width"), l0);
  }
  return 0;
}

template int width_spacings<2>(const CaseParams&, double, const char*);
template int width_spacings<3>(const CaseParams&, double, const char*);

}  // namespace granmps
