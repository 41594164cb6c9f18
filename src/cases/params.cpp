#include "cases/params.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "cases/case_type.hpp"
#include "cases/numerics.hpp"
#include "config/case_file.hpp"
#include "config/registry.hpp"
#include "physics/rheology_law.hpp"

namespace granmps {

namespace {

// The laws that read a [material] key, for its meaning in the reference: " (mu_i, ...)".
std::string readers_of(const std::string& key) {
  std::vector<std::string> names;
  for (const RheologyLaw* law : rheology_laws())
    if (law->reads(key)) names.push_back(law->name);
  return fmt::format(" (rheology: {})", fmt::join(names, ", "));
}

// The keys that every case reads, before the case types' tables.
std::vector<KeySpec> case_table_keys() {
  std::vector<KeySpec> k;
  k.push_back(name_key("case.type", std::nullopt, entry_names(case_types()),
                       "what the case builds: " + entry_docs(case_types())));
  k.push_back(
      text_key("case.name", "name of the case in outputs", "the case file's name without .toml"));
  k.push_back(integer_key("case.dimension", 2, 2, 3, "space dimension"));
  k.push_back(positive_key("case.end_time", "s", std::nullopt, "simulated time to run to"));
  return k;
}

// [material]: the choice of law and the base's friction; then each law's own keys.
std::vector<KeySpec> material_keys() {
  std::vector<KeySpec> k;
  k.push_back(name_key("material.rheology", "newtonian", entry_names(rheology_laws()),
                       "constitutive law: " + entry_docs(rheology_laws())));
  k.push_back(choice_key<WallFriction>(
      "material.wall_friction", "no_slip",
      {{"no_slip", WallFriction::no_slip}, {"coulomb", WallFriction::coulomb}},
      "base condition: no slip, or Coulomb friction tau_w <= mu_w p"));
  k.push_back(number_key("material.wall_friction_coefficient", "", 0.0, 0.0, unbounded, "mu_w"));
  for (const RheologyLaw* law : rheology_laws())
    for (KeySpec spec : law->keys) {
      spec.doc += readers_of(spec.key);
      k.push_back(std::move(spec));
    }
  return k;
}

// [grid]: the fields coarse-grained on a regular grid at each frame (analysis/grid_output.hpp,
// docs/method.md, Fields on a grid).
std::vector<KeySpec> grid_keys() {
  KeySpec write = flag_key("grid.write", false,
                           "write grid/grid_NNNNN.vti and .csv and grid.pvd at each frame");
  write.default_value.reset();
  write.derived = "true for 2D column and incline cases, false otherwise";
  return {
      write,
      positive_key("grid.spacing", "m", std::nullopt, "distance between the grid's nodes", "2 l0"),
      positive_key("grid.kernel_width", "m", std::nullopt,
                   "w of the cubic B-spline kernel (support +-2 w); a whole number of particle "
                   "spacings reproduces a lattice's constant and linear fields exactly, of grid "
                   "spacings integrates the density to the mass exactly",
                   "grid.spacing"),
      number_key("grid.time_window", "s", 0.0, 0.0, unbounded,
                 "each grid frame averages the steps of this much time before it, as PIV "
                 "does (mass-weighted); 0: the instant; at most output.interval")};
}

std::vector<KeySpec> gravity_and_output_keys() {
  std::vector<KeySpec> k;
  k.push_back(list_key("gravity.vector", "m/s^2", {0.0, -9.81}, -unbounded, unbounded,
                       "gravity vector (2 or 3 components); the incline tilts it by its angle"));
  const std::vector<KeySpec> numerics = numerics_keys();
  k.insert(k.end(), numerics.begin(), numerics.end());
  k.push_back(number_key("output.interval", "s", std::nullopt, 0.0, unbounded,
                         "simulated time between VTU frames and profiles", true, "end_time / 50"));
  k.push_back(integer_key("output.timeseries_every", 1, 1, 1e9, "steps between time-series rows"));
  k.push_back(number_key("output.progress_interval", "s", 2.0, 0.0, unbounded,
                         "wall seconds between progress lines"));
  k.push_back(flag_key("output.vtu", true, "write VTU frames"));
  k.push_back(flag_key("output.regimes", true,
                       "classify the flow regimes of a mu(I) material: the regime field, "
                       "regimes.csv, interface/ and the flowing layer's fits (docs/method.md)"));
  k.push_back(number_key("regimes.quasi_static_inertial_number", "", 1e-3, 0.0, unbounded,
                         "I below which a particle is quasi-static (GDR MiDi 2004)", true));
  k.push_back(number_key("regimes.free_fall_pressure_fraction", "", 0.1, 0.0, 1.0,
                         "free fall: p below this fraction of the overburden rho |g_y| (h - y)",
                         true));
  k.push_back(number_key("regimes.free_fall_acceleration_tolerance", "", 0.5, 0.0, 1.0,
                         "free fall: |a - g| below this fraction of |g|", true));
  k.push_back(number_key("regimes.averaging_time", "s", std::nullopt, 0.0, unbounded,
                         "time over which the pressure, I and acceleration that classify the "
                         "regimes are averaged (exponentially); 0: each step's own",
                         false, "0.02 sqrt(H/g), H the material's initial height"));
  k.push_back(number_key("output.checkpoint_wall_interval", "s", 60.0, 0.0, unbounded,
                         "wall seconds between checkpoints; 0: none on a timer"));
  k.push_back(integer_key("output.checkpoint_every", 0, 0, 1e9,
                          "steps between checkpoints; 0: none by step count"));
  const std::vector<KeySpec> grid = grid_keys();
  k.insert(k.end(), grid.begin(), grid.end());
  return k;
}

// Which keys a case reads: the common tables, its case type's, its law's; [[block]] keys only of
// the blocks the file has, 3D keys only in 3D.
bool key_applies(const CaseParams& p, const std::string& key) {
  const std::string k = spec_key(key);
  const KeySpec* spec = p.table->find(k);
  if (!spec) return false;
  if (spec->dimension != 0 && p.integer("case.dimension") != spec->dimension) return false;
  if (table_of(k) == "block[]") {
    bool in_block = false;
    for (int b = 0; b < p.blocks(); ++b)
      in_block = in_block || key.starts_with(fmt::format("block[{}].", b));
    if (!in_block) return false;
  }
  for (const CaseType* t : case_types())
    if (reads_key(t->keys, {}, k)) return case_type(p.string("case.type")).reads(k);
  for (const RheologyLaw* law : rheology_laws())
    if (law->reads(k)) return rheology_law(p.string("material.rheology")).reads(k);
  return true;
}

const KeyTable& granmps_key_table() {
  static const KeyTable table = [] {
    KeyTable t;
    t.keys = case_table_keys();
    for (const CaseType* type : case_types())
      t.keys.insert(t.keys.end(), type->keys.begin(), type->keys.end());
    const std::vector<KeySpec> material = material_keys(), rest = gravity_and_output_keys();
    t.keys.insert(t.keys.end(), material.begin(), material.end());
    t.keys.insert(t.keys.end(), rest.begin(), rest.end());
    t.applies = key_applies;
    return t;
  }();
  return table;
}

// The checks that need several keys; the geometry, which needs the lattice, is build_case's.
void check_case(const CaseParams& cp) {
  for (const char* key : {"case.type", "case.end_time", "numerics.spacing"})
    if (!cp.settings.count(key))
      fail_at(cp.file, 0, key, "", "required (" + expectation(*find_key_spec(key)) + ")");
  const CaseType& type = case_type(cp.string("case.type"));
  for (const auto& key : type.required)
    if (!cp.settings.count(key))
      fail_at(cp.file, 0, key, "", fmt::format("required for case.type = \"{}\"", type.name));
  if (type.check) type.check(cp);
  const RheologyLaw& law = rheology_law(cp.string("material.rheology"));
  if (law.check) law.check(cp);
  // A grid frame's window ends at the frame and must not reach back past the one before.
  const double interval = cp.given("output.interval") ? cp.number("output.interval")
                                                      : cp.number("case.end_time") / 50.0;
  if (cp.number("grid.time_window") > interval)
    cp.fail("grid.time_window",
            fmt::format("must not exceed output.interval = {:.6g} s (the frames' windows would "
                        "overlap)",
                        interval));
}

// The case type's defaults of other tables' keys (its validated operators) where the case gives
// none; the key table's defaults fill the rest. case.type was checked against the registry.
void fill_case_type_defaults(CaseParams& cp) {
  const auto it = cp.settings.find("case.type");
  if (it == cp.settings.end()) return;  // check_case reports it
  const CaseType& type = case_type(std::get<std::string>(it->second.value));
  for (const auto& [key, value] : type.defaults)
    if (!cp.settings.count(key))
      cp.settings[key] = Setting{value, fmt::format("default for {} cases", type.name), 0};
}

// What the reference says about each table: when it applies and what it is for.
std::string table_note(const std::string& table) {
  for (const CaseType* t : case_types())
    for (const auto& [name, note] : t->table_notes)
      if (name == table) return note;
  if (table == "case") return "What the case builds and how long it runs; every case needs it.";
  if (table == "material")
    return "The constitutive law. After `rheology` and the base's friction, each key belongs to "
           "the laws its meaning names and applies to those only; `density` with a granular "
           "law is an error.";
  if (table == "gravity") return "In 3D, two components leave g_z = 0.";
  if (table == "numerics")
    return "Discretisation, time step and linear solvers; `l0` is the particle spacing.";
  if (table == "output") return "What a run writes into its run directory.";
  if (table == "grid")
    return "Fields coarse-grained on a regular grid at each frame, as PIV measures them "
           "(docs/method.md, Fields on a grid); `granmps piv` compares them with a PIV file.";
  return "";
}

// Markdown table cell: no column breaks, no emphasis.
std::string cell(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '|' || c == '*') out += '\\';
    out += c;
  }
  return out;
}

// The Allowed column: choices, range (of each element of an array), or "any".
std::string allowed_markdown(const KeySpec& s) {
  if (s.type == ValueType::boolean) return "`true`, `false`";
  std::vector<std::string> parts;
  for (const auto& c : s.choices) parts.push_back(fmt::format("`\"{}\"`", c));
  if (!parts.empty()) return fmt::format("{}", fmt::join(parts, ", "));
  const std::string range = range_text(s);
  if (range.empty()) return "any";
  return fmt::format("{}`{}`", s.type == ValueType::numbers ? "each " : "", range);
}

// The Default column: the key table's default, and each case type's own.
std::string default_markdown(const KeySpec& s) {
  std::string def = s.default_value     ? fmt::format("`{}`", format_value(*s.default_value))
                    : s.derived.empty() ? "required"
                                        : cell(s.derived);
  for (const CaseType* t : case_types())
    for (const auto& [key, value] : t->defaults)
      if (key == s.key) def += fmt::format("; {} cases: `{}`", t->name, format_value(value));
  return def;
}

}  // namespace

const std::vector<KeySpec>& case_keys() {
  return granmps_key_table().keys;
}

const KeySpec* find_key_spec(const std::string& key) {
  return granmps_key_table().find(key);
}

std::string case_reference_markdown() {
  std::string md = R"(# Case file reference

<!-- Generated by `granmps reference` from the keys that src/cases/params.cpp, the case types
     (src/cases/case_types.def) and the rheology laws (src/physics/laws/laws.def) declare; do not edit.
     tests/test_params.cpp fails when this file and the parser disagree. -->

A case file is [TOML](https://toml.io) with the tables below. Messages and `--set` name a key
`table.key` (`--set numerics.spacing=0.005`), and a key of the N-th `[[block]]` table, counting
from 0, `block[N].key`. A key that is not listed here is an error, and so is a value of the
wrong type or outside its range.

- Default: the value used when the case does not give the key; "required": the case must give
  it; otherwise how the value is found when not given.
- Unit: SI; `l0` is a multiple of the particle spacing, `L0` of the column length.
- A number may be written as an integer (`end_time = 2`); an integer key takes integers only.
- A case type may have its own default for a key of another table (the operators its
  validation used, docs/method.md): the Default column names it ("column cases: ...").
- `granmps check CASE` prints the resolved case: the keys that apply to it, with unit and origin
  (file, --set, default, or "default for column cases").
)";
  for (const auto& table : granmps_key_table().tables()) {
    md += fmt::format("\n## {}\n\n", table == "block[]" ? "[[block]]" : "[" + table + "]");
    if (const std::string note = table_note(table); !note.empty()) md += note + "\n\n";
    md += "| Key | Type | Unit | Default | Allowed | Meaning |\n";
    md += "|-----|------|------|---------|---------|---------|\n";
    for (const auto& s : case_keys()) {
      if (table_of(s.key) != table) continue;
      std::string key = s.key;
      if (const auto b = key.find("[]"); b != std::string::npos) key.replace(b, 2, "[N]");
      const std::string def = default_markdown(s);
      md += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", key, type_word(s.type),
                        s.unit.empty() ? "-" : cell(s.unit), def, allowed_markdown(s), cell(s.doc));
    }
  }
  return md;
}

CaseParams parse_case_text(const std::string& text, const std::string& name,
                           const std::vector<std::string>& overrides) {
  CaseParams cp = read_case_text(text, name, overrides, granmps_key_table());
  if (cp.settings.empty())
    throw CaseError(
        fmt::format("{}: the case file is empty (it needs at least case.type, "
                    "case.end_time and numerics.spacing)",
                    name));
  fill_case_type_defaults(cp);
  fill_defaults(cp);
  check_case(cp);
  return cp;
}

CaseParams parse_case(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaseError(fmt::format("{}: cannot open the case file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_case_text(ss.str(), path, overrides);
}

}  // namespace granmps
