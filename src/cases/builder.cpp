#include "cases/builder.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <numbers>

#include <unistd.h>

namespace granmps {

namespace {

constexpr double bytes_per_particle_budget = 2500.0;

// The largest particle count this machine can hold: its memory over the measured peak per
// particle (1.7 KB with Jacobi, 2.3 KB with AMG at 1e6 particles in 2D, `granmps bench`), and
// never beyond the 32-bit particle ids.
double max_particles() {
  const double memory = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) *
                        static_cast<double>(::sysconf(_SC_PAGE_SIZE));
  return std::min(memory / bytes_per_particle_budget, 2.0e9);
}

// Thrown by the particle generators before they allocate more than max_particles(); build_case
// turns it into a CaseError on numerics.spacing.
struct TooManyParticles {
  double sites;
};

void check_room(std::size_t existing, double more) {
  if (static_cast<double>(existing) + more > max_particles())
    throw TooManyParticles{static_cast<double>(existing) + more};
}

// Lattice cells in a length (rounded up), refused beyond what any case could hold.
int cells(double length, double l0) {
  const double n = std::ceil(length / l0 - 1e-9);
  check_room(0, n);
  return static_cast<int>(n);
}

// Number of lattice spacings in a length that must be a whole number of them.
int whole_spacings(const CaseParams& p, const std::string& key, double length, double l0) {
  const double n = length / l0;
  check_room(0, n);
  const long long k = std::llround(n);
  if (k < 1 || std::abs(n - static_cast<double>(k)) > 1e-6 * std::max(1.0, n))
    p.fail(key, fmt::format("must be a whole number of spacings (l0 = {} m gives {:.4f})", l0, n));
  return static_cast<int>(k);
}

// Walls of a tank whose inner region is x in [x_lo, x_lo + nx l0], y >= 0 (and z in [0, nz l0]
// in 3D), up to y = ny l0. A lattice site belongs to the wall whose depth (in layers, 0 at the
// inner face) is the largest that claims it; the first wall_layers are wall particles, the rest
// dummies.
template <int D>
void add_tank_walls(ParticleSet<D>& ps, double x_lo, int nx, int ny, int nz, bool left, bool right,
                    int layers, int wall_layers, double l0) {
  const int i_lo = left ? -layers : 0, i_hi = right ? nx + layers : nx;
  const int k_lo = D == 3 ? -layers : 0, k_hi = D == 3 ? nz + layers : 1;
  check_room(ps.size(), double(i_hi - i_lo) * double(ny + layers) * double(k_hi - k_lo));
  for (int k = k_lo; k < k_hi; ++k)
    for (int j = -layers; j < ny; ++j)
      for (int i = i_lo; i < i_hi; ++i) {
        int depth = -1;
        if (i < 0) depth = std::max(depth, -i - 1);
        if (i >= nx) depth = std::max(depth, i - nx);
        if (j < 0) depth = std::max(depth, -j - 1);
        if (D == 3 && k < 0) depth = std::max(depth, -k - 1);
        if (D == 3 && k >= nz) depth = std::max(depth, k - nz);
        if (depth < 0) continue;  // inside the tank
        Vec<D> x = Vec<D>::zero();
        x[0] = x_lo + (i + 0.5) * l0;
        x[1] = (j + 0.5) * l0;
        if constexpr (D == 3) x[2] = (k + 0.5) * l0;
        ps.add(x, depth < wall_layers ? Kind::wall : Kind::dummy);
      }
}

// A gate: a wall of `layers` lattice columns starting at x_face and extending away from the
// column (direction +1 or -1), from the floor to height ny l0; wall group 1.
template <int D>
void add_gate(ParticleSet<D>& ps, double x_face, int direction, int ny, int nz, int layers,
              int wall_layers, double l0) {
  for (int k = 0; k < (D == 3 ? nz : 1); ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < layers; ++i) {
        Vec<D> x = Vec<D>::zero();
        x[0] = x_face + direction * (i + 0.5) * l0;
        x[1] = (j + 0.5) * l0;
        if constexpr (D == 3) x[2] = (k + 0.5) * l0;
        ps.add(x, i < wall_layers ? Kind::wall : Kind::dummy, 1);
      }
}

// Fluid on the lattice sites whose centres lie in the box [lo, hi], with hydrostatic pressure
// rho |g| (top - y) below the block's top.
template <int D>
int add_fluid_block(ParticleSet<D>& ps, const Vec<D>& lo, const Vec<D>& hi, double x_origin,
                    double l0, double rho_g) {
  // Sites are at x_origin + (i + 0.5) l0 along x and (j + 0.5) l0 along y and z.
  const auto first = [&](double a, double origin) {
    return std::ceil((a - origin) / l0 - 0.5 - 1e-9);
  };
  const auto last = [&](double b, double origin) {
    return std::floor((b - origin) / l0 - 0.5 + 1e-9);
  };
  double sites = 1.0;
  for (int d = 0; d < D; ++d) {
    const double origin = d == 0 ? x_origin : 0.0;
    sites *= std::max(0.0, last(hi[d], origin) - first(lo[d], origin) + 1.0);
  }
  check_room(ps.size(), sites);  // before any index below is cast to int
  int count = 0;
  const auto index = [](double v) { return static_cast<int>(v); };
  const int k0 = D == 3 ? index(first(lo[D - 1], 0.0)) : 0;
  const int k1 = D == 3 ? index(last(hi[D - 1], 0.0)) : 0;
  for (int k = k0; k <= k1; ++k)
    for (int j = index(first(lo[1], 0.0)); j <= index(last(hi[1], 0.0)); ++j)
      for (int i = index(first(lo[0], x_origin)); i <= index(last(hi[0], x_origin)); ++i) {
        Vec<D> x = Vec<D>::zero();
        x[0] = x_origin + (i + 0.5) * l0;
        x[1] = (j + 0.5) * l0;
        if constexpr (D == 3) x[2] = (k + 0.5) * l0;
        const std::size_t id = ps.add(x, Kind::fluid);
        ps.pressure()[id] = rho_g * std::max(0.0, hi[1] - x[1]);
        ++count;
      }
  return count;
}

}  // namespace

template <int D>
BuiltCase<D> build_case_unchecked(const CaseParams& p, ParticleSet<D>& ps) {
  BuiltCase<D> bc;
  CaseInfo& info = bc.info;
  SolverSettings<D>& s = bc.settings;
  if (p.integer("case.dimension") != D) p.fail("case.dimension", fmt::format("built as {}D", D));
  info.type = p.string("case.type");
  info.dimension = D;
  if (p.given("case.name")) {
    info.name = p.string("case.name");
  } else {
    std::string stem = p.file;
    const auto slash = stem.find_last_of('/');
    if (slash != std::string::npos) stem = stem.substr(slash + 1);
    const auto dot = stem.rfind(".toml");
    info.name = dot == std::string::npos ? stem : stem.substr(0, dot);
  }
  info.end_time = p.number("case.end_time");
  info.output_interval =
      p.given("output.interval") ? p.number("output.interval") : info.end_time / 50.0;
  info.progress_interval = p.number("output.progress_interval");
  info.timeseries_every = static_cast<int>(p.integer("output.timeseries_every"));
  info.write_vtu = p.boolean("output.vtu");
  info.checkpoint_wall_interval = p.number("output.checkpoint_wall_interval");
  info.checkpoint_every = static_cast<long>(p.integer("output.checkpoint_every"));
  info.max_retries = static_cast<int>(p.integer("numerics.max_retries"));
  const double l0 = p.number("numerics.spacing");
  info.spacing = l0;

  // Material. parse_case has checked the cross-key rules (a density only for Newtonian fluids,
  // mu_2 > mu_s, blocks in a tank, two of a, L0, H0), so they are not repeated here.
  const std::string rheology = p.string("material.rheology");
  info.granular = rheology == "mu_i";
  if (info.granular) {
    MuIParameters m;
    m.grain_diameter = p.number("material.grain_diameter");
    m.grain_density = p.number("material.grain_density");
    m.mu_s = p.number("material.mu_s");
    m.mu_2 = p.number("material.mu_2");
    m.I0 = p.number("material.I0");
    m.eta_max = p.number("material.eta_max");
    m.regularisation =
        p.string("material.regularisation") == "cap" ? Regularisation::cap : Regularisation::smooth;
    m.smooth_rate = p.number("material.smooth_rate");
    m.phi_max = p.number("material.phi_max");
    m.delta_phi = p.number("material.delta_phi");
    s.density = p.number("material.packing_fraction") * m.grain_density;
    bc.rheology = std::make_unique<MuI>(m);
  } else {
    s.density = p.given("material.density") ? p.number("material.density") : 1000.0;
    bc.rheology = std::make_unique<Newtonian>(p.number("material.viscosity"));
  }
  s.wall_friction = p.string("material.wall_friction") == "coulomb" ? WallFriction::coulomb
                                                                    : WallFriction::no_slip;
  s.wall_friction_coefficient = p.number("material.wall_friction_coefficient");

  // Numerics.
  s.spacing = l0;
  s.re_density = p.number("numerics.re_density");
  s.re_gradient = p.number("numerics.re_gradient");
  s.re_laplacian = p.number("numerics.re_laplacian");
  s.neighbor_skin = p.number("numerics.neighbor_skin");
  s.courant = p.number("numerics.courant");
  s.courant_limit = p.number("numerics.courant_limit");
  s.remove_escaped = p.string("numerics.escaped_particles") == "remove";
  s.force_number = p.number("numerics.force_number");
  s.dt_max = p.number("numerics.dt_max");
  s.dt_initial = p.number("numerics.dt_initial");
  // auto: explicit where its limit 0.2 rho l0^2 / eta_max never binds (water: 20 s at l0 = 1 cm,
  // against the force-number limit of 8e-4 s), so that no solve is spent on a negligible term;
  // implicit otherwise (a granular core, eta_max = 1e4 Pa s: 2e-6 s).
  const std::string& viscosity = p.string("numerics.viscosity");
  const double explicit_limit = 0.2 * s.density * l0 * l0 / bc.rheology->max_viscosity();
  double g2 = 0.0;
  for (double c : p.numbers("gravity.vector")) g2 += c * c;
  const double force_limit = g2 > 0.0 ? s.force_number * std::sqrt(l0 / std::sqrt(g2)) : s.dt_max;
  s.viscosity_scheme = viscosity == "implicit" ? ViscosityScheme::implicit
                       : viscosity == "explicit" || explicit_limit >= force_limit
                           ? ViscosityScheme::explicit_
                           : ViscosityScheme::implicit;
  s.corrected_velocity_gradient = p.boolean("numerics.corrected_velocity_gradient");
  const std::string gradient = p.string("numerics.gradient");
  s.gradient_form = gradient == "cmps"                ? GradientForm::cmps
                    : gradient == "corrected"         ? GradientForm::corrected
                    : gradient == "corrected_minimum" ? GradientForm::corrected_minimum
                                                      : GradientForm::minimum;
  s.corrected_divergence = p.string("numerics.divergence") == "corrected";
  s.source = p.string("numerics.ppe_source") == "pnd" ? PpeSource::pnd : PpeSource::mixed;
  s.gamma_s = p.number("numerics.gamma_s");
  s.compressibility = p.number("numerics.compressibility");
  s.pnd_relaxation = p.number("numerics.pnd_relaxation");
  s.clamp_negative_pressure = p.boolean("numerics.clamp_negative_pressure");
  s.surface_beta = p.number("numerics.surface_beta");
  s.surface_count_ratio = p.number("numerics.surface_count_ratio");
  s.collision = p.boolean("numerics.collision");
  s.collision_distance = p.number("numerics.collision_distance");
  s.restitution = p.number("numerics.restitution");
  s.shifting = p.number("numerics.shifting");
  s.ppe_tolerance = p.number("numerics.ppe_tolerance");
  s.ppe_max_iterations = static_cast<int>(p.integer("numerics.ppe_max_iterations"));
  s.viscosity_tolerance = p.number("numerics.viscosity_tolerance");
  s.viscosity_max_iterations = static_cast<int>(p.integer("numerics.viscosity_max_iterations"));
  const auto preconditioner = [&](const char* key) {
    const std::string& pc = p.string(key);
    return pc == "ichol"    ? Preconditioner::ichol
           : pc == "amg"    ? Preconditioner::amg
           : pc == "jacobi" ? Preconditioner::jacobi
                            : Preconditioner::automatic;
  };
  s.preconditioner = preconditioner("numerics.preconditioner");
  s.viscosity_preconditioner = preconditioner("numerics.viscosity_preconditioner");
  s.matrix_precision = p.string("numerics.matrix_precision") == "double" ? MatrixPrecision::double_
                                                                         : MatrixPrecision::single;
  for (const auto& [key, cell] :
       {std::pair{"numerics.ppe_deflation_cell", &s.ppe_deflation_cell},
        std::pair{"numerics.viscosity_deflation_cell", &s.viscosity_deflation_cell}}) {
    *cell = p.number(key);
    if (*cell > 0.0 && *cell < 1.0) p.fail(key, "must be 0 (off) or at least 1 Laplacian radius");
  }
  const int wall_layers = static_cast<int>(p.integer("numerics.wall_layers"));
  const double re_max = std::max({s.re_density, s.re_gradient, s.re_laplacian});
  const int layers = std::max(wall_layers, static_cast<int>(std::ceil(re_max - 1e-9)));

  // Gravity.
  const auto& gv = p.numbers("gravity.vector");
  if (gv.size() != 2 && gv.size() != static_cast<std::size_t>(D))
    p.fail("gravity.vector", fmt::format("needs {} components", D));
  for (std::size_t k = 0; k < gv.size(); ++k) s.gravity[static_cast<int>(k)] = gv[k];
  info.gravity = norm(s.gravity);
  const double rho_g = s.density * info.gravity;

  double top = 0.0;  // highest fluid, m
  double x_lo = 0.0, x_hi = 0.0;
  int nz = 0;
  if (info.type == "tank") {
    const int nblocks = p.blocks();
    const double length = p.number("tank.length");
    const int nx = whole_spacings(p, "tank.length", length, l0);
    x_lo = 0.0;
    x_hi = nx * l0;
    double width = 0.0;
    for (int b = 0; b < nblocks; ++b) {
      const auto key = [&](const char* c) { return fmt::format("block[{}].{}", b, c); };
      for (const char* c : {"x", "y"}) {
        if (!p.settings.count(key(c)))
          p.fail(key("x"), fmt::format("block {} has no {} range", b, c));
        const auto& r = p.numbers(key(c));
        if (r.size() != 2 || !(r[1] > r[0])) p.fail(key(c), "must be [low, high] with high > low");
      }
      if (D == 3 && p.settings.count(key("z"))) width = std::max(width, p.numbers(key("z"))[1]);
    }
    if constexpr (D == 3) {
      if (p.given("tank.width")) width = p.number("tank.width");
      if (!(width > 0.0)) p.fail("tank.width", "a 3D tank needs a width (or blocks with z ranges)");
      nz = whole_spacings(p, "tank.width", width, l0);
    }
    std::vector<std::pair<Vec<D>, Vec<D>>> blocks_so_far;
    for (int b = 0; b < nblocks; ++b) {
      const auto key = [&](const char* c) { return fmt::format("block[{}].{}", b, c); };
      const auto& rx = p.numbers(key("x"));
      const auto& ry = p.numbers(key("y"));
      if (rx[0] < -1e-12 || rx[1] > x_hi + 1e-12)
        p.fail(key("x"), fmt::format("the block lies outside the tank (0 to {} m)", x_hi));
      if (ry[0] < -1e-12) p.fail(key("y"), "the block lies below the tank floor (y = 0)");
      Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
      lo[0] = rx[0];
      hi[0] = rx[1];
      lo[1] = ry[0];
      hi[1] = ry[1];
      if constexpr (D == 3) {
        lo[2] = 0.0;
        hi[2] = nz * l0;
        if (p.settings.count(key("z"))) {
          const auto& rz = p.numbers(key("z"));
          if (rz.size() != 2 || !(rz[1] > rz[0]) || rz[0] < -1e-12 || rz[1] > hi[2] + 1e-12)
            p.fail(key("z"), "must be [low, high] inside the tank width");
          lo[2] = rz[0];
          hi[2] = rz[1];
        }
      }
      // Two blocks that share a region would put two particles on each of its lattice sites.
      for (std::size_t other = 0; other < blocks_so_far.size(); ++other) {
        bool overlap = true;
        for (int d = 0; d < D; ++d)
          overlap = overlap && std::min(hi[d], blocks_so_far[other].second[d]) -
                                       std::max(lo[d], blocks_so_far[other].first[d]) >
                                   0.5 * l0;
        if (overlap) p.fail(key("x"), fmt::format("the block overlaps block[{}]", other));
      }
      blocks_so_far.emplace_back(lo, hi);
      if (add_fluid_block(ps, lo, hi, 0.0, l0, rho_g) == 0)
        p.fail(key("x"), "the block holds no particle at this spacing");
      top = std::max(top, ry[1]);
      if (b == 0) {
        info.L0 = rx[1] - rx[0];
        info.H0 = ry[1] - ry[0];
        info.aspect_ratio = info.H0 / info.L0;
      }
    }
    const double height = p.given("tank.height") ? p.number("tank.height") : 1.2 * top;
    add_tank_walls(ps, 0.0, nx, cells(height, l0), nz, p.boolean("tank.left_wall"),
                   p.boolean("tank.right_wall"), layers, wall_layers, l0);
  } else if (info.type == "column") {
    const bool has_a = p.given("column.aspect_ratio"), has_L = p.given("column.length"),
               has_H = p.given("column.height");
    double L0 = has_L ? p.number("column.length") : 0.0,
           H0 = has_H ? p.number("column.height") : 0.0;
    const double a = has_a ? p.number("column.aspect_ratio") : H0 / L0;
    if (!has_L) L0 = H0 / a;
    if (!has_H) H0 = a * L0;
    // The column spans whole lattice columns; L0 is what the lattice holds.
    const int ncol = std::max(1, static_cast<int>(std::lround(L0 / l0)));
    if (ncol < 4)
      p.fail(has_L ? "column.length" : "column.height", "the column is under 4 spacings long");
    L0 = ncol * l0;
    info.L0 = L0;
    info.H0 = H0;
    info.aspect_ratio = H0 / L0;
    info.symmetric = p.boolean("column.symmetric");
    info.settle = p.string("column.initial") == "settled";
    info.settle_time = p.number("column.settle_time");
    const bool lift = p.string("column.gate") == "lift";
    if constexpr (D == 3) {
      if (!p.given("tank.width")) p.fail("tank.width", "a 3D column needs a tank width");
      nz = whole_spacings(p, "tank.width", p.number("tank.width"), l0);
    }
    const double default_length = (info.symmetric ? 24.0 : 12.0) * L0 *
                                  std::max(1.0, std::pow(info.aspect_ratio / 5.0, 2.0 / 3.0));
    // The default spans whole spacings, an even number of them for a symmetric tank.
    const double step = info.symmetric ? 2.0 * l0 : l0;
    const double length =
        p.given("tank.length") ? p.number("tank.length") : std::ceil(default_length / step) * step;
    const int nx = whole_spacings(p, "tank.length", length, l0);
    x_lo = info.symmetric ? -0.5 * nx * l0 : 0.0;
    if (info.symmetric && nx % 2 != 0)
      p.fail("tank.length", "a symmetric tank needs an even number of spacings");
    x_hi = x_lo + nx * l0;
    const double col_lo = info.symmetric ? -L0 : 0.0;
    if (col_lo < x_lo - 1e-12 || L0 > x_hi + 1e-12)
      p.fail("tank.length", fmt::format("the column (to x = {} m) does not fit in the tank", L0));
    Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
    lo[0] = col_lo;
    hi[0] = L0;
    hi[1] = H0;
    if constexpr (D == 3) hi[2] = nz * l0;
    add_fluid_block(ps, lo, hi, x_lo, l0, rho_g);
    top = H0;
    const double height = p.given("tank.height") ? p.number("tank.height") : 1.2 * H0;
    add_tank_walls(ps, x_lo, nx, cells(height, l0), nz, p.boolean("tank.left_wall"),
                   p.boolean("tank.right_wall"), layers, wall_layers, l0);
    if (lift || info.settle) {
      const int ny_gate = cells(1.1 * H0, l0);
      add_gate(ps, L0, +1, ny_gate, nz, layers, wall_layers, l0);
      if (info.symmetric) add_gate(ps, -L0, -1, ny_gate, nz, layers, wall_layers, l0);
      if (lift) {
        WallMotion<D> m;
        m.group = 1;
        m.velocity[1] = p.number("column.gate_speed");
        m.start = 0.0;
        s.wall_motions.push_back(m);
      }
    }
    for (double xs : p.numbers("column.sections")) info.sections_x.push_back(xs * L0);
    for (double yl : p.numbers("column.lines")) info.lines_y.push_back(yl * L0);
    const double t_ref = std::sqrt(H0 / info.gravity);
    for (double tp : p.numbers("column.profile_times")) info.profile_times.push_back(tp * t_ref);
  } else {  // incline
    const double theta = p.number("incline.angle") * std::numbers::pi / 180.0;
    const double depth = p.number("incline.depth");
    const double skin_radius = (re_max + s.neighbor_skin) * l0;
    const double length = p.given("incline.length") ? p.number("incline.length")
                                                    : std::ceil(4.0 * skin_radius / l0) * l0;
    const int nx = whole_spacings(p, "incline.length", length, l0);
    if (nx * l0 < 3.0 * skin_radius)
      p.fail("incline.length",
             fmt::format("must be at least {} m (3 neighbour radii)", 3.0 * skin_radius));
    if constexpr (D == 3) {
      if (!p.given("tank.width")) p.fail("tank.width", "a 3D incline needs a width");
      nz = whole_spacings(p, "tank.width", p.number("tank.width"), l0);
    }
    x_lo = 0.0;
    x_hi = nx * l0;
    const double g = info.gravity;
    s.gravity = Vec<D>::zero();
    s.gravity[0] = g * std::sin(theta);
    s.gravity[1] = -g * std::cos(theta);
    Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
    hi[0] = x_hi;
    hi[1] = depth;
    if constexpr (D == 3) hi[2] = nz * l0;
    add_fluid_block(ps, lo, hi, 0.0, l0, s.density * g * std::cos(theta));
    top = depth;
    add_tank_walls(ps, 0.0, nx, 0, nz, false, false, layers, wall_layers, l0);
    info.incline_angle = theta;
    info.incline_depth = depth;
    info.H0 = depth;
    info.L0 = x_hi;
  }
  if (ps.size() == 0) p.fail("numerics.spacing", "no particle was created");
  info.domain_x_lo = x_lo;
  info.domain_x_hi = x_hi;

  // The domain: the tank with its walls, and room above for splashes.
  const double margin = (layers + 1) * l0;
  s.domain.lo[0] = x_lo - margin;
  s.domain.hi[0] = x_hi + margin;
  s.domain.lo[1] = -margin;
  s.domain.hi[1] =
      3.0 * std::max(top, p.given("tank.height") ? p.number("tank.height") : top) + margin;
  if constexpr (D == 3) {
    s.domain.lo[2] = -margin;
    s.domain.hi[2] = nz * l0 + margin;
  }
  if (info.type == "incline") {
    s.domain.periodic[0] = true;
    s.domain.lo[0] = 0.0;
    s.domain.hi[0] = x_hi;
  }
  return bc;
}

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

template BuiltCase<2> build_case(const CaseParams&, ParticleSet<2>&);
template BuiltCase<3> build_case(const CaseParams&, ParticleSet<3>&);
template void remove_group(ParticleSet<2>&, int);
template void remove_group(ParticleSet<3>&, int);

}  // namespace granmps
