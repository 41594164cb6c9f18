#include "physics/linear_system.hpp"

#include <HYPRE.h>
#include <HYPRE_krylov.h>
#include <HYPRE_parcsr_ls.h>
#include <mpi.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <stdexcept>

namespace granmps {

namespace {

// hypre needs MPI; a run on one machine is a single MPI process started without mpirun (an MPI
// "singleton"). Initialised on first use, finalised at exit.
void ensure_mpi() {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (initialised) return;
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  HYPRE_Init();
  std::atexit([] {
    int finalised = 0;
    MPI_Finalized(&finalised);
    if (!finalised) {
      HYPRE_Finalize();
      MPI_Finalize();
    }
  });
}

// Rows [lo, hi) of thread t of nt: equal shares of the stored entries (wall and surface rows are
// short), fixed for a matrix and a thread count.
std::pair<int, int> rows_of_thread(const int* outer, int n, int t, int nt) {
  const auto first_row_at = [&](int share) {
    const long target = static_cast<long>(outer[n]) * share / nt;
    return static_cast<int>(std::lower_bound(outer, outer + n, target) - outer);
  };
  return {first_row_at(t), t + 1 == nt ? n : first_row_at(t + 1)};
}

// Jacobi-preconditioned conjugate gradients on a CSR matrix in one parallel region: the product
// q = A p fused with p . q, the updates of x and r fused with r . z and r . r (z = D^-1 r is never
// stored), three barriers per iteration. Partial sums are added in thread order, so the result
// is the same on every run with the same thread count. Stops at |b - A x| <= tol |b| (the
// recursive residual, as Eigen's CG, which it replaces: Eigen's vector operations are serial).
SolveStats jacobi_pcg(const SparseMatrix& A, const Eigen::VectorXd& inv_diag,
                      const Eigen::VectorXd& b, Eigen::VectorXd& x, double tol, int max_iter,
                      Eigen::VectorXd& r, Eigen::VectorXd& p, Eigen::VectorXd& q) {
  const int n = static_cast<int>(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* col = A.innerIndexPtr();
  const double* val = A.valuePtr();
  r.resize(n);
  p.resize(n);
  q.resize(n);
  const int max_threads = omp_get_max_threads();
  // Two buffers of per-thread partials, used in turn, so that one barrier per reduction suffices.
  std::vector<double> part(static_cast<std::size_t>(2 * 2 * max_threads), 0.0);
  SolveStats st;
  double b2 = 0.0, rr = 0.0;
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const auto [lo, hi] = rows_of_thread(outer, n, t, nt);
    double* part0 = part.data();                    // [2 * thread + k], first buffer
    double* part1 = part.data() + 2 * max_threads;  // second buffer
    const auto total = [&](const double* buf, int k) {
      double s = 0.0;
      for (int u = 0; u < nt; ++u) s += buf[2 * u + k];
      return s;
    };
    // r = b - A x, p = D^-1 r; partials of b . b and r . z.
    double sb = 0.0, srz = 0.0, srr = 0.0;
    for (int i = lo; i < hi; ++i) {
      double ax = 0.0;
      for (int k = outer[i]; k < outer[i + 1]; ++k) ax += val[k] * x[col[k]];
      const double ri = b[i] - ax;
      r[i] = ri;
      p[i] = inv_diag[i] * ri;
      sb += b[i] * b[i];
      srz += ri * p[i];
      srr += ri * ri;
    }
    part0[2 * t] = sb;
    part0[2 * t + 1] = srz;
    part1[2 * t] = srr;
#pragma omp barrier
    const double bb = total(part0, 0);
    double rz = total(part0, 1);
    double res2 = total(part1, 0);
    int it = 0;
    const double target = tol * tol * bb;
    while (res2 > target && it < max_iter) {
#pragma omp barrier  // every thread has read the buffers before they are written again
      // q = A p, p . q
      double spq = 0.0;
      for (int i = lo; i < hi; ++i) {
        double s = 0.0;
        for (int k = outer[i]; k < outer[i + 1]; ++k) s += val[k] * p[col[k]];
        q[i] = s;
        spq += p[i] * s;
      }
      part0[2 * t] = spq;
#pragma omp barrier
      const double alpha = rz / total(part0, 0);
      // x += alpha p, r -= alpha q; partials of r . z and r . r
      double rz_new = 0.0, rr_new = 0.0;
      for (int i = lo; i < hi; ++i) {
        x[i] += alpha * p[i];
        const double ri = r[i] - alpha * q[i];
        r[i] = ri;
        rz_new += ri * inv_diag[i] * ri;
        rr_new += ri * ri;
      }
      part1[2 * t] = rz_new;
      part1[2 * t + 1] = rr_new;
#pragma omp barrier
      const double rz_next = total(part1, 0);
      res2 = total(part1, 1);
      ++it;
      if (res2 <= target) break;
      const double beta = rz_next / rz;
      rz = rz_next;
      for (int i = lo; i < hi; ++i) p[i] = inv_diag[i] * r[i] + beta * p[i];
#pragma omp barrier  // the product reads p of other threads' rows
    }
    if (t == 0) {
      st.iterations = it;
      b2 = bb;
      rr = res2;
    }
  }
  st.residual = b2 > 0.0 ? std::sqrt(rr / b2) : 0.0;
  st.converged = rr <= tol * tol * b2;
  return st;
}

}  // namespace

// Conjugate gradients preconditioned by one BoomerAMG V-cycle (HMIS coarsening, extended+i
// interpolation, symmetric hybrid Gauss-Seidel smoothing: hypre's recommended set for 2D and 3D
// Poisson-like problems; strength threshold 0.5, measured on the 20k dam break to need 9.4
// iterations per PPE solve against 11.4 at 0.25, as the MPS stencil of ~29 neighbours is dense).
// The hierarchy is built once per matrix (prepare) and reused for every right-hand side, as the
// viscous prediction solves one system per velocity component.
class AmgSolver {
 public:
  AmgSolver() { ensure_mpi(); }
  ~AmgSolver() { release(); }
  AmgSolver(const AmgSolver&) = delete;
  AmgSolver& operator=(const AmgSolver&) = delete;

  void setup(const SparseMatrix& A) {
    release();
    n_ = static_cast<int>(A.rows());
    if (n_ == 0) return;
    HYPRE_IJMatrixCreate(MPI_COMM_SELF, 0, n_ - 1, 0, n_ - 1, &A_);
    HYPRE_IJMatrixSetObjectType(A_, HYPRE_PARCSR);
    std::vector<int> sizes(static_cast<std::size_t>(n_));
    rows_.resize(static_cast<std::size_t>(n_));
    std::iota(rows_.begin(), rows_.end(), 0);
    for (int r = 0; r < n_; ++r)
      sizes[static_cast<std::size_t>(r)] = A.outerIndexPtr()[r + 1] - A.outerIndexPtr()[r];
    HYPRE_IJMatrixSetRowSizes(A_, sizes.data());
    HYPRE_IJMatrixInitialize(A_);
    HYPRE_IJMatrixSetValues(A_, n_, sizes.data(), rows_.data(), A.innerIndexPtr(), A.valuePtr());
    HYPRE_IJMatrixAssemble(A_);
    HYPRE_IJMatrixGetObject(A_, reinterpret_cast<void**>(&parA_));
    for (HYPRE_IJVector* v : {&b_, &x_}) {
      HYPRE_IJVectorCreate(MPI_COMM_SELF, 0, n_ - 1, v);
      HYPRE_IJVectorSetObjectType(*v, HYPRE_PARCSR);
      HYPRE_IJVectorInitialize(*v);
      HYPRE_IJVectorAssemble(*v);
    }
    HYPRE_IJVectorGetObject(b_, reinterpret_cast<void**>(&parb_));
    HYPRE_IJVectorGetObject(x_, reinterpret_cast<void**>(&parx_));
    HYPRE_ParCSRPCGCreate(MPI_COMM_SELF, &pcg_);
    HYPRE_PCGSetTwoNorm(pcg_, 1);  // |r| / |b|, the criterion of the Eigen solvers
    HYPRE_BoomerAMGCreate(&amg_);
    HYPRE_BoomerAMGSetMaxIter(amg_, 1);
    HYPRE_BoomerAMGSetTol(amg_, 0.0);
    HYPRE_BoomerAMGSetCoarsenType(amg_, 10);
    HYPRE_BoomerAMGSetInterpType(amg_, 6);
    HYPRE_BoomerAMGSetPMaxElmts(amg_, 4);
    HYPRE_BoomerAMGSetRelaxType(amg_, 6);
    HYPRE_BoomerAMGSetStrongThreshold(amg_, 0.5);
    HYPRE_BoomerAMGSetAggNumLevels(amg_, 1);
    HYPRE_PCGSetPrecond(pcg_, reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_BoomerAMGSolve),
                        reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_BoomerAMGSetup), amg_);
    HYPRE_ParCSRPCGSetup(pcg_, parA_, parb_, parx_);
  }

  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance, int max_iter) {
    SolveStats st;
    if (n_ == 0) return st;
    HYPRE_IJVectorSetValues(b_, n_, rows_.data(), b.data());
    HYPRE_IJVectorSetValues(x_, n_, rows_.data(), x.data());
    HYPRE_PCGSetTol(pcg_, tolerance);
    HYPRE_PCGSetMaxIter(pcg_, max_iter);
    HYPRE_ClearAllErrors();
    HYPRE_ParCSRPCGSolve(pcg_, parA_, parb_, parx_);
    HYPRE_IJVectorGetValues(x_, n_, rows_.data(), x.data());
    HYPRE_Int iterations = 0;
    HYPRE_Real residual = 0.0;
    HYPRE_PCGGetNumIterations(pcg_, &iterations);
    HYPRE_PCGGetFinalRelativeResidualNorm(pcg_, &residual);
    st.iterations = iterations;
    st.residual = residual;
    st.converged = residual <= tolerance;
    return st;
  }

 private:
  void release() {
    if (pcg_) HYPRE_ParCSRPCGDestroy(pcg_);
    if (amg_) HYPRE_BoomerAMGDestroy(amg_);
    if (A_) HYPRE_IJMatrixDestroy(A_);
    if (b_) HYPRE_IJVectorDestroy(b_);
    if (x_) HYPRE_IJVectorDestroy(x_);
    pcg_ = amg_ = nullptr;
    A_ = nullptr;
    b_ = x_ = nullptr;
  }

  int n_ = 0;
  std::vector<int> rows_;
  HYPRE_IJMatrix A_ = nullptr;
  HYPRE_ParCSRMatrix parA_ = nullptr;
  HYPRE_IJVector b_ = nullptr, x_ = nullptr;
  HYPRE_ParVector parb_ = nullptr, parx_ = nullptr;
  HYPRE_Solver pcg_ = nullptr, amg_ = nullptr;
};

SpdSystem::SpdSystem() = default;
SpdSystem::~SpdSystem() = default;

void SpdSystem::set_row_sizes(const std::vector<int>& sizes) {
  const int n = static_cast<int>(sizes.size());
  A_.resize(n, n);
  A_.makeCompressed();
  long nnz = 0;
  for (int s : sizes) nnz += s;
  A_.resizeNonZeros(nnz);
  int* outer = A_.outerIndexPtr();
  outer[0] = 0;
  for (int r = 0; r < n; ++r) outer[r + 1] = outer[r] + sizes[static_cast<std::size_t>(r)];
}

void SpdSystem::prepare(Preconditioner pc) {
  if (pc == Preconditioner::automatic)
    pc = A_.rows() > amg_threshold ? Preconditioner::amg : Preconditioner::jacobi;
  prepared_ = pc;
  if (pc == Preconditioner::jacobi) {
    const int n = static_cast<int>(A_.rows());
    inverse_diagonal_.resize(n);
    const int* outer = A_.outerIndexPtr();
    const int* col = A_.innerIndexPtr();
    const double* val = A_.valuePtr();
#pragma omp parallel for schedule(static)
    for (int i = 0; i < n; ++i) {
      double d = 0.0;
      for (int k = outer[i]; k < outer[i + 1]; ++k)
        if (col[k] == i) d = val[k];
      inverse_diagonal_[i] = d != 0.0 ? 1.0 / d : 1.0;
    }
  } else if (pc == Preconditioner::ichol) {
    cg_ichol_.compute(A_);
  } else {
    if (!amg_) amg_ = std::make_unique<AmgSolver>();
    amg_->setup(A_);
  }
}

SolveStats SpdSystem::solve_prepared(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                                     int max_iter) {
  SolveStats st;
  if (A_.rows() == 0) return st;
  if (b.norm() == 0.0) {
    x.setZero();
    return st;
  }
  auto run = [&](auto& cg) {
    cg.setTolerance(tolerance);
    cg.setMaxIterations(max_iter);
    x = cg.solveWithGuess(b, x);
    st.iterations = static_cast<int>(cg.iterations());
    st.residual = cg.error();
    st.converged = cg.info() == Eigen::Success;
  };
  if (prepared_ == Preconditioner::jacobi)
    st = jacobi_pcg(A_, inverse_diagonal_, b, x, tolerance, max_iter, r_, p_, q_);
  else if (prepared_ == Preconditioner::ichol)
    run(cg_ichol_);
  else
    st = amg_->solve(b, x, tolerance, max_iter);
  return st;
}

SolveStats SpdSystem::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                            int max_iter, Preconditioner pc) {
  prepare(pc);
  return solve_prepared(b, x, tolerance, max_iter);
}

}  // namespace granmps
