// Shared by the MPI test programs of tests/mpi/: the processes, a shipped case file, gathering on
// process 0, and the exit status of the whole launch.
#pragma once
#include <mpi.h>

#include <filesystem>
#include <string>
#include <vector>

#include "cases/params.hpp"
#include "linear/amg.hpp"

namespace granmps::mpi_testing {

struct World {
  int rank = 0, size = 1;
};

// MPI and hypre started; this process's rank and the number of processes.
inline World start() {
  ensure_mpi_and_hypre();
  World w;
  MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &w.size);
  return w;
}

// cases/FILE of the source tree with the overrides.
inline CaseParams shipped_case(const std::string& file, const std::vector<std::string>& sets) {
  return parse_case((std::filesystem::path(GRANMPS_SOURCE_DIR) / "cases" / file).string(), sets);
}

// Every process's values, in process order, on process 0 (empty elsewhere).
inline std::vector<int> gather_on_first(const std::vector<int>& mine, const World& w) {
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(w.size)), offsets(counts.size(), 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<int> all(w.rank == 0 ? static_cast<std::size_t>(offsets.back() + counts.back()) : 0);
  MPI_Gatherv(mine.data(), n, MPI_INT, all.data(), counts.data(), offsets.data(), MPI_INT, 0,
              MPI_COMM_WORLD);
  return all;
}

// 0 where no process counted a failure (and the launch had at least two processes), else 1.
inline int exit_status(int failures, const World& w) {
  if (w.rank == 0 && w.size < 2) {
    std::printf("FAILED: run with mpirun -np 2 or more\n");
    ++failures;
  }
  int all = 0;
  MPI_Allreduce(&failures, &all, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  return all == 0 ? 0 : 1;
}

}  // namespace granmps::mpi_testing
