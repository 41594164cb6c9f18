// Symmetric positive definite systems assembled row by row from the neighbour lists straight into
// CSR storage (linear/csr.hpp), and solved with preconditioned conjugate gradients from a warm
// start (linear/cg.hpp), optionally deflated (linear/deflation.hpp), or with hypre's BoomerAMG
// (linear/amg.hpp). docs/method.md, Linear solves.
#pragma once
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "linear/cg.hpp"
#include "linear/csr.hpp"
#include "linear/deflation.hpp"
#include "linear/options.hpp"
#include "linear/row_block.hpp"

namespace granmps {

class AmgSolver;     // linear/amg.hpp
struct CoarseSpace;  // linear/coarse_space.hpp

// Rows of an SPD matrix over the unknowns of a step (filled in parallel after set_row_sizes, see
// CsrRows), and its solves.
class SpdSystem : public CsrRows {
 public:
  SpdSystem();
  ~SpdSystem();
  SpdSystem(const SpdSystem&) = delete;
  SpdSystem& operator=(const SpdSystem&) = delete;

  // Solves A x = b to the relative tolerance, starting from x.
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance, int max_iter,
                   Preconditioner pc);
  // Deflation of the next prepare()'s solves (linear/deflation.hpp): the caller fills
  // coarse_group_of_row() (one group per row, in [0, groups): the cells of a grid in `dimension`
  // dimensions, at least as wide as the coupling radius), then calls set_coarse_groups; groups = 0
  // turns it off. `build` says when the coarse space is built.
  using CoarseBuild = granmps::CoarseBuild;
  std::vector<int>& coarse_group_of_row();
  void set_coarse_groups(int groups, int dimension, CoarseBuild build = CoarseBuild::when_needed);
  // The rows are this process's block of a system distributed over the processes of
  // block.comm, their columns numbered globally: every solve is then hypre's PCG across them,
  // preconditioned by hypre's diagonal scaling where Jacobi or auto is asked for, up to
  // amg_threshold unknowns in all, and by BoomerAMG otherwise (no deflation), and every process
  // takes part in each, an empty block too.
  // MPI_COMM_SELF: a system of one process, as by default.
  void set_row_block(RowBlock block) { block_ = block; }
  const RowBlock& row_block() const { return block_; }
  bool distributed() const { return block_.comm != MPI_COMM_SELF; }
  // Several right-hand sides with one factorisation of the preconditioner.
  void prepare(Preconditioner pc);
  SolveStats solve_prepared(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                            int max_iter);
  // K right-hand sides at once, interleaved (entry i of column c at i K + c), each to its own
  // relative tolerance: with the Jacobi preconditioner one product reads the matrix for all K.
  template <int K>
  std::array<SolveStats, K> solve_prepared_interleaved(const std::vector<double>& b,
                                                       std::vector<double>& x, double tolerance,
                                                       int max_iter);

 private:
  // The CG of our own (cg.hpp) on K interleaved columns, from the prepared deflation's start.
  template <int K>
  void solve_cg(const double* b, double* x, double tolerance, int max_iter, SolveStats* stats);

  Preconditioner prepared_ = Preconditioner::jacobi;
  RowBlock block_;
  Eigen::VectorXd inverse_diagonal_;  // Jacobi's
  std::vector<double> work_;          // the CG's vectors, partial sums and factor (cg.hpp)
  std::vector<int> iwork_;            // where the factor's rows start and hold their diagonal
  std::unique_ptr<AmgSolver> amg_;
  std::unique_ptr<CoarseSpace> coarse_;          // its groups, A Z and factor, kept between steps
  std::optional<CoarseRequest> coarse_request_;  // for the next prepare()
  PreparedDeflation deflation_;                  // of the prepared matrix's solves
};

}  // namespace granmps
