// The mu(I) rheology of Jop, Forterre & Pouliquen (2006), docs/method.md, Rheology: the glass
// beads of the seed paper by default.
#include <fmt/format.h>

#include "physics/rheology_law.hpp"

namespace granmps {

const RheologyLaw& mu_i_law() {
  static const RheologyLaw law{
      .name = "mu_i",
      .doc = "mu(I) of Jop, Forterre & Pouliquen (2006)",
      .keys = {positive_key("material.grain_diameter", "m", 0.5e-3, "d_s, grain diameter"),
               positive_key("material.grain_density", "kg/m^3", 2500.0, "rho_s, grain density"),
               number_key("material.packing_fraction", "", 0.6, 0.0, 1.0,
                          "phi_0: bulk density rho_b = phi_0 rho_s", true),
               number_key("material.mu_s", "", 0.38186, 0.0, unbounded,
                          "mu(0), tan(20.9 deg) for glass beads"),
               number_key("material.mu_2", "", 0.64347, 0.0, unbounded,
                          "mu(inf), tan(32.76 deg) for glass beads"),
               positive_key("material.I0", "", 0.279, "I0 of Jop et al. (2006)"),
               positive_key("material.eta_max", "Pa s", 1.0e4,
                            "viscosity cap of the quasi-static core"),
               choice_key<Regularisation>(
                   "material.regularisation", "cap",
                   {{"cap", Regularisation::cap}, {"smooth", Regularisation::smooth}},
                   "eta = min(tau_y/|gamma|, eta_max), or tau_y/sqrt(|gamma|^2 + smooth_rate^2), "
                   "with the yield stress tau_y (mu p for a granular law)"),
               positive_key("material.smooth_rate", "1/s", 1.0e-3,
                            "lambda of the smooth regularisation"),
               number_key("material.phi_max", "", 0.6, 0.0, 1.0,
                          "phi_max of phi = phi_max - delta_phi I", true),
               number_key("material.delta_phi", "", 0.2, 0.0, unbounded, "delta_phi of phi(I)")},
      .shared_keys = {},
      .check =
          [](const CaseParams& p) {
            reject_fluid_density(p);
            if (!(p.number("material.mu_2") > p.number("material.mu_s")))
              p.fail("material.mu_2",
                     "must exceed material.mu_s = " + toml_number(p.number("material.mu_s")));
          },
      .density = grain_bulk_density,
      .make = [](const CaseParams& p) -> std::unique_ptr<Rheology> {
        MuIParameters m;
        m.grain_diameter = p.number("material.grain_diameter");
        m.grain_density = p.number("material.grain_density");
        m.mu_s = p.number("material.mu_s");
        m.mu_2 = p.number("material.mu_2");
        m.I0 = p.number("material.I0");
        const PlasticRegularisation r = read_regularisation(p);
        m.eta_max = r.eta_max;
        m.regularisation = r.kind;
        m.smooth_rate = r.smooth_rate;
        m.phi_max = p.number("material.phi_max");
        m.delta_phi = p.number("material.delta_phi");
        return std::make_unique<MuI>(m);
      }};
  return law;
}

}  // namespace granmps
