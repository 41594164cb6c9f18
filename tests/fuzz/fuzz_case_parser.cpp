// libFuzzer target for the case-file parser: any input must either parse or be refused with a
// CaseError (the one-line message naming file, key and value); anything else (another exception,
// a crash, a sanitizer report) is a bug. Built by the fuzz preset (clang), run by scripts/fuzz.sh.
#include <cstddef>
#include <cstdint>
#include <string>

#include "cases/params.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const granmps::CaseParams p = granmps::parse_case_text(text, "fuzz.toml");
    (void)p.to_toml();  // a case that parses must also print
  } catch (const granmps::CaseError&) {
  }
  return 0;
}
