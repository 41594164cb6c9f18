// The processes of a run (issue #26; docs/method.md, Distributed runs): one, or those of an MPI
// launch (mpirun -np R granmps run), which split the particles by space (Zoltan's RCB) and
// split them again as the material spreads. Process 0 writes every output from the whole state,
// gathered to it, but for the frames' particles, a piece from each process; the others step
// their share. On one process every call here is a pass-through.
#pragma once
#include <mpi.h>

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/particles.hpp"
#include "io/csv.hpp"
#include "io/pvd.hpp"
#include "solver/solver.hpp"

namespace granmps {

// A failure on the writing process (an output that could not be written, a run directory that
// exists) that every process throws together, so that none waits for it in a collective call.
class SharedFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The communicator of a run started by an MPI launch of more than one process (MPI initialised
// and MPI_COMM_WORLD larger than one), else MPI_COMM_NULL.
MPI_Comm launched_comm();
// Initialises MPI (and hypre, whose solves the processes share) in a process of such a launch,
// before any command runs; finalised at exit.
void start_launched_mpi();

template <int D>
class RunRanks {
 public:
  // The cost of a wall or dummy particle in the split, a material particle's being 1: with
  // every tank site a particle, the idle ones far from the material take part in little (the
  // weight the scaling bench measured, docs/scaling.md).
  static constexpr double wall_weight = 0.01;
  // A new split when the heaviest process carries more than this share above the mean.
  static constexpr double imbalance_tolerance = 0.05;

  explicit RunRanks(MPI_Comm comm);

  bool distributed() const { return comm_ != MPI_COMM_NULL; }
  MPI_Comm comm() const { return comm_; }
  bool root() const { return rank_ == 0; }  // the process that writes
  int rank() const { return rank_; }
  int size() const { return size_; }

  // Splits the particles of process 0 among all (the others' are dropped: every process holds
  // the same whole set on entry, built or read). Collective.
  void split(ParticleSet<D>& particles);
  // Between steps: sends the particles that left this process's box of the split to the
  // process whose box holds them, and splits them again (new boxes) when the heaviest process
  // then carries more than imbalance_tolerance above the mean weight. Returns whether it split.
  // Collective.
  bool rebalance(ParticleSet<D>& particles);
  // The balance now: the largest process's count over the mean, of the material particles and
  // of all particles; and the splits so far (the first included).
  struct Balance {
    double material = 1.0, particles = 1.0;
    long splits = 0;
  };
  Balance balance(const ParticleSet<D>& particles) const;
  long splits() const { return splits_; }
  // balance.csv, distributed: the balance at the time-series rows (a restart keeps the rows up to
  // its time). record_balance is collective; the writing process opens and writes the file.
  void open_balance(const std::filesystem::path& file, bool resumed, double time);
  void record_balance(const ParticleSet<D>& particles, double time, double t_star);
  // The largest material share over the mean at any recorded row.
  double largest_imbalance() const { return largest_imbalance_; }

  // A step's figures summed over the processes where they count particles (work, surface,
  // escaped); the solves' figures are the same on every process.
  StepStats summed(StepStats stats) const;

  // The whole state, on the writing process: the own particles on one process, else a gather
  // of every process's (walls: with the wall and dummy particles). Empty on the others.
  ParticleSet<D>& whole(ParticleSet<D>& own, bool walls);

  // Runs write on the writing process; a failure there is thrown on every process as a
  // SharedFailure with its message. On one process: write().
  template <typename Write>
  void on_root(Write&& write) {
    if (!distributed()) return write();
    std::string failure;
    if (root()) try {
        write();
      } catch (const std::exception& e) {
        failure = e.what();
        if (failure.empty()) failure = "an output failed";
      }
    agree_on(failure);
  }
  // Runs write on every process; a failure on any is thrown on every process as a SharedFailure
  // naming the first failing process. On one process: write().
  template <typename Write>
  void on_each(Write&& write) {
    if (!distributed()) return write();
    std::string failure;
    try {
      write();
    } catch (const std::exception& e) {
      failure = e.what();
      if (failure.empty()) failure = "an output failed";
    }
    agree_on(failure);
  }
  // The particles of a frame, listed in pvd: dir/frames/STEM.vtu of `own`, or, distributed, a
  // piece dir/frames/STEM_pK.vtu of each process's own particles and the STEM.pvtu that lists
  // them (docs/method.md, Distributed runs). Collective.
  void write_frame_particles(const ParticleSet<D>& own, const std::filesystem::path& dir,
                             const std::string& stem, double time, PvdSeries& pvd);
  // The writing process's value, on every process.
  bool from_root(bool value) const;
  // Sums over the processes, in place, on every process.
  void sum(std::vector<double>& values) const;
  // Whether any process says so.
  bool any(bool value) const;

 private:
  // Throws SharedFailure with the first failing process's failure, unless every one is empty.
  void agree_on(const std::string& failure) const;
  void resplit(ParticleSet<D>& particles);  // RCB of every process's particles

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  long splits_ = 0;
  std::vector<double> boxes_;  // each process's box of the last split (rcb_owners)
  ParticleSet<D> whole_;
  std::optional<CsvWriter> balance_;
  double largest_imbalance_ = 1.0;
};

}  // namespace granmps
