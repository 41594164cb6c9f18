// Symmetric positive definite systems assembled row by row from the neighbour lists straight into
// CSR storage, and solved with preconditioned conjugate gradients from a warm start.
#pragma once
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <vector>

#include "solver/settings.hpp"

namespace granmps {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

struct SolveStats {
  int iterations = 0;
  double residual = 0.0;  // relative: |b - A x| / |b|
  bool converged = true;
};

// Rows of an SPD matrix over the unknowns of a step. Row r's entries are appended by the caller in
// ascending column order through row_begin / add / row_end, or filled in parallel after
// set_row_sizes.
class AmgSolver;   // hypre BoomerAMG as the preconditioner of hypre's PCG (linear_system.cpp)
struct Deflation;  // the coarse space of deflated CG (linear_system.cpp)

class SpdSystem {
 public:
  SpdSystem();
  ~SpdSystem();
  SpdSystem(const SpdSystem&) = delete;
  SpdSystem& operator=(const SpdSystem&) = delete;

  // Allocates the rows with the given number of stored entries each (diagonal included).
  void set_row_sizes(const std::vector<int>& sizes);
  int* columns(int row) { return A_.innerIndexPtr() + A_.outerIndexPtr()[row]; }
  double* values(int row) { return A_.valuePtr() + A_.outerIndexPtr()[row]; }
  int rows() const { return static_cast<int>(A_.rows()); }
  const SparseMatrix& matrix() const { return A_; }

  // Solves A x = b to the relative tolerance, starting from x.
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance, int max_iter,
                   Preconditioner pc);
  // Deflation (Saad, Yeung, Erhel & Guyomarc'h 2000, SIAM J. Sci. Comput. 21): the CG of our own
  // (Jacobi or IC) keeps its search directions A-orthogonal to a coarse space of piecewise-constant
  // vectors, one per group of rows (coarse_group_of_row()[r] in [0, groups): the cells of a grid in
  // `dimension` dimensions, at least as wide as the coupling radius), and solves the coarse system
  // Z^T A Z exactly each iteration. The smooth error modes, which a local preconditioner removes
  // slowest, are then removed at once. Taken up by the next prepare() only (for the matrix as it
  // is then); groups = 0 turns it off.
  // The caller fills coarse_group_of_row() (one group per row), then calls set_coarse_groups.
  std::vector<int>& coarse_group_of_row();
  void set_coarse_groups(int groups, int dimension);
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
  SparseMatrix A_;
  Preconditioner prepared_ = Preconditioner::jacobi;
  // Conjugate gradients of our own (pcg in linear_system.cpp), with Jacobi or block IC(0): every
  // vector operation runs under OpenMP, fused with the product or the reductions it follows.
  Eigen::VectorXd inverse_diagonal_;
  std::vector<double> work_;  // its vectors, partial sums and factor, kept between solves
  std::vector<int> iwork_;    // where the factor's rows start and hold their diagonal
  std::unique_ptr<AmgSolver> amg_;
  std::unique_ptr<Deflation> deflation_;
  bool deflate_ = false;          // deflation prepared for the current matrix
  bool deflation_built_ = false;  // and its coarse space built
  // The coarse space for a solve from x, built on first need; null where the start already
  // meets the tolerance or there is no deflation.
  template <int K>
  Deflation* deflation_for(const double* b, const double* x, double tolerance);
};

}  // namespace granmps
