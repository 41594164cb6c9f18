// The registered rheology laws beyond mu(I): the constant-friction (Drucker-Prager-like) law and
// Herschel-Bulkley, built through their registrations from a parsed case as a run builds them;
// their limits, regularisations and frame invariance (docs/method.md, Rheology).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "cases/params.hpp"
#include "mps/operators.hpp"
#include "physics/rheology_law.hpp"

namespace granmps {
namespace {

// A handful of flops on O(1) numbers: a few ulps, so 1e-14 relative is "exact" for these checks.
constexpr double kExact = 1e-14;

// The law of a minimal incline case with these [material] settings, built by its registration.
std::unique_ptr<Rheology> law_of(const std::vector<std::string>& material) {
  std::vector<std::string> sets = material;
  const CaseParams p = parse_case_text(
      "[case]\ntype = \"incline\"\nend_time = 1.0\n[incline]\nangle = 25.0\ndepth = 0.02\n"
      "[numerics]\nspacing = 0.002\n",
      "law.toml", sets);
  return rheology_law(p.string("material.rheology")).make(p);
}

double tan_deg(double deg) {
  return std::tan(deg * std::numbers::pi / 180.0);
}

TEST(RheologyLaws, EveryLawIsAChoiceAndOwnsItsKeys) {
  const KeySpec* rheology = find_key_spec("material.rheology");
  ASSERT_NE(rheology, nullptr);
  std::vector<std::string> names;
  for (const RheologyLaw* law : rheology_laws()) {
    names.push_back(law->name);
    ASSERT_NE(law->make, nullptr) << law->name;
    ASSERT_NE(law->density, nullptr) << law->name;
    for (const KeySpec& k : law->keys) {
      EXPECT_TRUE(k.key.starts_with("material.")) << k.key;
      EXPECT_NE(find_key_spec(k.key), nullptr) << k.key;
      // The reference's meaning names the law.
      EXPECT_NE(find_key_spec(k.key)->doc.find(law->name), std::string::npos) << k.key;
      // Owned by one law only: the others share it by name.
      int owners = 0;
      for (const RheologyLaw* other : rheology_laws())
        owners += std::any_of(other->keys.begin(), other->keys.end(),
                              [&](const KeySpec& o) { return o.key == k.key; });
      EXPECT_EQ(owners, 1) << k.key;
    }
    for (const std::string& key : law->shared_keys)
      EXPECT_NE(find_key_spec(key), nullptr) << law->name << " shares " << key;
  }
  EXPECT_EQ(rheology->choices, names);
  for (const char* name : {"newtonian", "mu_i", "constant_friction", "herschel_bulkley"})
    EXPECT_NO_THROW(rheology_law(name)) << name;
  EXPECT_THROW(rheology_law("no_such_law"), std::logic_error);
}

TEST(RheologyLaws, ConstantFrictionCarriesTanPhiTimesPressure) {
  const double phi = 30.0, eta_max = 100.0;  // deg, Pa s
  const auto law =
      law_of({"material.rheology=constant_friction", fmt::format("material.friction_angle={}", phi),
              fmt::format("material.eta_max={}", eta_max)});
  const double mu = tan_deg(phi);
  EXPECT_EQ(law->name(), "constant_friction");
  EXPECT_EQ(law->max_viscosity(), eta_max);
  for (double pressure : {10.0, 1000.0, 2e4}) {
    // Above |gamma| = mu p / eta_max the shear stress eta |gamma| is the yield stress mu p,
    // whatever the rate: the law has no rate dependence (unlike mu(I)).
    for (double factor : {1.5, 10.0, 1e4}) {
      const double gamma = factor * mu * pressure / eta_max;
      const RheologyState s = law->evaluate(gamma, pressure);
      EXPECT_NEAR(s.eta * gamma, mu * pressure, kExact * mu * pressure) << gamma;
      EXPECT_NEAR(s.mu, mu, kExact);
      EXPECT_EQ(s.I, 0.0);
    }
    // Below it the cap holds.
    for (double gamma : {0.0, 1e-9, 0.5 * mu * pressure / eta_max})
      EXPECT_EQ(law->evaluate(gamma, pressure).eta, eta_max) << gamma;
  }
  // No strength without pressure (p+ = max(p, 0)).
  for (double pressure : {0.0, -300.0})
    for (double gamma : {0.0, 2.0}) EXPECT_EQ(law->evaluate(gamma, pressure).eta, 0.0);
  // The bulk density of the grains, phi_0 rho_s.
  const CaseParams p = parse_case_text(
      "[case]\ntype = \"incline\"\nend_time = 1.0\n[incline]\nangle = 25.0\ndepth = 0.02\n"
      "[material]\nrheology = \"constant_friction\"\ngrain_density = 2000.0\n"
      "packing_fraction = 0.5\n[numerics]\nspacing = 0.002\n",
      "cf.toml");
  EXPECT_EQ(rheology_law("constant_friction").density(p), 1000.0);
}

TEST(RheologyLaws, ConstantFrictionSmoothRegularisation) {
  const double lambda = 0.1;  // 1/s
  const auto law =
      law_of({"material.rheology=constant_friction", "material.friction_angle=25.0",
              "material.regularisation=smooth", fmt::format("material.smooth_rate={}", lambda),
              "material.eta_max=1e12"});  // far above every value below: only the smooth law acts
  const double mu = tan_deg(25.0), pressure = 800.0;
  for (double gamma : {0.0, 0.01, 0.1, 1.0, 30.0}) {
    const double expected = mu * pressure / std::sqrt(gamma * gamma + lambda * lambda);
    EXPECT_NEAR(law->evaluate(gamma, pressure).eta, expected, kExact * expected) << gamma;
  }
}

TEST(RheologyLaws, HerschelBulkleyStressIsYieldPlusPowerLaw) {
  const double tau_y = 50.0, K = 3.0, eta_max = 1e6;  // Pa, Pa s^n, Pa s
  for (double n : {0.4, 1.0, 1.7}) {
    SCOPED_TRACE(::testing::Message() << "n " << n);
    const auto law = law_of(
        {"material.rheology=herschel_bulkley", fmt::format("material.yield_stress={}", tau_y),
         fmt::format("material.consistency={}", K), fmt::format("material.flow_index={}", n),
         fmt::format("material.eta_max={}", eta_max)});
    EXPECT_EQ(law->name(), "herschel_bulkley");
    for (double gamma : {0.5, 3.0, 40.0, 1e3}) {
      const double tau = tau_y + K * std::pow(gamma, n);
      EXPECT_NEAR(law->evaluate(gamma, 123.0).eta * gamma, tau, kExact * tau) << gamma;
    }
    // At rest the cap: the yield stress holds the material.
    EXPECT_EQ(law->evaluate(0.0, 0.0).eta, eta_max);
    // Pressure-independent.
    EXPECT_EQ(law->evaluate(2.0, 0.0).eta, law->evaluate(2.0, 1e5).eta);
  }
  // Without a yield stress and n = 1 it is the Newtonian fluid of viscosity K at any rate.
  const auto bingham0 = law_of({"material.rheology=herschel_bulkley", "material.consistency=2.5"});
  for (double gamma : {0.0, 1e-6, 1.0, 1e4}) EXPECT_EQ(bingham0->evaluate(gamma, 0.0).eta, 2.5);
}

TEST(RheologyLaws, HerschelBulkleySmoothRegularisation) {
  const double tau_y = 20.0, K = 2.0, n = 0.5, lambda = 0.05;
  const auto law =
      law_of({"material.rheology=herschel_bulkley", fmt::format("material.yield_stress={}", tau_y),
              fmt::format("material.consistency={}", K), fmt::format("material.flow_index={}", n),
              "material.regularisation=smooth", fmt::format("material.smooth_rate={}", lambda),
              "material.eta_max=1e12"});
  for (double gamma : {0.0, 0.01, 1.0, 100.0}) {
    const double r = std::sqrt(gamma * gamma + lambda * lambda);
    const double expected = tau_y / r + K * std::pow(r, n - 1.0);
    EXPECT_NEAR(law->evaluate(gamma, 0.0).eta, expected, kExact * expected) << gamma;
  }
}

// |gamma| is the invariant sqrt(0.5 gamma:gamma) of the strain rate, so the viscosity of a
// simple shear of rate s is the same in any orientation, and a rigid rotation has none.
TEST(RheologyLaws, ViscosityIsFrameInvariant) {
  const std::vector<std::unique_ptr<Rheology>> laws = [] {
    std::vector<std::unique_ptr<Rheology>> l;
    l.push_back(law_of({"material.rheology=constant_friction", "material.eta_max=1e3"}));
    l.push_back(
        law_of({"material.rheology=herschel_bulkley", "material.yield_stress=10.0",
                "material.consistency=0.5", "material.flow_index=0.6", "material.eta_max=1e3"}));
    return l;
  }();
  const double s = 7.0, pressure = 400.0;  // 1/s, Pa
  for (const auto& law : laws) {
    SCOPED_TRACE(law->name());
    const double eta = law->evaluate(s, pressure).eta;
    for (double angle : {0.0, 0.3, 1.0, 2.5}) {
      // G' = R G R^T for G = s e_x e_y^T, rotated by `angle` about z (2D and 3D).
      const double c = std::cos(angle), sn = std::sin(angle);
      Mat<3> G = Mat<3>::zero();
      const double ex[2] = {c, sn}, ey[2] = {-sn, c};
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) G.m[a][b] = s * ex[a] * ey[b];
      Mat<2> G2 = Mat<2>::zero();
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) G2.m[a][b] = G.m[a][b];
      EXPECT_NEAR(shear_rate(G), s, kExact * s);
      EXPECT_NEAR(shear_rate(G2), s, kExact * s);
      EXPECT_NEAR(law->evaluate(shear_rate(G), pressure).eta, eta, 1e-12 * eta);
    }
    // A rigid rotation at rate s: no strain rate, the cap of a yield-stress law.
    Mat<2> W = Mat<2>::zero();
    W.m[0][1] = s;
    W.m[1][0] = -s;
    EXPECT_EQ(shear_rate(W), 0.0);
    EXPECT_EQ(law->evaluate(shear_rate(W), pressure).eta, 1e3);
  }
}

}  // namespace
}  // namespace granmps
