// The split of the particles among MPI processes by space (issue #26: domain decomposition):
// recursive coordinate bisection by Zoltan (Boman et al., the Zoltan library of Sandia's
// Trilinos; Debian's libtrilinos-zoltan-dev), the partitioner that particle codes use for this.
#pragma once
#include <mpi.h>

#include <vector>

#include "core/vec.hpp"

namespace granmps {

// Each process passes the positions (and weights, the cost of each particle) of the particles it
// holds; returns for each the process that should hold it, so that every process gets an equal
// share of the summed weight in a box of space (cuts normal to the axes, recursively). Collective
// over comm; the same input on the same number of processes gives the same owners. Throws
// std::runtime_error with Zoltan's message when it fails.
// boxes, where given: the cells of the cuts, which tile space, one per process in turn, each
// as its D lower then D upper bounds (unbounded sides at -+DBL_MAX); box_owner reads them.
template <int D>
std::vector<int> rcb_owners(const std::vector<Vec<D>>& positions,
                            const std::vector<double>& weights, MPI_Comm comm,
                            std::vector<double>* boxes = nullptr);

// The process whose box (rcb_owners) holds x: the first that does, or the nearest where none
// does. The same on every process.
template <int D>
int box_owner(const std::vector<double>& boxes, const Vec<D>& x);

}  // namespace granmps
