#include "linear/cg.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "linear/coarse_space.hpp"
#include "linear/row_kernels.hpp"

namespace granmps {

namespace {

using linear_detail::row_dot;
using linear_detail::rows_of_thread;

// The incomplete Cholesky factor IC(0) of the diagonal block [lo, hi) of A: L has the pattern of
// A's lower triangle inside the block. Its values are stored beside A's (L[k] for A's entry k),
// so that A's column indices serve both (the diagonal as 1 / L_ii), and L^T too: L_ji in the place
// of a_ij (j > i), so that both triangular solves gather. Rows are sorted by column, so row i's
// part of the block is first[i] .. diag[i] - 1 (below the diagonal), diag[i], then diag[i] + 1 ..
// last[i] - 1 (above). Left-looking: the entries of row i are scattered into w (zero on [lo, hi),
// and left so), and L_ij = (a_ij - sum_k L_ik L_jk) / L_jj takes the L_ik already final in w. A
// pivot that is not positive (not met on the MPS matrices, which are M-matrices) falls back to the
// diagonal of A. cursor (n ints) walks each row's upper part while L^T is filled in row order.
template <typename T>
void factor_block(const int* outer, const int* col, const T* val, int lo, int hi, int* first,
                  int* diag, int* last, int* cursor, double* L, double* w) {
  for (int i = lo; i < hi; ++i) {
    int kb = outer[i];
    while (kb < outer[i + 1] && col[kb] < lo) ++kb;
    int kd = kb;
    while (col[kd] < i) ++kd;  // the diagonal is stored
    int ke = kd + 1;
    while (ke < outer[i + 1] && col[ke] < hi) ++ke;
    first[i] = kb;
    diag[i] = kd;
    last[i] = ke;
    cursor[i] = kd + 1;
    for (int k = kd + 1; k < ke; ++k) L[k] = 0.0;  // L^T's places, filled by the rows below
    for (int k = kb; k < kd; ++k) w[col[k]] = val[k];
    double d = val[kd];
    for (int k = kb; k < kd; ++k) {
      const int j = col[k];
      double s = w[j];
      for (int m = first[j]; m < diag[j]; ++m) s -= L[m] * w[col[m]];
      const double lij = s * L[diag[j]];
      w[j] = lij;
      L[k] = lij;
      d -= lij * lij;
      // L_ij in row j's place for column i: rows come in ascending order, so the cursor of row
      // j only moves forward (the MPS matrices are structurally symmetric; a missing mirror
      // entry is skipped rather than overrun).
      while (cursor[j] < last[j] && col[cursor[j]] < i) ++cursor[j];
      if (cursor[j] < last[j] && col[cursor[j]] == i) L[cursor[j]] = lij;
    }
    L[kd] = 1.0 / std::sqrt(d > 0.0 ? d : val[kd]);  // stored inverted: the solves multiply
    for (int k = kb; k < kd; ++k) w[col[k]] = 0.0;
  }
}

// z = (L L^T)^-1 r on the block [lo, hi), K columns interleaved, and the partials r . z.
template <int K>
void apply_block_factor(const int* col, const int* first, const int* diag, const int* last,
                        const double* L, int lo, int hi, const double* r, double* z,
                        std::array<double, K>& rz) {
  for (int i = lo; i < hi; ++i) {
    const auto s = row_dot<K>(L, col, first[i], diag[i], z);
    for (int c = 0; c < K; ++c) z[i * K + c] = (r[i * K + c] - s[c]) * L[diag[i]];
  }
  for (int i = hi - 1; i >= lo; --i) {
    const auto s = row_dot<K>(L, col, diag[i] + 1, last[i], z);
    for (int c = 0; c < K; ++c) {
      z[i * K + c] = (z[i * K + c] - s[c]) * L[diag[i]];
      rz[c] += r[i * K + c] * z[i * K + c];
    }
  }
}

}  // namespace

// The CG for K right-hand sides at once, in one parallel region (the layout of its buffers and
// its barriers: cg.hpp), with granmps' two preconditioners: Jacobi, or IC(0) of each thread's
// diagonal block of rows (block Jacobi with incomplete Cholesky blocks, factorised at the start
// of the solve by the thread that applies it), and optionally deflated by a coarse space
// (start.coarse, see SpdSystem::set_coarse_groups). The K systems share the matrix, so the
// product reads it once for all of them (the viscous prediction solves one per velocity
// component); each keeps its own CG coefficients and stops on its own. The product q = A p is
// fused with p . q, the updates of x and r with the preconditioner and r . z and r . r.
//
// Deflated CG (Saad, Yeung, Erhel & Guyomarc'h 2000, Algorithm 3.1 with a preconditioner): the
// start is corrected by x += Z E^-1 Z^T r, so that Z^T r = 0, and every direction by
// p -= Z E^-1 (A Z)^T z, so that Z^T A p = 0 and the residuals stay orthogonal to Z. The coarse
// vector's partial sums ride on the update loop's barrier; each thread then solves the small
// coarse system itself, which costs no extra barrier in the iterations.
template <int K, bool Ichol, typename T>
void pcg(const CsrMatrix<T>& A, const double* inv_diag, const CgStart& start, const double* b,
         double* x, double tol, int max_iter, std::vector<double>& work, std::vector<int>& iwork,
         SolveStats* stats) {
  CoarseSpace* const dfl = start.coarse;
  const bool residual_given = start.residual_given;
  const int n = static_cast<int>(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* col = A.innerIndexPtr();
  const T* val = A.valuePtr();
  const int max_threads = omp_get_max_threads();
  // work and iwork as cg.hpp lays them out.
  const int stride = 2 * K;
  const auto len = static_cast<std::size_t>(K) * static_cast<std::size_t>(n);
  const auto nnz = static_cast<std::size_t>(outer[n]);
  const std::size_t parts = static_cast<std::size_t>(2 * stride * max_threads);
  work.resize(3 * len + parts + (Ichol ? len + nnz + static_cast<std::size_t>(n) : 0));
  double* r = work.data();
  double* p = r + len;
  double* q = p + len;
  double* part = q + len;
  double* z = part + parts;
  double* L = z + len;
  double* w = L + nnz;
  if constexpr (Ichol) iwork.resize(4 * static_cast<std::size_t>(n));
  int* first = iwork.data();
  int* diag = first + n;
  int* last = diag + n;
  int* cursor = last + n;
  const std::size_t coarse_len = dfl ? static_cast<std::size_t>(dfl->groups) * K : 0;
  // Per thread: the partials in CoarseSpace::copies copies, the coarse solution, a work vector.
  const std::size_t coarse_block = (CoarseSpace::copies + 2) * coarse_len;
  if (dfl) dfl->scratch.resize(coarse_block * static_cast<std::size_t>(max_threads));
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const auto [lo, hi] = rows_of_thread(outer, n, t, nt);
    double* part0 = part;
    double* part1 = part + stride * max_threads;
    const auto total = [&](const double* buf, int k) {
      double s = 0.0;
      for (int u = 0; u < nt; ++u) s += buf[stride * u + k];
      return s;
    };
    // This thread's partial sums of a coarse vector Z^T v, and its coarse solution y. Row i adds
    // into copy i mod copies, so that consecutive rows, which mostly add into the same groups,
    // do not wait on each other's additions.
    double* coarse_part =
        dfl ? dfl->scratch.data() + coarse_block * static_cast<std::size_t>(t) : nullptr;
    double* y = dfl ? coarse_part + CoarseSpace::copies * coarse_len : nullptr;
    const int* group = dfl ? dfl->group.data() : nullptr;
    const auto zero_coarse_part = [&] {
      std::fill(coarse_part, coarse_part + CoarseSpace::copies * coarse_len, 0.0);
    };
    const auto part_of_row = [&](int i) {
      return coarse_part + static_cast<std::size_t>(i % CoarseSpace::copies) * coarse_len;
    };
    // Adds row i's share of (A Z)^T v, for v_i = vi.
    const CoarseSpace::ThreadPart* my_az = dfl ? &dfl->az_part_of_row(lo) : nullptr;
    const auto add_az_transpose = [&](int i, const std::array<double, K>& vi) {
      double* part_i = part_of_row(i);
      const auto az = dfl->az_row(i, *my_az);
      for (int e = 0; e < az.count; ++e) {
        const auto h = static_cast<std::size_t>(az.group[e]);
        for (int c = 0; c < K; ++c) part_i[h * K + c] += az.val[e] * vi[c];
      }
    };
    // After a barrier: y = E^-1 (the threads' partials added in thread and copy order).
    const auto solve_coarse = [&] {
      for (std::size_t k = 0; k < coarse_len; ++k) {
        double s = 0.0;
        for (int u = 0; u < nt; ++u)
          for (int copy = 0; copy < CoarseSpace::copies; ++copy)
            s += dfl->scratch[coarse_block * static_cast<std::size_t>(u) +
                              static_cast<std::size_t>(copy) * coarse_len + k];
        y[k] = s;
      }
      dfl->coarse_solve<K>(y, y, y + coarse_len);
    };
    // v -= Z y on this thread's rows.
    const auto subtract_coarse = [&](double* v) {
      for (int i = lo; i < hi; ++i)
        for (int c = 0; c < K; ++c) v[i * K + c] -= y[static_cast<std::size_t>(group[i]) * K + c];
    };
    const auto z_of = [&](int i) {
      std::array<double, K> zi;
      for (int c = 0; c < K; ++c) zi[c] = Ichol ? z[i * K + c] : inv_diag[i] * r[i * K + c];
      return zi;
    };
    if constexpr (Ichol) {
      for (int i = lo; i < hi; ++i) w[i] = 0.0;
      factor_block(outer, col, val, lo, hi, first, diag, last, cursor, L, w);
    }
    // r = b - A x (unless the start gave it), p = z = M^-1 r; partials of
    // b . b, r . z and r . r.
    std::array<double, K> sb{}, srz{}, srr{};
    if (!residual_given)
      for (int i = lo; i < hi; ++i) {
        const auto ax = row_dot<K>(val, col, outer[i], outer[i + 1], x);
        for (int c = 0; c < K; ++c) r[i * K + c] = b[i * K + c] - ax[c];
      }
    if (dfl) {  // x += Z E^-1 Z^T r, r -= A Z E^-1 Z^T r
      zero_coarse_part();
      for (int i = lo; i < hi; ++i)
        for (int c = 0; c < K; ++c)
          part_of_row(i)[static_cast<std::size_t>(group[i]) * K + c] += r[i * K + c];
#pragma omp barrier
      solve_coarse();
      for (int i = lo; i < hi; ++i) {
        std::array<double, K> azy{};
        const auto az = dfl->az_row(i, *my_az);
        for (int e = 0; e < az.count; ++e)
          for (int c = 0; c < K; ++c)
            azy[c] += az.val[e] * y[static_cast<std::size_t>(az.group[e]) * K + c];
        for (int c = 0; c < K; ++c) {
          x[i * K + c] += y[static_cast<std::size_t>(group[i]) * K + c];
          r[i * K + c] -= azy[c];
        }
      }
#pragma omp barrier  // every thread has read the partials before they are written again
    }
    if constexpr (Ichol) apply_block_factor<K>(col, first, diag, last, L, lo, hi, r, z, srz);
    if (dfl) {  // p = z - Z E^-1 (A Z)^T z
      zero_coarse_part();
      for (int i = lo; i < hi; ++i) add_az_transpose(i, z_of(i));
#pragma omp barrier
      solve_coarse();
    }
    for (int i = lo; i < hi; ++i)
      for (int c = 0; c < K; ++c) {
        const double ri = r[i * K + c];
        p[i * K + c] = Ichol ? z[i * K + c] : inv_diag[i] * ri;
        sb[c] += b[i * K + c] * b[i * K + c];
        if constexpr (!Ichol) srz[c] += ri * p[i * K + c];
        srr[c] += ri * ri;
      }
    if (dfl) subtract_coarse(p);
    for (int c = 0; c < K; ++c) {
      part0[stride * t + c] = sb[c];
      part0[stride * t + K + c] = srz[c];
      part1[stride * t + c] = srr[c];
    }
#pragma omp barrier
    std::array<double, K> target{}, rz{}, res2{};
    std::array<bool, K> active{};
    std::array<int, K> iterations{};
    bool any = false;
    for (int c = 0; c < K; ++c) {
      target[c] = tol * tol * total(part0, c);
      rz[c] = total(part0, K + c);
      res2[c] = total(part1, c);
      active[c] = res2[c] > target[c];
      if (target[c] == 0.0) {  // b_c = 0: the solution is 0
        for (int i = lo; i < hi; ++i) x[i * K + c] = 0.0;
        res2[c] = 0.0;
        active[c] = false;
      }
      any = any || active[c];
    }
    for (int it = 0; any && it < max_iter; ++it) {
#pragma omp barrier  // every thread has read the buffers before they are written again
      // q = A p, p . q
      std::array<double, K> spq{};
      for (int i = lo; i < hi; ++i) {
        const auto s = row_dot<K>(val, col, outer[i], outer[i + 1], p);
        for (int c = 0; c < K; ++c) {
          q[i * K + c] = s[c];
          spq[c] += p[i * K + c] * s[c];
        }
      }
      for (int c = 0; c < K; ++c) part0[stride * t + c] = spq[c];
#pragma omp barrier
      std::array<double, K> alpha{};
      for (int c = 0; c < K; ++c) alpha[c] = active[c] ? rz[c] / total(part0, c) : 0.0;
      // x += alpha p, r -= alpha q, z = M^-1 r on this thread's rows; partials of r . z, r . r
      // (and of (A Z)^T z)
      std::array<double, K> rz_new{}, rr_new{};
      for (int i = lo; i < hi; ++i)
        for (int c = 0; c < K; ++c) {
          x[i * K + c] += alpha[c] * p[i * K + c];
          const double ri = r[i * K + c] - alpha[c] * q[i * K + c];
          r[i * K + c] = ri;
          if constexpr (!Ichol) rz_new[c] += ri * inv_diag[i] * ri;
          rr_new[c] += ri * ri;
        }
      if constexpr (Ichol) apply_block_factor<K>(col, first, diag, last, L, lo, hi, r, z, rz_new);
      if (dfl) {
        zero_coarse_part();
        for (int i = lo; i < hi; ++i) add_az_transpose(i, z_of(i));
      }
      for (int c = 0; c < K; ++c) {
        part1[stride * t + c] = rz_new[c];
        part1[stride * t + K + c] = rr_new[c];
      }
#pragma omp barrier
      std::array<double, K> beta{};
      any = false;
      for (int c = 0; c < K; ++c) {
        if (!active[c]) continue;
        ++iterations[c];
        res2[c] = total(part1, K + c);
        const double rz_next = total(part1, c);
        beta[c] = rz_next / rz[c];
        rz[c] = rz_next;
        active[c] = res2[c] > target[c];
        any = any || active[c];
      }
      if (!any || it + 1 == max_iter) break;
      const auto new_direction = [&](int i, int c) {
        return (Ichol ? z[i * K + c] : inv_diag[i] * r[i * K + c]) + beta[c] * p[i * K + c];
      };
      if (dfl) {  // p = z + beta p - Z y, in one pass
        solve_coarse();
        for (int i = lo; i < hi; ++i) {
          const double* yi = y + static_cast<std::size_t>(group[i]) * K;
          for (int c = 0; c < K; ++c)
            p[i * K + c] = active[c] ? new_direction(i, c) - yi[c] : p[i * K + c] - yi[c];
        }
      } else {
        for (int i = lo; i < hi; ++i)
          for (int c = 0; c < K; ++c)
            if (active[c]) p[i * K + c] = new_direction(i, c);
      }
#pragma omp barrier  // the product reads p of other threads' rows
    }
    if (t == 0)
      for (int c = 0; c < K; ++c) {
        const double bb = target[c] / (tol * tol);
        stats[c].iterations = iterations[c];
        stats[c].residual = bb > 0.0 ? std::sqrt(res2[c] / bb) : 0.0;
        stats[c].converged = res2[c] <= target[c];
      }
  }
}

#define GRANMPS_PCG(K, ICHOL, T)                                                            \
  template void pcg<K, ICHOL, T>(const CsrMatrix<T>&, const double*, const CgStart&,        \
                                 const double*, double*, double, int, std::vector<double>&, \
                                 std::vector<int>&, SolveStats*);
#define GRANMPS_PCG_K(K)        \
  GRANMPS_PCG(K, false, float)  \
  GRANMPS_PCG(K, true, float)   \
  GRANMPS_PCG(K, false, double) \
  GRANMPS_PCG(K, true, double)
GRANMPS_PCG_K(1)
GRANMPS_PCG_K(2)
GRANMPS_PCG_K(3)
#undef GRANMPS_PCG_K
#undef GRANMPS_PCG

}  // namespace granmps
