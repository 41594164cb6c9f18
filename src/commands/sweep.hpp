// `granmps sweep CASE --vary key=v1,v2,...`: one run per value, one after another or side by side
// within the thread budget, then a table across them (and, for column cases, runout and final
// height against aspect ratio with Lube et al.'s laws). A sweep over numerics.jitter_seed is an
// ensemble of realisations: the table is followed by each figure's mean, standard deviation and
// standard error (ensemble.csv).
#pragma once
#include <filesystem>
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
  int processes = 1;              // MPI processes of each run (mpi_launcher)
  bool force = false;
};

// One run of a sweep or a convergence study: its overrides (key=value, after the command's own),
// its directory, and how the progress lines name it.
struct Variant {
  std::string label;
  std::vector<std::string> sets;
  std::filesystem::path dir;
};

// Runs `granmps run CASE --set SETS... --set VARIANT_SETS...` for every variant into its
// directory, `jobs` at a time with threads_each threads each (on `processes` MPI processes each,
// through mpi_launcher, with threads_each threads per process), printing a line on stderr as
// each starts and finishes (sweep's and converge's progress); returns their exit statuses.
// Under an MPI launch (commands/launch_runs.hpp) each runs on every process of it instead, one
// after another.
std::vector<int> run_variants(const std::string& case_file, const std::vector<std::string>& sets,
                              const std::vector<Variant>& variants, int jobs, int threads_each,
                              int processes);

// How each run of a sweep or convergence study works, for its first line: "2 threads each", or
// "2 MPI processes of 1 thread each".
std::string workers(int processes, int threads);

// Creates dir for a set of runs; an existing non-empty one is removed with `force`, else it is
// an error naming `what` and --force.
void prepare_runs_directory(const std::filesystem::path& dir, bool force, const char* what);

// Validates every variant before it starts one (a bad value is CaseError with nothing written);
// returns the exit code: 0 when every run completed.
int run_sweep(const SweepOptions& options);

}  // namespace granmps
