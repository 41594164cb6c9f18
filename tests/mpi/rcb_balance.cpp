// The split of a collapse's particles among MPI processes by Zoltan's recursive coordinate
// bisection (neighbors/partition.hpp; issue #26, domain decomposition), run by ctest as
// `mpirun -np 2` (Mpi.RcbKeepsTheRanksBalancedThroughTheCollapse). Process 0 runs the a = 5 column
// (cases/column_a5.toml at 10 particles across L0, to t* = 8, past its stop) and, at every
// 0.5 t*, all processes split its particles (material, walls and dummies, each of weight 1:
// what a rank would hold and search) afresh, as a run rebalances while the material spreads
// along x. The bar: the largest rank within 15% of the mean count at every sample. The
// history is printed. Exit status 0 when every sample holds.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "mpi_helpers.hpp"
#include "neighbors/partition.hpp"
#include "solver/solver.hpp"

using namespace granmps;

int main() {
  const mpi_testing::World world = mpi_testing::start();
  const int rank = world.rank, size = world.size;
  const CaseParams p =
      mpi_testing::shipped_case("column_a5.toml", {"numerics.spacing=5e-3", "case.end_time=2.0"});
  ParticleSet<2> ps;
  BuiltCase<2> bc = build_case<2>(p, ps);
  const double t_ref = std::sqrt(bc.info.H0 / bc.info.gravity);
  Solver<2> solver(ps, bc.settings, std::move(bc.rheology));  // process 0 steps it
  int failures = 0;
  for (int sample = 0; sample <= 16; ++sample) {
    const double t_star = 0.5 * sample;
    if (rank == 0)
      while (solver.time() < t_star * t_ref - 1e-12) {
        solver.set_dt(std::min(solver.dt(), t_star * t_ref - solver.time()));
        solver.step();
      }
    std::vector<Vec<2>> x;
    if (rank == 0) x = ps.position();
    const std::vector<double> w(x.size(), 1.0);
    const std::vector<int> owners = rcb_owners(x, w, MPI_COMM_WORLD);
    std::vector<long long> held(static_cast<std::size_t>(size), 0), total(held.size(), 0);
    for (int o : owners) ++held[static_cast<std::size_t>(o)];
    MPI_Reduce(held.data(), total.data(), size, MPI_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    if (rank != 0) continue;
    long long sum = 0, largest = 0;
    for (long long c : total) {
      sum += c;
      largest = std::max(largest, c);
    }
    const double mean = static_cast<double>(sum) / size, ratio = largest / mean;
    std::printf("t* = %4.1f: %lld particles; per rank", t_star, sum);
    for (long long c : total) std::printf(" %lld", c);
    std::printf("; largest / mean = %.4f\n", ratio);
    if (!(ratio <= 1.15)) {
      std::printf("FAILED: the largest rank holds %.1f%% above the mean (bar 15%%)\n",
                  100.0 * (ratio - 1.0));
      ++failures;
    }
  }
  return mpi_testing::exit_status(failures, world);
}
