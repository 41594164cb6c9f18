// The move of particles between MPI processes (issue #26, domain decomposition): after a new
// split (partition.hpp) each particle, with every registered field, goes to its owner; and the
// halo, the copies of the particles near a process's own that its neighbour search reads.
#pragma once
#include <mpi.h>

#include <string>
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

// Copies to process root the particles of every process (all of them, or only the material's)
// with every field of `from`, process 0's first, each in its order: the whole state, where one
// process writes what a run on one would (a frame, a checkpoint, the time series). `to` keeps
// the fields it has (zero where `from` has none of that name) and gains the others of `from`,
// registered in `from`'s order; it is left empty on the other processes. Collective over comm.
template <int D>
void gather(const ParticleSet<D>& from, bool walls, ParticleSet<D>& to, int root, MPI_Comm comm);

// The halo of a process: copies ("ghosts") of the other processes' particles within a radius of
// its own, appended after its own particles, which a neighbour search of that radius reads; and
// the lists that refresh the ghosts' fields between the phases of a step, as the owners change
// them (docs/method.md, Distributed runs).
template <int D>
class Halo {
 public:
  // Drops the ghosts of a previous build (the particles from own() on), then appends copies of
  // the other processes' particles within radius of this one's, with all their fields, in the
  // order of migrate. Collective over comm.
  void build(ParticleSet<D>& particles, double radius, MPI_Comm comm);
  // Removes the ghosts (the particles from own() on); the own particles may then change (a
  // migration, a removal) before the next build.
  void drop(ParticleSet<D>& particles) {
    particles.resize(own_);
    ghosts_ = 0;
  }
  // Particles [0, own()) are this process's, [own(), own() + ghosts()) the ghosts.
  std::size_t own() const { return own_; }
  std::size_t ghosts() const { return ghosts_; }
  std::size_t ghosts_built() const { return built_; }  // by the last build, dropped or not
  // Sends the owners' current values of the named fields (scalars, vectors or integers) to their
  // ghosts: the same particles as at build(), at the same indices, wherever they have moved since
  // (a sort or a migration of the own particles needs a new build). Collective; every process
  // names the same fields.
  void refresh(ParticleSet<D>& particles, const std::vector<std::string>& fields) const;
  // The same for an array of one value per particle, own and ghosts (the global numbers of a
  // distributed system's unknowns, global_rows).
  template <typename T>
  void refresh(std::vector<T>& values) const;
  // Bytes this process has sent for its ghosts elsewhere: at the last build, and by every
  // refresh since (the halo's share of a step's communication).
  double bytes_built() const { return bytes_built_; }
  double bytes_refreshed() const { return bytes_refreshed_; }
  // Wall seconds in build() and refresh() since the process started: the halo's communication
  // with its packing, and the waits for the slowest process.
  double seconds() const { return seconds_; }

 private:
  MPI_Comm comm_ = MPI_COMM_SELF;
  std::vector<std::size_t> send_particles_;  // own particles copied out, by receiving process
  std::vector<int> send_count_, receive_count_;
  std::size_t own_ = 0, ghosts_ = 0, built_ = 0;
  double bytes_built_ = 0.0;
  mutable double bytes_refreshed_ = 0.0;
  mutable double seconds_ = 0.0;
};

// The rows of a distributed system whose unknowns are particles (the PPE's, the viscous
// prediction's): process r numbers its own unknowns (unknown[i] for i < own) in particle order
// from the sum of the counts of the processes before it; each ghost gets its owner's number, or
// -1 where it is no unknown. Collective.
struct GlobalRows {
  std::vector<int> row;  // of each particle, own and ghosts; -1: no unknown
  int first = 0;         // this process's first row
  int count = 0;         // this process's rows
  int total = 0;         // over all processes
};
template <int D>
GlobalRows global_rows(const Halo<D>& halo, const std::vector<char>& unknown, MPI_Comm comm);

}  // namespace granmps
