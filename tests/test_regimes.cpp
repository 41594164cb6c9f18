// The flow regimes of analysis/regimes.hpp (docs/method.md, Flow regimes): the classification
// on particles whose fields are set by hand, the interface and the flowing layer's fit on layers
// of known shape, and the seed's findings on the collapse of a tall column.
#include <gtest/gtest.h>

#include <cmath>

#include "analysis/regimes.hpp"
#include "run_helpers.hpp"

namespace granmps {
namespace {

constexpr double rho = 1500.0, g = 9.81;  // kg/m^3, m/s^2

// A layer of the lattice of spacing l0, nx by ny sites on the floor, with the fields that the
// classification reads: a hydrostatic pressure, zero acceleration, I = 1e-4 (at rest).
void layer(ParticleSet<2>& ps, int nx, int ny, double l0) {
  ps.add_scalar("I");
  ps.add_scalar("tau_xy");
  ps.add_vector(acceleration_field);
  register_regime_averages(ps);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) ps.add(Vec<2>{(i + 0.5) * l0, (j + 0.5) * l0}, Kind::fluid);
  for (std::size_t k = 0; k < ps.size(); ++k) {
    ps.pressure()[k] = rho * g * (ny * l0 - ps.position()[k][1]);
    ps.scalar("I")[k] = 1e-4;
  }
}

TEST(Regimes, ClassifiedByInertialNumberPressureAndAcceleration) {
  const double l0 = 1e-3;
  ParticleSet<2> ps;
  layer(ps, 4, 10, l0);
  ps.add(Vec<2>{0.5 * l0, -0.5 * l0}, Kind::wall);
  const Vec<2> gravity{0.0, -g};
  // The column x = 0.5 l0 (sites 0-9): site 9, the top, falls freely (no pressure, a = g);
  // site 8 has no pressure but rests on its contacts (a = 0); site 5 flows (I above 1e-3);
  // site 3 is unloaded (p = 0.05 of its overburden) and falls at 0.6 g: free fall within the
  // default tolerance of 0.5 g; site 2 falls at 0.4 g: not.
  auto& a = ps.vector(acceleration_field);
  auto& p = ps.pressure();
  p[9] = 0.0;
  a[9] = gravity;
  p[8] = 0.0;
  ps.scalar("I")[5] = 0.02;
  p[3] *= 0.05;
  a[3] = 0.6 * gravity;
  p[2] *= 0.05;
  a[2] = 0.4 * gravity;
  advance_regime_averages(ps, 1e-4, 0.0);  // the averages take the fields as set
  classify_regimes(ps, gravity, rho, l0, RegimeThresholds{});
  const auto& r = ps.integer(regime_field);
  const auto is = [&](std::size_t k, Regime want) { return r[k] == static_cast<int>(want); };
  EXPECT_TRUE(is(9, Regime::free_fall));
  EXPECT_TRUE(is(8, Regime::quasi_static));
  EXPECT_TRUE(is(5, Regime::flowing));
  EXPECT_TRUE(is(3, Regime::free_fall));
  EXPECT_TRUE(is(2, Regime::quasi_static));
  EXPECT_TRUE(is(0, Regime::quasi_static));
  EXPECT_TRUE(is(ps.size() - 1, Regime::none));  // the wall
  // A stricter tolerance drops site 3 from the free fall.
  RegimeThresholds strict;
  strict.free_fall_acceleration_tolerance = 0.2;
  classify_regimes(ps, gravity, rho, l0, strict);
  EXPECT_TRUE(is(3, Regime::quasi_static));
  // Averaged over tau = 10 dt, a free fall that starts in the last step is not yet one: the
  // average acceleration is a tenth of g.
  a[3] = gravity;
  advance_regime_averages(ps, 1e-4, 0.0);
  a[3] = Vec<2>::zero();
  advance_regime_averages(ps, 1e-4, 0.0);
  a[3] = gravity;
  advance_regime_averages(ps, 1e-4, 1e-3);
  EXPECT_NEAR(ps.vector(averaged_acceleration_field)[3][1], -0.1 * g, 1e-12);
  classify_regimes(ps, gravity, rho, l0, RegimeThresholds{});
  EXPECT_TRUE(is(3, Regime::quasi_static));
}

TEST(Regimes, StatisticsAreEachRegionsMeanAndSpread) {
  const double l0 = 1e-3;
  ParticleSet<2> ps;
  layer(ps, 2, 4, l0);
  ps.add_int(regime_field);
  auto& r = ps.integer(regime_field);
  auto& tau = ps.scalar("tau_xy");
  // Quasi-static: tau = 10, 30 Pa; flowing: -20 Pa (twice), at 1 m/s; the rest free fall.
  const std::vector<int> regime = {1, 1, 2, 2, 3, 3, 3, 3};
  const std::vector<double> stress = {10.0, 30.0, -20.0, -20.0, 0.0, 0.0, 0.0, 0.0};
  for (std::size_t k = 0; k < ps.size(); ++k) {
    r[k] = regime[k];
    tau[k] = stress[k];
    if (regime[k] == 2) ps.velocity()[k] = Vec<2>{0.6, -0.8};
  }
  const std::vector<RegionStats> s = region_stats(ps, l0);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].particles, 2u);
  EXPECT_DOUBLE_EQ(s[0].size, 2.0 * l0 * l0);
  EXPECT_DOUBLE_EQ(s[0].tau_mean, 20.0);
  EXPECT_NEAR(s[0].tau_std, 10.0, 1e-12);
  EXPECT_DOUBLE_EQ(s[1].tau_mean, -20.0);
  EXPECT_DOUBLE_EQ(s[1].abs_tau_mean, 20.0);
  EXPECT_NEAR(s[1].speed_mean, 1.0, 1e-15);
  EXPECT_EQ(s[2].particles, 4u);
  EXPECT_DOUBLE_EQ(s[2].abs_tau_mean, 0.0);
}

// A static layer 8 spacings deep under a flowing one 12 deep, with a linear velocity in the
// flowing layer: the interface lies at 8 l0 in every bin (the layer's exact boundary) and the fit
// recovers the line exactly (R^2 = 1 to round-off).
TEST(Regimes, InterfaceAndFitOfAStaticLayerUnderALinearFlow) {
  const double l0 = 1e-3, slope = 50.0, u0 = -0.2;  // 1/s, m/s
  ParticleSet<2> ps;
  layer(ps, 30, 20, l0);
  ps.add_int(regime_field);
  for (std::size_t k = 0; k < ps.size(); ++k) {
    const double y = ps.position()[k][1];
    const bool flowing = y > 8.0 * l0;
    ps.integer(regime_field)[k] =
        static_cast<int>(flowing ? Regime::flowing : Regime::quasi_static);
    ps.velocity()[k] = Vec<2>{flowing ? u0 + slope * y : 0.0, 0.0};
  }
  const InterfaceProfile itf = static_interface(ps, 0.0, 30 * l0, l0);
  ASSERT_EQ(itf.x.size(), 30u);
  for (std::size_t b = 0; b < itf.x.size(); ++b) {
    EXPECT_NEAR(itf.y_interface[b], 8.0 * l0, 1e-12);
    EXPECT_NEAR(itf.h[b], 20.0 * l0, 1e-12);
  }
  const FlowingFit fit = fit_flowing_layer(ps, itf, 15.0 * l0, l0);
  EXPECT_EQ(fit.bins, 12);
  EXPECT_NEAR(fit.slope, slope, 1e-9);
  EXPECT_NEAR(fit.intercept, u0, 1e-12);
  EXPECT_NEAR(fit.r_squared, 1.0, 1e-12);
}

}  // namespace
}  // namespace granmps

namespace granmps {
namespace {

// The seed's findings on the collapse of a = 7 (docs/method.md, Flow regimes): a free-falling top
// whose shear stress is very small, and a quasi-static core whose shear stress exceeds the
// flowing layer's. Run at 20 particles across L0 (the shipped case has 40) to t* = 2.05; the
// region means are averaged over the rows within t* +- 0.05, as `granmps regimes` does, since a
// step's stress carries the pressure's step-to-step noise. At 40 across the ratios are 0.013 and
// 1.82 at t* = 1, 0.034 and 2.09 at t* = 2; at 20 across (this test) 0.028 and 1.51 at t* = 1,
// 0.050 and 1.81 at t* = 2. The bars are the issue's: the top's mean |tau_xy| below 10% of the
// core's, and the core's above the flowing layer's. By t* = 1 the free-falling top has mostly
// landed (17 and 10 grains at t* = 1 and 2 here): it is the large region of t* < 0.6.
TEST(RegimesValidation, TallColumnHasAStressFreeTopAndAStifferCore) {
  const CaseParams p = parse_case((testing::kSourceDir / "cases" / "column_a7.toml").string(),
                                  {"numerics.spacing=2.5e-3", "case.end_time=0.388",
                                   "output.interval=0.1", "grid.write=false"});
  const testing::RunOutput r = testing::run_and_load(p, "regimes_a7", 2);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  ASSERT_GT(r.regimes.rows(), 0u);
  const auto& ts = r.regimes["t_star"];
  const auto mean_near = [&](double at, const std::string& column) {
    double sum = 0.0, n = 0.0;
    for (std::size_t k = 0; k < r.regimes.rows(); ++k)
      if (std::abs(ts[k] - at) <= 0.05 && std::isfinite(r.regimes[column][k])) {
        sum += r.regimes[column][k];
        n += 1.0;
      }
    return n > 0.0 ? sum / n : std::nan("");
  };
  // Early on the upper portion falls: at t* = 0.5, 56% of the grains at 20 across (1568 of 2800)
  // are in free fall; the bar, a quarter, says the top is a region and not a few droplets.
  const double material = r.summary.at("fluid_particles").get<double>();
  const double early = mean_near(0.5, "free_fall_particles");
  std::printf("  t* = 0.5: %.0f of %.0f grains in free fall\n", early, material);
  EXPECT_GT(early, 0.25 * material);
  for (const double at : {1.0, 2.0}) {
    const double core = mean_near(at, "quasi_static_abs_tau_xy_mean_Pa"),
                 flowing = mean_near(at, "flowing_abs_tau_xy_mean_Pa"),
                 top = mean_near(at, "free_fall_abs_tau_xy_mean_Pa"),
                 falling = mean_near(at, "free_fall_particles");
    std::printf(
        "  t* = %.0f: mean |tau_xy| core %.1f Pa, flowing %.1f Pa, free-falling top %.2f Pa "
        "(%.0f particles); top/core %.3f, core/flowing %.2f\n",
        at, core, flowing, top, falling, top / core, core / flowing);
    EXPECT_GT(falling, 0.0) << "no free-falling top at t* = " << at;
    EXPECT_LT(top, 0.1 * core) << "t* = " << at;
    EXPECT_GT(core, flowing) << "t* = " << at;
  }
}

}  // namespace
}  // namespace granmps
