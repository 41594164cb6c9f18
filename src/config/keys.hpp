// The keys of a case file: each declared once, with its type, unit, default, range and meaning,
// by the code that reads it (a rheology law, a case type, the solver's numerics). The parser
// checks files against them, `granmps check` prints them and docs/case-reference.md is generated
// from them, so that the three cannot drift apart.
#pragma once
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <typeinfo>
#include <utility>
#include <variant>
#include <vector>

namespace granmps {

class CaseParams;

enum class ValueType { number, integer, boolean, string, numbers };

using Value = std::variant<double, long long, bool, std::string, std::vector<double>>;

struct KeySpec {
  std::string key;  // dotted path; "block[].x" for the keys of each [[block]] table
  ValueType type = ValueType::number;
  std::string unit;                    // "" for dimensionless
  std::optional<Value> default_value;  // none: required, or derived where `derived` says so
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;  // value must be > min rather than >= min
  std::vector<std::string> choices;
  std::string doc;
  std::string derived;  // how the value is found when the file does not give it
  // A choice key's values map to the enumerators of one enum, choice_values[i] for choices[i]
  // (CaseParams::choice<E> reads them); null for a choice read as a name.
  const std::type_info* choice_enum = nullptr;
  std::vector<int> choice_values;
  int dimension = 0;  // 3: the key applies to 3D cases only; 0: to any
};

inline constexpr double unbounded = std::numeric_limits<double>::infinity();

// Builders of the common kinds of key.
KeySpec number_key(std::string key, std::string unit, std::optional<double> def, double lo,
                   double hi, std::string doc, bool lo_exclusive = false, std::string derived = "");
KeySpec positive_key(std::string key, std::string unit, std::optional<double> def, std::string doc,
                     std::string derived = "");  // > 0
KeySpec integer_key(std::string key, std::optional<long long> def, double lo, double hi,
                    std::string doc);
KeySpec flag_key(std::string key, bool def, std::string doc);
KeySpec text_key(std::string key, std::string doc, std::string derived);
KeySpec list_key(std::string key, std::string unit, std::vector<double> def, double lo, double hi,
                 std::string doc, std::string derived = "");
// A choice read as a name (a registered rheology, a case type).
KeySpec name_key(std::string key, std::optional<std::string> def, std::vector<std::string> names,
                 std::string doc);
// A choice whose every value maps to an enumerator of E: a value without one cannot be written.
template <typename E>
KeySpec choice_key(std::string key, std::optional<std::string> def,
                   const std::vector<std::pair<std::string, E>>& values, std::string doc) {
  std::vector<std::string> names;
  std::vector<int> codes;
  for (const auto& [name, code] : values) {
    names.push_back(name);
    codes.push_back(static_cast<int>(code));
  }
  KeySpec s = name_key(std::move(key), std::move(def), std::move(names), std::move(doc));
  s.choice_enum = &typeid(E);
  s.choice_values = std::move(codes);
  return s;
}

// Every key of a kind of case file, in the order of its reference, and which of them a given
// case uses (the keys of its case type and rheology, say): the parser's and the printer's table.
struct KeyTable {
  std::vector<KeySpec> keys;
  // Whether `key` (a file's name, "block[2].x") is used by the case; unused given keys are
  // listed apart by CaseParams::to_toml().
  std::function<bool(const CaseParams&, const std::string& key)> applies;

  const KeySpec* find(const std::string& key) const;  // "block[3].x" finds "block[].x"
  std::vector<std::string> tables() const;            // "case", "block[]", ... in key order
};

// block[3].x -> block[].x
std::string spec_key(const std::string& key);
// "numerics" for numerics.spacing, "block[]" for block[].x; "spacing" for numerics.spacing.
std::string table_of(const std::string& key);
std::string leaf_of(const std::string& key);

std::string format_value(const Value& v);  // as TOML
std::string toml_number(double x);
std::string toml_string(const std::string& x);
std::string type_word(ValueType t);
// "> 0", "[1, 6]", "(0, 1]"; "" when unbounded.
std::string range_text(const KeySpec& s);
std::string choices_text(const KeySpec& s);  // "\"a\", \"b\""
// What a valid value looks like, with its unit: for the messages about a missing or bad value.
std::string expectation(const KeySpec& s);

}  // namespace granmps
