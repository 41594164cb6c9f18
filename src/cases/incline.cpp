// A layer on a slope, periodic along it (docs/method.md, Validation cases): gravity tilted by the
// angle, a no-slip (or Coulomb) base, the steady Bagnold, Nusselt or plug solutions.
#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "cases/case_type.hpp"
#include "cases/lattice.hpp"

namespace granmps {

namespace {

template <int D>
CaseExtent build_incline(CaseBuild<D>& c) {
  const CaseParams& p = c.p;
  SolverSettings<D>& s = c.settings;
  const double l0 = c.l0;
  const double theta = p.number("incline.angle") * std::numbers::pi / 180.0;
  const double depth = p.number("incline.depth");
  const double re_max = s.largest_re();
  const double skin_radius = (re_max + s.neighbor_skin) * l0;
  const double length = p.given("incline.length") ? p.number("incline.length")
                                                  : std::ceil(4.0 * skin_radius / l0) * l0;
  const int nx = whole_spacings(p, "incline.length", length, l0);
  if (nx * l0 < 3.0 * skin_radius)
    p.fail("incline.length",
           fmt::format("must be at least {} m (3 neighbour radii)", 3.0 * skin_radius));
  CaseExtent e;
  e.nz = width_spacings<D>(p, l0, "a 3D incline needs a width");
  e.x_hi = nx * l0;
  const double g = c.info.gravity;
  s.gravity = Vec<D>::zero();
  s.gravity[0] = g * std::sin(theta);
  s.gravity[1] = -g * std::cos(theta);
  Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
  hi[0] = e.x_hi;
  hi[1] = depth;
  if constexpr (D == 3) hi[2] = e.nz * l0;
  add_fluid_block(c.particles, lo, hi, 0.0, l0, s.density * g * std::cos(theta));
  e.top = depth;
  // The floor; in 3D with a channel its side walls too, to half the depth above the layer.
  const int wall_rows = D == 3 && p.given("channel.width") ? cells(1.5 * depth, l0) : 0;
  add_tank_walls(c.settings, 0.0, nx, wall_rows, e.nz, false, false, c.layers, c.wall_layers, l0);
  s.tank_walls->periodic_x = true;
  c.info.incline_angle = theta;
  c.info.incline_depth = depth;
  c.info.H0 = depth;
  c.info.L0 = e.x_hi;
  e.periodic_x = true;
  read_channel(p, s);
  return e;
}

}  // namespace

const CaseType& incline_case() {
  static const CaseType type{
      .name = "incline",
      .doc = "a periodic layer on an incline",
      .keys = {number_key("incline.angle", "deg", std::nullopt, 0.0, 89.0, "slope angle theta"),
               positive_key("incline.depth", "m", std::nullopt, "layer depth h"),
               positive_key("incline.length", "m", std::nullopt,
                            "periodic length along the slope; at least 3 neighbour radii",
                            "4 neighbour radii of (max re + neighbor_skin) l0, rounded up to "
                            "whole spacings")},
      .shared_keys = {"tank.width", "channel.width", "channel.wall_friction"},
      .required = {"incline.angle", "incline.depth"},
      // The consistent operators and shifting: the Bagnold profile's validation used them
      // (docs/method.md, Validation cases); the plain ones add friction and slow the layer.
      // The slope drives the layer without end, so the free-fall speed from its top does not
      // bound its speed (2.1 m/s at the surface against 0.77 m/s for the 30 mm layer), and the
      // number-density term keeps its printed time dt (docs/method.md, Pressure).
      .defaults = {{"numerics.gradient", std::string("corrected_minimum")},
                   {"numerics.divergence", std::string("corrected")},
                   {"numerics.shifting", 0.05},
                   {"numerics.density_relaxation", false}},
      .table_notes = {{"incline", "A periodic layer on a slope, case.type = \"incline\"."}},
      .check = check_channel,
      .build2 = build_incline<2>,
      .build3 = build_incline<3>};
  return type;
}

}  // namespace granmps
