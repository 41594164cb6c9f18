#include "linear/linear_system.hpp"

#include <algorithm>
#include <stdexcept>
#include <type_traits>

#include "linear/amg.hpp"
#include "linear/coarse_space.hpp"

namespace granmps {

SpdSystem::SpdSystem() = default;
SpdSystem::~SpdSystem() = default;

std::vector<int>& SpdSystem::coarse_group_of_row() {
  if (!coarse_) coarse_ = std::make_unique<CoarseSpace>();
  return coarse_->group;
}

void SpdSystem::set_coarse_groups(int groups, int dimension, CoarseBuild build) {
  if (groups == 0) {
    coarse_request_.reset();
    return;
  }
  if (!coarse_ || coarse_->group.size() != static_cast<std::size_t>(rows()))
    throw std::invalid_argument("set_coarse_groups: one group per row of the matrix");
  coarse_request_ = CoarseRequest{groups, dimension == 3 ? 27 : dimension == 2 ? 9 : 3, build};
}

void SpdSystem::prepare(Preconditioner pc) {
  // auto: Jacobi when deflated (the coarse space does what AMG's levels would, at a fraction of
  // the setup), else AMG above amg_threshold unknowns.
  const bool deflation_set = coarse_request_.has_value();
  if (distributed()) {
    // Across processes hypre solves: for Jacobi or auto, diagonal scaling up to amg_threshold
    // unknowns over all processes (the columns) and AMG above, where the iterations of diagonal
    // scaling without a coarse space grow with the size; AMG for the others.
    coarse_request_.reset();
    prepared_ = Preconditioner::amg;
    deflation_ = PreparedDeflation();
    if (!amg_) amg_ = std::make_unique<AmgSolver>();
    with_matrix([&](const auto& A) {
      const bool diagonal = (pc == Preconditioner::jacobi || pc == Preconditioner::automatic) &&
                            A.cols() <= amg_threshold;
      amg_->setup(A, block_, diagonal);
    });
    return;
  }
  if (pc == Preconditioner::automatic)
    pc = rows() > amg_threshold && !deflation_set ? Preconditioner::amg : Preconditioner::jacobi;
  prepared_ = pc;
  // The coarse space is built for this matrix (A Z and the factor of Z^T A Z) when the groups
  // were set for it, by the first solve that does not already start converged; hypre's AMG has
  // its own coarse levels.
  deflation_ = pc != Preconditioner::amg && deflation_set ? coarse_->prepare(*coarse_request_)
                                                          : PreparedDeflation();
  coarse_request_.reset();
  if (pc == Preconditioner::jacobi) {
    with_matrix([&](const auto& A) {
      const int n = static_cast<int>(A.rows());
      inverse_diagonal_.resize(n);
      const int* outer = A.outerIndexPtr();
      const int* col = A.innerIndexPtr();
      const auto* val = A.valuePtr();
      // The diagonal by bisection of the row's columns, which the assembly writes in ascending
      // order; a row out of order is scanned whole. A scan of every row read half of a
      // product's bytes (docs/performance.md).
#pragma omp parallel for schedule(static)
      for (int i = 0; i < n; ++i) {
        const int* first = col + outer[i];
        const int* last = col + outer[i + 1];
        const int* k = std::lower_bound(first, last, i);
        if (k == last || *k != i) k = std::find(first, last, i);
        const double d = k != last ? static_cast<double>(val[k - col]) : 0.0;
        inverse_diagonal_[i] = d != 0.0 ? 1.0 / d : 1.0;
      }
    });
  } else if (pc == Preconditioner::ichol) {
    // factorised inside the solve, block by block, by the thread that applies it
  } else {
    if (!amg_) amg_ = std::make_unique<AmgSolver>();
    with_matrix([&](const auto& A) { amg_->setup(A, block_); });
  }
}

template <int K>
void SpdSystem::solve_cg(const double* b, double* x, double tolerance, int max_iter,
                         SolveStats* stats) {
  with_matrix([&](const auto& A) {
    using T = typename std::decay_t<decltype(A)>::Scalar;
    const CgStart start = deflation_.start<K>(A, b, x, tolerance, work_);
    (prepared_ == Preconditioner::ichol ? pcg<K, true, T>
                                        : pcg<K, false, T>)(A, inverse_diagonal_.data(), start, b,
                                                            x, tolerance, max_iter, work_, iwork_,
                                                            stats);
  });
}

SolveStats SpdSystem::solve_prepared(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                                     int max_iter) {
  SolveStats st;
  // A distributed solve is collective: no process leaves it early.
  if (distributed()) return amg_->solve(b, x, tolerance, max_iter);
  if (rows() == 0) return st;
  if (b.norm() == 0.0) {
    x.setZero();
    return st;
  }
  if (prepared_ == Preconditioner::amg) return amg_->solve(b, x, tolerance, max_iter);
  solve_cg<1>(b.data(), x.data(), tolerance, max_iter, &st);
  return st;
}

template <int K>
std::array<SolveStats, K> SpdSystem::solve_prepared_interleaved(const std::vector<double>& b,
                                                                std::vector<double>& x,
                                                                double tolerance, int max_iter) {
  std::array<SolveStats, K> st{};
  const auto n = static_cast<std::size_t>(rows());
  if (n == 0 && !distributed()) return st;
  if (prepared_ != Preconditioner::amg) {
    solve_cg<K>(b.data(), x.data(), tolerance, max_iter, st.data());
    return st;
  }
  // AMG takes one column at a time.
  Eigen::VectorXd bc(static_cast<Eigen::Index>(n)), xc(static_cast<Eigen::Index>(n));
  for (int c = 0; c < K; ++c) {
    for (std::size_t i = 0; i < n; ++i) {
      bc[static_cast<Eigen::Index>(i)] = b[i * K + c];
      xc[static_cast<Eigen::Index>(i)] = x[i * K + c];
    }
    st[c] = solve_prepared(bc, xc, tolerance, max_iter);
    for (std::size_t i = 0; i < n; ++i) x[i * K + c] = xc[static_cast<Eigen::Index>(i)];
  }
  return st;
}

template std::array<SolveStats, 2> SpdSystem::solve_prepared_interleaved<2>(
    const std::vector<double>&, std::vector<double>&, double, int);
template std::array<SolveStats, 3> SpdSystem::solve_prepared_interleaved<3>(
    const std::vector<double>&, std::vector<double>&, double, int);

SolveStats SpdSystem::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                            int max_iter, Preconditioner pc) {
  prepare(pc);
  return solve_prepared(b, x, tolerance, max_iter);
}

}  // namespace granmps
