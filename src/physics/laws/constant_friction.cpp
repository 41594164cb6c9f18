// A constant friction coefficient, mu = tan(phi): the Drucker-Prager-like plastic law of SPH
// granular models, regularised like mu(I) (docs/method.md, Rheology). Below the friction angle
// a layer on an incline holds (creeping at the cap's rate); above it, it accelerates.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "physics/rheology_law.hpp"

namespace granmps {

namespace {

class ConstantFriction final : public Rheology {
 public:
  ConstantFriction(double mu, double packing_fraction, PlasticRegularisation r)
      : mu_(mu), phi_(packing_fraction), r_(r) {}
  RheologyState evaluate(double shear_rate, double pressure) const override {
    const double yield = mu_ * std::max(pressure, 0.0);  // mu p+, Pa
    return {plastic_viscosity(yield, shear_rate, r_.kind, r_.eta_max, r_.smooth_rate), 0.0, mu_,
            phi_};
  }
  double max_viscosity() const override { return r_.eta_max; }
  std::string name() const override { return "constant_friction"; }

 private:
  double mu_;   // tan(phi)
  double phi_;  // volume fraction, reported as is
  PlasticRegularisation r_;
};

}  // namespace

const RheologyLaw& constant_friction_law() {
  static const RheologyLaw law{
      .name = "constant_friction",
      .doc = "a constant friction coefficient mu = tan(friction_angle) (Drucker-Prager-like)",
      .keys = {number_key("material.friction_angle", "deg", 20.9, 0.0, 89.0,
                          "phi of mu = tan(phi); 20.9 deg is mu_s of glass beads", true)},
      .shared_keys = {"material.grain_density", "material.packing_fraction", "material.eta_max",
                      "material.regularisation", "material.smooth_rate"},
      .check = reject_fluid_density,
      .density = grain_bulk_density,
      .make = [](const CaseParams& p) -> std::unique_ptr<Rheology> {
        const double phi = p.number("material.friction_angle") * std::numbers::pi / 180.0;
        return std::make_unique<ConstantFriction>(
            std::tan(phi), p.number("material.packing_fraction"), read_regularisation(p));
      }};
  return law;
}

}  // namespace granmps
