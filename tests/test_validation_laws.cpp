// Validation of the constant-friction and Herschel-Bulkley laws on the 25 deg incline of
// cases/incline_bagnold.toml and cases/incline_newtonian.toml (docs/method.md, Validation cases),
// at CI resolution (15 particles deep): the constant-friction layer holds above its friction angle
// and slides at its analytic acceleration below it; the Herschel-Bulkley film reaches its analytic
// plug velocity and plug depth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "run_helpers.hpp"

namespace granmps {
namespace {

using namespace granmps::testing;

constexpr double kTheta = 25.0 * std::numbers::pi / 180.0, kG = 9.81;  // rad, m/s^2

// The acceleration of the mean velocity between the second frame and the last, m/s^2.
double mean_acceleration(const RunOutput& r, double t1, double t2) {
  EXPECT_GE(r.late_frames.size(), 4u);
  return (mean_velocity(r.late_frames.back()) - mean_velocity(r.late_frames.at(1))) / (t2 - t1);
}

// The glass-bead layer of cases/incline_bagnold.toml with the constant-friction law at `phi` deg.
RunOutput run_constant_friction(double phi, double end_time) {
  const CaseParams p = parse_case(
      (kSourceDir / "cases" / "incline_bagnold.toml").string(),
      {"numerics.spacing=2e-3", fmt::format("case.end_time={}", end_time), "output.interval=0.1",
       "material.rheology=constant_friction", fmt::format("material.friction_angle={}", phi)});
  return run_and_load(p, fmt::format("friction{}", phi), 1, 0.0);
}

TEST(LawValidation, ConstantFrictionSlidesAtItsAccelerationBelowTheSlope) {
  // phi = 20 deg < 25 deg: tau/p = tan(theta) exceeds mu everywhere, and the layer's momentum
  // balance, with the base stress mu p, gives the mean velocity's acceleration
  // a = g (sin theta - tan(phi) cos theta), whatever the profile inside.
  const double phi = 20.0, t1 = 0.1, t2 = 0.3;
  const RunOutput r = run_constant_friction(phi, t2);
  ASSERT_EQ(r.summary.at("status"), "completed") << r.failure;
  const double a = mean_acceleration(r, t1, t2);
  const double exact =
      kG * (std::sin(kTheta) - std::tan(phi * std::numbers::pi / 180.0) * std::cos(kTheta));
  std::printf(
      "  constant friction %.0f deg: mean u %.4f m/s at %.1f s: a = %.4f m/s^2 from %.1f s, "
      "exact %.4f (ratio %.4f)\n",
      phi, mean_velocity(r.late_frames.back()), t2, a, t1, exact, a / exact);
  // The base's shear band is one or two rows thick (the law has no rate dependence to widen
  // it), and the first rows' |gamma|, from the corrected gradient over 2.1 l0, averages the band
  // with the slower-sheared rows above: eta = mu p / |gamma| comes out too high there and the
  // base holds more than mu p. Measured ratio 0.805 at 15 particles deep and 0.862 at 30 (l0 =
  // 1 mm; docs/performance.md has the runs): it converges with l0. The band [0.75, 1.02] takes
  // that and fails on a wrong friction: mu = tan(20.9 deg) (mu(I)'s mu_s) gives 0.66 with the
  // same error, a law without friction or a degree read as a radian far more.
  EXPECT_GT(a / exact, 0.75);
  EXPECT_LT(a / exact, 1.02);
}

TEST(LawValidation, ConstantFrictionHoldsAboveTheSlope) {
  // phi = 30 deg > 25 deg: the layer must hold: its mean velocity must not grow.
  const double phi = 30.0, t1 = 0.1, t2 = 0.3;
  const RunOutput r = run_constant_friction(phi, t2);
  ASSERT_EQ(r.summary.at("status"), "completed") << r.failure;
  const double a = mean_acceleration(r, t1, t2);
  const double u2 = mean_velocity(r.late_frames.back());
  const double a20 =
      kG * (std::sin(kTheta) - std::tan(20.0 * std::numbers::pi / 180.0) * std::cos(kTheta));
  std::printf(
      "  constant friction %.0f deg: mean u %.5f m/s at %.1f s (a = %.5f m/s^2 from %.1f s); "
      "the 20 deg layer's exact a = %.4f m/s^2, mean u %.4f m/s\n",
      phi, u2, t2, a, t1, a20, a20 * t2);
  // The release from the lattice's hydrostatic state moves the layer by half a millimetre in
  // the first 0.1 s (mean u 4.7 mm/s at 15 deep), then it holds: measured a = 0.0015 m/s^2,
  // 0.16% of the 20 deg layer's, with only the surface row, at p+ near 0, creeping. A layer that
  // slides at any friction below its slope's would exceed 2% of that acceleration at once, and
  // 5% of its mean velocity bounds the start's jolt.
  EXPECT_LT(std::abs(a), 0.02 * a20);
  EXPECT_LT(std::abs(u2), 0.05 * a20 * t2);
}

// Herschel-Bulkley film on the incline: the stress rho g sin(theta) (h - z) falls below tau_y
// above z_y = h - tau_y / (rho g sin theta), where the film moves as a plug; below it
// K (du/dz)^n = rho g sin(theta) (z_y - z), so that
//   u(z) = n/(n+1) (G/K)^(1/n) [z_y^(1+1/n) - (z_y - z)^(1+1/n)],  G = rho g sin(theta).
struct HerschelBulkleyFilm {
  double rho = 1500.0, h = 0.03, tau_y = 60.0, K = 20.0, n = 0.5;
  double G() const { return rho * kG * std::sin(kTheta); }
  double z_yield() const { return h - tau_y / G(); }
  double u(double z) const {
    const double zy = z_yield(), m = 1.0 + 1.0 / n;
    const double c = n / (n + 1.0) * std::pow(G() / K, 1.0 / n);
    return c * (std::pow(zy, m) - std::pow(std::max(zy - z, 0.0), m));
  }
};

TEST(LawValidation, HerschelBulkleyFilmReachesItsPlugProfile) {
  const HerschelBulkleyFilm hb;
  const double l0 = 2e-3;
  const CaseParams p = parse_case(
      (kSourceDir / "cases" / "incline_newtonian.toml").string(),
      {"numerics.spacing=2e-3", "case.end_time=1.5", "output.interval=0.5",
       "material.rheology=herschel_bulkley", fmt::format("material.yield_stress={}", hb.tau_y),
       fmt::format("material.consistency={}", hb.K), fmt::format("material.flow_index={}", hb.n)});
  const RunOutput r = run_and_load(p, "herschel_bulkley", 1);
  ASSERT_EQ(r.summary.at("status"), "completed") << r.failure;
  // Rows of the lattice (the film stays layered): mean u of each row at its mean height.
  const std::vector<std::pair<double, double>> profile = row_profile(r.last_frame, l0);
  const double u_plug = hb.u(hb.h);
  // The plug: the rows above z_y move together at the plug velocity.
  double plug_sum = 0.0, plug_min = 1e300, plug_max = -1e300, err2 = 0.0;
  int plug_rows = 0;
  for (const auto& [z, u] : profile) {
    err2 += (u - hb.u(z)) * (u - hb.u(z));
    if (z < hb.z_yield() + 0.5 * l0) continue;
    plug_sum += u;
    plug_min = std::min(plug_min, u);
    plug_max = std::max(plug_max, u);
    ++plug_rows;
  }
  const double plug = plug_sum / plug_rows;
  const double l2 = std::sqrt(err2 / static_cast<double>(profile.size())) / u_plug;
  // The plug's depth: where the profile reaches 99% of the plug's speed, interpolated between
  // rows, against the exact profile's 99% height z_y (1 - 0.01^(n/(n+1))).
  double z99 = profile.back().first;
  for (std::size_t k = 1; k < profile.size(); ++k)
    if (profile[k].second >= 0.99 * plug && profile[k - 1].second < 0.99 * plug) {
      const auto [za, ua] = profile[k - 1];
      const auto [zb, ub] = profile[k];
      z99 = za + (0.99 * plug - ua) / (ub - ua) * (zb - za);
      break;
    }
  const double z99_exact = hb.z_yield() * (1.0 - std::pow(0.01, hb.n / (hb.n + 1.0)));
  std::printf(
      "  Herschel-Bulkley film: plug %.4f m/s over %d rows (spread %.4f), exact %.4f; "
      "99%% height %.4f m, exact %.4f; L2 error %.2f%% of the plug speed\n",
      plug, plug_rows, plug_max - plug_min, u_plug, z99, z99_exact, 100.0 * l2);
  // The sheared layer's viscosity varies by a factor of 2 over its lowest rows, where the
  // pair viscosities' harmonic means over the Laplacian's 3.1 l0 carry less stress than the
  // exact profile's: the film is slow by O(l0/h). Measured: plug 9.7% slow at 15 particles deep
  // (within 2% of its value at 3 s) and 4.0% at 30 (2 s), L2 error 10.5% and 5%; the 99% height
  // 1.2 l0 and 1.5 l0 above the exact one (the kernel rounds the profile's corner at the yield
  // surface). 12%, 15% and the Laplacian radius take that and fail on a wrong law: by the exact
  // profile, tau_y 20% high makes the plug 26% slower, n = 1 read for 0.5 76% slower.
  EXPECT_NEAR(plug / u_plug, 1.0, 0.12);
  EXPECT_LT((plug_max - plug_min) / u_plug, 0.02);  // rigid: measured 0.01%
  EXPECT_NEAR(z99, z99_exact, 3.1 * l0);
  EXPECT_LT(l2, 0.15);
}

}  // namespace
}  // namespace granmps
