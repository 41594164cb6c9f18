// The halo of neighbors/migrate.hpp (issue #26), run by ctest as `mpirun -np 2`
// (Mpi.HaloHoldsEveryNeighbourOfTheOwnParticles). The a = 1.25 column, partly collapsed on
// process 0 (0.1 s of the solver, so that the particles are off their lattice), is split by RCB
// and migrated; each process adds the halo of the search radius (3.3 l0: the Laplacian's r_e of
// 3.1 l0 and a skin). Then every own particle must see, among its own process's particles and
// ghosts, exactly the neighbours it has in the whole set (counted by brute force; exact: the
// same positions, copied). Exit status 0 when every particle's count matches.
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <vector>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "mpi_helpers.hpp"
#include "neighbors/migrate.hpp"
#include "neighbors/partition.hpp"
#include "solver/solver.hpp"

using namespace granmps;

namespace {

// For each of the first `own` particles, the number of others within radius among all.
std::vector<int> neighbour_counts(const std::vector<Vec<2>>& x, std::size_t own, double radius) {
  std::vector<int> c(own, 0);
  for (std::size_t i = 0; i < own; ++i)
    for (std::size_t j = 0; j < x.size(); ++j)
      if (j != i && norm(x[j] - x[i]) <= radius) ++c[i];
  return c;
}

}  // namespace

int main() {
  const mpi_testing::World world = mpi_testing::start();
  const int rank = world.rank;
  const CaseParams p = mpi_testing::shipped_case("column_a1.25.toml", {"numerics.spacing=2.5e-3"});
  ParticleSet<2> ps;
  BuiltCase<2> bc = build_case<2>(p, ps);
  const double radius = 3.3 * bc.info.spacing;
  {
    Solver<2> solver(ps, bc.settings, std::move(bc.rheology));  // adds the walls near the material
    if (rank == 0)
      while (solver.time() < 0.1) solver.step();
  }
  if (rank != 0) ps.resize(0);
  // The whole set's counts on process 0, by id (the walls' ids follow the lattice's sites).
  std::map<int, int> whole;
  if (rank == 0) {
    const std::vector<int> c = neighbour_counts(ps.position(), ps.size(), radius);
    for (std::size_t i = 0; i < ps.size(); ++i) whole[ps.integer("id")[i]] = c[i];
  }
  migrate(ps, rcb_owners(ps.position(), std::vector<double>(ps.size(), 1.0), MPI_COMM_WORLD),
          MPI_COMM_WORLD);
  const std::size_t own = add_halo(ps, radius, MPI_COMM_WORLD);
  const std::vector<int> c = neighbour_counts(ps.position(), own, radius);
  std::printf("process %d: %zu own particles and %zu ghosts\n", rank, own, ps.size() - own);
  // Gather (id, count) of the own particles on process 0 and compare.
  std::vector<int> mine;
  for (std::size_t i = 0; i < own; ++i) mine.insert(mine.end(), {ps.integer("id")[i], c[i]});
  const std::vector<int> all = mpi_testing::gather_on_first(mine, world);
  int failures = 0;
  if (rank == 0) {
    std::size_t wrong = 0, seen = 0;
    for (std::size_t k = 0; k + 1 < all.size(); k += 2, ++seen)
      if (const auto it = whole.find(all[k]); it == whole.end() || it->second != all[k + 1])
        ++wrong;
    std::printf("%zu particles, %zu with another neighbour count than in the whole set\n", seen,
                wrong);
    if (wrong > 0 || seen != whole.size()) {
      std::printf("FAILED: the halo misses neighbours (or particles were lost)\n");
      ++failures;
    }
  }
  return mpi_testing::exit_status(failures, world);
}
