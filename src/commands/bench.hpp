// `granmps bench`: speed figures for the two benchmark cases of cases/bench/ (the peers' problems),
// the 3D channel collapse at 1e5 and 1e6 grains and a size sweep of the dam break, each run as its
// own `granmps run` process, so that its peak memory is its own.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace granmps {

struct BenchOptions {
  int threads = 0;        // 0: all cores
  bool quick = false;     // small sizes and short simulated times only
  std::string json_file;  // also write the records here
  // Runs of each short case (the size sweep below 1e6 and the speed-up): the record is the run of
  // median loop time, with every run's time and the best. On a shared machine the same run's wall
  // time moves from minute to minute, so one run says little about the code.
  int repeat = 3;
  // Only the records whose name starts with this (e.g. "channel3d"); empty: all. The derived
  // figures (speed-up, exponents) need the whole bench.
  std::string only;
};

// The run a repeated measurement reports: the one of median time (the lower median for an even
// count; equal times keep their order), so that one disturbed run moves the figure by one place.
std::size_t median_run(const std::vector<double>& seconds);

// Prints a table of the records and the derived figures (1-to-2-thread speed-up, the exponent of
// the PPE solve time per step against N); returns the exit code.
int run_bench(const BenchOptions& options);

}  // namespace granmps
