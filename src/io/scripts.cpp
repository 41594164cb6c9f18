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

int run_script(const char* script, const std::vector<std::string>& args) {
  if (access(python, X_OK) != 0) {
    fmt::print(stderr,
               "granmps: {} not found; install the Debian package python3-matplotlib "
               "(apt-get install python3-matplotlib python3-numpy)\n",
               python);
    return 1;
  }
  if (!fs::exists(script)) {
    fmt::print(stderr, "granmps: {} not found (the source tree has moved?)\n", script);
    return 1;
  }
  std::vector<std::string> argv{python, script};
  argv.insert(argv.end(), args.begin(), args.end());
  try {
    return run_external(argv);
  } catch (const std::runtime_error& e) {
    fmt::print(stderr, "granmps: {}\n", e.what());
    return 1;
  }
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

int run_validation(bool quick, int processes) {
  // The script runs this very executable on the validation cases, behind the MPI launcher.
  ::setenv("GRANMPS_EXE", self_executable().c_str(), 1);
  std::string launcher;
  for (const auto& w : mpi_launcher(processes)) launcher += (launcher.empty() ? "" : " ") + w;
  ::setenv("GRANMPS_LAUNCH", launcher.c_str(), 1);
  return run_script(validation_script,
                    quick ? std::vector<std::string>{"--quick"} : std::vector<std::string>{});
}

}  // namespace granmps
