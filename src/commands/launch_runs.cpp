#include "commands/launch_runs.hpp"

#include <fmt/format.h>
#include <mpi.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fcntl.h>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "cases/params.hpp"
#include "commands/piv.hpp"
#include "commands/run.hpp"
#include "commands/run_ranks.hpp"
#include "core/exit_codes.hpp"
#include "io/checkpoint.hpp"
#include "io/scripts.hpp"
#include "solver/solver.hpp"

namespace granmps {

FailureExit failure_exit(const std::exception_ptr& failure) {
  try {
    std::rethrow_exception(failure);
  } catch (const CaseError& e) {
    return {exit_bad_case, fmt::format("granmps: error: {}", e.what())};
  } catch (const PivError& e) {
    return {exit_bad_case, fmt::format("granmps: error: {}", e.what())};
  } catch (const RunInterrupted& e) {
    return {exit_interrupted, fmt::format("granmps: {}", e.what())};
  } catch (const CheckpointError& e) {
    return {exit_bad_case, fmt::format("granmps: error: {}", e.what())};
  } catch (const StepFailure& e) {
    return {exit_numerical, fmt::format("granmps: simulation failed: {}", e.what())};
  } catch (const SharedFailure& e) {
    return {exit_io, fmt::format("granmps: error: {}", e.what())};
  } catch (const std::exception& e) {
    return {exit_io, fmt::format("granmps: error: {}", e.what()), true};
  }
}

bool launch_serves_runs() {
  return launched_comm() != MPI_COMM_NULL;
}

int launch_processes() {
  const MPI_Comm comm = launched_comm();
  int size = 1;
  if (comm != MPI_COMM_NULL) MPI_Comm_size(comm, &size);
  return size;
}

namespace {

// A message from process 0 to every process: its length, then its bytes (JSON). The length is
// a non-blocking broadcast that the waiting processes test every millisecond, so that they leave
// the cores to process 0 (and its scripts) between runs; MPI's blocking wait would spin.
std::string broadcast_message(const std::string& from_root) {
  const MPI_Comm comm = launched_comm();
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  long long length = static_cast<long long>(from_root.size());
  MPI_Request request = MPI_REQUEST_NULL;
  MPI_Ibcast(&length, 1, MPI_LONG_LONG, 0, comm, &request);
  for (int done = 0; !done;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::string text = rank == 0 ? from_root : std::string(static_cast<std::size_t>(length), '\0');
  MPI_Bcast(text.data(), static_cast<int>(length), MPI_CHAR, 0, comm);
  return text;
}

// This process's share of a run; the exit status every process agrees on (the failures of a
// distributed run reach every process together; any other stops the launch, as `granmps run`
// under mpirun does).
int run_here(const LaunchedRun& run, bool reports) {
  try {
    RunOptions options;
    options.out_dir = run.out_dir;
    options.threads = run.threads;
    options.quiet = true;
    options.force = run.force;
    run_case(parse_case(run.case_file, run.sets), options);
    return exit_ok;
  } catch (...) {
    const FailureExit f = failure_exit(std::current_exception());
    if (f.local) {
      int rank = 0, size = 1;
      MPI_Comm_rank(launched_comm(), &rank);
      MPI_Comm_size(launched_comm(), &size);
      fmt::print(stderr, "{} (on process {} of {}); stopping every process\n", f.line, rank, size);
      MPI_Abort(launched_comm(), f.status);
    }
    if (reports) fmt::print(stderr, "{}\n", f.line);
    return f.status;
  }
}

// Starts a new measure of this process's peak resident memory (Linux's VmHWM, reset through
// clear_refs); false where it cannot.
bool reset_peak_memory() {
  std::ofstream refs("/proc/self/clear_refs");
  refs << "5";
  refs.flush();
  return static_cast<bool>(refs);
}

// This process's peak resident memory since the reset, in bytes (NaN where unknown).
double peak_memory() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return 1024.0 * std::strtod(line.c_str() + 6, nullptr);
  return std::numeric_limits<double>::quiet_NaN();
}

// run_here between the measures of the peak memory, summed over the processes onto process 0.
int measured_run_here(const LaunchedRun& run, bool reports, double* peak_memory_bytes) {
  const bool measured = reset_peak_memory();
  const int status = run_here(run, reports);
  const double mine = measured ? peak_memory() : std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  MPI_Reduce(&mine, &sum, 1, MPI_DOUBLE, MPI_SUM, 0, launched_comm());
  if (peak_memory_bytes) *peak_memory_bytes = sum;
  return status;
}

LaunchedRun run_from_json(const nlohmann::json& j) {
  LaunchedRun run;
  run.case_file = j.at("case").get<std::string>();
  run.sets = j.value("sets", std::vector<std::string>{});
  run.out_dir = j.at("out").get<std::string>();
  run.threads = j.value("threads", 0);
  run.force = j.value("force", false);
  return run;
}

}  // namespace

int run_on_launch(const LaunchedRun& run, double* peak_memory_bytes) {
  const nlohmann::json message = {{"case", run.case_file},
                                  {"sets", run.sets},
                                  {"out", run.out_dir},
                                  {"threads", run.threads},
                                  {"force", run.force}};
  broadcast_message(message.dump());
  return measured_run_here(run, true, peak_memory_bytes);
}

int serve_launch_runs() {
  for (;;) {
    const nlohmann::json message = nlohmann::json::parse(broadcast_message(std::string()));
    if (message.contains("end")) return message["end"].get<int>();
    measured_run_here(run_from_json(message), false, nullptr);
  }
}

void end_launch_runs(int status) {
  broadcast_message(nlohmann::json{{"end", status}}.dump());
}

namespace {

// A line from the script's end of the socket, without its newline; false at the end (the script
// has exited or closed it).
bool read_line(int fd, std::string& line) {
  line.clear();
  for (char c = 0;;) {
    const ssize_t n = ::read(fd, &c, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    if (c == '\n') return true;
    line += c;
  }
}

void write_line(int fd, const std::string& line) {
  const std::string text = line + "\n";
  for (std::size_t sent = 0; sent < text.size();) {
    const ssize_t n = ::write(fd, text.data() + sent, text.size() - sent);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the script has gone; its exit status says why
    sent += static_cast<std::size_t>(n);
  }
}

}  // namespace

int validate_on_launch(bool quick) {
  int ends[2] = {-1, -1};
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, ends) != 0)
    throw std::runtime_error(fmt::format(
        "granmps validate: cannot open the socket to its script: {}", std::strerror(errno)));
  // ends[0] is this process's and stays out of the script; ends[1] is the script's.
  ::fcntl(ends[0], F_SETFD, FD_CLOEXEC);
  ::setenv("GRANMPS_RUN_FD", std::to_string(ends[1]).c_str(), 1);
  ::setenv("GRANMPS_RUN_PROCESSES", std::to_string(launch_processes()).c_str(), 1);
  const pid_t script = start_validation(quick, 1);
  ::close(ends[1]);
  ::unsetenv("GRANMPS_RUN_FD");
  if (script < 0) {
    ::close(ends[0]);
    return 1;
  }
  // One request a line, {"case", "sets", "out", "force"} (scripts/validate.py); the reply is
  // the run's exit status.
  for (std::string line; read_line(ends[0], line);) {
    int status = exit_usage;
    try {
      status = run_on_launch(run_from_json(nlohmann::json::parse(line)));
    } catch (const nlohmann::json::exception& e) {
      fmt::print(stderr, "granmps validate: a request of its script is not a run ({}): {}\n",
                 e.what(), line);
    }
    write_line(ends[0], std::to_string(status));
  }
  ::close(ends[0]);
  return wait_script(script);
}

}  // namespace granmps
