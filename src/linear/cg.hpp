// Preconditioned conjugate gradients of our own on a CSR matrix (docs/method.md, Linear solves):
// K right-hand sides at once, Jacobi or block IC(0), optionally deflated (linear/deflation.hpp).
//
// Work buffers. The CG keeps its vectors between solves in two buffers (SpdSystem's work_ and
// iwork_), for n rows, K interleaved columns (entry i of column c at i K + c), nnz stored entries
// and T = omp_get_max_threads() threads:
//
//   work  = r | p | q | part0 | part1 | z | L | w
//           r, p, q, z: K n each (residual, direction, A p, preconditioned residual);
//           part0, part1: 2 K T each, thread t's partial sums at 2 K t .. 2 K t + 2 K - 1;
//           L: nnz, the IC(0) factor in the places of A's entries; w: n, IC(0)'s scatter row.
//           z, L and w exist with IC(0) only (Jacobi's z = D^-1 r is never stored).
//   iwork = first | diag | last | cursor, n each (IC(0) only, see factor_block in cg.cpp).
//   CoarseSpace::scratch (deflation): per thread, the partial sums of a coarse vector Z^T v in
//           CoarseSpace::copies copies, its coarse solution y and a work vector (groups K each).
//
// r comes first so that the check of the start (PreparedDeflation::start) can leave b - A x
// there (CgStart::residual_given) before pcg sizes the rest of the buffer (resize keeps it).
//
// Barrier rules. The whole solve runs in one parallel region; thread t owns the rows [lo, hi) of
// rows_of_thread (equal shares of the stored entries) and is the only one to write r, p, q, z,
// x and L on them, its own partial sums part0[t], part1[t] and its own coarse scratch. Other
// threads' rows are read in two places only: the product A p (p of every row) and the coarse
// solve (every thread's coarse partials). Hence:
//   - set-up: the IC(0) blocks and r = b - A x need no barrier (x is not yet written);
//     deflated, the start's coarse partials are written, barrier, each thread solves the coarse
//     system into its own y and corrects x and r on its rows, barrier (every thread has read the
//     partials before they are zeroed again); then the coarse partials of (A Z)^T z, barrier,
//     coarse solve; p on own rows and the partials of b . b, r . z (part0) and r . r (part1),
//     barrier; every thread adds up the totals itself, in thread order.
//   - iteration: barrier (the totals of the last step are read before part0 is written);
//     q = A p and p . q into part0, barrier, alpha from part0's total; x, r, z and the partials
//     of r . z, r . r into part1 (and the coarse partials of (A Z)^T z), barrier, beta from
//     part1's total; the coarse solve and p = z + beta p - Z y on own rows, barrier (the next
//     product reads other threads' p). part0 and part1 are used in turn, so one barrier per
//     reduction suffices: a buffer is written again only after a barrier that follows its reads.
// Partial sums are always added in thread order: the same result on every run with the same
// thread count.
#pragma once
#include <vector>

#include "linear/csr.hpp"

namespace granmps {

struct SolveStats {
  int iterations = 0;
  double residual = 0.0;  // relative: |b - A x| / |b|
  bool converged = true;
};

struct CoarseSpace;  // linear/coarse_space.hpp

// The start of one CG solve: the coarse space to deflate by (null: none), and whether the
// residual b - A x of the start is already in r, the first K n entries of work.
struct CgStart {
  CoarseSpace* coarse = nullptr;
  bool residual_given = false;
};

// Solves A x = b for K interleaved columns from the start x, each column to |b_c - A x_c| <= tol
// |b_c| (the recursive residual, as in Eigen's CG), preconditioned by Jacobi (inv_diag: 1 / A_ii)
// or, with Ichol, by IC(0) of each thread's diagonal block; stats[c] for each column.
template <int K, bool Ichol, typename T>
void pcg(const CsrMatrix<T>& A, const double* inv_diag, const CgStart& start, const double* b,
         double* x, double tol, int max_iter, std::vector<double>& work, std::vector<int>& iwork,
         SolveStats* stats);

}  // namespace granmps
