#include "config/case_params.hpp"

#include <fmt/format.h>
#include <algorithm>

namespace granmps {

void fail_at(const std::string& where, int line, const std::string& key, const std::string& value,
             const std::string& what) {
  const std::string place = line > 0 ? fmt::format("{}:{}", where, line) : where;
  if (value.empty()) throw CaseError(fmt::format("{}: {} is not given: {}", place, key, what));
  throw CaseError(fmt::format("{}: {} = {}: {}", place, key, value, what));
}

bool CaseParams::given(const std::string& key) const {
  const auto it = settings.find(key);
  return it != settings.end() && !it->second.is_default();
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

int CaseParams::choice_code(const std::string& key, const std::type_info& type) const {
  const KeySpec* spec = table ? table->find(key) : nullptr;
  // A programming error, not the user's: the key is read as another enum than it maps to.
  if (!spec || !spec->choice_enum || *spec->choice_enum != type)
    throw std::logic_error(fmt::format("{} is not a choice of this enum type", key));
  const std::string& value = string(key);
  const auto it = std::find(spec->choices.begin(), spec->choices.end(), value);
  if (it == spec->choices.end()) fail(key, "must be one of " + choices_text(*spec));
  return spec->choice_values[static_cast<std::size_t>(it - spec->choices.begin())];
}

int CaseParams::blocks() const {
  int n = 0;
  while (settings.count(fmt::format("block[{}].x", n)) ||
         settings.count(fmt::format("block[{}].y", n)))
    ++n;
  return n;
}

bool CaseParams::applies(const std::string& key) const {
  return table && table->applies(*this, key);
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
  const auto entry = [&](const std::string& key, const KeySpec& spec) {
    const Setting& s = settings.at(key);
    return fmt::format("{} = {}  # {}{}\n", leaf_of(key), format_value(s.value),
                       spec.unit.empty() ? "" : "[" + spec.unit + "] ", s.origin);
  };
  const auto body = [&](const std::string& t, const std::string& prefix) {
    std::string b;
    for (const auto& spec : table->keys) {
      if (table_of(spec.key) != t) continue;
      const std::string key = prefix + "." + leaf_of(spec.key);
      if (settings.count(key) && applies(key)) b += entry(key, spec);
    }
    return b;
  };
  for (const auto& t : table->tables()) {
    if (t == "block[]") {
      for (int b = 0; b < blocks(); ++b)
        if (const std::string keys = body(t, fmt::format("block[{}]", b)); !keys.empty())
          out += "\n[[block]]\n" + keys;
    } else if (const std::string keys = body(t, t); !keys.empty()) {
      out += fmt::format("\n[{}]\n", t) + keys;
    }
  }
  // Given keys that this case ignores: shown, so that a misplaced key does not go unnoticed.
  std::string unused;
  for (const auto& [key, s] : settings)
    if (!s.is_default() && !applies(key))
      unused += fmt::format("#   {} = {}  # {}\n", key, format_value(s.value), s.origin);
  if (!unused.empty()) out += "\n# Given but not used by this case:\n" + unused;
  return out;
}

}  // namespace granmps
