#include "commands/distributed_case.hpp"

#include <stdexcept>
#include <utility>
#include <vector>

#include "cases/builder.hpp"
#include "neighbors/migrate.hpp"
#include "neighbors/partition.hpp"

namespace granmps {

template <int D>
std::unique_ptr<Solver<D>> distributed_solver(const CaseParams& params, ParticleSet<D>& ps,
                                              double wall_weight, MPI_Comm comm) {
  BuiltCase<D> bc = build_case<D>(params, ps);
  if (!bc.settings.all_wall_sites)
    throw std::invalid_argument(
        "a distributed run needs every tank site a particle: numerics.wall_sites = \"all\"");
  {
    ParticleSet<D> scratch;  // a rheology for the solver that makes the sites particles
    BuiltCase<D> sites = build_case<D>(params, scratch);
    Solver<D> walls(ps, sites.settings, std::move(sites.rheology));
  }
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) ps.resize(0);
  std::vector<double> weight(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i)
    weight[i] = is_fluid(ps.kind()[i]) ? 1.0 : wall_weight;
  migrate(ps, rcb_owners(ps.position(), weight, comm), comm);
  bc.settings.tank_walls.reset();  // the sites are particles already, split with the rest
  auto solver = std::make_unique<Solver<D>>(ps, bc.settings, std::move(bc.rheology));
  solver->distribute(comm);
  return solver;
}

template std::unique_ptr<Solver<2>> distributed_solver<2>(const CaseParams&, ParticleSet<2>&,
                                                          double, MPI_Comm);
template std::unique_ptr<Solver<3>> distributed_solver<3>(const CaseParams&, ParticleSet<3>&,
                                                          double, MPI_Comm);

}  // namespace granmps
