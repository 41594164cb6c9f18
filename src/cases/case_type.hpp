// Case types registered by name: each declares the keys of its own table (with units, defaults,
// ranges and meaning), the keys of other tables it reads, the checks across them, and builds its
// particles. To add a case type, write one file in cases/ that defines its entry and add its line
// to cases/case_types.def.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "cases/builder.hpp"
#include "config/case_params.hpp"

namespace granmps {

// What a case type's builder reads and fills: the lattice parameters the common part resolved.
template <int D>
struct CaseBuild {
  const CaseParams& p;
  ParticleSet<D>& particles;
  SolverSettings<D>& settings;  // the builder may tilt gravity or add wall motions
  CaseInfo& info;               // the builder fills L0, H0 and its own geometry
  double l0;                    // m
  int layers;                   // wall and dummy layers: they cover the largest kernel radius
  int wall_layers;              // of which wall particles (in the PPE)
  double rho_g;                 // rho |g|, Pa/m
};

// The region a case type filled: the tank's inner extent along x (m), its width along z in
// spacings (3D), the highest material (m) and whether x is periodic. The common part makes the
// domain from it.
struct CaseExtent {
  double x_lo = 0.0, x_hi = 0.0;
  int nz = 0;
  double top = 0.0;
  bool periodic_x = false;
};

struct CaseType {
  std::string name;                      // the value of case.type
  std::string doc;                       // one line for the case reference
  std::vector<KeySpec> keys;             // the keys of its own tables
  std::vector<std::string> shared_keys;  // keys of other case types' tables it reads
  std::vector<std::string> required;     // keys it needs given (no default)
  // Defaults of other tables' keys for this case type: the operators its validation used
  // (docs/method.md, Validation cases). A case file's value or --set still wins.
  std::vector<std::pair<std::string, Value>> defaults;
  // The reference's note on each of its own tables.
  std::vector<std::pair<std::string, std::string>> table_notes;
  // The checks across its keys, at parse time (the geometry is checked by build).
  void (*check)(const CaseParams& p) = nullptr;
  CaseExtent (*build2)(CaseBuild<2>& b) = nullptr;
  CaseExtent (*build3)(CaseBuild<3>& b) = nullptr;

  bool reads(const std::string& key) const;  // owns it or shares it (a spec key)
  template <int D>
  CaseExtent build(CaseBuild<D>& b) const {
    if constexpr (D == 2)
      return build2(b);
    else
      return build3(b);
  }
};

// Every registered case type, in the order of case_types.def.
const std::vector<const CaseType*>& case_types();
// The case type of that name; std::logic_error where none is registered.
const CaseType& case_type(const std::string& name);

// `TABLE.front_thickness`, h_f of the front in metres; by default 0.05 L0 (docs/method.md,
// Quantities). read_front_thickness sets info.front_thickness from it, after L0.
KeySpec front_thickness_key(const std::string& table, const std::string& what_L0);
void read_front_thickness(const CaseParams& p, const std::string& table, CaseInfo& info);

// The [channel] table (docs/method.md, Channels): the side walls' distance W and friction mu_w,
// both or neither; read_channel puts them into the solver's side-wall drag (2D only).
std::vector<KeySpec> channel_keys();
void check_channel(const CaseParams& p);
template <int D>
void read_channel(const CaseParams& p, SolverSettings<D>& s);

// The lattice extent along z of a 3D case, in spacings (0 in 2D): channel.width where a channel
// is given (tank.width, if given too, must equal it), else tank.width; a column or an incline
// between side walls needs one of them, else it fails with `missing`.
template <int D>
int width_spacings(const CaseParams& p, double l0, const char* missing);

}  // namespace granmps
