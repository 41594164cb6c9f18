// The PCG + BoomerAMG solve of linear/amg.hpp over MPI processes (issue #26, distributed solves),
// run by ctest as `mpirun -np 2` (Mpi.DistributedPcgMatchesOneProcess). A 2D Poisson matrix (the
// 5-point Laplacian on an n x n grid with Dirichlet sides: SPD, condition number about
// 0.4 n^2) is split in blocks of rows, one a process; the distributed solution must be the one
// process's solution of the whole system. Both stop at |r|/|b| < 1e-10, so they differ by at
// most cond * 1e-10 relative, 1.6e-7 at n = 64: the bar, 1e-6, is that bound with a margin for
// the two hierarchies' different coarsening, well below any error that a wrong block (a lost
// coupling across the cut) makes (order 1). The residual of the distributed solution, computed
// here independently of hypre across the blocks, must be below the tolerance too.
// Exit status 0 when every check holds; messages name the check that fails.
#include <mpi.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "linear/amg.hpp"
#include "mpi_helpers.hpp"

using namespace granmps;

namespace {

constexpr int n = 64;  // grid points a side

// Rows [first, last) of the Laplacian, columns in the global numbering, and the right-hand side.
CsrMatrix<double> poisson_rows(int first, int last, Eigen::VectorXd& b) {
  std::vector<Eigen::Triplet<double, int>> t;
  b.resize(last - first);
  for (int r = first; r < last; ++r) {
    const int i = r % n, j = r / n;
    t.emplace_back(r - first, r, 4.0);
    if (i > 0) t.emplace_back(r - first, r - 1, -1.0);
    if (i < n - 1) t.emplace_back(r - first, r + 1, -1.0);
    if (j > 0) t.emplace_back(r - first, r - n, -1.0);
    if (j < n - 1) t.emplace_back(r - first, r + n, -1.0);
    const double x = (i + 0.5) / n, y = (j + 0.5) / n;
    b[r - first] = std::sin(3.0 * x) * std::cos(2.0 * y) + x * y;
  }
  CsrMatrix<double> A(last - first, n * n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

}  // namespace

int main() {
  const mpi_testing::World world = mpi_testing::start();
  const int rank = world.rank, size = world.size;
  const int N = n * n, first = N * rank / size, last = N * (rank + 1) / size;
  constexpr double tolerance = 1e-10;
  int failures = 0;

  Eigen::VectorXd b;
  const CsrMatrix<double> A = poisson_rows(first, last, b);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(last - first);
  AmgSolver distributed;
  distributed.setup(A, RowBlock{MPI_COMM_WORLD, first});
  const SolveStats st = distributed.solve(b, x, tolerance, 200);

  // The residual over all blocks, from the rows and the gathered solution.
  std::vector<int> counts(size), offsets(size);
  for (int r = 0; r < size; ++r) {
    offsets[r] = N * r / size;
    counts[r] = N * (r + 1) / size - offsets[r];
  }
  Eigen::VectorXd x_all(N);
  MPI_Allgatherv(x.data(), last - first, MPI_DOUBLE, x_all.data(), counts.data(), offsets.data(),
                 MPI_DOUBLE, MPI_COMM_WORLD);
  const Eigen::VectorXd r = b - A * x_all;
  double sums[2] = {r.squaredNorm(), b.squaredNorm()}, total[2] = {0.0, 0.0};
  MPI_Allreduce(sums, total, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  const double residual = std::sqrt(total[0] / total[1]);

  if (rank == 0) {
    Eigen::VectorXd b_all;
    const CsrMatrix<double> A_all = poisson_rows(0, N, b_all);
    Eigen::VectorXd x_one = Eigen::VectorXd::Zero(N);
    AmgSolver one;
    one.setup(A_all);
    const SolveStats st1 = one.solve(b_all, x_one, tolerance, 200);
    const double difference = (x_all - x_one).cwiseAbs().maxCoeff() / x_one.cwiseAbs().maxCoeff();
    std::printf(
        "distributed PCG + BoomerAMG, %d processes, %d unknowns: %d iterations, |r|/|b| = %.2e "
        "(hypre %.2e); one process: %d iterations, |r|/|b| = %.2e; largest difference %.2e of "
        "max |x|\n",
        size, N, st.iterations, residual, st.residual, st1.iterations, st1.residual, difference);
    if (!st.converged || residual > tolerance * (1.0 + 1e-6)) {
      std::printf("FAILED: the distributed solve did not reach |r|/|b| < %.0e\n", tolerance);
      ++failures;
    }
    if (!st1.converged) {
      std::printf("FAILED: the one-process solve did not converge\n");
      ++failures;
    }
    if (!(difference < 1e-6)) {
      std::printf("FAILED: the solutions differ by %.2e of max |x| (bar 1e-6)\n", difference);
      ++failures;
    }
  }
  return mpi_testing::exit_status(failures, world);
}
