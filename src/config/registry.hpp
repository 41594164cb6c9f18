// What the registries of named entries (rheology laws, case types) share: the lookup by name and
// the test whether an entry reads a key.
#pragma once
#include <fmt/format.h>
#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "config/keys.hpp"

namespace granmps {

// The entry of that name; std::logic_error where none is registered (the parser has checked the
// name against the registry's choices first). `kind` names the registry in the message.
template <typename Entry>
const Entry& find_named(const std::vector<const Entry*>& entries, const std::string& name,
                        const char* kind) {
  for (const Entry* e : entries)
    if (e->name == name) return *e;
  throw std::logic_error(fmt::format("no {} \"{}\" is registered", kind, name));
}

// The entries' names, in registration order: the choices of the key that selects one.
template <typename Entry>
std::vector<std::string> entry_names(const std::vector<const Entry*>& entries) {
  std::vector<std::string> names;
  for (const Entry* e : entries) names.push_back(e->name);
  return names;
}

// "doc (\"name\"), doc (\"name\"), ...": the entries for the selecting key's meaning.
template <typename Entry>
std::string entry_docs(const std::vector<const Entry*>& entries) {
  std::string docs;
  for (const Entry* e : entries)
    docs += fmt::format("{}{} (\"{}\")", docs.empty() ? "" : ", ", e->doc, e->name);
  return docs;
}

// Whether an entry owns `key` (a spec key) among `keys` or shares it by name.
inline bool reads_key(const std::vector<KeySpec>& keys, const std::vector<std::string>& shared,
                      const std::string& key) {
  return std::any_of(keys.begin(), keys.end(), [&](const KeySpec& k) { return k.key == key; }) ||
         std::find(shared.begin(), shared.end(), key) != shared.end();
}

}  // namespace granmps
