// Fields on a grid, like PIV (issue #25, item 3; docs/method.md, Fields on a grid): the
// coarse-graining is exact on a lattice where it must be, its density integrates to the
// material's mass on a run, a PIV file made of a run's own grid compares at zero, the incline's
// profile through the grid is as good as the particles', and bad keys are refused by name.
#include <gtest/gtest.h>
#include <omp.h>

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "analysis/grid_fields.hpp"
#include "analysis/grid_output.hpp"
#include "bagnold.hpp"
#include "cases/lattice.hpp"
#include "commands/piv.hpp"
#include "run_helpers.hpp"

namespace granmps {
namespace {

using namespace granmps::testing;

const fs::path kExe = GRANMPS_EXE;

// A linear field a + b . x.
template <int D>
struct Linear {
  double a;
  Vec<D> b;
  double operator()(const Vec<D>& x) const {
    double f = a;
    for (int k = 0; k < D; ++k) f += b[k] * x[k];
    return f;
  }
};

template <int D>
Vec<D> vec(std::initializer_list<double> c) {
  Vec<D> v = Vec<D>::zero();
  int k = 0;
  for (const double x : c)
    if (k < D) v[k++] = x;
  return v;
}

// A block of n^D material particles on the lattice of spacing l0 from the origin
// (cases/lattice.hpp), with the fields the grid reads set to linear functions of position: the
// velocity's components and every scalar (the pressure, tau_xy, |gamma|, I, mu, phi).
template <int D>
std::vector<Linear<D>> linear_block(ParticleSet<D>& ps, int n, double l0) {
  for (const char* f : {"tau_xy", "shear_rate", "I", "mu", "phi"}) ps.add_scalar(f);
  Vec<D> hi = Vec<D>::zero();
  for (int a = 0; a < D; ++a) hi[a] = n * l0;
  add_fluid_block(ps, Vec<D>::zero(), hi, 0.0, l0, 0.0);
  // u, v (, w), then the scalars in the order of grid_particle_scalars; slopes of order 1/(n l0)
  // so that every field changes by O(1) of its constant across the block.
  const double s = 1.0 / (n * l0);
  std::vector<Linear<D>> f = {{0.3, vec<D>({2 * s, -1 * s, 0.5 * s})},
                              {-0.1, vec<D>({0.5 * s, 3 * s, -0.25 * s})},
                              {0.2, vec<D>({0.1 * s, 0.2 * s, 0.3 * s})},
                              {100.0, vec<D>({50 * s, -80 * s, 10 * s})},
                              {-20.0, vec<D>({5 * s, 15 * s, -7 * s})},
                              {3.0, vec<D>({-1 * s, 2 * s, 0.5 * s})},
                              {1e-3, vec<D>({2e-3 * s, -5e-4 * s, 1e-4 * s})},
                              {0.4, vec<D>({0.1 * s, 0.05 * s, -0.02 * s})},
                              {0.6, vec<D>({-0.1 * s, -0.05 * s, 0.01 * s})}};
  f.erase(f.begin() + D, f.begin() + 3);  // a 2D block has no w
  auto& u = ps.velocity();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const Vec<D> x = ps.position()[i];
    for (int a = 0; a < D; ++a) u[i][a] = f[static_cast<std::size_t>(a)](x);
    for (std::size_t k = 0; k < grid_particle_scalars.size(); ++k) {
      const std::string name = grid_particle_scalars[k];
      auto& field = name == "pressure" ? ps.pressure() : ps.scalar(name);
      field[i] = f[D + k](x);
    }
  }
  return f;
}

// The largest error, relative to each field's largest magnitude over the block, of the grid's
// fields at the nodes whose kernel support lies inside the block (where the lattice is whole):
// fill = 1, density = rho_material, each field its linear value.
template <int D>
double block_error(const GridSpec<D>& g, const GridFields<D>& f,
                   const std::vector<Linear<D>>& exact, int n, double l0, std::size_t& nodes) {
  double err = 0.0;
  nodes = 0;
  for (std::size_t node = 0; node < g.nodes(); ++node) {
    const Vec<D> X = g.node(node);
    bool inside = true;
    for (int a = 0; a < D; ++a)
      inside = inside && X[a] - 2 * g.kernel_width >= 0.0 && X[a] + 2 * g.kernel_width <= n * l0;
    if (!inside) continue;
    ++nodes;
    Vec<D> corner = Vec<D>::zero();
    for (int a = 0; a < D; ++a) corner[a] = n * l0;
    std::vector<double> got;
    for (int a = 0; a < D; ++a) got.push_back(f.velocity[node][a]);
    for (const auto* v : {&f.pressure, &f.tau_xy, &f.shear_rate, &f.I, &f.mu})
      got.push_back((*v)[node]);
    got.push_back(f.solid_fraction[node]);  // fill (1) times the mean phi
    for (std::size_t k = 0; k < got.size(); ++k) {
      const double scale = std::max(std::abs(exact[k](Vec<D>::zero())), std::abs(exact[k](corner)));
      err = std::max(err, std::abs(got[k] - exact[k](X)) / scale);
    }
    err = std::max(err, std::abs(f.fill[node] - 1.0));
    err = std::max(err, std::abs(f.density[node] / g.material_density - 1.0));
  }
  return err;
}

// A grid over the block at nodes that do not sit on the lattice's symmetry points (origin and
// spacing off the lattice), no walls.
template <int D>
GridSpec<D> block_grid(int n, double l0, double w, double rho) {
  GridSpec<D> g;
  g.spacing = 0.9 * l0;
  g.kernel_width = w;
  g.material_density = rho;
  g.particle_mass = rho * std::pow(l0, D);
  for (int a = 0; a < D; ++a) {
    g.origin[a] = (0.37 - 0.13 * a) * l0;
    g.count[a] = static_cast<int>((n * l0 - g.origin[a]) / g.spacing) + 1;
  }
  return g;
}

template <int D>
double lattice_error(int n, double w_over_l0, std::size_t& nodes) {
  const double l0 = 0.01, rho = 1500.0;
  ParticleSet<D> ps;
  const auto exact = linear_block(ps, n, l0);
  const GridSpec<D> g = block_grid<D>(n, l0, w_over_l0 * l0, rho);
  std::vector<double> sums;
  coarse_grain(ps, g, sums);
  return block_error(g, grid_fields(g, sums, 1.0), exact, n, l0, nodes);
}

// The B-spline of width w = k l0 sums to a constant over the lattice and has no first moment
// (grid_fields.hpp): what is left is round-off, sums of at most (4 k)^D terms of O(1) each,
// some 1e-15 relative; 1e-12 leaves room for that and fails on any real error (a kernel whose
// normalisation or first moment is off shows at 1e-3 and more).
TEST(GridFields, LatticeReproducesConstantAndLinearFields2D) {
  for (const double k : {1.0, 2.0}) {
    std::size_t nodes = 0;
    const double err = lattice_error<2>(24, k, nodes);
    std::printf("  2D, w = %.0f l0: largest relative error %.2e over %zu interior nodes\n", k, err,
                nodes);
    EXPECT_GT(nodes, 50u);
    EXPECT_LT(err, 1e-12);
  }
}

TEST(GridFields, LatticeReproducesConstantAndLinearFields3D) {
  std::size_t nodes = 0;
  const double err = lattice_error<3>(12, 1.0, nodes);
  std::printf("  3D, w = l0: largest relative error %.2e over %zu interior nodes\n", err, nodes);
  EXPECT_GT(nodes, 100u);
  EXPECT_LT(err, 1e-12);
}

// The exactness needs w to be a whole number of spacings: at w = 1.5 l0 the lattice aliases
// through sinc^4(2/3) = 0.03 (grid_fields.hpp), so the density ripples by percents.
TEST(GridFields, KernelWidthOffTheLatticeIsNotExact) {
  std::size_t nodes = 0;
  const double err = lattice_error<2>(24, 1.5, nodes);
  std::printf("  2D, w = 1.5 l0: largest relative error %.2e\n", err);
  EXPECT_GT(err, 1e-3);
  EXPECT_NE(kernel_width_warning(1.5e-3, 1e-3), "");
  EXPECT_EQ(kernel_width_warning(2e-3, 1e-3), "");
}

// Each node sums its own cells in a fixed order: the sums are the same bit for bit at any
// thread count.
TEST(GridFields, SumsDoNotDependOnTheThreadCount) {
  ParticleSet<2> ps;
  linear_block(ps, 40, 0.01);
  const GridSpec<2> g = block_grid<2>(40, 0.01, 0.01, 1500.0);
  const int before = omp_get_max_threads();
  std::vector<double> one, two;
  omp_set_num_threads(1);
  coarse_grain(ps, g, one);
  omp_set_num_threads(2);
  coarse_grain(ps, g, two);
  omp_set_num_threads(before);
  EXPECT_EQ(one, two);
}

// The window's frame is the mass-weighted time average: two steps of the same particles, moving
// at 1 then 2 m/s, over dt = 0.1 and 0.3 s in a window of 0.35 s before t = 0.4 s: weights 0.05
// (the first step clipped to the window) and 0.3, u = (0.05 + 0.6) / 0.35. A step before the
// window does not count.
TEST(GridFields, TimeWindowIsTheMassWeightedTimeAverage) {
  const fs::path dir =
      fs::temp_directory_path() / fmt::format("granmps_grid_window_{}", ::getpid());
  fs::remove_all(dir);
  ParticleSet<2> ps;
  linear_block(ps, 12, 0.01);
  const GridSpec<2> g = block_grid<2>(12, 0.01, 0.01, 1500.0);
  GridSeries<2> series(g, 0.35, dir);
  series.open(nullptr);
  const auto move_at = [&](double speed) {
    for (auto& u : ps.velocity()) u = vec<2>({speed, 0.0});
  };
  move_at(5.0);
  EXPECT_FALSE(series.in_window(0.05, 0.4));
  series.after_step(ps, 0.05, 0.05, 0.4);  // before the window: ignored
  move_at(1.0);
  series.after_step(ps, 0.1, 0.1, 0.4);
  move_at(2.0);
  series.after_step(ps, 0.4, 0.3, 0.4);
  series.write_frame(ps, 0.4, 7);
  const Table t = read_csv(dir / "grid" / "grid_00007.csv");
  const double expected = (0.05 * 1.0 + 0.3 * 2.0) / 0.35;
  std::size_t material = 0;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    if (std::isnan(t["u_m_s"][r])) continue;
    ++material;
    // The same particles at both steps: the ratio of sums, round-off only.
    EXPECT_NEAR(t["u_m_s"][r], expected, 1e-12);
  }
  EXPECT_GT(material, 50u);
  EXPECT_TRUE(fs::exists(dir / "grid" / "grid_00007.vti"));
  EXPECT_NE(slurp(dir / "grid.pvd").find("grid/grid_00007.vti"), std::string::npos);
  fs::remove_all(dir);
}

// Runs a case into a fresh temporary directory (kept while the test suite runs).
fs::path run_into(const CaseParams& p, const std::string& tag) {
  const fs::path dir =
      fs::temp_directory_path() / fmt::format("granmps_grid_{}_{}", tag, ::getpid());
  RunOptions opt;
  opt.out_dir = dir;
  opt.quiet = true;
  opt.force = true;
  run_case(p, opt);
  return dir;
}

// The a = 1.25 column at 20 across L0 (spacing 2.5 mm) to t = 0.2 s (2.5 sqrt(H0/g), in the
// middle of its collapse), frames every 0.05 s; the grid is on by default for a 2D column.
class GridOnColumn : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    params_ = new CaseParams(
        parse_case((kSourceDir / "cases" / "column_a1.25.toml").string(),
                   {"numerics.spacing=2.5e-3", "case.end_time=0.2", "output.interval=0.05"}));
    dir_ = run_into(*params_, "column");
  }
  static void TearDownTestSuite() {
    if (!std::getenv("GRANMPS_KEEP_RUNS")) fs::remove_all(dir_);
    delete params_;
  }
  static inline CaseParams* params_ = nullptr;
  static inline fs::path dir_;
};

// The bar: the grid's integral of the density within 1% of the material's mass, by the
// trapezoidal rule (the nodes on the back wall and the floor carry half a cell; the material
// does not reach the end wall). With w = h (the default) the node sums of each particle's kernel
// and of its images across the walls are exactly 1 (grid_fields.hpp), and the images' halves
// of the wall nodes' cells make up what the rule leaves out: exact but for round-off, where the
// material's kernels all lie inside the grid (the grid's top is 2 w above the material's).
// Measured: at most 1.3e-15 over the five frames.
TEST_F(GridOnColumn, DensityIntegratesToTheMaterialsMass) {
  const auto summary = nlohmann::json::parse(slurp(dir_ / "summary.json"));
  ASSERT_EQ(summary.at("status"), "completed");
  ASSERT_EQ(summary.at("escaped_particles").get<double>(), 0.0);
  const double l0 = 2.5e-3, h = summary.at("grid").at("spacing_m").get<double>();
  const double rho =
      params_->number("material.packing_fraction") * params_->number("material.grain_density");
  const double mass = summary.at("fluid_particles").get<double>() * rho * l0 * l0;
  const auto frames = read_pvd(dir_ / "grid.pvd");
  ASSERT_EQ(frames.size(), 5u);
  double worst = 0.0;
  for (const auto& [t, vti] : frames) {
    const Table g = read_csv(dir_ / (vti.substr(0, vti.size() - 4) + ".csv"));
    double integral = 0.0;
    for (std::size_t r = 0; r < g.rows(); ++r)
      integral += g["density_kg_m3"][r] * h * h * (g["x_m"][r] == 0.0 ? 0.5 : 1.0) *
                  (g["y_m"][r] == 0.0 ? 0.5 : 1.0);
    std::printf("  t = %.2f s: grid mass %.9f kg/m, particles %.9f kg/m (%+.1e)\n", t, integral,
                mass, integral / mass - 1.0);
    worst = std::max(worst, std::abs(integral / mass - 1.0));
  }
  // The bar is 1%; the sum is exact, so that anything beyond round-off (1e-15 of the
  // sum of some 5000 nodes) is a fault: an image missing at a wall or a corner, a kernel's node
  // sum off.
  EXPECT_LT(worst, 1e-9);
}

// A synthetic PIV file of the run's own grid, through the command as a user runs it: the
// velocity at every material node and at the centre of every cell with material at its four
// nodes (there the mean of the four, which is what bilinear interpolation gives). The command
// interpolates the same numbers in another order: round-off of 1e-16 of speeds of O(1) m/s;
// 1e-12 m/s fails on any offset of a node or a cell.
TEST_F(GridOnColumn, PivOfTheRunsOwnGridComparesAtZero) {
  const fs::path grid = dir_ / "grid" / "grid_00002.csv";  // t = 0.1 s
  const Table g = read_csv(grid);
  std::vector<double> xs = g["x_m"], ys = g["y_m"];
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  const std::size_t nx = xs.size(), ny = ys.size();
  ASSERT_EQ(nx * ny, g.rows());
  const auto& u = g["u_m_s"];
  const auto& v = g["v_m_s"];
  const fs::path piv = dir_ / "self_piv.csv";
  std::ofstream out(piv);
  out << "# the run's own grid at t = 0.1 s\nx,y,u,v\n";
  std::size_t points = 0;
  for (std::size_t n = 0; n < g.rows(); ++n)
    if (std::isfinite(u[n])) {
      out << fmt::format("{},{},{},{}\n", g["x_m"][n], g["y_m"][n], u[n], v[n]);
      ++points;
    }
  for (std::size_t j = 0; j + 1 < ny; ++j)
    for (std::size_t i = 0; i + 1 < nx; ++i) {
      const std::size_t c[4] = {i + nx * j, i + 1 + nx * j, i + nx * (j + 1), i + 1 + nx * (j + 1)};
      if (!std::all_of(c, c + 4, [&](std::size_t n) { return std::isfinite(u[n]); })) continue;
      out << fmt::format("{},{},{},{}\n", 0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1]),
                         0.25 * (u[c[0]] + u[c[1]] + u[c[2]] + u[c[3]]),
                         0.25 * (v[c[0]] + v[c[1]] + v[c[2]] + v[c[3]]));
      ++points;
    }
  out.close();
  ASSERT_GT(points, 100u);
  const auto [rc, text] = shell(fmt::format("{} piv {} --piv {} --time 0.1 --json", kExe.string(),
                                            dir_.string(), piv.string()));
  ASSERT_EQ(rc, 0) << text;
  const auto j = nlohmann::json::parse(text);
  std::printf("  %zu PIV points, overlap %zu, RMS |u - u_piv| %.2e m/s, largest %.2e m/s\n", points,
              j.at("overlap_points").get<std::size_t>(),
              j.at("rms_vector_difference_m_s").get<double>(),
              j.at("max_vector_difference_m_s").get<double>());
  EXPECT_EQ(j.at("frame").get<long>(), 2);
  EXPECT_EQ(j.at("overlap_points").get<std::size_t>(), points);
  EXPECT_LT(j.at("rms_vector_difference_m_s").get<double>(), 1e-12);
  EXPECT_LT(j.at("max_vector_difference_m_s").get<double>(), 1e-12);

  // The text form names what it compared.
  const auto [rc_text, plain] =
      shell(fmt::format("{} piv {} --piv {}", kExe.string(), grid.string(), piv.string()));
  EXPECT_EQ(rc_text, 0) << plain;
  EXPECT_NE(plain.find(fmt::format("in the overlap: {}", points)), std::string::npos) << plain;
}

// A PIV file the comparison cannot use is refused with the file, line and column; a field that
// misses the grid exits non-zero.
TEST_F(GridOnColumn, PivRefusesWhatItCannotCompare) {
  const auto error = [](const std::string& text) {
    try {
      parse_piv_csv(text, "piv.csv");
    } catch (const PivError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("x,y,u,w\n0,0,0,0\n").find("piv.csv:1: column 4: unknown column 'w'"),
            std::string::npos);
  EXPECT_NE(error("x,y,u\n0,0,0\n").find("piv.csv:1: the header lacks column v"),
            std::string::npos);
  EXPECT_NE(error("# comment\nx,y,u,v\n0.01,0.01,nan,0\n").find("piv.csv:3: column 3 (u)"),
            std::string::npos);
  EXPECT_NE(error("x,y,u,v\n0.01,0.0x1,0,0\n").find("piv.csv:2: column 2 (y): '0.0x1' is not a"),
            std::string::npos);
  EXPECT_NE(error("x,y,u,v\n0.01,0.01,0\n").find("piv.csv:2: 3 cells, the header has 4"),
            std::string::npos);
  EXPECT_NE(error("v,u,y,x\n").find("no PIV vectors"), std::string::npos);
  EXPECT_EQ(error("v, u ,y,x\r\n1,2,3,4\r\n"), "");  // any order, spaces and CRLF

  const fs::path far = dir_ / "far_piv.csv";
  std::ofstream(far) << "x,y,u,v\n10.0,10.0,0,0\n";
  const auto [rc, out] =
      shell(fmt::format("{} piv {} --piv {}", kExe.string(), dir_.string(), far.string()));
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("no PIV point lies in the overlap"), std::string::npos) << out;
}

// Bagnold on the incline through the grid (the bar): the grid's profile u(y) is as close
// to the exact profile as the particles' rows are, within 1% of the surface speed of each other,
// at every height whose kernel support lies inside the layer. 10 particles deep for CI, 3 s from
// rest (a steady layer takes 20 s, too long for CI; the bar compares the two errors, which the
// start-up does not change); the exact profile is the continuum model's start-up at 3 s
// (bagnold.hpp), against which the particles' error and the grid's are both measured. The grid
// (w = l0, node spacing l0/2) has nodes at the rows' centres; there it weighs rows k - 1, k,
// k + 1 by 1/6, 2/3, 1/6, which differs from row k by l0^2 u''/6: for the Bagnold profile
// (1/8) (l0/depth)^2 sqrt(depth/(depth - y)) of u_s, 0.25% at the highest height compared, so
// 1% leaves room for the particles' disorder along the slope. The heights within 2 w of the
// base or of the surface (rows 0, 1, 8, 9) are left out: there the kernel's support leaves the
// layer, and the average is one-sided at the surface and mirrored at the base.
// Measured: at most 0.25% of u_s (the mean over the columns), each column within 0.5%.
TEST(GridOnIncline, BagnoldThroughTheGridMatchesTheParticles) {
  const double l0 = 3e-3, depth = 0.03, theta = 25.0 * std::numbers::pi / 180.0, t_end = 3.0;
  const CaseParams p =
      parse_case((kSourceDir / "cases" / "incline_bagnold.toml").string(),
                 {"numerics.spacing=3e-3", fmt::format("case.end_time={}", t_end),
                  "output.interval=0.5", "grid.spacing=1.5e-3", "grid.kernel_width=3e-3"});
  const fs::path dir = run_into(p, "incline");
  const auto frames = read_pvd(dir / "frames.pvd");
  const auto grids = read_pvd(dir / "grid.pvd");
  ASSERT_FALSE(frames.empty());
  ASSERT_EQ(frames.size(), grids.size());
  ASSERT_NEAR(grids.back().first, t_end, 1e-9);
  const auto rows = row_profile(read_vtu(dir / frames.back().second), l0);
  const Table g =
      read_csv(dir / (grids.back().second.substr(0, grids.back().second.size() - 4) + ".csv"));
  const double w = l0, h = 0.5 * l0;
  const auto exact = [&](double z) { return mu_i_layer_startup(theta, depth, z, {t_end}).front(); };
  const double u_s = exact(depth);
  std::printf("  incline 25 deg, 10 rows, t = %.1f s; exact surface speed %.4f m/s\n", t_end, u_s);
  std::printf("  %6s %9s %9s %9s %10s %10s\n", "y/l0", "exact", "particles", "grid", "grid-part",
              "col spread");
  int compared = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const double y = (k + 0.5) * l0;
    if (y - 2 * w < -1e-12 || y + 2 * w > depth + 1e-12) continue;
    // The node row at y: the mean over the grid's columns, and each column.
    double sum = 0.0, lo = 1e300, hi = -1e300;
    int columns = 0;
    for (std::size_t r = 0; r < g.rows(); ++r) {
      if (std::abs(g["y_m"][r] - y) > 1e-3 * h) continue;
      const double u = g["u_m_s"][r];
      ASSERT_TRUE(std::isfinite(u)) << "no material at y = " << y;
      sum += u;
      lo = std::min(lo, u);
      hi = std::max(hi, u);
      ++columns;
    }
    ASSERT_GT(columns, 0) << "no node at y = " << y;
    const double grid = sum / columns;
    const auto [y_row, u_row] = rows[k];
    const double err_particle = u_row - exact(y_row), err_grid = grid - exact(y);
    std::printf("  %6.2f %9.4f %9.4f %9.4f %+9.2f%% %9.2f%%\n", y / l0, exact(y), u_row, grid,
                100.0 * (err_grid - err_particle) / u_s, 100.0 * (hi - lo) / u_s);
    EXPECT_LT(std::abs(err_grid - err_particle), 0.01 * u_s) << "y = " << y;
    // Each column by itself too: the layer is uniform along the slope.
    EXPECT_LT(
        std::max(std::abs(lo - exact(y) - err_particle), std::abs(hi - exact(y) - err_particle)),
        0.01 * u_s)
        << "y = " << y;
    ++compared;
  }
  EXPECT_EQ(compared, 6);  // rows 2 to 7 of 10
  if (!std::getenv("GRANMPS_KEEP_RUNS")) fs::remove_all(dir);
}

// The keys' checks: each bad value is a CaseError that names its key.
TEST(GridKeys, BadValuesNameTheKey) {
  const std::string base =
      "[case]\ntype = \"tank\"\nend_time = 1.0\n[tank]\nlength = 1.0\n"
      "[[block]]\nx = [0.0, 0.5]\ny = [0.0, 0.5]\n[numerics]\nspacing = 0.1\n";
  const auto error = [&](const std::vector<std::string>& sets) {
    try {
      parse_case_text(base, "test.toml", sets);
    } catch (const CaseError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error({}), "");
  EXPECT_NE(error({"grid.spacing=-0.01"}).find("grid.spacing"), std::string::npos);
  EXPECT_NE(error({"grid.kernel_width=0"}).find("grid.kernel_width"), std::string::npos);
  EXPECT_NE(error({"grid.time_window=-1"}).find("grid.time_window"), std::string::npos);
  // The window may not reach past the frame before (output.interval = end_time / 50 = 0.02 s).
  EXPECT_NE(error({"grid.time_window=0.05"}).find("grid.time_window"), std::string::npos);
  EXPECT_EQ(error({"grid.time_window=0.02"}), "");

  // A kernel wider than a quarter of an incline's period is refused when the run sets up.
  const CaseParams incline =
      parse_case((kSourceDir / "cases" / "incline_bagnold.toml").string(),
                 {"numerics.spacing=3e-3", "grid.kernel_width=0.02", "case.end_time=0.01"});
  std::string message;
  try {
    run_into(incline, "wide_kernel");
  } catch (const CaseError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("grid.kernel_width"), std::string::npos) << message;
  fs::remove_all(fs::temp_directory_path() /
                 fmt::format("granmps_grid_wide_kernel_{}", ::getpid()));
}

}  // namespace
}  // namespace granmps
