// Herschel-Bulkley: a yield stress and a power-law consistency, tau = tau_y + K |gamma|^n where
// it flows (mud, debris flows, pastes; Bingham for n = 1), regularised like mu(I)
// (docs/method.md, Rheology): eta = min(tau_y/r + K r^(n-1), eta_max) with r = |gamma| (cap) or
// sqrt(|gamma|^2 + smooth_rate^2) (smooth).
#include <algorithm>
#include <cmath>

#include "physics/rheology_law.hpp"

namespace granmps {

namespace {

class HerschelBulkley final : public Rheology {
 public:
  HerschelBulkley(double yield_stress, double consistency, double index, PlasticRegularisation r)
      : tau_y_(yield_stress), k_(consistency), n_(index), r_(r) {}
  RheologyState evaluate(double shear_rate, double) const override {
    const double rate = r_.kind == Regularisation::cap
                            ? shear_rate
                            : std::sqrt(shear_rate * shear_rate + r_.smooth_rate * r_.smooth_rate);
    // pow(0, n - 1) is 0, 1 or +inf for n above, at or below 1: the cap then takes over.
    const double eta = plastic_viscosity(tau_y_, shear_rate, r_.kind, r_.eta_max, r_.smooth_rate) +
                       k_ * std::pow(rate, n_ - 1.0);
    return {std::min(eta, r_.eta_max), 0.0, 0.0, 0.0};
  }
  double max_viscosity() const override { return r_.eta_max; }
  std::string name() const override { return "herschel_bulkley"; }

 private:
  double tau_y_;  // Pa
  double k_;      // Pa s^n
  double n_;
  PlasticRegularisation r_;
};

}  // namespace

const RheologyLaw& herschel_bulkley_law() {
  static const RheologyLaw law{
      .name = "herschel_bulkley",
      .doc = "Herschel-Bulkley, tau = yield_stress + consistency |gamma|^flow_index",
      .keys = {number_key("material.yield_stress", "Pa", 0.0, 0.0, unbounded,
                          "tau_y of Herschel-Bulkley"),
               positive_key("material.consistency", "Pa s^n", 1.0,
                            "K of Herschel-Bulkley (the viscosity for flow_index = 1)"),
               number_key("material.flow_index", "", 1.0, 0.0, 5.0,
                          "n of Herschel-Bulkley: below 1 shear-thinning, 1 Bingham", true)},
      .shared_keys = {"material.density", "material.eta_max", "material.regularisation",
                      "material.smooth_rate"},
      .check =
          [](const CaseParams& p) {
            if (p.number("material.consistency") >= p.number("material.eta_max"))
              p.fail("material.consistency", "must be below material.eta_max = " +
                                                 toml_number(p.number("material.eta_max")) +
                                                 " Pa s, the viscosity cap");
          },
      .density = fluid_density,
      .make = [](const CaseParams& p) -> std::unique_ptr<Rheology> {
        return std::make_unique<HerschelBulkley>(
            p.number("material.yield_stress"), p.number("material.consistency"),
            p.number("material.flow_index"), read_regularisation(p));
      }};
  return law;
}

}  // namespace granmps
