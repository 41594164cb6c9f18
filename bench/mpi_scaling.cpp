// Strong scaling of the distributed step (issue #26; docs/scaling.md):
//   mpirun -np R granmps_mpi_bench CASE [--set key=value ...] [--steps N] [--warmup W]
//                                   [--wall-weight F]
// Builds the case on every process (every tank site a particle, the distributed run's solvers
// on any number of processes, so that 1 and R processes solve alike: hypre's PCG with diagonal
// scaling or BoomerAMG, SpdSystem::set_row_block), splits it by RCB
// (a material particle weighs 1, a wall or dummy F, default 0.01), and times N steps of
// Solver::distribute after W unrecorded ones. Prints the material particle-steps per second, each
// process's share (own particles, ghosts, bytes sent a step for its halo, seconds in the halo's
// exchanges) and the PPE iterations. OpenMP threads inside each process as OMP_NUM_THREADS says.
#include <mpi.h>
#include <omp.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cases/params.hpp"
#include "commands/distributed_case.hpp"
#include "linear/amg.hpp"
#include "solver/solver.hpp"

using namespace granmps;

namespace {

template <int D>
int bench(const CaseParams& p, int steps, int warmup, double wall_weight, int rank, int size) {
  ParticleSet<D> ps;
  const std::unique_ptr<Solver<D>> split =
      distributed_solver<D>(p, ps, wall_weight, MPI_COMM_WORLD);
  Solver<D>& solver = *split;
  for (int k = 0; k < warmup; ++k) solver.step();
  const double halo0 = solver.halo()->seconds();
  double bytes = 0.0, ghosts = 0.0, ppe = 0.0;
  std::array<double, phase_count> phases{};
  MPI_Barrier(MPI_COMM_WORLD);
  const double t0 = MPI_Wtime();
  for (int k = 0; k < steps; ++k) {
    solver.step();
    bytes += solver.halo()->bytes_built() + solver.halo()->bytes_refreshed();
    ghosts += static_cast<double>(solver.halo()->ghosts_built());
    ppe += solver.last_stats().ppe_iterations;
    for (int ph = 0; ph < phase_count; ++ph)
      phases[static_cast<std::size_t>(ph)] +=
          solver.last_stats().phase_seconds[static_cast<std::size_t>(ph)];
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const double wall = MPI_Wtime() - t0;
  long material = 0;
  for (auto k : ps.kind()) material += is_fluid(k) ? 1 : 0;
  const double own = static_cast<double>(ps.size());
  const double halo_seconds = solver.halo()->seconds() - halo0;
  // own, ghosts a step, material, bytes a step, halo seconds: one row a process, on process 0.
  const double row[5] = {own, ghosts / steps, double(material), bytes / steps, halo_seconds};
  std::vector<double> rows(static_cast<std::size_t>(5 * size));
  MPI_Gather(row, 5, MPI_DOUBLE, rows.data(), 5, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  if (rank == 0) {
    double total_material = 0.0;
    for (int r = 0; r < size; ++r) total_material += rows[static_cast<std::size_t>(5 * r + 2)];
    std::printf(
        "%dD, %d process%s x %d thread%s, %.0f material particles, %d steps in %.3f s: "
        "%.4g material particle-steps/s; %.1f PPE iterations a step\n",
        D, size, size == 1 ? "" : "es", omp_get_max_threads(),
        omp_get_max_threads() == 1 ? "" : "s", total_material, steps, wall,
        total_material * steps / wall, ppe / steps);
    std::printf("  process 0's steps by phase:");
    for (int ph = 0; ph < phase_count; ++ph)
      std::printf(" %s %.0f%%", phase_names[ph],
                  100.0 * phases[static_cast<std::size_t>(ph)] / wall);
    std::printf("\n");
    for (int r = 0; r < size; ++r) {
      const double* q = rows.data() + 5 * r;
      std::printf(
          "  process %d: %.0f own particles (%.0f material), %.0f ghosts (%.1f%% of its "
          "own), %.0f bytes sent a step for its halo, %.3f s in the halo's exchanges "
          "(%.1f%% of the steps)\n",
          r, q[0], q[2], q[1], 100.0 * q[1] / q[0], q[3], q[4], 100.0 * q[4] / wall);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ensure_mpi_and_hypre();
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (argc < 2) {
    if (rank == 0)
      std::fprintf(stderr,
                   "usage: granmps_mpi_bench CASE [--set key=value ...] [--steps N] "
                   "[--warmup W] [--wall-weight F]\n");
    return 1;
  }
  // The solvers of the distributed run (SpdSystem::set_row_block): on one process too, so that
  // 1 and R processes solve alike.
  std::vector<std::string> sets = {"numerics.wall_sites=\"all\""};
  int steps = 10, warmup = 2;
  double wall_weight = 0.01;  // a wall's or dummy's cost in the split, a material particle's 1
  for (int k = 2; k + 1 < argc; k += 2) {
    const std::string flag = argv[k];
    if (flag == "--set")
      sets.push_back(argv[k + 1]);
    else if (flag == "--steps")
      steps = std::atoi(argv[k + 1]);
    else if (flag == "--warmup")
      warmup = std::atoi(argv[k + 1]);
    else if (flag == "--wall-weight")
      wall_weight = std::atof(argv[k + 1]);
    else {
      if (rank == 0) std::fprintf(stderr, "granmps_mpi_bench: unknown option %s\n", argv[k]);
      return 1;
    }
  }
  try {
    const CaseParams p = parse_case(argv[1], sets);
    return p.integer("case.dimension") == 3 ? bench<3>(p, steps, warmup, wall_weight, rank, size)
                                            : bench<2>(p, steps, warmup, wall_weight, rank, size);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granmps_mpi_bench (process %d): %s\n", rank, e.what());
    MPI_Abort(MPI_COMM_WORLD, 2);
  }
  return 2;
}
