// mu(I) rheology (Jop, Forterre & Pouliquen 2006) with glass-bead parameters, its cap and smooth
// regularisations, and the Newtonian law (docs/method.md, Rheology).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "physics/rheology.hpp"

namespace granmps {
namespace tests {
namespace {

// A handful of flops on O(1) numbers: a few ulps, so 1e-14 relative is "exact" for these checks.
constexpr double kExact = 1e-14;

double deg(double d) {
  return d * std::numbers::pi / 180.0;
}

MuIParameters glass_beads() {
  MuIParameters p;
  p.mu_s = std::tan(deg(20.9));
  p.mu_2 = std::tan(deg(32.76));
  p.I0 = 0.279;
  p.grain_diameter = 0.5e-3;  // m
  p.grain_density = 2500.0;   // kg/m^3
  return p;
}

// Independent statement of the law in the form docs/method.md writes it.
double mu_of_I(const MuIParameters& p, double I) {
  return I == 0.0 ? p.mu_s : p.mu_s + (p.mu_2 - p.mu_s) / (p.I0 / I + 1.0);
}

TEST(Rheology, DefaultsAreGlassBeads) {
  const MuIParameters defaults;
  const MuIParameters exact = glass_beads();
  // The method prints 0.38186 and 0.64347 (5 decimals): the defaults agree to half a unit there.
  EXPECT_NEAR(defaults.mu_s, exact.mu_s, 5e-6);
  EXPECT_NEAR(defaults.mu_2, exact.mu_2, 5e-6);
  EXPECT_EQ(defaults.I0, 0.279);
}

TEST(Rheology, FrictionLimits) {
  const MuIParameters p = glass_beads();
  const MuI law(p);
  EXPECT_EQ(law.friction(0.0), p.mu_s);  // I -> 0: mu_s exactly (the I/(I0+I) term is 0)
  EXPECT_NEAR(law.friction(p.I0), 0.5 * (p.mu_s + p.mu_2), kExact);
  const double big = law.friction(1e6);
  // mu_2 - mu(1e6) = (mu_2 - mu_s) I0 / (I0 + 1e6) = 7.3e-8: within 1e-7 of mu_2, from below.
  EXPECT_NEAR(big, p.mu_2, 1e-7);
  EXPECT_LT(big, p.mu_2);
  EXPECT_NEAR(big, p.mu_2 - (p.mu_2 - p.mu_s) * p.I0 / (p.I0 + 1e6), kExact);
  // Monotone between the limits, matching the printed law at a few points.
  double last = law.friction(0.0);
  for (double I : {1e-4, 1e-2, 0.1, 0.279, 1.0, 10.0}) {
    const double mu = law.friction(I);
    EXPECT_NEAR(mu, mu_of_I(p, I), kExact) << "I " << I;
    EXPECT_GT(mu, last);
    last = mu;
  }
}

TEST(Rheology, InertialNumberAndViscosity) {
  const MuIParameters p = glass_beads();
  const MuI law(p);
  for (double gamma : {2.0, 10.0, 200.0})
    for (double pressure : {50.0, 1000.0, 2e4}) {
      SCOPED_TRACE(::testing::Message() << "|gamma| " << gamma << " p " << pressure);
      const double I = gamma * p.grain_diameter * std::sqrt(p.grain_density / pressure);
      EXPECT_NEAR(law.inertial_number(gamma, pressure), I, kExact * I);
      const RheologyState s = law.evaluate(gamma, pressure);
      EXPECT_NEAR(s.I, I, kExact * I);
      EXPECT_NEAR(s.mu, mu_of_I(p, I), kExact);
      const double eta = mu_of_I(p, I) * pressure / gamma;
      ASSERT_LT(eta, p.eta_max);  // these states are below the cap
      EXPECT_NEAR(s.eta, eta, kExact * eta);
      EXPECT_NEAR(s.phi, p.phi_max - p.delta_phi * I, kExact);
    }
  // A hand value: |gamma| = 10/s, p = 1000 Pa: I = 10 * 5e-4 * sqrt(2.5) = 7.9057e-3.
  EXPECT_NEAR(law.evaluate(10.0, 1000.0).I, 7.90569415e-3, 1e-11);  // 9 digits given
}

TEST(Rheology, CapHoldsAtSmallShearRates) {
  MuIParameters p = glass_beads();
  p.eta_max = 100.0;  // Pa s
  const MuI law(p);
  EXPECT_EQ(law.max_viscosity(), 100.0);
  const double pressure = 1000.0;
  // mu p / |gamma| > eta_max below |gamma| = mu_s p / eta_max ~ 3.8/s: the cap must hold.
  for (double gamma : {0.0, 1e-12, 1e-6, 1e-2, 1.0, 3.0})
    EXPECT_EQ(law.evaluate(gamma, pressure).eta, 100.0) << "|gamma| " << gamma;
  // Above it the law itself applies again.
  const RheologyState s = law.evaluate(50.0, pressure);
  EXPECT_LT(s.eta, 100.0);
  EXPECT_NEAR(s.eta, s.mu * pressure / 50.0, kExact * s.eta);
  // At rest: I = 0, mu = mu_s.
  const RheologyState rest = law.evaluate(0.0, pressure);
  EXPECT_EQ(rest.I, 0.0);
  EXPECT_EQ(rest.mu, p.mu_s);
}

TEST(Rheology, NoStrengthWithoutPressure) {
  // docs/method.md, Rheology: p+ = max(p, 0) and mu p -> 0 at the free surface, so eta -> 0.
  for (Regularisation reg : {Regularisation::cap, Regularisation::smooth}) {
    MuIParameters p = glass_beads();
    p.regularisation = reg;
    const MuI law(p);
    for (double pressure : {0.0, -500.0})
      for (double gamma : {0.0, 1.0}) {
        const RheologyState s = law.evaluate(gamma, pressure);
        EXPECT_EQ(s.eta, 0.0) << "p " << pressure << " |gamma| " << gamma;
        EXPECT_TRUE(std::isfinite(s.I));
        EXPECT_TRUE(std::isfinite(s.mu));
      }
  }
}

TEST(Rheology, SmoothRegularisation) {
  MuIParameters p = glass_beads();
  p.regularisation = Regularisation::smooth;
  p.smooth_rate = 0.1;  // 1/s
  p.eta_max = 1e12;     // far above every value below, so only the smooth law acts
  const MuI law(p);
  const double pressure = 800.0;
  for (double gamma : {0.0, 0.01, 0.1, 1.0, 30.0}) {
    const RheologyState s = law.evaluate(gamma, pressure);
    const double I = gamma * p.grain_diameter * std::sqrt(p.grain_density / pressure);
    const double expected =
        mu_of_I(p, I) * pressure / std::sqrt(gamma * gamma + p.smooth_rate * p.smooth_rate);
    EXPECT_NEAR(s.eta, expected, kExact * expected) << "|gamma| " << gamma;
    EXPECT_NEAR(s.I, I, kExact * (I + 1e-300));
  }
  // At rest: finite, mu_s p / lambda.
  EXPECT_NEAR(law.evaluate(0.0, pressure).eta, p.mu_s * pressure / 0.1,
              kExact * p.mu_s * pressure / 0.1);
}

TEST(Rheology, Newtonian) {
  const Newtonian water(1e-3);
  for (double gamma : {0.0, 1.0, 1e4})
    for (double pressure : {-10.0, 0.0, 1e5}) {
      const RheologyState s = water.evaluate(gamma, pressure);
      EXPECT_EQ(s.eta, 1e-3);
      EXPECT_EQ(s.I, 0.0);
      EXPECT_EQ(s.mu, 0.0);
      EXPECT_EQ(s.phi, 0.0);
    }
  EXPECT_EQ(water.max_viscosity(), 1e-3);
  EXPECT_EQ(water.name(), "newtonian");
  EXPECT_EQ(MuI(glass_beads()).name(), "mu_i");
}

}  // namespace
}  // namespace tests
}  // namespace granmps
