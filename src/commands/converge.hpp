// `granmps converge CASE [--levels N] [--ratio R] [--samples S]`: the case at spacings l0, l0/R,
// l0/R^2, ..., each once or as the mean of S realisations (seeded starts), then a table of the
// figures a user reads (runout, final height, stop time, with their standard errors over the
// realisations), their change from level to level, the L1 distances between successive front
// histories and final surfaces, the observed order and a Richardson estimate where the sequence is
// monotone (docs/method.md, Convergence), in converge.csv and converge.png.
#pragma once
#include <limits>
#include <string>
#include <vector>

namespace granmps {

struct ConvergeOptions {
  std::string case_file;
  int levels = 3;
  double ratio = 2.0;
  std::vector<std::string> sets;  // overrides applied to every level
  std::string out_dir;            // empty: runs/<case name>_converge
  int threads = 0;                // total budget, shared by the jobs' processes; 0: all cores
  int processes = 1;              // MPI processes of each level's run (mpi_launcher)
  // Realisations per level (numerics.jitter_seed = 1..samples, numerics.position_jitter =
  // jitter): the level's figures are their means, with standard errors. 1: one run, as built.
  int samples = 1;
  double jitter = 1e-5;  // l0
  int jobs = 1;          // realisations side by side
  bool force = false;
};

// The observed order p = ln(e1/e2)/ln(r) and the Richardson estimate q2 + e2/(r^p - 1) of a
// figure at three levels whose spacings fall by r, e1 = q1 - q0, e2 = q2 - q1; NaN for both
// where the differences change sign or do not shrink (no asymptotic range to extrapolate).
struct Extrapolation {
  double order = std::numeric_limits<double>::quiet_NaN();
  double estimate = std::numeric_limits<double>::quiet_NaN();
};
Extrapolation richardson(double q0, double q1, double q2, double r);

// Checks every level (keys and geometry) before the first runs: a bad one is CaseError with
// nothing written. Returns the exit code: 0 when every level completed.
int run_converge(const ConvergeOptions& options);

}  // namespace granmps
