#include "config/case_file.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace granmps {

namespace {

// A value as the file wrote it, on one line and short, for messages.
std::string node_text(const toml::node& node) {
  std::string s;
  if (const auto* str = node.as_string()) {
    s = toml_string(str->get());
  } else if (const auto* f = node.as_floating_point()) {
    s = toml_number(f->get());
  } else if (const auto* a = node.as_array()) {
    s.push_back('[');
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (i) s += ", ";
      s += node_text(*a->get(i));
    }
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
std::string key_hint(const std::string& key, const KeyTable& table) {
  const std::string k = spec_key(key);
  std::vector<std::string> names;
  for (const auto& s : table.keys) names.push_back(s.key);
  std::string best = closest(k, names);
  for (const auto& s : table.keys)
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

void flatten(const toml::table& toml_table, const std::string& prefix, const std::string& file,
             CaseParams& out) {
  const KeyTable& table = *out.table;
  for (const auto& [k, node] : toml_table) {
    const std::string name(k.str());
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const int line = static_cast<int>(node.source().begin.line);
    if (node.is_table()) {
      // Tables only at the top, and only those of the reference.
      std::vector<std::string> tables;
      for (const auto& t : table.tables())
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
    const KeySpec* spec = table.find(key);
    if (!spec || name.find_first_of(".[]") != std::string::npos ||
        (spec->key.find("[]") != std::string::npos) != (prefix.rfind("block[", 0) == 0))
      fail_at(file, line, key, node_text(node), "unknown key" + key_hint(key, table));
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
  const KeySpec* spec = cp.table->find(key);
  if (!spec)
    throw CaseError(fmt::format("--set {}: unknown key {}{}", o, key, key_hint(key, *cp.table)));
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

}  // namespace

CaseParams read_case_text(const std::string& text, const std::string& name,
                          const std::vector<std::string>& overrides, const KeyTable& table) {
  CaseParams cp;
  cp.file = name;
  cp.table = &table;
  flatten(parse_toml(text, name), "", name, cp);
  for (const auto& o : overrides) apply_override(o, cp);
  return cp;
}

void fill_defaults(CaseParams& cp) {
  for (const auto& spec : cp.table->keys) {
    if (spec.key.find("[]") != std::string::npos || !spec.default_value) continue;
    if (!cp.settings.count(spec.key))
      cp.settings[spec.key] = Setting{*spec.default_value, "default", 0};
  }
}

}  // namespace granmps
