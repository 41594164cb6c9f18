// The step shared among MPI processes (docs/method.md, Distributed runs): the halo's ghosts
// around each step, and the agreement on a failure. The phases' refreshes are in step().
#include <fmt/format.h>

#include <algorithm>
#include <limits>

#include "solver/solver.hpp"

namespace granmps {

template <int D>
void Solver<D>::distribute(MPI_Comm comm) {
  dist_ = std::make_unique<Distribution>(Distribution{comm, Halo<D>()});
  // The tank's sites are all particles already, split among the processes with the rest.
  s_.tank_walls.reset();
  // hypre's PCG with AMG across the processes; no deflation by cells of one process's rows.
  s_.ppe_deflation_cell = s_.viscosity_deflation_cell = 0.0;
  dt_ = step_limit_ = s_.dt_initial > 0.0 ? s_.dt_initial : stable_dt();
}

template <int D>
void Solver<D>::add_ghosts() {
  if (!dist_) return;
  // The radius of the neighbour lists: every neighbour of an own particle is own or a ghost.
  dist_->halo.build(ps_, s_.list_radius(), dist_->comm);
}

template <int D>
void Solver<D>::drop_ghosts() {
  if (dist_) dist_->halo.drop(ps_);
}

template <int D>
void Solver<D>::fail_together(const std::string& failure) const {
  int rank = 0, first = 0;
  MPI_Comm_rank(dist_->comm, &rank);
  const int mine = failure.empty() ? std::numeric_limits<int>::max() : rank;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, dist_->comm);
  if (first == std::numeric_limits<int>::max()) return;
  int length = rank == first ? static_cast<int>(failure.size()) : 0;
  MPI_Bcast(&length, 1, MPI_INT, first, dist_->comm);
  std::string message =
      rank == first ? failure : std::string(static_cast<std::size_t>(length), ' ');
  MPI_Bcast(message.data(), length, MPI_CHAR, first, dist_->comm);
  throw StepFailure(fmt::format("process {}: {}", first, message));
}

#define GRANMPS_DISTRIBUTED(D)                   \
  template void Solver<D>::distribute(MPI_Comm); \
  template void Solver<D>::add_ghosts();         \
  template void Solver<D>::drop_ghosts();        \
  template void Solver<D>::fail_together(const std::string&) const;
GRANMPS_DISTRIBUTED(2)
GRANMPS_DISTRIBUTED(3)
#undef GRANMPS_DISTRIBUTED

}  // namespace granmps
