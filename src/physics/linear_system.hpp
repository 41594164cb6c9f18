// Symmetric positive definite systems assembled row by row from the neighbour lists straight into
// CSR storage, and solved with preconditioned conjugate gradients from a warm start.
#pragma once
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <utility>
#include <vector>

#include "solver/settings.hpp"

namespace granmps {

// The matrices' entries are stored in single or double precision (MatrixPrecision); the vectors,
// the preconditioners and every sum are double. Single precision stores an entry in 8 bytes
// instead of 12, which the assembly writes and every product of the CG reads: the 1e5-particle
// dam break runs about 10% faster (docs/method.md). Rounding perturbs the MPS weights by 6e-8 of
// themselves, far below the solve's tolerance (1e-6); what the CG solves is the stored matrix.
// But the rounding is not mirror-exact: two weights that differ in their last double bit round
// to floats 6e-8 apart, now and then, and a symmetric collapse, whose symmetric state is
// unstable, then breaks its symmetry within 0.2 s, where double precision keeps it.
template <typename T>
using CsrMatrix = Eigen::SparseMatrix<T, Eigen::RowMajor, int>;

// The stored values of one row, in the system's precision.
class RowValues {
 public:
  RowValues(float* single, double* dbl) : single_(single), double_(dbl) {}
  void set(int k, double v) const {
    if (single_)
      single_[k] = static_cast<float>(v);
    else
      double_[k] = v;
  }

 private:
  float* single_;
  double* double_;
};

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

  // The precision of the entries from the next set_row_sizes on (single by default).
  void set_precision(MatrixPrecision p) { precision_ = p; }
  // Allocates the rows with the given number of stored entries each (diagonal included).
  void set_row_sizes(const std::vector<int>& sizes);
  int* columns(int row) { return inner() + outer()[row]; }
  RowValues values(int row) {
    return single() ? RowValues(As_.valuePtr() + outer()[row], nullptr)
                    : RowValues(nullptr, Ad_.valuePtr() + outer()[row]);
  }
  int rows() const { return static_cast<int>(single() ? As_.rows() : Ad_.rows()); }
  // The pattern: where each row starts (rows() + 1 offsets) and the entries' columns.
  const int* outer() const { return single() ? As_.outerIndexPtr() : Ad_.outerIndexPtr(); }
  const int* inner() const { return single() ? As_.innerIndexPtr() : Ad_.innerIndexPtr(); }
  int* outer() { return single() ? As_.outerIndexPtr() : Ad_.outerIndexPtr(); }
  int* inner() { return single() ? As_.innerIndexPtr() : Ad_.innerIndexPtr(); }
  // Whether row r's stored entries (every row's: r < 0) are finite.
  bool finite(int r = -1) const;
  // The stored matrix, widened to double (for checks).
  CsrMatrix<double> matrix_in_double() const;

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
  // The coarse space is built after the start's residual shows that the solve must iterate
  // (when_needed: a start that meets the tolerance then costs one product), or beside that
  // check (beside_check: the coarse matrix assembled first, then factorised by one thread while
  // the others compute the residual), for solves that seldom start converged.
  enum class CoarseBuild { when_needed, beside_check };
  std::vector<int>& coarse_group_of_row();
  void set_coarse_groups(int groups, int dimension, CoarseBuild build = CoarseBuild::when_needed);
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
  bool single() const { return stored_ == MatrixPrecision::single; }
  // Calls f with the stored matrix.
  template <typename F>
  decltype(auto) with_matrix(F&& f) const {
    return single() ? f(As_) : f(Ad_);
  }
  MatrixPrecision precision_ = MatrixPrecision::single;  // for the next set_row_sizes
  MatrixPrecision stored_ = MatrixPrecision::single;     // of the matrix held
  CsrMatrix<float> As_;
  CsrMatrix<double> Ad_;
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
  CoarseBuild coarse_build_ = CoarseBuild::when_needed;
  // The coarse space for a solve from x, built on first need; null where the start already
  // meets the tolerance or there is no deflation. residual_given: whether it left b - A x at
  // the start of work_ (it computes it to decide).
  template <int K>
  Deflation* deflation_for(const double* b, const double* x, double tolerance,
                           bool& residual_given);
};

}  // namespace granmps
