#include "config/keys.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granmps {

KeySpec number_key(std::string key, std::string unit, std::optional<double> def, double lo,
                   double hi, std::string doc, bool lo_exclusive, std::string derived) {
  KeySpec s;
  s.key = std::move(key);
  s.unit = std::move(unit);
  if (def) s.default_value = *def;
  s.min = lo;
  s.max = hi;
  s.min_exclusive = lo_exclusive;
  s.doc = std::move(doc);
  s.derived = std::move(derived);
  return s;
}

KeySpec positive_key(std::string key, std::string unit, std::optional<double> def, std::string doc,
                     std::string derived) {
  return number_key(std::move(key), std::move(unit), def, 0.0, unbounded, std::move(doc), true,
                    std::move(derived));
}

KeySpec integer_key(std::string key, std::optional<long long> def, double lo, double hi,
                    std::string doc) {
  KeySpec s = number_key(std::move(key), "", std::nullopt, lo, hi, std::move(doc));
  s.type = ValueType::integer;
  if (def) s.default_value = *def;
  return s;
}

KeySpec flag_key(std::string key, bool def, std::string doc) {
  KeySpec s = number_key(std::move(key), "", std::nullopt, -unbounded, unbounded, std::move(doc));
  s.type = ValueType::boolean;
  s.default_value = def;
  return s;
}

KeySpec text_key(std::string key, std::string doc, std::string derived) {
  KeySpec s = number_key(std::move(key), "", std::nullopt, -unbounded, unbounded, std::move(doc),
                         false, std::move(derived));
  s.type = ValueType::string;
  return s;
}

KeySpec list_key(std::string key, std::string unit, std::vector<double> def, double lo, double hi,
                 std::string doc, std::string derived) {
  KeySpec s = number_key(std::move(key), std::move(unit), std::nullopt, lo, hi, std::move(doc),
                         false, std::move(derived));
  s.type = ValueType::numbers;
  if (s.derived.empty() && !def.empty()) s.default_value = std::move(def);
  return s;
}

KeySpec name_key(std::string key, std::optional<std::string> def, std::vector<std::string> names,
                 std::string doc) {
  if (def && std::find(names.begin(), names.end(), *def) == names.end())
    throw std::logic_error(fmt::format("{}: default \"{}\" is not one of its choices", key, *def));
  KeySpec s = text_key(std::move(key), std::move(doc), "");
  s.choices = std::move(names);
  if (def) s.default_value = *def;
  return s;
}

const KeySpec* KeyTable::find(const std::string& key) const {
  const std::string k = spec_key(key);
  for (const auto& s : keys)
    if (s.key == k) return &s;
  return nullptr;
}

std::vector<std::string> KeyTable::tables() const {
  std::vector<std::string> names;
  for (const auto& s : keys)
    if (std::find(names.begin(), names.end(), table_of(s.key)) == names.end())
      names.push_back(table_of(s.key));
  return names;
}

std::string spec_key(const std::string& key) {
  const auto open = key.find('[');
  if (open == std::string::npos) return key;
  const auto close = key.find(']', open);
  if (close == std::string::npos) return key;
  return key.substr(0, open + 1) + key.substr(close);
}

std::string table_of(const std::string& key) {
  return key.substr(0, key.rfind('.'));
}

std::string leaf_of(const std::string& key) {
  return key.substr(key.rfind('.') + 1);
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

std::string expectation(const KeySpec& s) {
  if (!s.choices.empty()) return "one of " + choices_text(s);
  std::string range = range_text(s);
  if (std::isfinite(s.min) && std::isfinite(s.max)) range = "in " + range;
  const ValueType t = s.type;
  std::string e =
      t == ValueType::boolean
          ? "true or false"
          : (t == ValueType::integer || t == ValueType::numbers ? "an " : "a ") + type_word(t);
  if (!range.empty())
    return e + (s.type == ValueType::numbers ? ", each " : " ") + range +
           (s.unit.empty() ? "" : " " + s.unit);
  return e + (s.unit.empty() ? "" : " (" + s.unit + ")");
}

}  // namespace granmps
