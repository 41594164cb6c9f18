// The Python helper scripts, run with Debian's /usr/bin/python3: the plots of a run and of a
// parameter sweep (scripts/plot_run.py, matplotlib: figures are easier to keep right there than
// in C++, and the script also works on its own), and the validation table (scripts/validate.py).
#pragma once
#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace granmps {

// Runs scripts/plot_run.py RUN_DIR with /usr/bin/python3, writing run_dir/plots/*.png. Returns the
// script's exit status: 0, or non-zero with its message on stderr (a missing run directory, or
// matplotlib / numpy not installed, naming the Debian package). Returns 1 with a message if
// /usr/bin/python3 or the script is missing.
int plot_run(const std::filesystem::path& run_dir);

// Runs scripts/plot_run.py --sweep TABLE --output PNG: runout and final height against aspect
// ratio with Lube et al.'s scaling laws, from a CSV with columns aspect_ratio, runout,
// final_height_over_L0. Returns as plot_run.
int plot_sweep(const std::filesystem::path& table_csv, const std::filesystem::path& out_png);

// Runs scripts/plot_run.py --converge TABLE --output PNG: the figures of a convergence study
// against the number of particles across L0, with the Richardson estimates, and the front
// histories and final surfaces of its levels (the level_K run directories beside the table).
// Returns as plot_run.
int plot_convergence(const std::filesystem::path& table_csv, const std::filesystem::path& out_png);

// `granmps validate [--quick] [--processes N]`: runs scripts/validate.py with this executable,
// each case on N MPI processes (mpi_launcher) where N > 1; it prints a table of result against
// reference and exits 0 when every row holds.
int run_validation(bool quick, int processes);
// run_validation in two halves: the script started (its process, or -1 having said why not), and
// its exit status waited for (1 where the wait fails, having said why).
pid_t start_validation(bool quick, int processes);
int wait_script(pid_t pid);

}  // namespace granmps
