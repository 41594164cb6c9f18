// The halo of neighbors/migrate.hpp (issue #26), run by ctest as `mpirun -np 2`
// (Mpi.HaloHoldsEveryNeighbourOfTheOwnParticles). The a = 1.25 column, partly collapsed on
// process 0 (0.1 s of the solver, so that the particles are off their lattice), is split by RCB
// and migrated; each process builds the halo of the search radius (3.3 l0: the Laplacian's r_e
// of 3.1 l0 and a skin). Then every own particle must see, among its own process's particles and
// ghosts, exactly the neighbours it has in the whole set (counted by brute force; exact: the
// same positions, copied). A refresh must then give every ghost its owner's new values (exact:
// copies), a second build must replace the ghosts rather than add to them, and global_rows must
// number the material's unknowns 0..N-1 once each, every ghost carrying its owner's number.
// Exit status 0 when all of this holds.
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

// The value an owner gives its particle of this id in the refresh test.
Vec<2> tagged_velocity(int id) {
  return Vec<2>{{0.5 * id, -1.0 * id}};
}

// Owners write new velocities and pressures, ghosts get garbage; after the refresh every ghost
// holds its owner's values. Then a rebuild keeps the ghost count (no ghosts of ghosts).
int check_refresh(ParticleSet<2>& ps, Halo<2>& halo, double radius, const mpi_testing::World& w) {
  const auto& id = ps.integer("id");
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const bool own = i < halo.own();
    ps.velocity()[i] = own ? tagged_velocity(id[i]) : Vec<2>{{1e300, 1e300}};
    ps.pressure()[i] = own ? 3.0 * id[i] : -1.0;
  }
  halo.refresh(ps, {"velocity", "pressure"});
  int wrong = 0;
  for (std::size_t i = halo.own(); i < ps.size(); ++i)
    if (ps.velocity()[i][0] != tagged_velocity(id[i])[0] ||
        ps.velocity()[i][1] != tagged_velocity(id[i])[1] || ps.pressure()[i] != 3.0 * id[i])
      ++wrong;
  const std::size_t ghosts = halo.ghosts();
  const double refreshed = halo.bytes_refreshed();
  halo.build(ps, radius, MPI_COMM_WORLD);
  std::printf(
      "process %d: %d ghosts with other values than their owners' after the refresh; "
      "%zu ghosts after a rebuild (%zu before); %.0f bytes sent by the build, %.0f by "
      "the refresh\n",
      w.rank, wrong, halo.ghosts(), ghosts, halo.bytes_built(), refreshed);
  if (wrong > 0 || halo.ghosts() != ghosts || ps.size() != halo.own() + ghosts) {
    std::printf("FAILED: the refresh or the rebuild\n");
    return 1;
  }
  return 0;
}

// The material's particles numbered across the processes.
int check_global_rows(const ParticleSet<2>& ps, const Halo<2>& halo, const mpi_testing::World& w) {
  std::vector<char> unknown(halo.own());
  for (std::size_t i = 0; i < halo.own(); ++i) unknown[i] = is_fluid(ps.kind()[i]) ? 1 : 0;
  const GlobalRows g = global_rows(halo, unknown, MPI_COMM_WORLD);
  // (id, row, 1 if own) of every particle, on process 0.
  std::vector<int> mine;
  for (std::size_t i = 0; i < ps.size(); ++i)
    mine.insert(mine.end(), {ps.integer("id")[i], g.row[i], i < halo.own() ? 1 : 0});
  const std::vector<int> all = mpi_testing::gather_on_first(mine, w);
  if (w.rank != 0) return 0;
  std::map<int, int> row_of_id;
  std::vector<int> seen(static_cast<std::size_t>(g.total), 0);
  int bad = 0;
  for (std::size_t k = 0; k + 2 < all.size(); k += 3)
    if (all[k + 2] == 1) {
      row_of_id[all[k]] = all[k + 1];
      if (all[k + 1] >= g.total)
        ++bad;
      else if (all[k + 1] >= 0)
        ++seen[static_cast<std::size_t>(all[k + 1])];
    }
  for (int c : seen) bad += c != 1 ? 1 : 0;
  int ghost_bad = 0;
  for (std::size_t k = 0; k + 2 < all.size(); k += 3)
    if (all[k + 2] == 0 && row_of_id.at(all[k]) != all[k + 1]) ++ghost_bad;
  std::printf(
      "global rows: %d unknowns; %d numbered other than once; %d ghosts with another "
      "number than their owner's\n",
      g.total, bad, ghost_bad);
  if (bad > 0 || ghost_bad > 0 || g.total == 0) {
    std::printf("FAILED: global_rows\n");
    return 1;
  }
  return 0;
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
  Halo<2> halo;
  halo.build(ps, radius, MPI_COMM_WORLD);
  const std::size_t own = halo.own();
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
  failures += check_refresh(ps, halo, radius, world);
  failures += check_global_rows(ps, halo, world);
  return mpi_testing::exit_status(failures, world);
}
