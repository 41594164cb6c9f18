// `granmps sweep CASE --vary key=v1,v2,...`: one run per value, one after another or side by side
// within the thread budget, then a table across them (and, for column cases, runout and final
// height against aspect ratio with Lube et al.'s laws).
#pragma once
#include <string>
#include <vector>

namespace granmps {

struct SweepOptions {
  std::string case_file;
  std::string vary;               // key=v1,v2,...
  std::vector<std::string> sets;  // further overrides, applied to every run
  std::string out_dir;            // empty: runs/<case name>_sweep
  int threads = 0;                // total budget; 0: all cores
  int jobs = 1;                   // runs side by side
  bool force = false;
};

// Validates every variant before it starts one (a bad value is CaseError with nothing written);
// returns the exit code: 0 when every run completed.
int run_sweep(const SweepOptions& options);

}  // namespace granmps
