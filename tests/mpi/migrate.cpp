// The move of particles between MPI processes (neighbors/migrate.hpp; issue #26), run by ctest as
// `mpirun -np 2` (Mpi.MigrationMovesEveryParticleWithItsFields). Process 0 builds the a = 1.25
// column (its material and gate); Zoltan's RCB splits it (partition.hpp) and migrate sends each
// particle to its owner. Exact checks (integers and copied doubles, no tolerance): no particle
// is lost or doubled (the ids gathered are 0..N-1 once each), each process holds what the split
// gave it, every field travelled with its particle (a field set to x + 2 y before still is), and
// sending everything back to process 0 returns the same set. Exit status 0 when all hold.
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <vector>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "mpi_helpers.hpp"
#include "neighbors/migrate.hpp"
#include "neighbors/partition.hpp"

using namespace granmps;

namespace {

int failures = 0;

void expect(bool ok, int rank, const char* what) {
  if (!ok) {
    std::printf("FAILED on process %d: %s\n", rank, what);
    ++failures;
  }
}

// The ids of every process's particles, gathered on process 0 and sorted.
std::vector<int> all_ids(ParticleSet<2>& ps, const mpi_testing::World& world) {
  std::vector<int> ids = mpi_testing::gather_on_first(ps.integer("id"), world);
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace

int main() {
  const mpi_testing::World world = mpi_testing::start();
  const int rank = world.rank;
  const CaseParams p = mpi_testing::shipped_case("column_a1.25.toml", {"numerics.spacing=2.5e-3"});
  ParticleSet<2> ps;
  BuiltCase<2> bc = build_case<2>(p, ps);
  ps.add_scalar("check");
  ps.add_int("owner");
  if (rank != 0) ps.resize(0);  // the whole case starts on process 0
  int total = static_cast<int>(ps.size());
  MPI_Bcast(&total, 1, MPI_INT, 0, MPI_COMM_WORLD);
  for (std::size_t i = 0; i < ps.size(); ++i)
    ps.scalar("check")[i] = ps.position()[i][0] + 2.0 * ps.position()[i][1];

  const std::vector<int> owners =
      rcb_owners(ps.position(), std::vector<double>(ps.size(), 1.0), MPI_COMM_WORLD);
  ps.integer("owner") = owners;
  migrate(ps, owners, MPI_COMM_WORLD);
  std::printf("process %d holds %zu of %d particles\n", rank, ps.size(), total);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.integer("owner")[i] != rank) {
      expect(false, rank, "a particle is not on the process the split gave it");
      break;
    }
    if (ps.scalar("check")[i] != ps.position()[i][0] + 2.0 * ps.position()[i][1]) {
      expect(false, rank, "a field did not travel with its particle");
      break;
    }
  }
  std::vector<int> ids = all_ids(ps, world);
  std::vector<int> expected(static_cast<std::size_t>(total));
  std::iota(expected.begin(), expected.end(), 0);
  if (rank == 0) expect(ids == expected, rank, "particles were lost or doubled");

  migrate(ps, std::vector<int>(ps.size(), 0), MPI_COMM_WORLD);  // everything back to process 0
  expect(rank == 0 ? ps.size() == static_cast<std::size_t>(total) : ps.size() == 0, rank,
         "the way back did not gather every particle on process 0");
  ids = all_ids(ps, world);
  if (rank == 0) expect(ids == expected, rank, "the way back lost or doubled particles");
  return mpi_testing::exit_status(failures, world);
}
