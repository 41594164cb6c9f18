// The Newtonian fluid: a constant viscosity (water, the dam break and the Nusselt film).
#include "physics/rheology_law.hpp"

namespace granmps {

const RheologyLaw& newtonian_law() {
  static const RheologyLaw law{
      .name = "newtonian",
      .doc = "a constant viscosity",
      .keys = {positive_key("material.density", "kg/m^3", std::nullopt,
                            "density of a fluid (a granular law takes its bulk density "
                            "packing_fraction * grain_density)",
                            "1000"),
               number_key("material.viscosity", "Pa s", 1.0e-3, 0.0, unbounded,
                          "Newtonian viscosity")},
      .shared_keys = {},
      .check = nullptr,
      .density = fluid_density,
      .make = [](const CaseParams& p) -> std::unique_ptr<Rheology> {
        return std::make_unique<Newtonian>(p.number("material.viscosity"));
      }};
  return law;
}

}  // namespace granmps
