#include "cases/params.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>

namespace granmps {

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

KeySpec num(std::string key, std::string unit, std::optional<double> def, double lo, double hi,
            std::string doc, bool lo_exclusive = false, std::string derived = "") {
  KeySpec s{
      std::move(key), ValueType::number, std::move(unit), std::nullopt, lo, hi, lo_exclusive, {},
      std::move(doc), std::move(derived)};
  if (def) s.default_value = *def;
  return s;
}
KeySpec pos(std::string key, std::string unit, std::optional<double> def, std::string doc,
            std::string derived = "") {
  return num(std::move(key), std::move(unit), def, 0.0, inf, std::move(doc), true,
             std::move(derived));
}
KeySpec integer(std::string key, std::optional<long long> def, double lo, double hi,
                std::string doc) {
  KeySpec s{
      std::move(key), ValueType::integer, "", std::nullopt, lo, hi, false, {}, std::move(doc), ""};
  if (def) s.default_value = *def;
  return s;
}
KeySpec flag(std::string key, bool def, std::string doc) {
  return KeySpec{
      std::move(key), ValueType::boolean, "", Value{def}, -inf, inf, false, {}, std::move(doc), ""};
}
KeySpec choice(std::string key, std::optional<std::string> def, std::vector<std::string> choices,
               std::string doc) {
  KeySpec s{std::move(key),     ValueType::string, "", std::nullopt, -inf, inf, false,
            std::move(choices), std::move(doc),    ""};
  if (def) s.default_value = *def;
  return s;
}
KeySpec text(std::string key, std::string doc, std::string derived) {
  return KeySpec{std::move(key), ValueType::string, "", std::nullopt, -inf, inf, false, {},
                 std::move(doc), std::move(derived)};
}
KeySpec list(std::string key, std::string unit, std::vector<double> def, double lo, double hi,
             std::string doc, std::string derived = "") {
  KeySpec s{std::move(key), ValueType::numbers, std::move(unit), std::nullopt, lo, hi, false, {},
            std::move(doc), std::move(derived)};
  if (s.derived.empty() && !def.empty()) s.default_value = std::move(def);
  return s;
}

std::vector<KeySpec> make_keys() {
  std::vector<KeySpec> k;
  // [case]
  k.push_back(choice("case.type", std::nullopt, {"tank", "column", "incline"},
                     "what the case builds: fluid blocks in a tank (hydrostatics, dam break), a "
                     "granular column collapse, or a periodic layer on an incline"));
  k.push_back(
      text("case.name", "name of the case in outputs", "the case file's name without .toml"));
  k.push_back(integer("case.dimension", 2, 2, 3, "space dimension"));
  k.push_back(pos("case.end_time", "s", std::nullopt, "simulated time to run to"));
  // [tank]
  k.push_back(pos("tank.length", "m", std::nullopt,
                  "inner length of the tank along x (x = 0 at its back wall; for a symmetric "
                  "column the tank spans -length/2 to length/2)",
                  "tank: required; column: 12 L0 (symmetric: 24 L0) times max(1, (a/5)^(2/3)), "
                  "rounded up to whole spacings"));
  k.push_back(pos("tank.height", "m", std::nullopt, "height of the tank walls",
                  "1.2 times the highest fluid"));
  k.push_back(pos("tank.width", "m", std::nullopt, "inner width along z (3D only)",
                  "tank: the largest z of the blocks; column and incline: required"));
  k.push_back(flag("tank.left_wall", true, "wall at the back (x = 0)"));
  k.push_back(flag("tank.right_wall", true, "wall at the far end (x = length)"));
  // [[block]]
  k.push_back(list("block[].x", "m", {}, -inf, inf, "x range [x0, x1] of a fluid block"));
  k.push_back(list("block[].y", "m", {}, -inf, inf, "y range [y0, y1] of a fluid block"));
  k.push_back(list("block[].z", "m", {}, -inf, inf, "z range [z0, z1] of a fluid block (3D)",
                   "the tank width"));
  // [column]
  k.push_back(pos("column.aspect_ratio", "", std::nullopt, "a = H0/L0", "H0 / L0"));
  k.push_back(pos("column.length", "m", std::nullopt,
                  "L0: length of a one-sided column, half-width of a symmetric one", "H0 / a"));
  k.push_back(pos("column.height", "m", std::nullopt, "H0: initial height", "a L0"));
  k.push_back(flag("column.symmetric", false,
                   "release both ways from a column of half-width L0 centred on x = 0"));
  k.push_back(choice("column.gate", "remove", {"remove", "lift"},
                     "gate removed at t = 0, or a wall lifted at gate_speed"));
  k.push_back(pos("column.gate_speed", "m/s", 1.0, "speed of a lifted gate"));
  k.push_back(choice("column.initial", "hydrostatic", {"hydrostatic", "settled"},
                     "initial pressure rho_b g (H0 - y), or settle the column behind the gate "
                     "for settle_time first"));
  k.push_back(
      pos("column.settle_time", "s", 0.2, "settling time behind the gate (initial = settled)"));
  k.push_back(list("column.sections", "L0", {0.5, 1.0, 2.0}, -inf, inf,
                   "x of the vertical sections for u(y), v(y) and tau_xy(y), in units of L0"));
  k.push_back(list("column.lines", "L0", {0.25}, 0.0, inf,
                   "heights of the horizontal lines for u(x), v(x), tau_xy(x), in units of L0"));
  k.push_back(list("column.profile_times", "sqrt(H0/g)", {1.0, 2.0, 3.0}, 0.0, inf,
                   "times of the section and line profiles, in units of sqrt(H0/g)"));
  // [incline]
  k.push_back(num("incline.angle", "deg", std::nullopt, 0.0, 89.0, "slope angle theta"));
  k.push_back(pos("incline.depth", "m", std::nullopt, "layer depth h"));
  k.push_back(pos("incline.length", "m", std::nullopt,
                  "periodic length along the slope; at least 3 neighbour radii",
                  "4 neighbour radii of (max re + neighbor_skin) l0, rounded up to whole "
                  "spacings"));
  // [material]
  k.push_back(choice("material.rheology", "newtonian", {"newtonian", "mu_i"}, "constitutive law"));
  k.push_back(pos("material.density", "kg/m^3", std::nullopt,
                  "density of a Newtonian fluid (for mu_i the bulk density is "
                  "packing_fraction * grain_density)",
                  "1000"));
  k.push_back(num("material.viscosity", "Pa s", 1.0e-3, 0.0, inf, "Newtonian viscosity"));
  k.push_back(pos("material.grain_diameter", "m", 0.5e-3, "d_s, grain diameter (mu_i)"));
  k.push_back(pos("material.grain_density", "kg/m^3", 2500.0, "rho_s, grain density (mu_i)"));
  k.push_back(num("material.packing_fraction", "", 0.6, 0.0, 1.0,
                  "phi_0: bulk density rho_b = phi_0 rho_s (mu_i)", true));
  k.push_back(num("material.mu_s", "", 0.38186, 0.0, inf, "mu(0), tan(20.9 deg) for glass beads"));
  k.push_back(
      num("material.mu_2", "", 0.64347, 0.0, inf, "mu(inf), tan(32.76 deg) for glass beads"));
  k.push_back(pos("material.I0", "", 0.279, "I0 of Jop et al. (2006)"));
  k.push_back(pos("material.eta_max", "Pa s", 1.0e4, "viscosity cap of the quasi-static core"));
  k.push_back(choice("material.regularisation", "cap", {"cap", "smooth"},
                     "eta = min(mu p/|gamma|, eta_max), or mu p/sqrt(|gamma|^2 + smooth_rate^2)"));
  k.push_back(pos("material.smooth_rate", "1/s", 1.0e-3, "lambda of the smooth regularisation"));
  k.push_back(
      num("material.phi_max", "", 0.6, 0.0, 1.0, "phi_max of phi = phi_max - delta_phi I", true));
  k.push_back(num("material.delta_phi", "", 0.2, 0.0, inf, "delta_phi of phi(I)"));
  k.push_back(choice("material.wall_friction", "no_slip", {"no_slip", "coulomb"},
                     "base condition: no slip, or Coulomb friction tau_w <= mu_w p"));
  k.push_back(num("material.wall_friction_coefficient", "", 0.0, 0.0, inf, "mu_w"));
  // [gravity]
  k.push_back(list("gravity.vector", "m/s^2", {0.0, -9.81}, -inf, inf,
                   "gravity vector (2 or 3 components); the incline tilts it by its angle"));
  // [numerics]
  k.push_back(pos("numerics.spacing", "m", std::nullopt, "initial particle spacing l0"));
  k.push_back(num("numerics.re_density", "l0", 2.1, 1.0, 6.0,
                  "kernel radius of the number density and free surface", true));
  k.push_back(num("numerics.re_gradient", "l0", 2.1, 1.0, 6.0,
                  "kernel radius of gradient, divergence and velocity gradient", true));
  k.push_back(num("numerics.re_laplacian", "l0", 3.1, 1.0, 6.0,
                  "kernel radius of the Laplacian (PPE, viscosity)", true));
  k.push_back(num("numerics.neighbor_skin", "l0", 0.5, 0.0, 3.0,
                  "extra radius of the neighbour list, so that it stays valid at r*"));
  k.push_back(num("numerics.courant", "", 0.2, 0.0, 1.0, "u_max dt / l0", true));
  k.push_back(
      num("numerics.force_number", "", 0.025, 0.0, 1.0, "dt <= force_number sqrt(l0/|g|)", true));
  k.push_back(pos("numerics.dt_max", "s", 1.0e-2, "largest time step"));
  k.push_back(
      num("numerics.dt_initial", "s", 0.0, 0.0, inf, "first time step; 0: from the limits"));
  k.push_back(choice("numerics.viscosity", "auto", {"auto", "implicit", "explicit"},
                     "viscous term implicit (SPD solve) or explicit (dt <= 0.2 rho l0^2/eta_max); "
                     "auto: explicit where that limit never binds (water), implicit otherwise"));
  k.push_back(flag("numerics.corrected_velocity_gradient", true,
                   "velocity gradient with the corrective matrix (exact for linear fields)"));
  k.push_back(choice("numerics.gradient", "corrected",
                     {"minimum", "cmps", "corrected", "corrected_minimum"},
                     "pressure gradient: minimum-pressure form, conservative CMPS form "
                     "(Khayyer & Gotoh 2008), corrected (exact for linear fields, stabilised "
                     "by the most negative residual), or corrected_minimum (exact for linear "
                     "fields, stabilised by the minimum form's repulsion p_i - min p_j)"));
  k.push_back(choice("numerics.divergence", "corrected", {"corrected", "plain"},
                     "divergence of the PPE source: corrected (trace of the corrected velocity "
                     "gradient, zero for a shear on any particle arrangement) or plain"));
  k.push_back(choice("numerics.ppe_source", "mixed", {"mixed", "pnd"},
                     "PPE source: divergence plus number density (Tanaka & Masunaga 2010), or "
                     "number density only (Koshizuka & Oka 1996)"));
  k.push_back(num("numerics.gamma_s", "", 0.01, 0.0, 1.0, "weight of the number-density term"));
  k.push_back(
      num("numerics.compressibility", "1/Pa", 1.0e-8, 0.0, 1.0e-3, "alpha of the mixed source"));
  k.push_back(
      num("numerics.pnd_relaxation", "", 0.2, 0.0, 1.0, "relaxation of the pnd source", true));
  k.push_back(flag("numerics.clamp_negative_pressure", true, "set negative pressures to zero"));
  k.push_back(num("numerics.surface_beta", "", 0.97, 0.0, 1.0,
                  "surface if n* < beta n0 (and the neighbour count test)", true));
  k.push_back(num("numerics.surface_count_ratio", "", 0.85, 0.0, 1.0,
                  "surface if the neighbour count < ratio times the lattice count", true));
  k.push_back(flag("numerics.collision", true, "collision model for close approaching pairs"));
  k.push_back(choice("numerics.escaped_particles", "fail", {"fail", "remove"},
                     "a material particle that leaves the domain stops the run (fail), or is "
                     "removed and counted (remove, as weakly compressible SPH codes do)"));
  k.push_back(num("numerics.collision_distance", "l0", 0.7, 0.0, 1.0,
                  "pairs closer than this collide", true));
  k.push_back(
      num("numerics.shifting", "", 0.0, 0.0, 1.0,
          "particle-shifting coefficient C (Xu et al. 2009): interior particles move by C u_max dt "
          "sum (l0/r)^2 r_hat away from close neighbours; 0 turns it off"));
  k.push_back(num("numerics.restitution", "", 0.2, 0.0, 1.0, "restitution of collisions"));
  k.push_back(
      num("numerics.ppe_tolerance", "", 1.0e-6, 1e-14, 1e-2,
          "PPE residual over the norm of its source term (the divergence and compression to "
          "remove)"));
  k.push_back(integer("numerics.ppe_max_iterations", 5000, 1, 1e7, "PPE iteration limit"));
  k.push_back(num("numerics.viscosity_tolerance", "", 1.0e-6, 1e-14, 1e-2,
                  "relative residual of the viscous solves"));
  k.push_back(
      integer("numerics.viscosity_max_iterations", 5000, 1, 1e7, "viscous solve iteration limit"));
  k.push_back(choice("numerics.preconditioner", "auto", {"auto", "jacobi", "ichol", "amg"},
                     "preconditioner of the PPE's conjugate gradients: Jacobi, incomplete "
                     "Cholesky IC(0) on each thread's block of rows, hypre's BoomerAMG algebraic "
                     "multigrid, or auto (Jacobi, deflated by numerics.ppe_deflation_cell; "
                     "without deflation AMG above 40,000 unknowns: measured by granmps bench)"));
  k.push_back(num("numerics.ppe_deflation_cell", "re_laplacian", 1.6, 0.0, 1000.0,
                  "deflated CG for the PPE with Jacobi or IC (Saad et al. 2000): the unknowns are "
                  "grouped by square cells this many Laplacian radii wide, and each solve removes "
                  "the groups' piecewise-constant error exactly; 0 turns it off, otherwise at "
                  "least 1"));
  k.push_back(num("numerics.viscosity_deflation_cell", "re_laplacian", 1.6, 0.0, 1000.0,
                  "deflated CG for the implicit viscous solves (Jacobi or IC), as "
                  "numerics.ppe_deflation_cell; 0 turns it off, otherwise at least 1"));
  k.push_back(choice("numerics.viscosity_preconditioner", "jacobi", {"jacobi", "ichol", "amg"},
                     "preconditioner of the implicit viscous solves"));
  k.push_back(
      choice("numerics.matrix_precision", "single", {"single", "double"},
             "how the PPE and viscous matrices store their entries (vectors and sums are "
             "double either way): single was about 10% faster at 1e5 particles and 114 bytes "
             "a particle smaller at 1e6; double keeps a symmetric collapse mirror-symmetric"));
  k.push_back(num("numerics.courant_limit", "", 1.0, 0.0, 10.0,
                  "a step whose u_max dt / l0 exceeds this fails (and is retried)", true));
  k.push_back(integer("numerics.max_retries", 4, 0, 20,
                      "retries of a failed step, each with half the previous dt"));
  k.push_back(integer("numerics.wall_layers", 2, 1, 4,
                      "layers of wall particles (in the PPE); dummy layers complete the "
                      "kernel radius"));
  // [output]
  k.push_back(num("output.interval", "s", std::nullopt, 0.0, inf,
                  "simulated time between VTU frames and profiles", true, "end_time / 50"));
  k.push_back(integer("output.timeseries_every", 1, 1, 1e9, "steps between time-series rows"));
  k.push_back(
      num("output.progress_interval", "s", 2.0, 0.0, inf, "wall seconds between progress lines"));
  k.push_back(flag("output.vtu", true, "write VTU frames"));
  k.push_back(num("output.checkpoint_wall_interval", "s", 60.0, 0.0, inf,
                  "wall seconds between checkpoints; 0: none on a timer"));
  k.push_back(integer("output.checkpoint_every", 0, 0, 1e9,
                      "steps between checkpoints; 0: none by step count"));
  return k;
}

// The keys of the mu(I) rheology, unused by a Newtonian fluid.
const std::set<std::string> mu_i_keys = {
    "material.grain_diameter", "material.grain_density",  "material.packing_fraction",
    "material.mu_s",           "material.mu_2",           "material.I0",
    "material.eta_max",        "material.regularisation", "material.smooth_rate",
    "material.phi_max",        "material.delta_phi"};

std::string spec_key(const std::string& key) {
  // block[3].x -> block[].x
  const auto open = key.find('[');
  if (open == std::string::npos) return key;
  const auto close = key.find(']', open);
  if (close == std::string::npos) return key;
  return key.substr(0, open + 1) + key.substr(close);
}

// "numerics" for numerics.spacing, "block[]" for block[].x.
std::string table_of(const std::string& key) {
  return key.substr(0, key.rfind('.'));
}
std::string leaf_of(const std::string& key) {
  return key.substr(key.rfind('.') + 1);
}

// The tables in the order of the reference.
const std::vector<std::string>& table_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& s : case_keys())
      if (std::find(n.begin(), n.end(), table_of(s.key)) == n.end()) n.push_back(table_of(s.key));
    return n;
  }();
  return names;
}

std::string table_header(const std::string& table) {
  return table == "block[]" ? "[[block]]" : "[" + table + "]";
}

std::string type_word(ValueType t) {
  switch (t) {
    case ValueType::number:
      return "number";
    case ValueType::integer:
      return "integer";
    case ValueType::boolean:
      return "boolean";
    case ValueType::string:
      return "string";
    case ValueType::numbers:
      return "array of numbers";
  }
  return "";
}

std::string expected_type(ValueType t) {
  if (t == ValueType::boolean) return "true or false";
  return (t == ValueType::integer || t == ValueType::numbers ? "an " : "a ") + type_word(t);
}

// "> 0", "[1, 6]", "(0, 1]"; "" when unbounded.
std::string range_text(const KeySpec& s) {
  const bool lo = std::isfinite(s.min), hi = std::isfinite(s.max);
  if (lo && hi) return fmt::format("{}{}, {}]", s.min_exclusive ? "(" : "[", s.min, s.max);
  if (lo) return fmt::format("{} {}", s.min_exclusive ? ">" : ">=", s.min);
  if (hi) return fmt::format("<= {}", s.max);
  return "";
}

std::string choices_text(const KeySpec& s) {
  std::string all;
  for (const auto& c : s.choices) all += (all.empty() ? "\"" : ", \"") + c + "\"";
  return all;
}

// What a valid value looks like, with its unit: for the messages about a missing or bad value.
std::string expectation(const KeySpec& s) {
  if (!s.choices.empty()) return "one of " + choices_text(s);
  std::string range = range_text(s);
  if (std::isfinite(s.min) && std::isfinite(s.max)) range = "in " + range;
  std::string e = expected_type(s.type);
  if (!range.empty())
    return e + (s.type == ValueType::numbers ? ", each " : " ") + range +
           (s.unit.empty() ? "" : " " + s.unit);
  return e + (s.unit.empty() ? "" : " (" + s.unit + ")");
}

std::string toml_number(double x) {
  std::string s = fmt::format("{}", x);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string toml_string(const std::string& x) {
  std::string s = "\"";
  for (const char c : x) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\')
      s += {'\\', c};
    else if (u < 0x20 || u == 0x7f)
      s += fmt::format("\\u{:04X}", u);
    else
      s += c;
  }
  return s + "\"";
}

// A value as the file wrote it, on one line and short, for messages.
std::string node_text(const toml::node& node) {
  std::string s;
  if (const auto* str = node.as_string()) {
    s = toml_string(str->get());
  } else if (const auto* f = node.as_floating_point()) {
    s = toml_number(f->get());
  } else if (const auto* a = node.as_array()) {
    s = "[";
    for (std::size_t i = 0; i < a->size(); ++i) s += (i ? ", " : "") + node_text(*a->get(i));
    s += "]";
  } else {
    std::ostringstream os;
    node.visit([&os](const auto& n) { os << n; });
    s = os.str();
  }
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

// "WHERE:LINE: KEY = VALUE: what", or "WHERE: KEY is not given: what" without a value.
[[noreturn]] void fail_at(const std::string& where, int line, const std::string& key,
                          const std::string& value, const std::string& what) {
  const std::string place = line > 0 ? fmt::format("{}:{}", where, line) : where;
  if (value.empty()) throw CaseError(fmt::format("{}: {} is not given: {}", place, key, what));
  throw CaseError(fmt::format("{}: {} = {}: {}", place, key, value, what));
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  std::iota(row.begin(), row.end(), std::size_t{0});
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// The name within two edits of `word` (a typo), or "".
std::string closest(const std::string& word, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_distance = 3;
  for (const auto& n : names)
    if (const std::size_t d = edit_distance(word, n); d < best_distance) {
      best_distance = d;
      best = n;
    }
  return best;
}

// " (did you mean numerics.spacing?)": a typo, or the right name in the wrong table.
std::string key_hint(const std::string& key) {
  const std::string k = spec_key(key);
  std::vector<std::string> names;
  for (const auto& s : case_keys()) names.push_back(s.key);
  std::string best = closest(k, names);
  for (const auto& s : case_keys())
    if (best.empty() && leaf_of(s.key) == leaf_of(k)) best = s.key;
  if (best.empty()) return " (see docs/case-reference.md)";
  // A block key with the index the file used.
  const auto open = key.find('['), close = key.find(']');
  if (const auto b = best.find("[]"); b != std::string::npos && close != std::string::npos)
    best.replace(b, 2, key.substr(open, close - open + 1));
  return " (did you mean " + best + "?)";
}

// Converts a TOML node to the spec's type, or fails naming where, line, key and value.
Value convert(const toml::node& node, const KeySpec& spec, const std::string& key,
              const std::string& where, int line) {
  const auto fail = [&](const std::string& what) -> Value {
    fail_at(where, line, key, node_text(node), what);
  };
  const auto bad_type = [&]() { return fail("expected " + expectation(spec)); };
  const auto check_range = [&](double v) {
    if (!std::isfinite(v)) fail("must be a finite number");
    const bool below = spec.min_exclusive ? !(v > spec.min) : !(v >= spec.min);
    if (below || !(v <= spec.max))
      fail(fmt::format("{} {}{}{}", spec.type == ValueType::numbers ? "each element must" : "must",
                       std::isfinite(spec.min) && std::isfinite(spec.max) ? "lie in " : "be ",
                       range_text(spec), spec.unit.empty() ? "" : " " + spec.unit));
  };
  switch (spec.type) {
    case ValueType::number: {
      double v;
      if (const auto* f = node.as_floating_point())
        v = f->get();
      else if (const auto* i = node.as_integer())
        v = static_cast<double>(i->get());
      else
        return bad_type();
      check_range(v);
      return v;
    }
    case ValueType::integer: {
      const auto* i = node.as_integer();
      if (!i) return bad_type();
      check_range(static_cast<double>(i->get()));
      return static_cast<long long>(i->get());
    }
    case ValueType::boolean: {
      const auto* b = node.as_boolean();
      if (!b) return bad_type();
      return b->get();
    }
    case ValueType::string: {
      const auto* s = node.as_string();
      if (!s) return bad_type();
      const std::string v = s->get();
      if (!spec.choices.empty() &&
          std::find(spec.choices.begin(), spec.choices.end(), v) == spec.choices.end())
        return fail("must be one of " + choices_text(spec));
      return v;
    }
    case ValueType::numbers: {
      const auto* a = node.as_array();
      if (!a) return bad_type();
      std::vector<double> v;
      for (const auto& e : *a) {
        if (const auto* f = e.as_floating_point())
          v.push_back(f->get());
        else if (const auto* i = e.as_integer())
          v.push_back(static_cast<double>(i->get()));
        else
          return bad_type();
        check_range(v.back());
      }
      return v;
    }
  }
  return bad_type();
}

void flatten(const toml::table& table, const std::string& prefix, const std::string& file,
             CaseParams& out) {
  for (const auto& [k, node] : table) {
    const std::string name(k.str());
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const int line = static_cast<int>(node.source().begin.line);
    if (node.is_table()) {
      // Tables only at the top, and only those of the reference.
      std::vector<std::string> tables;
      for (const auto& t : table_names())
        if (t != "block[]") tables.push_back(t);
      if (prefix.empty() && std::find(tables.begin(), tables.end(), key) != tables.end()) {
        flatten(*node.as_table(), key, file, out);
        continue;
      }
      if (key == "block")
        throw CaseError(
            fmt::format("{}:{}: [block]: a fluid block is a [[block]] table (an "
                        "array of tables), not [block]",
                        file, line));
      const std::string hint = closest(key, tables);
      throw CaseError(fmt::format(
          "{}:{}: unknown table [{}]{}", file, line, key,
          hint.empty() ? " (see docs/case-reference.md)" : " (did you mean [" + hint + "]?)"));
    }
    if (const auto* arr = node.as_array(); arr && !arr->empty() && arr->is_array_of_tables()) {
      if (!prefix.empty() || key != "block")
        throw CaseError(fmt::format("{}:{}: unknown array of tables [[{}]] (only [[block]] is one)",
                                    file, line, key));
      int index = 0;
      for (const auto& e : *arr)
        flatten(*e.as_table(), fmt::format("block[{}]", index++), file, out);
      continue;
    }
    // A quoted name with dots or brackets would pass for a key of another table.
    const KeySpec* spec = find_key_spec(key);
    if (!spec || name.find_first_of(".[]") != std::string::npos ||
        (spec->key.find("[]") != std::string::npos) != (prefix.rfind("block[", 0) == 0))
      fail_at(file, line, key, node_text(node), "unknown key" + key_hint(key));
    out.settings[key] = Setting{convert(node, *spec, key, file, line), "file", line};
  }
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

toml::table parse_toml(const std::string& text, const std::string& name) {
  try {
    return toml::parse(std::string_view(text), std::string_view(name));
  } catch (const toml::parse_error& e) {
    std::string what(e.description());
    // One line, whatever bytes the file held.
    for (char& c : what)
      if (static_cast<unsigned char>(c) < 0x20) c = ' ';
    // Quote the line if it is text: a message about a string or a bracket is clearer with it.
    std::istringstream in(text);
    std::string line;
    for (std::size_t n = 0; n < e.source().begin.line; ++n) std::getline(in, line);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const bool printable = std::all_of(line.begin(), line.end(), [](char c) {
      return static_cast<unsigned char>(c) >= 0x20 && static_cast<unsigned char>(c) < 0x7f;
    });
    if (printable && !trim(line).empty())
      what += fmt::format(" (in `{}`)", trim(line).substr(0, 60));
    throw CaseError(fmt::format("{}:{}:{}: not valid TOML: {}", name, e.source().begin.line,
                                e.source().begin.column, what));
  }
}

// An override "key=value": the value in TOML syntax, or else taken as a string.
void apply_override(const std::string& o, CaseParams& cp) {
  const auto eq = o.find('=');
  const std::string key = trim(o.substr(0, eq));
  if (eq == std::string::npos || key.empty())
    throw CaseError(fmt::format("--set {}: expected key=value", o));
  const std::string value = trim(o.substr(eq + 1));
  const KeySpec* spec = find_key_spec(key);
  if (!spec) throw CaseError(fmt::format("--set {}: unknown key {}{}", o, key, key_hint(key)));
  if (const auto brackets = spec->key.find("[]"); brackets != std::string::npos) {
    // Blocks come from the file: --set changes one, it does not add one.
    bool found = false;
    for (int b = 0; b < cp.blocks(); ++b)
      found = found || key == fmt::format("block[{}]{}", b, spec->key.substr(brackets + 2));
    if (!found)
      throw CaseError(fmt::format(
          "--set {}: {} is not a key of a [[block]] of the file (it has {})", o, key, cp.blocks()));
  }
  toml::table t;
  try {
    t = toml::parse(std::string_view("v = " + value), std::string_view("--set"));
  } catch (const toml::parse_error&) {
    // Not a TOML value: a bare word, taken as a string.
  }
  const toml::node* node = t.size() == 1 ? t.get("v") : nullptr;
  const toml::value<std::string> word(value);
  cp.settings[key] = Setting{convert(node ? *node : word, *spec, key, "--set", 0), "--set", 0};
}

// The checks that need several keys; the geometry, which needs the lattice, is build_case's.
void check_case(const CaseParams& cp) {
  for (const char* key : {"case.type", "case.end_time", "numerics.spacing"})
    if (!cp.settings.count(key))
      fail_at(cp.file, 0, key, "", "required (" + expectation(*find_key_spec(key)) + ")");
  const std::string& type = cp.string("case.type");
  std::vector<std::string> needed;
  if (type == "tank") needed = {"tank.length"};
  if (type == "incline") needed = {"incline.angle", "incline.depth"};
  for (const auto& key : needed)
    if (!cp.settings.count(key))
      fail_at(cp.file, 0, key, "", fmt::format("required for case.type = \"{}\"", type));
  if (type == "tank" && cp.blocks() == 0)
    cp.fail("case.type", "a tank case needs at least one [[block]] of fluid");
  if (type == "column") {
    const int given =
        cp.given("column.aspect_ratio") + cp.given("column.length") + cp.given("column.height");
    if (given != 2)
      cp.fail(cp.given("column.aspect_ratio") ? "column.aspect_ratio" : "column.length",
              "give exactly two of column.aspect_ratio, column.length and column.height");
  }
  if (cp.string("material.rheology") == "mu_i") {
    if (cp.given("material.density"))
      cp.fail("material.density",
              "not used by mu_i: the bulk density is packing_fraction * grain_density");
    if (!(cp.number("material.mu_2") > cp.number("material.mu_s")))
      cp.fail("material.mu_2",
              "must exceed material.mu_s = " + toml_number(cp.number("material.mu_s")));
  }
}

// What the reference says about each table: when it applies and what it is for.
std::string table_note(const std::string& table) {
  if (table == "case") return "What the case builds and how long it runs; every case needs it.";
  if (table == "tank")
    return "The tank around the fluid, for case.type = \"tank\" and \"column\"; an \"incline\" "
           "uses only `tank.width` (3D).";
  if (table == "block[]")
    return "The fluid of a \"tank\" case, one `[[block]]` table per block (an array of tables). "
           "A block fills the lattice sites inside its ranges, with hydrostatic pressure below "
           "its top; the first block sets L0 and H0 of the analysis. `--set block[0].x=[0.0, "
           "0.2]` changes block 0 of the file.";
  if (table == "column")
    return "A granular column collapse, case.type = \"column\". Give exactly two of "
           "`aspect_ratio`, `length` and `height`; L0 is rounded to whole spacings.";
  if (table == "incline") return "A periodic layer on a slope, case.type = \"incline\".";
  if (table == "material")
    return "The constitutive law. `grain_diameter` to `delta_phi` apply to rheology = \"mu_i\" "
           "only, `density` and `viscosity` to \"newtonian\" only; `density` with \"mu_i\" is an "
           "error.";
  if (table == "gravity") return "In 3D, two components leave g_z = 0.";
  if (table == "numerics")
    return "Discretisation, time step and linear solvers; `l0` is the particle spacing.";
  if (table == "output") return "What a run writes into its run directory.";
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

}  // namespace

const std::vector<KeySpec>& case_keys() {
  static const std::vector<KeySpec> keys = make_keys();
  return keys;
}

const KeySpec* find_key_spec(const std::string& key) {
  const std::string k = spec_key(key);
  for (const auto& s : case_keys())
    if (s.key == k) return &s;
  return nullptr;
}

std::string case_reference_markdown() {
  std::string md = R"(# Case file reference

<!-- Generated from case_keys() in src/cases/params.cpp by `granmps reference`; do not edit.
     tests/test_params.cpp fails when this file and the parser disagree. -->

A case file is [TOML](https://toml.io) with the tables below. Messages and `--set` name a key
`table.key` (`--set numerics.spacing=0.005`), and a key of the N-th `[[block]]` table, counting
from 0, `block[N].key`. A key that is not listed here is an error, and so is a value of the
wrong type or outside its range.

- Default: the value used when the case does not give the key; "required": the case must give
  it; otherwise how the value is found when not given.
- Unit: SI; `l0` is a multiple of the particle spacing, `L0` of the column length.
- A number may be written as an integer (`end_time = 2`); an integer key takes integers only.
- `granmps check CASE` prints the resolved case: the keys that apply to it, with unit and origin
  (file, --set or default).
)";
  for (const auto& table : table_names()) {
    md += fmt::format("\n## {}\n\n", table_header(table));
    if (const std::string note = table_note(table); !note.empty()) md += note + "\n\n";
    md += "| Key | Type | Unit | Default | Allowed | Meaning |\n";
    md += "|-----|------|------|---------|---------|---------|\n";
    for (const auto& s : case_keys()) {
      if (table_of(s.key) != table) continue;
      std::string key = s.key;
      if (const auto b = key.find("[]"); b != std::string::npos) key.replace(b, 2, "[N]");
      const std::string def = s.default_value ? fmt::format("`{}`", format_value(*s.default_value))
                              : s.derived.empty() ? "required"
                                                  : cell(s.derived);
      md += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", key, type_word(s.type),
                        s.unit.empty() ? "-" : cell(s.unit), def, allowed_markdown(s), cell(s.doc));
    }
  }
  return md;
}

std::string format_value(const Value& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) {
          return toml_number(x);
        } else if constexpr (std::is_same_v<T, long long>) {
          return fmt::format("{}", x);
        } else if constexpr (std::is_same_v<T, bool>) {
          return x ? "true" : "false";
        } else if constexpr (std::is_same_v<T, std::string>) {
          return toml_string(x);
        } else {
          std::string s = "[";
          for (std::size_t i = 0; i < x.size(); ++i) s += (i ? ", " : "") + toml_number(x[i]);
          return s + "]";
        }
      },
      v);
}

CaseParams parse_case_text(const std::string& text, const std::string& name,
                           const std::vector<std::string>& overrides) {
  CaseParams cp;
  cp.file = name;
  flatten(parse_toml(text, name), "", name, cp);
  for (const auto& o : overrides) apply_override(o, cp);
  if (cp.settings.empty())
    throw CaseError(
        fmt::format("{}: the case file is empty (it needs at least case.type, "
                    "case.end_time and numerics.spacing)",
                    name));
  for (const auto& spec : case_keys()) {
    if (spec.key.find("[]") != std::string::npos || !spec.default_value) continue;
    if (!cp.settings.count(spec.key))
      cp.settings[spec.key] = Setting{*spec.default_value, "default", 0};
  }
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

bool CaseParams::given(const std::string& key) const {
  const auto it = settings.find(key);
  return it != settings.end() && it->second.origin != "default";
}

const Setting& CaseParams::get(const std::string& key) const {
  const auto it = settings.find(key);
  if (it == settings.end()) fail_at(file, 0, key, "", "required for this case");
  return it->second;
}

double CaseParams::number(const std::string& key) const {
  return std::get<double>(get(key).value);
}
long long CaseParams::integer(const std::string& key) const {
  return std::get<long long>(get(key).value);
}
bool CaseParams::boolean(const std::string& key) const {
  return std::get<bool>(get(key).value);
}
const std::string& CaseParams::string(const std::string& key) const {
  return std::get<std::string>(get(key).value);
}
const std::vector<double>& CaseParams::numbers(const std::string& key) const {
  return std::get<std::vector<double>>(get(key).value);
}

int CaseParams::blocks() const {
  int n = 0;
  while (settings.count(fmt::format("block[{}].x", n)) ||
         settings.count(fmt::format("block[{}].y", n)))
    ++n;
  return n;
}

bool CaseParams::applies(const std::string& key) const {
  const std::string k = spec_key(key);
  const std::string table = table_of(k);
  const std::string& type = string("case.type");
  const std::string& rheology = string("material.rheology");
  if ((k == "tank.width" || k == "block[].z") && integer("case.dimension") != 3) return false;
  if (table == "block[]") {
    bool in_block = false;
    for (int b = 0; b < blocks(); ++b)
      in_block = in_block || key.starts_with(fmt::format("block[{}].", b));
    return type == "tank" && in_block;
  }
  if (table == "column" || table == "incline") return type == table;
  if (table == "tank") return type != "incline" || k == "tank.width";
  if (k == "material.density" || k == "material.viscosity") return rheology == "newtonian";
  if (mu_i_keys.count(k)) return rheology == "mu_i";
  return true;
}

void CaseParams::fail(const std::string& key, const std::string& what) const {
  const auto it = settings.find(key);
  if (it == settings.end()) fail_at(file, 0, key, "", what);
  fail_at(it->second.origin == "--set" ? "--set" : file, it->second.line, key,
          format_value(it->second.value), what);
}

std::string CaseParams::to_toml() const {
  std::string out = fmt::format(
      "# granmps resolved case (from {})\n"
      "# Keys that apply to this case, with unit and origin (file, --set or default).\n",
      file);
  const auto entry = [&](const std::string& key) {
    const Setting& s = settings.at(key);
    const std::string& unit = find_key_spec(key)->unit;
    return fmt::format("{} = {}  # {}{}\n", leaf_of(key), format_value(s.value),
                       unit.empty() ? "" : "[" + unit + "] ", s.origin);
  };
  const auto body = [&](const std::string& table, const std::string& prefix) {
    std::string b;
    for (const auto& spec : case_keys()) {
      if (table_of(spec.key) != table) continue;
      const std::string key = prefix + "." + leaf_of(spec.key);
      if (settings.count(key) && applies(key)) b += entry(key);
    }
    return b;
  };
  for (const auto& table : table_names()) {
    if (table == "block[]") {
      for (int b = 0; b < blocks(); ++b)
        if (const std::string keys = body(table, fmt::format("block[{}]", b)); !keys.empty())
          out += "\n[[block]]\n" + keys;
    } else if (const std::string keys = body(table, table); !keys.empty()) {
      out += fmt::format("\n[{}]\n", table) + keys;
    }
  }
  // Given keys that this case ignores: shown, so that a misplaced key does not go unnoticed.
  std::string unused;
  for (const auto& [key, s] : settings)
    if (s.origin != "default" && !applies(key))
      unused += fmt::format("#   {} = {}  # {}\n", key, format_value(s.value), s.origin);
  if (!unused.empty()) out += "\n# Given but not used by this case:\n" + unused;
  return out;
}

}  // namespace granmps
