#include "physics/rheology_law.hpp"

#include <fmt/format.h>

#include "config/registry.hpp"

namespace granmps {

#define GRANMPS_RHEOLOGY(law) const RheologyLaw& law##_law();
#include "physics/laws/laws.def"
#undef GRANMPS_RHEOLOGY

const std::vector<const RheologyLaw*>& rheology_laws() {
  static const std::vector<const RheologyLaw*> laws = {
#define GRANMPS_RHEOLOGY(law) &law##_law(),
#include "physics/laws/laws.def"
#undef GRANMPS_RHEOLOGY
  };
  return laws;
}

const RheologyLaw& rheology_law(const std::string& name) {
  return find_named(rheology_laws(), name, "rheology law");
}

bool RheologyLaw::reads(const std::string& key) const {
  return reads_key(keys, shared_keys, key);
}

void reject_fluid_density(const CaseParams& p) {
  if (p.given("material.density"))
    p.fail("material.density", fmt::format("not used by {}: the bulk density is packing_fraction "
                                           "* grain_density",
                                           p.string("material.rheology")));
}

double fluid_density(const CaseParams& p) {
  return p.given("material.density") ? p.number("material.density") : 1000.0;
}

double grain_bulk_density(const CaseParams& p) {
  return p.number("material.packing_fraction") * p.number("material.grain_density");
}

PlasticRegularisation read_regularisation(const CaseParams& p) {
  return {p.choice<Regularisation>("material.regularisation"), p.number("material.eta_max"),
          p.number("material.smooth_rate")};
}

}  // namespace granmps
