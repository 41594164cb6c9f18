// Reading a TOML case file against a KeyTable: every key known, every value of its type and in
// its range, overrides applied, defaults filled. The checks across keys are the caller's.
#pragma once
#include <string>
#include <vector>

#include "config/case_params.hpp"

namespace granmps {

// The file's keys and the overrides ("key=value", value in TOML syntax; a bare word is a string),
// without defaults. Throws CaseError naming the file, line, key and value.
CaseParams read_case_text(const std::string& text, const std::string& name,
                          const std::vector<std::string>& overrides, const KeyTable& table);

// Adds the default of every key not given (the [[block]] keys have none).
void fill_defaults(CaseParams& cp);

}  // namespace granmps
