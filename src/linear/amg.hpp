// hypre's BoomerAMG as the preconditioner of hypre's PCG (internal to src/linear/; the
// automatic choice of SpdSystem::prepare takes it above amg_threshold unknowns, and every
// distributed system), or hypre's diagonal scaling for a small distributed system that asks for
// Jacobi.
#pragma once
#include <HYPRE.h>
#include <HYPRE_krylov.h>
#include <HYPRE_parcsr_ls.h>
#include <mpi.h>

#include <Eigen/Core>
#include <vector>

#include "linear/cg.hpp"
#include "linear/csr.hpp"
#include "linear/row_block.hpp"

namespace granmps {

// Initialises MPI (as a singleton when not started by mpirun) and hypre on first use; both are
// finalised at exit.
void ensure_mpi_and_hypre();

// Conjugate gradients preconditioned by one BoomerAMG V-cycle (HMIS coarsening, extended+i
// interpolation, symmetric hybrid Gauss-Seidel smoothing: hypre's recommended set for 2D and 3D
// Poisson-like problems; strength threshold 0.5 rather than 0.25, as the MPS stencil of about 29
// neighbours is dense, docs/performance.md).
// The hierarchy is built once per matrix (prepare) and reused for every right-hand side, as the
// viscous prediction solves one system per velocity component.
class AmgSolver {
 public:
  AmgSolver();
  ~AmgSolver();
  AmgSolver(const AmgSolver&) = delete;
  AmgSolver& operator=(const AmgSolver&) = delete;

  // Builds the hierarchy for A, this process's rows of the system (the values widened to
  // double: hypre takes double). diagonal: hypre's diagonal scaling (Jacobi) instead of AMG, for
  // the small distributed systems that ask for Jacobi: no setup beyond the diagonal.
  template <typename T>
  void setup(const CsrMatrix<T>& A, RowBlock block = {}, bool diagonal = false);
  // Solves A x = b from x to the relative tolerance (|r| / |b| over all the blocks); b and x
  // hold this process's rows.
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance, int max_iter);

 private:
  void release();

  int n_ = 0;
  MPI_Comm comm_ = MPI_COMM_SELF;
  std::vector<int> rows_;  // the global numbers of this process's rows
  HYPRE_IJMatrix A_ = nullptr;
  HYPRE_ParCSRMatrix parA_ = nullptr;
  HYPRE_IJVector b_ = nullptr, x_ = nullptr;
  HYPRE_ParVector parb_ = nullptr, parx_ = nullptr;
  HYPRE_Solver pcg_ = nullptr, amg_ = nullptr;
};

}  // namespace granmps
