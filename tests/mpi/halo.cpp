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
#include "linear/amg.hpp"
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
  ensure_mpi_and_hypre();
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::filesystem::path source = GRANMPS_SOURCE_DIR;
  const CaseParams p =
      parse_case((source / "cases" / "column_a1.25.toml").string(), {"numerics.spacing=2.5e-3"});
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
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), offsets(counts.size(), 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<int> all(rank == 0 ? static_cast<std::size_t>(offsets.back() + counts.back()) : 0);
  MPI_Gatherv(mine.data(), n, MPI_INT, all.data(), counts.data(), offsets.data(), MPI_INT, 0,
              MPI_COMM_WORLD);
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
    if (size < 2) {
      std::printf("FAILED: run with mpirun -np 2 or more\n");
      ++failures;
    }
  }
  MPI_Bcast(&failures, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return failures == 0 ? 0 : 1;
}
