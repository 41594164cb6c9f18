// Case files of granmps: the table of every key, assembled from the common tables, the
// registered case types (cases/case_types.def) and rheology laws (physics/laws/laws.def); the
// parser checks files against it, `granmps check` prints it and docs/case-reference.md is
// generated from it, so that the three cannot drift apart.
#pragma once
#include <string>
#include <vector>

#include "config/case_params.hpp"

namespace granmps {

const std::vector<KeySpec>& case_keys();
const KeySpec* find_key_spec(const std::string& key);  // "block[3].x" finds "block[].x"

// Every key of case_keys() as Markdown, one section per table: what docs/case-reference.md holds
// and `granmps reference` prints.
std::string case_reference_markdown();

// Reads a case file, applies the overrides ("key=value", value in TOML syntax; a bare word is a
// string), checks every key, type and range and the keys that must agree with each other (the
// geometry is checked by build_case), and fills the defaults.
CaseParams parse_case(const std::string& path, const std::vector<std::string>& overrides = {});
CaseParams parse_case_text(const std::string& text, const std::string& name,
                           const std::vector<std::string>& overrides = {});

}  // namespace granmps
