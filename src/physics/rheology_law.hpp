// Rheology laws registered by name: each law's entry declares the [material] keys it owns (with
// units, defaults, ranges and meaning), reads them itself and builds its Rheology. To add a law,
// write one file in physics/laws/ that defines its entry and add its line to physics/laws/laws.def.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "config/case_params.hpp"
#include "physics/rheology.hpp"

namespace granmps {

struct RheologyLaw {
  std::string name;                      // the value of material.rheology
  std::string doc;                       // one line for the case reference
  std::vector<KeySpec> keys;             // the [material] keys it owns
  std::vector<std::string> shared_keys;  // keys it reads that another law owns
  // The checks across its keys, once defaults are filled (CaseParams::fail names the key).
  void (*check)(const CaseParams& p) = nullptr;
  // Bulk density rho (kg/m^3) of the material, from its keys.
  double (*density)(const CaseParams& p) = nullptr;
  std::unique_ptr<Rheology> (*make)(const CaseParams& p) = nullptr;

  bool reads(const std::string& key) const;  // owns it or shares it
};

// Every registered law, in the order of laws.def.
const std::vector<const RheologyLaw*>& rheology_laws();
// The law of that name; std::logic_error where none is registered (the parser has checked the
// name against rheology_laws() first).
const RheologyLaw& rheology_law(const std::string& name);

// Fails on material.density for a law whose density comes from the grains (rho_b = phi_0 rho_s).
void reject_fluid_density(const CaseParams& p);
// The density of a fluid: material.density, 1000 kg/m^3 where not given.
double fluid_density(const CaseParams& p);
// The bulk density phi_0 rho_s of a granular material, kg/m^3.
double grain_bulk_density(const CaseParams& p);
// material.regularisation with its eta_max and smooth_rate, shared by the yield-stress laws.
struct PlasticRegularisation {
  Regularisation kind = Regularisation::cap;
  double eta_max = 1e4;       // Pa s
  double smooth_rate = 1e-3;  // 1/s
};
PlasticRegularisation read_regularisation(const CaseParams& p);

}  // namespace granmps
