// `granmps bench`: speed figures for the two benchmark cases of cases/bench/ (the peers' problems)
// and a size sweep of the dam break, each run as its own `granmps run` process, so that its peak
// memory is its own.
#pragma once
#include <string>

namespace granmps {

struct BenchOptions {
  int threads = 0;        // 0: all cores
  bool quick = false;     // small sizes and short simulated times only
  std::string json_file;  // also write the records here
};

// Prints a table of the records and the derived figures (1-to-2-thread speed-up, the exponent of
// the PPE solve time per step against N); returns the exit code.
int run_bench(const BenchOptions& options);

}  // namespace granmps
