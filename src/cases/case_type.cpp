#include "cases/case_type.hpp"

#include <fmt/format.h>

#include "cases/lattice.hpp"
#include "config/registry.hpp"

namespace granmps {

#define GRANMPS_CASE_TYPE(type) const CaseType& type##_case();
#include "cases/case_types.def"
#undef GRANMPS_CASE_TYPE

const std::vector<const CaseType*>& case_types() {
  static const std::vector<const CaseType*> types = {
#define GRANMPS_CASE_TYPE(type) &type##_case(),
#include "cases/case_types.def"
#undef GRANMPS_CASE_TYPE
  };
  return types;
}

const CaseType& case_type(const std::string& name) {
  return find_named(case_types(), name, "case type");
}

bool CaseType::reads(const std::string& key) const {
  return reads_key(keys, shared_keys, key);
}

template <int D>
int width_spacings(const CaseParams& p, double l0, const char* missing) {
  if constexpr (D == 3) {
    if (!p.given("tank.width")) p.fail("tank.width", missing);
    return whole_spacings(p, "tank.width", p.number("tank.width"), l0);
  }
  return 0;
}

template int width_spacings<2>(const CaseParams&, double, const char*);
template int width_spacings<3>(const CaseParams&, double, const char*);

}  // namespace granmps
