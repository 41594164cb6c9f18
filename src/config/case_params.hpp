// The values of one case, read against its KeyTable: typed access by key, the error that names
// the file, line, key and value, and the resolved case printed back as a case file.
#pragma once
#include <map>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <vector>

#include "config/keys.hpp"

namespace granmps {

// A case-file error: the message names the file, the line where known, the key and the value.
class CaseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Setting {
  Value value;
  std::string origin;  // "file", "--set", "default" or "default for column cases"

  bool is_default() const { return origin.starts_with("default"); }
  int line = 0;  // line in the case file, 0 if none
};

class CaseParams {
 public:
  std::string file;  // path of the case file, for messages
  std::map<std::string, Setting> settings;
  const KeyTable* table = nullptr;  // the keys it was read against (static storage)

  bool given(const std::string& key) const;  // in the file or by --set (not a default)
  double number(const std::string& key) const;
  long long integer(const std::string& key) const;
  bool boolean(const std::string& key) const;
  const std::string& string(const std::string& key) const;
  const std::vector<double>& numbers(const std::string& key) const;
  // The enumerator that a choice key's value maps to (KeySpec::choice_values).
  template <typename E>
  E choice(const std::string& key) const {
    return static_cast<E>(choice_code(key, typeid(E)));
  }
  int blocks() const;  // number of [[block]] tables

  // Whether the key is used by this case (KeyTable::applies); to_toml() prints only these.
  bool applies(const std::string& key) const;

  // Error about one key's value: "FILE:LINE: KEY = VALUE: what".
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  // The resolved case as a case file: every key that applies, with its unit and origin (file,
  // --set, default) in comments; given keys that do not apply are listed as comments.
  std::string to_toml() const;

 private:
  const Setting& get(const std::string& key) const;
  int choice_code(const std::string& key, const std::type_info& type) const;
};

// "WHERE:LINE: KEY = VALUE: what", or "WHERE: KEY is not given: what" without a value.
[[noreturn]] void fail_at(const std::string& where, int line, const std::string& key,
                          const std::string& value, const std::string& what);

}  // namespace granmps
