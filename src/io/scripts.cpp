#include "io/scripts.hpp"

#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>
#include <unistd.h>

#include "io/process.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

// The Debian interpreter, which is where python3-matplotlib installs (a pyenv or venv python
// earlier on PATH usually lacks it).
constexpr const char* python = "/usr/bin/python3";
constexpr const char* plot_script = GRANMPS_SOURCE_DIR "/scripts/plot_run.py";
constexpr const char* validation_script = GRANMPS_SOURCE_DIR "/scripts/validate.py";

// Starts the script with /usr/bin/python3; returns its process, or -1 having said why not.
pid_t start_script(const char* script, const std::vector<std::string>& args) {
  if (access(python, X_OK) != 0) {
    fmt::print(stderr,
               "granmps: {} not found; install the Debian package python3-matplotlib "
               "(apt-get install python3-matplotlib python3-numpy)\n",
               python);
    return -1;
  }
  if (!fs::exists(script)) {
    fmt::print(stderr, "granmps: {} not found (the source tree has moved?)\n", script);
    return -1;
  }
  std::vector<std::string> argv{python, script};
  argv.insert(argv.end(), args.begin(), args.end());
  try {
    return spawn_process(argv);
  } catch (const std::runtime_error& e) {
    fmt::print(stderr, "granmps: {}\n", e.what());
    return -1;
  }
}

int run_script(const char* script, const std::vector<std::string>& args) {
  const pid_t pid = start_script(script, args);
  return pid < 0 ? 1 : wait_script(pid);
}

}  // namespace

int plot_run(const fs::path& run_dir) {
  return run_script(plot_script, {run_dir.string()});
}

int plot_sweep(const fs::path& table_csv, const fs::path& out_png) {
  return run_script(plot_script, {"--sweep", table_csv.string(), "--output", out_png.string()});
}

int plot_convergence(const fs::path& table_csv, const fs::path& out_png) {
  return run_script(plot_script, {"--converge", table_csv.string(), "--output", out_png.string()});
}

pid_t start_validation(bool quick, int processes) {
  // The script runs this very executable on the validation cases, behind the MPI launcher.
  ::setenv("GRANMPS_EXE", self_executable().c_str(), 1);
  std::string launcher;
  for (const auto& w : mpi_launcher(processes)) launcher += (launcher.empty() ? "" : " ") + w;
  ::setenv("GRANMPS_LAUNCH", launcher.c_str(), 1);
  return start_script(validation_script,
                      quick ? std::vector<std::string>{"--quick"} : std::vector<std::string>{});
}

int wait_script(pid_t pid) {
  try {
    return wait_process(pid, python).status;
  } catch (const std::runtime_error& e) {
    fmt::print(stderr, "granmps: {}\n", e.what());
    return 1;
  }
}

int run_validation(bool quick, int processes) {
  const pid_t pid = start_validation(quick, processes);
  return pid < 0 ? 1 : wait_script(pid);
}

}  // namespace granmps
