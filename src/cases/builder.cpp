#include "cases/builder.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include "cases/case_type.hpp"
#include "cases/lattice.hpp"
#include "cases/numerics.hpp"
#include "physics/rheology_law.hpp"

namespace granmps {

namespace {

// The case's name: case.name, or the file's name without .toml.
std::string case_name(const CaseParams& p) {
  if (p.given("case.name")) return p.string("case.name");
  std::string stem = p.file;
  const auto slash = stem.find_last_of('/');
  if (slash != std::string::npos) stem = stem.substr(slash + 1);
  const auto dot = stem.rfind(".toml");
  return dot == std::string::npos ? stem : stem.substr(0, dot);
}

// What the run loop and the outputs read: end time, output intervals, checkpoints, retries.
void read_run_info(const CaseParams& p, CaseInfo& info) {
  info.name = case_name(p);
  info.end_time = p.number("case.end_time");
  info.output_interval =
      p.given("output.interval") ? p.number("output.interval") : info.end_time / 50.0;
  info.progress_interval = p.number("output.progress_interval");
  info.timeseries_every = static_cast<int>(p.integer("output.timeseries_every"));
  info.write_vtu = p.boolean("output.vtu");
  // The regimes read I, which only the mu(I) law defines.
  info.regimes = p.boolean("output.regimes") && p.string("material.rheology") == "mu_i";
  info.quasi_static_inertial_number = p.number("regimes.quasi_static_inertial_number");
  info.free_fall_pressure_fraction = p.number("regimes.free_fall_pressure_fraction");
  info.free_fall_acceleration_tolerance = p.number("regimes.free_fall_acceleration_tolerance");
  info.regime_averaging_time =
      p.given("regimes.averaging_time") ? p.number("regimes.averaging_time") : -1.0;
  info.checkpoint_wall_interval = p.number("output.checkpoint_wall_interval");
  info.checkpoint_every = static_cast<long>(p.integer("output.checkpoint_every"));
  info.max_retries = static_cast<int>(p.integer("numerics.max_retries"));
  info.spacing = p.number("numerics.spacing");
}

template <int D>
void read_gravity(const CaseParams& p, SolverSettings<D>& s) {
  const auto& gv = p.numbers("gravity.vector");
  if (gv.size() != 2 && gv.size() != static_cast<std::size_t>(D))
    p.fail("gravity.vector", fmt::format("needs {} components", D));
  for (std::size_t k = 0; k < gv.size(); ++k) s.gravity[static_cast<int>(k)] = gv[k];
}

// The domain: the tank with its walls, and room above for splashes; periodic along x where the
// case type says so.
template <int D>
Box<D> case_domain(const CaseParams& p, const CaseExtent& e, int layers, double l0) {
  Box<D> domain;
  const double margin = (layers + 1) * l0;
  domain.lo[0] = e.x_lo - margin;
  domain.hi[0] = e.x_hi + margin;
  domain.lo[1] = -margin;
  domain.hi[1] =
      3.0 * std::max(e.top, p.given("tank.height") ? p.number("tank.height") : e.top) + margin;
  if constexpr (D == 3) {
    domain.lo[2] = -margin;
    domain.hi[2] = e.nz * l0 + margin;
  }
  if (e.periodic_x) {
    domain.periodic[0] = true;
    domain.lo[0] = 0.0;
    domain.hi[0] = e.x_hi;
  }
  return domain;
}

// splitmix64 (Steele, Lea & Flood 2014): a well-mixed 64-bit value of a counter, the same on
// every platform, unlike the distributions of <random>.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// numerics.position_jitter: each material particle moves by a displacement uniform within
// +-amplitude (m) per component, drawn from the seed and its id (the same for any order).
template <int D>
void jitter_material(ParticleSet<D>& ps, double amplitude, std::uint64_t seed) {
  if (amplitude <= 0.0) return;
  const auto& kind = ps.kind();
  const auto& id = ps.integer("id");
  auto& x = ps.position();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (!is_fluid(kind[i])) continue;
    for (int a = 0; a < D; ++a) {
      const std::uint64_t counter =
          (seed * 0x100000000ull + static_cast<std::uint32_t>(id[i])) * D +
          static_cast<unsigned>(a);
      const double u = static_cast<double>(splitmix64(counter) >> 11) * 0x1.0p-53;  // [0, 1)
      x[i][a] += amplitude * (2.0 * u - 1.0);
    }
  }
}

template <int D>
BuiltCase<D> build_case_unchecked(const CaseParams& p, ParticleSet<D>& ps) {
  BuiltCase<D> bc;
  CaseInfo& info = bc.info;
  SolverSettings<D>& s = bc.settings;
  if (p.integer("case.dimension") != D) p.fail("case.dimension", fmt::format("built as {}D", D));
  info.type = p.string("case.type");
  info.dimension = D;
  read_run_info(p, info);
  // parse_case has checked the cross-key rules of the law and the case type.
  const RheologyLaw& law = rheology_law(p.string("material.rheology"));
  s.density = law.density(p);
  bc.rheology = law.make(p);
  s.face_friction.fill(p.choice<WallFriction>("material.wall_friction") == WallFriction::coulomb
                           ? p.number("material.wall_friction_coefficient")
                           : -1.0);
  read_numerics(p, bc.rheology->max_viscosity(), s);
  const int wall_layers = static_cast<int>(p.integer("numerics.wall_layers"));
  const int layers = boundary_layers(s, wall_layers);
  read_gravity(p, s);
  info.gravity = norm(s.gravity);

  CaseBuild<D> build{p, ps, s, info, info.spacing, layers, wall_layers, s.density * info.gravity};
  const CaseExtent extent = case_type(info.type).build(build);
  if (ps.size() == 0) p.fail("numerics.spacing", "no particle was created");
  jitter_material(ps, info.spacing * p.number("numerics.position_jitter"),
                  static_cast<std::uint64_t>(p.integer("numerics.jitter_seed")));
  if (s.tank_walls) {
    // The walls' particle ids follow the material's and the gates'. The memory check: all
    // the sites where all become particles; else the solver's two flags a brick of sites
    // (WallSites), a particle's budget for every 1e4 sites of the tank's box.
    s.tank_walls->first_id = static_cast<std::int32_t>(ps.size());
    check_room(ps.size(),
               s.all_wall_sites ? s.tank_walls->wall_sites() : s.tank_walls->box_sites() / 1e4);
  }
  info.domain_x_lo = extent.x_lo;
  info.domain_x_hi = extent.x_hi;
  info.width = extent.nz * info.spacing;
  s.domain = case_domain<D>(p, extent, layers, info.spacing);
  read_density_relaxation(p, extent.top, s);
  return bc;
}

}  // namespace

template <int D>
BuiltCase<D> build_case(const CaseParams& p, ParticleSet<D>& ps) {
  try {
    return build_case_unchecked(p, ps);
  } catch (const TooManyParticles& e) {
    ps.resize(0);
    p.fail("numerics.spacing",
           fmt::format("the case would hold at least {:.3g} particles; this machine's memory "
                       "({:.1f} GiB) holds about {:.3g} (at {:.0f} bytes each)",
                       e.sites, max_particles() * bytes_per_particle_budget / 1073741824.0,
                       max_particles(), bytes_per_particle_budget));
  }
}

template <int D>
void remove_group(ParticleSet<D>& ps, int group) {
  std::vector<std::uint32_t> keep;
  const auto& g = ps.integer("group");
  const auto& kind = ps.kind();
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (is_fluid(kind[i]) || g[i] != group) keep.push_back(static_cast<std::uint32_t>(i));
  ps.permute(keep);
}

namespace {
template <int D>
BuildCount count_built(const CaseParams& p) {
  ParticleSet<D> ps;
  const BuiltCase<D> bc = build_case<D>(p, ps);
  BuildCount c;
  c.total = ps.size();
  for (const auto k : ps.kind()) c.material += is_fluid(k) ? 1 : 0;
  if (bc.settings.tank_walls) c.wall_sites = bc.settings.tank_walls->wall_sites();
  return c;
}
}  // namespace

BuildCount check_build(const CaseParams& p) {
  return p.integer("case.dimension") == 3 ? count_built<3>(p) : count_built<2>(p);
}

template BuiltCase<2> build_case(const CaseParams&, ParticleSet<2>&);
template BuiltCase<3> build_case(const CaseParams&, ParticleSet<3>&);
template void remove_group(ParticleSet<2>&, int);
template void remove_group(ParticleSet<3>&, int);

}  // namespace granmps
