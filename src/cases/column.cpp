// The granular column collapse (docs/method.md, Validation cases): a column of L0 x H0 against the
// back wall of a tank, or a symmetric one of half-width L0 on the axis, released at t = 0 by
// removing or lifting its gate, from a hydrostatic or a settled state.
#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include "cases/case_type.hpp"
#include "cases/lattice.hpp"

namespace granmps {

namespace {

enum class Gate { remove, lift };
enum class InitialState { hydrostatic, settled };
enum class Shape { box, cylinder };

// L0 and H0 from the two of a, L0 and H0 that the case gives; L0 spans whole lattice columns.
void column_size(const CaseParams& p, double l0, CaseInfo& info) {
  const bool has_a = p.given("column.aspect_ratio"), has_L = p.given("column.length"),
             has_H = p.given("column.height");
  double L0 = has_L ? p.number("column.length") : 0.0, H0 = has_H ? p.number("column.height") : 0.0;
  const double a = has_a ? p.number("column.aspect_ratio") : H0 / L0;
  if (!has_L) L0 = H0 / a;
  if (!has_H) H0 = a * L0;
  const int ncol = std::max(1, static_cast<int>(std::lround(L0 / l0)));
  if (ncol < 4)
    p.fail(has_L ? "column.length" : "column.height", "the column is under 4 spacings long");
  info.L0 = ncol * l0;
  info.H0 = H0;
  info.aspect_ratio = H0 / info.L0;
}

// The sections, lines and profile times of the analysis, from units of L0 and sqrt(H0/g).
void column_analysis(const CaseParams& p, CaseInfo& info) {
  for (double xs : p.numbers("column.sections")) info.sections_x.push_back(xs * info.L0);
  for (double yl : p.numbers("column.lines")) info.lines_y.push_back(yl * info.L0);
  const double t_ref = std::sqrt(info.H0 / info.gravity);
  for (double tp : p.numbers("column.profile_times")) info.profile_times.push_back(tp * t_ref);
}

// A cylinder of radius R0 = L0 and height H0 on the floor (docs/method.md, Validation cases): the
// quarter x, z >= 0 between two free-slip symmetry planes (the tank's x = 0 and z = 0 walls), or
// the full circle on the axis of a square tank; released at t = 0 (no gate).
template <int D>
CaseExtent build_cylinder(CaseBuild<D>& c) {
  const CaseParams& p = c.p;
  CaseInfo& info = c.info;
  const double l0 = c.l0, R0 = info.L0, H0 = info.H0, a = info.aspect_ratio;
  if constexpr (D == 2) {
    p.fail("column.shape", "a cylinder is 3D: set case.dimension = 3");
  } else {
    if (p.choice<Gate>("column.gate") != Gate::remove)
      p.fail("column.gate", "a cylinder is released without a gate (remove)");
    if (p.choice<InitialState>("column.initial") != InitialState::hydrostatic)
      p.fail("column.initial", "a cylinder starts hydrostatic");
    if (p.given("tank.width"))
      p.fail("tank.width", "a cylinder's tank is square: give tank.length only");
    info.cylinder = true;
    info.quarter = p.boolean("column.quarter");
    // The radius reached, from Lube et al. (2004), with half as much again and two spacings.
    const double reach = R0 * (1.0 + 1.5 * std::max(1.24 * a, 1.6 * std::sqrt(a))) + 2.0 * l0;
    const double half =
        p.given("tank.length") ? p.number("tank.length") : std::ceil(reach / l0) * l0;
    const int n_half = whole_spacings(p, "tank.length", half, l0);
    if (n_half * l0 < R0 + 2.0 * l0)
      p.fail("tank.length", fmt::format("the cylinder (radius {} m) does not fit in the tank", R0));
    CaseExtent e;
    const int n = info.quarter ? n_half : 2 * n_half;
    e.nz = n;
    e.x_lo = info.quarter ? 0.0 : -n_half * l0;
    e.x_hi = e.x_lo + n * l0;
    info.axis_x = 0.0;
    info.axis_z = info.quarter ? 0.0 : n_half * l0;
    Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
    lo[0] = info.quarter ? 0.0 : -R0;
    hi[0] = R0;
    hi[1] = H0;
    lo[2] = info.quarter ? 0.0 : info.axis_z - R0;
    hi[2] = info.axis_z + R0;
    add_fluid_block<D>(c.particles, lo, hi, e.x_lo, l0, c.rho_g, [&](const Vec<D>& x) {
      return std::hypot(x[0] - info.axis_x, x[2] - info.axis_z) <= R0;
    });
    e.top = H0;
    const double height = p.given("tank.height") ? p.number("tank.height") : 1.2 * H0;
    add_tank_walls(c.settings, e.x_lo, n, cells(height, l0), e.nz, true, true, c.layers,
                   c.wall_layers, l0);
    if (info.quarter)  // the planes x = 0 and z = 0 are the symmetry's: free slip
      for (const int axis : {0, 2}) c.settings.face_friction[wall_face_index(axis, +1)] = 0.0;
    column_analysis(p, info);
    read_front_thickness(p, "column", info);
    return e;
  }
}

template <int D>
CaseExtent build_column(CaseBuild<D>& c) {
  const CaseParams& p = c.p;
  CaseInfo& info = c.info;
  const double l0 = c.l0;
  column_size(p, l0, info);
  if (p.choice<Shape>("column.shape") == Shape::cylinder) return build_cylinder(c);
  const double L0 = info.L0, H0 = info.H0;
  info.symmetric = p.boolean("column.symmetric");
  info.settle = p.choice<InitialState>("column.initial") == InitialState::settled;
  info.settle_time = p.number("column.settle_time");
  const bool lift = p.choice<Gate>("column.gate") == Gate::lift;
  CaseExtent e;
  e.nz = width_spacings<D>(p, l0, "a 3D column needs a tank width");
  const double default_length = (info.symmetric ? 24.0 : 12.0) * L0 *
                                std::max(1.0, std::pow(info.aspect_ratio / 5.0, 2.0 / 3.0));
  // The default spans whole spacings, an even number of them for a symmetric tank.
  const double step = info.symmetric ? 2.0 * l0 : l0;
  const double length =
      p.given("tank.length") ? p.number("tank.length") : std::ceil(default_length / step) * step;
  const int nx = whole_spacings(p, "tank.length", length, l0);
  e.x_lo = info.symmetric ? -0.5 * nx * l0 : 0.0;
  if (info.symmetric && nx % 2 != 0)
    p.fail("tank.length", "a symmetric tank needs an even number of spacings");
  e.x_hi = e.x_lo + nx * l0;
  const double col_lo = info.symmetric ? -L0 : 0.0;
  if (col_lo < e.x_lo - 1e-12 || L0 > e.x_hi + 1e-12)
    p.fail("tank.length", fmt::format("the column (to x = {} m) does not fit in the tank", L0));
  Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
  lo[0] = col_lo;
  hi[0] = L0;
  hi[1] = H0;
  if constexpr (D == 3) hi[2] = e.nz * l0;
  add_fluid_block(c.particles, lo, hi, e.x_lo, l0, c.rho_g);
  e.top = H0;
  const double height = p.given("tank.height") ? p.number("tank.height") : 1.2 * H0;
  add_tank_walls(c.settings, e.x_lo, nx, cells(height, l0), e.nz, p.boolean("tank.left_wall"),
                 p.boolean("tank.right_wall"), c.layers, c.wall_layers, l0);
  if (lift || info.settle) {
    const int ny_gate = cells(1.1 * H0, l0);
    add_gate(c.particles, L0, +1, ny_gate, e.nz, c.layers, c.wall_layers, l0);
    if (info.symmetric) add_gate(c.particles, -L0, -1, ny_gate, e.nz, c.layers, c.wall_layers, l0);
    if (lift) {
      WallMotion<D> m;
      m.group = gate_walls;
      m.velocity[1] = p.number("column.gate_speed");
      m.start = 0.0;
      c.settings.wall_motions.push_back(m);
    }
  }
  column_analysis(p, info);
  read_front_thickness(p, "column", info);
  read_channel(p, c.settings);
  return e;
}

// The column's own keys, then the [channel] table's.
std::vector<KeySpec> column_keys(std::vector<KeySpec> k) {
  for (KeySpec& c : channel_keys()) k.push_back(std::move(c));
  return k;
}

}  // namespace

const CaseType& column_case() {
  static const CaseType type{
      .name = "column",
      .doc = "a granular column collapse",
      .keys = column_keys(
          {positive_key("column.aspect_ratio", "", std::nullopt, "a = H0/L0", "H0 / L0"),
           positive_key("column.length", "m", std::nullopt,
                        "L0: length of a one-sided column, half-width of a symmetric one",
                        "H0 / a"),
           positive_key("column.height", "m", std::nullopt, "H0: initial height", "a L0"),
           flag_key("column.symmetric", false,
                    "release both ways from a column of half-width L0 centred on x = 0"),
           choice_key<Shape>("column.shape", "box",
                             {{"box", Shape::box}, {"cylinder", Shape::cylinder}},
                             "box: L0 x H0 (x W in 3D); cylinder (3D): radius R0 = length, "
                             "height H0, spreading in every direction"),
           flag_key("column.quarter", true,
                    "a cylinder: the quarter x, z >= 0 between two free-slip symmetry planes; "
                    "false: the full circle"),
           choice_key<Gate>("column.gate", "remove",
                            {{"remove", Gate::remove}, {"lift", Gate::lift}},
                            "gate removed at t = 0, or a wall lifted at gate_speed"),
           positive_key("column.gate_speed", "m/s", 1.0, "speed of a lifted gate"),
           choice_key<InitialState>(
               "column.initial", "hydrostatic",
               {{"hydrostatic", InitialState::hydrostatic}, {"settled", InitialState::settled}},
               "initial pressure rho_b g (H0 - y), or settle the column behind the gate for "
               "settle_time first"),
           positive_key("column.settle_time", "s", 0.2,
                        "settling time behind the gate (initial = settled)"),
           front_thickness_key("column", "L0"),
           list_key("column.sections", "L0", {0.5, 1.0, 2.0}, -unbounded, unbounded,
                    "x of the vertical sections for u(y), v(y) and tau_xy(y), in units of L0"),
           list_key("column.lines", "L0", {0.25}, 0.0, unbounded,
                    "heights of the horizontal lines for u(x), v(x), tau_xy(x), in units of L0"),
           list_key("column.profile_times", "sqrt(H0/g)", {1.0, 2.0, 3.0}, 0.0, unbounded,
                    "times of the section and line profiles, in units of sqrt(H0/g)")}),
      .shared_keys = {"tank.length", "tank.height", "tank.width", "tank.left_wall",
                      "tank.right_wall"},
      .required = {},
      // The plain operators: the collapse's validation (the Lube band and the convergence of
      // docs/method.md, Validation cases) used them; the consistent ones of the incline run
      // out 1.6 times Lube's law at 20 across (both plain operators add friction). Shifting of
      // the particles at p = 0 keeps a falling top from opening into chains whose landing
      // throws particles out (docs/method.md, Known limits); shifting the whole flow would
      // take the plain operators' friction away (a = 5 ran out 21% further).
      .defaults = {{"numerics.gradient", std::string("minimum")},
                   {"numerics.divergence", std::string("plain")},
                   {"numerics.shifting", 0.05},
                   {"numerics.shifted_particles", std::string("zero_pressure")}},
      .table_notes = {{"column",
                       "A granular column collapse, case.type = \"column\". Give exactly two of "
                       "`aspect_ratio`, `length` and `height`; L0 is rounded to whole "
                       "spacings."},
                      {"channel",
                       "Side walls a distance `width` apart with friction `wall_friction` "
                       "(column cases own it, incline cases read it). In 2D they act as the "
                       "drag 2 mu_w p / W against the velocity (Jop, Forterre & Pouliquen "
                       "2005); without the table there are none."}},
      .check =
          [](const CaseParams& p) {
            const int given = p.given("column.aspect_ratio") + p.given("column.length") +
                              p.given("column.height");
            if (given != 2)
              p.fail(p.given("column.aspect_ratio") ? "column.aspect_ratio" : "column.length",
                     "give exactly two of column.aspect_ratio, column.length and column.height");
            check_channel(p);
          },
      .build2 = build_column<2>,
      .build3 = build_column<3>};
  return type;
}

}  // namespace granmps
