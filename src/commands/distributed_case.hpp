// The start of a run distributed over MPI processes (issue #26; docs/method.md, Distributed
// runs): the case built on every process and split among them.
#pragma once
#include <mpi.h>

#include <memory>

#include "cases/params.hpp"
#include "core/particles.hpp"
#include "solver/solver.hpp"

namespace granmps {

// Every process builds the case (the same fields, registered in the same order) with every tank
// site a particle; process 0's particles are split by Zoltan's RCB, a material particle weighing
// 1 and a wall or dummy wall_weight (their idle sites cost little), and migrated. particles (empty
// on entry) then holds this process's share, and the solver returned steps it distributed, its
// clock at the case's start. Collective over comm. Throws std::invalid_argument unless the case
// gives numerics.wall_sites = "all".
template <int D>
std::unique_ptr<Solver<D>> distributed_solver(const CaseParams& params, ParticleSet<D>& particles,
                                              double wall_weight, MPI_Comm comm);

}  // namespace granmps
