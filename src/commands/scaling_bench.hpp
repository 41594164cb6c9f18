// `granmps bench --case CASE` (under `mpirun -np R` or not): the strong scaling of the distributed
// step (issue #26; docs/scaling.md). The case is stepped on 1, 2, 4, ... and R processes in turn,
// the first r of the launch (the others wait), each with every tank site a particle and the
// distributed run's solvers, split by RCB.
#pragma once
#include <string>
#include <vector>

namespace granmps {

struct ScalingBenchOptions {
  std::string case_file;
  std::vector<std::string> sets;  // --set overrides of the case
  int steps = 10, warmup = 2;     // timed steps, after unrecorded ones
  double wall_weight = 0.01;      // a wall's or dummy's cost in the split, a material particle's 1
  std::string json_file;          // also write the records here (process 0)
};

// Prints, for each process count, the material particle-steps per second with the speed-up and
// efficiency against one process, the PPE iterations, process 0's phases and each process's own
// particles, ghosts, bytes sent a step for its halo and seconds in the halo's exchanges.
// Collective over MPI_COMM_WORLD. Returns exit_ok; throws CaseError for a bad case.
int run_scaling_bench(const ScalingBenchOptions& options);

}  // namespace granmps
