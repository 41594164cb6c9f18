// The move of particles between MPI processes (issue #26, domain decomposition): after a new
// split (partition.hpp) each particle, with every registered field, goes to its owner; and the
// halo, the copies of the particles near a process's own that its neighbour search reads.
#pragma once
#include <mpi.h>

#include <vector>

#include "core/particles.hpp"

namespace granmps {

// Sends each particle of this process to owners[i] with all its fields (the registry of
// ParticleSet: every process must have registered the same fields, in the same order) and keeps
// what the others send: this process then holds the particles from process 0, 1, ... in turn,
// each sender's in its own order, so that the result does not depend on timing. Collective over
// comm. Throws std::invalid_argument when owners does not match the particles or names a process
// outside comm, std::runtime_error when the processes' fields differ.
template <int D>
void migrate(ParticleSet<D>& particles, const std::vector<int>& owners, MPI_Comm comm);

// Appends to this process's particles copies of the other processes' particles that lie within
// radius of its own (the halo a neighbour search of that radius reads), with all their fields,
// in the order of migrate. Returns the number of own particles, which stay first. Collective.
template <int D>
std::size_t add_halo(ParticleSet<D>& particles, double radius, MPI_Comm comm);

}  // namespace granmps
