#include "linear/amg.hpp"

#include <mpi.h>

#include <cstdlib>
#include <numeric>

namespace granmps {

// hypre needs MPI; a run on one machine is a single MPI process started without mpirun (an MPI
// "singleton").
void ensure_mpi_and_hypre() {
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

AmgSolver::AmgSolver() {
  ensure_mpi_and_hypre();
}
AmgSolver::~AmgSolver() {
  release();
}

template <typename T>
void AmgSolver::setup(const CsrMatrix<T>& A, RowBlock block, bool diagonal) {
  release();
  n_ = static_cast<int>(A.rows());
  comm_ = block.comm;
  // One process with nothing to solve skips hypre; a distributed system's every block takes part
  // in hypre's collective calls, an empty one too.
  if (n_ == 0 && comm_ == MPI_COMM_SELF) return;
  const int lo = block.first, hi = block.first + n_ - 1;
  HYPRE_IJMatrixCreate(comm_, lo, hi, lo, hi, &A_);
  HYPRE_IJMatrixSetObjectType(A_, HYPRE_PARCSR);
  std::vector<int> sizes(static_cast<std::size_t>(n_));
  rows_.resize(static_cast<std::size_t>(n_));
  std::iota(rows_.begin(), rows_.end(), lo);
  for (int r = 0; r < n_; ++r)
    sizes[static_cast<std::size_t>(r)] = A.outerIndexPtr()[r + 1] - A.outerIndexPtr()[r];
  HYPRE_IJMatrixSetRowSizes(A_, sizes.data());
  HYPRE_IJMatrixInitialize(A_);
  // hypre takes double values: a copy for the call (AMG holds its own copy of A anyway)
  const std::vector<double> values(A.valuePtr(), A.valuePtr() + A.nonZeros());
  HYPRE_IJMatrixSetValues(A_, n_, sizes.data(), rows_.data(), A.innerIndexPtr(), values.data());
  HYPRE_IJMatrixAssemble(A_);
  HYPRE_IJMatrixGetObject(A_, reinterpret_cast<void**>(&parA_));
  for (HYPRE_IJVector* v : {&b_, &x_}) {
    HYPRE_IJVectorCreate(comm_, lo, hi, v);
    HYPRE_IJVectorSetObjectType(*v, HYPRE_PARCSR);
    HYPRE_IJVectorInitialize(*v);
    HYPRE_IJVectorAssemble(*v);
  }
  HYPRE_IJVectorGetObject(b_, reinterpret_cast<void**>(&parb_));
  HYPRE_IJVectorGetObject(x_, reinterpret_cast<void**>(&parx_));
  HYPRE_ParCSRPCGCreate(comm_, &pcg_);
  HYPRE_PCGSetTwoNorm(pcg_, 1);  // |r| / |b|, the criterion of the Eigen solvers
  if (diagonal) {
    HYPRE_PCGSetPrecond(pcg_, reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_ParCSRDiagScale),
                        reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_ParCSRDiagScaleSetup),
                        nullptr);
    HYPRE_ParCSRPCGSetup(pcg_, parA_, parb_, parx_);
    return;
  }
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

template void AmgSolver::setup<float>(const CsrMatrix<float>&, RowBlock, bool);
template void AmgSolver::setup<double>(const CsrMatrix<double>&, RowBlock, bool);

SolveStats AmgSolver::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                            int max_iter) {
  SolveStats st;
  if (!pcg_) return st;  // nothing to solve (setup's empty system on one process)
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

void AmgSolver::release() {
  if (pcg_) HYPRE_ParCSRPCGDestroy(pcg_);
  if (amg_) HYPRE_BoomerAMGDestroy(amg_);
  if (A_) HYPRE_IJMatrixDestroy(A_);
  if (b_) HYPRE_IJVectorDestroy(b_);
  if (x_) HYPRE_IJVectorDestroy(x_);
  pcg_ = amg_ = nullptr;
  A_ = nullptr;
  b_ = x_ = nullptr;
}

}  // namespace granmps
