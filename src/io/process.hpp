// Child processes: granmps runs (bench, sweep) and helper scripts (plots), with the standard
// streams inherited.
#pragma once
#include <sys/types.h>

#include <string>
#include <vector>

namespace granmps {

struct ProcessResult {
  int status = 0;                // exit status, or 128 + the signal number that ended it
  double peak_memory_bytes = 0;  // the child's peak resident memory
};

// Starts argv[0] (searched on PATH unless it holds a '/') with arguments argv. Throws
// std::runtime_error naming the program if it cannot be started.
pid_t spawn_process(const std::vector<std::string>& argv);

// Waits for a child started by spawn_process.
ProcessResult wait_process(pid_t pid, const std::string& name);

// spawn_process, then wait_process; returns the exit status.
int run_external(const std::vector<std::string>& argv);

// The path of the running granmps executable (to start granmps runs as children); where a build
// has replaced it since it started, the path of the new one.
std::string self_executable();

// The command that starts a child on `processes` MPI processes, to put before its argv: empty for
// one; else the words of $GRANMPS_MPIEXEC (default "mpiexec", e.g. "mpiexec --oversubscribe")
// and "-n N". A blank $GRANMPS_MPIEXEC is std::runtime_error.
std::vector<std::string> mpi_launcher(int processes);

}  // namespace granmps
