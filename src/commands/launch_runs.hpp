// The runs of the commands that start runs (sweep, converge, validate, bench) under an MPI launch,
// `mpirun -np R granmps sweep ...` (issue #26; docs/method.md, Distributed runs). Process 0 drives
// the command as it would without mpirun; each run it starts runs on all R processes of the
// launch, one after another, in the processes themselves (run_case, distributed as `mpirun
// granmps run` is), where without mpirun the command would start `mpiexec -n R granmps run`.
// The other processes serve: they wait for each run's request from process 0, take their share
// of it, and stop when process 0 ends the service with the command's exit status.
#pragma once
#include <exception>
#include <string>
#include <vector>

namespace granmps {

// One run: `granmps run CASE --out OUT_DIR --set SETS... --threads THREADS [--force]`.
struct LaunchedRun {
  std::string case_file;
  std::vector<std::string> sets;
  std::string out_dir;
  int threads = 0;  // OpenMP threads of each process; 0: the default
  bool force = false;
};

// An exit status and the line that reports it (docs: the exit codes of `granmps --help`), for
// the exception being handled. `local` marks a failure of this process alone (any exception but
// the shared ones of a case, a checkpoint, a step, a signal or an output, which reach every
// process of a distributed run together).
struct FailureExit {
  int status = 0;
  std::string line;
  bool local = false;
};
FailureExit failure_exit(const std::exception_ptr& failure);

// Whether this process belongs to an MPI launch of more than one process, whose runs are served.
bool launch_serves_runs();
// The number of processes of the launch (1 without one).
int launch_processes();

// Process 0: runs the run on every process of the launch; returns its exit status (0 when it
// completed), having reported a failure on stderr. peak_memory_bytes: the sum over the processes
// of each one's peak resident memory during the run (NaN where Linux cannot reset the peak).
int run_on_launch(const LaunchedRun& run, double* peak_memory_bytes = nullptr);
// Every other process: serves process 0's runs until it ends the service; returns the status
// process 0 ends it with. Between runs it waits without spinning.
int serve_launch_runs();
// Process 0: ends the service with the command's exit status.
void end_launch_runs(int status);

// Process 0: `granmps validate` under the launch: scripts/validate.py asks for its runs through
// a socket (GRANMPS_RUN_FD) and each runs on every process (run_on_launch). Returns the script's
// exit status.
int validate_on_launch(bool quick);

}  // namespace granmps
