// Runs one case from its file to a run directory: resolved case, VTU frames with a PVD series,
// the time series, profiles and summary.json.
#pragma once
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "cases/params.hpp"
#include "core/exit_codes.hpp"

namespace granmps {

// The run was stopped by SIGINT or SIGTERM after finishing its step; the checkpoint, frames,
// time series and summary.json (status "interrupted") were written first.
class RunInterrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where a run stands after a step (RunOptions::after_step).
struct StepReport {
  double time = 0.0;      // simulated s
  double end_time = 0.0;  // s
  double dt = 0.0;        // the step just taken, s
  double steps = 0;       // steps since the run started (restarts included)
  int ppe_iterations = 0;
  double wall_seconds = 0.0;  // of the time loop in this invocation
};

struct RunOptions {
  std::filesystem::path out_dir;  // empty: runs/<case name>
  int threads = 0;                // 0: OpenMP default
  bool quiet = false;
  bool verbose = false;  // also a line per frame, checkpoint and retried step
  bool force = false;    // overwrite an existing run directory
  // SIGINT and SIGTERM stop the run after its step (the command). A host with handlers of its
  // own (the Python module) leaves them alone and stops the run through after_step.
  bool catch_signals = true;
  // Called after every step and its outputs, on the thread that runs the case; false stops the
  // run as a signal does (checkpoint, outputs, status "interrupted", then RunInterrupted).
  std::function<bool(const StepReport&)> after_step;
};

// The checkpoint of a run directory (written every N steps or T wall seconds, at a signal and at
// the end), from which `granmps run --restart RUN_DIR` continues.
std::filesystem::path checkpoint_file(const std::filesystem::path& run_dir);

// Continues the run in run_dir from its checkpoint, with the case it recorded (plus overrides
// such as a later end time). The result is bit-identical to an uninterrupted run.
nlohmann::json restart_run(const std::filesystem::path& run_dir,
                           const std::vector<std::string>& overrides, const RunOptions& options);

// Runs the case; returns summary.json's content. Throws CaseError for bad input, StepFailure
// (after writing the last state) for numerical failure, std::runtime_error for I/O.
nlohmann::json run_case(const CaseParams& params, const RunOptions& options);

// The default run directory of a case.
std::filesystem::path default_run_dir(const CaseParams& params);
// The directory a fresh run of the case writes: options.out_dir, else the default.
std::filesystem::path run_directory(const CaseParams& params, const RunOptions& options);

}  // namespace granmps
