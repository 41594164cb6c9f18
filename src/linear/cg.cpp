#include "linear/cg.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>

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

// The vectors of one solve, carved out of work and iwork as cg.hpp lays them out.
template <int K, bool Ichol, typename T>
struct CgData {
  static constexpr int stride = 2 * K;  // a thread's partial sums in part0 and part1
  int n, max_threads;
  const int* outer;
  const int* col;
  const T* val;
  const double* inv_diag;
  const double* b;
  double* x;
  double *r, *p, *q, *part0, *part1, *z, *L, *w;
  int *first, *diag, *last, *cursor;
  CoarseSpace* dfl;
  std::size_t coarse_len, coarse_block;

  CgData(const CsrMatrix<T>& A, const double* inv_diag_, CoarseSpace* coarse, const double* b_,
         double* x_, std::vector<double>& work, std::vector<int>& iwork)
      : n(static_cast<int>(A.rows())),
        max_threads(omp_get_max_threads()),
        outer(A.outerIndexPtr()),
        col(A.innerIndexPtr()),
        val(A.valuePtr()),
        inv_diag(inv_diag_),
        b(b_),
        x(x_),
        dfl(coarse) {
    const auto len = static_cast<std::size_t>(K) * static_cast<std::size_t>(n);
    const auto nnz = static_cast<std::size_t>(outer[n]);
    const std::size_t parts = static_cast<std::size_t>(2 * stride * max_threads);
    work.resize(3 * len + parts + (Ichol ? len + nnz + static_cast<std::size_t>(n) : 0));
    r = work.data();
    p = r + len;
    q = p + len;
    part0 = q + len;
    part1 = part0 + stride * max_threads;
    z = part0 + parts;
    L = z + len;
    w = L + nnz;
    if constexpr (Ichol) iwork.resize(4 * static_cast<std::size_t>(n));
    first = iwork.data();
    diag = first + n;
    last = diag + n;
    cursor = last + n;
    coarse_len = dfl ? static_cast<std::size_t>(dfl->groups) * K : 0;
    // Per thread: the partials in CoarseSpace::copies copies, the coarse solution, a work vector.
    coarse_block = (CoarseSpace::copies + 2) * coarse_len;
    if (dfl) dfl->scratch.resize(coarse_block * static_cast<std::size_t>(max_threads));
  }
};

// One thread's part of the solve, inside the parallel region: its rows [lo, hi) and its coarse
// scratch. No step here waits on another thread: pcg places the barriers between them.
template <int K, bool Ichol, typename T>
class CgThread {
 public:
  using Sums = std::array<double, K>;
  explicit CgThread(const CgData<K, Ichol, T>& d)
      : d_(d), nt_(omp_get_num_threads()), t_(omp_get_thread_num()) {
    std::tie(lo_, hi_) = rows_of_thread(d.outer, d.n, t_, nt_);
    if (d.dfl) {
      coarse_part_ = d.dfl->scratch.data() + d.coarse_block * static_cast<std::size_t>(t_);
      y_ = coarse_part_ + CoarseSpace::copies * d.coarse_len;
      group_ = d.dfl->group.data();
      my_az_ = &d.dfl->az_part_of_row(lo_);
    }
  }
  bool deflated() const { return d_.dfl != nullptr; }
  // The sum of entry k of every thread's partials in buf (part0 or part1), in thread order.
  double total(const double* buf, int k) const {
    double s = 0.0;
    for (int u = 0; u < nt_; ++u) s += buf[d_.stride * u + k];
    return s;
  }

  // IC(0) of this thread's block, then r = b - A x (unless the start gave it).
  void factor_and_residual(bool residual_given) {
    if constexpr (Ichol) {
      for (int i = lo_; i < hi_; ++i) d_.w[i] = 0.0;
      factor_block(d_.outer, d_.col, d_.val, lo_, hi_, d_.first, d_.diag, d_.last, d_.cursor, d_.L,
                   d_.w);
    }
    if (!residual_given)
      for (int i = lo_; i < hi_; ++i) {
        const auto ax = row_dot<K>(d_.val, d_.col, d_.outer[i], d_.outer[i + 1], d_.x);
        for (int c = 0; c < K; ++c) d_.r[i * K + c] = d_.b[i * K + c] - ax[c];
      }
  }
  // Deflated start, before a barrier: this thread's partials of Z^T r.
  void add_coarse_residual() {
    zero_coarse_part();
    for (int i = lo_; i < hi_; ++i)
      for (int c = 0; c < K; ++c)
        part_of_row(i)[static_cast<std::size_t>(group_[i]) * K + c] += d_.r[i * K + c];
  }
  // Deflated start, after it: y = E^-1 Z^T r; x += Z y, r -= A Z y.
  void correct_start() {
    solve_coarse();
    for (int i = lo_; i < hi_; ++i) {
      std::array<double, K> azy{};
      const auto az = d_.dfl->az_row(i, *my_az_);
      for (int e = 0; e < az.count; ++e)
        for (int c = 0; c < K; ++c)
          azy[c] += az.val[e] * y_[static_cast<std::size_t>(az.group[e]) * K + c];
      for (int c = 0; c < K; ++c) {
        d_.x[i * K + c] += y_[static_cast<std::size_t>(group_[i]) * K + c];
        d_.r[i * K + c] -= azy[c];
      }
    }
  }
  // z = M^-1 r with IC(0), adding to the partials of r . z.
  void precondition(Sums& rz) {
    if constexpr (Ichol)
      apply_block_factor<K>(d_.col, d_.first, d_.diag, d_.last, d_.L, lo_, hi_, d_.r, d_.z, rz);
  }
  // Deflated, before a barrier: this thread's partials of (A Z)^T z.
  void add_az_transpose_z() {
    zero_coarse_part();
    for (int i = lo_; i < hi_; ++i) add_az_transpose(i, z_of(i));
  }
  // After that barrier: y = E^-1 (the threads' partials added in thread and copy order).
  void solve_coarse() {
    for (std::size_t k = 0; k < d_.coarse_len; ++k) {
      double s = 0.0;
      for (int u = 0; u < nt_; ++u)
        for (int copy = 0; copy < CoarseSpace::copies; ++copy)
          s += d_.dfl->scratch[d_.coarse_block * static_cast<std::size_t>(u) +
                               static_cast<std::size_t>(copy) * d_.coarse_len + k];
      y_[k] = s;
    }
    d_.dfl->template coarse_solve<K>(y_, y_, y_ + d_.coarse_len);
  }
  // p = z (- Z y, deflated) and this thread's partials of b . b, r . z (part0) and r . r (part1).
  void first_direction(Sums srz) {
    Sums sb{}, srr{};
    for (int i = lo_; i < hi_; ++i)
      for (int c = 0; c < K; ++c) {
        const double ri = d_.r[i * K + c];
        d_.p[i * K + c] = Ichol ? d_.z[i * K + c] : d_.inv_diag[i] * ri;
        sb[c] += d_.b[i * K + c] * d_.b[i * K + c];
        if constexpr (!Ichol) srz[c] += ri * d_.p[i * K + c];
        srr[c] += ri * ri;
      }
    if (deflated())  // v -= Z y on this thread's rows
      for (int i = lo_; i < hi_; ++i)
        for (int c = 0; c < K; ++c)
          d_.p[i * K + c] -= y_[static_cast<std::size_t>(group_[i]) * K + c];
    for (int c = 0; c < K; ++c) {
      d_.part0[d_.stride * t_ + c] = sb[c];
      d_.part0[d_.stride * t_ + K + c] = srz[c];
      d_.part1[d_.stride * t_ + c] = srr[c];
    }
  }
  // x_c = 0 on this thread's rows (b_c = 0).
  void zero_solution(int c) {
    for (int i = lo_; i < hi_; ++i) d_.x[i * K + c] = 0.0;
  }
  // q = A p and this thread's partials of p . q (part0).
  void product() {
    Sums spq{};
    for (int i = lo_; i < hi_; ++i) {
      const auto s = row_dot<K>(d_.val, d_.col, d_.outer[i], d_.outer[i + 1], d_.p);
      for (int c = 0; c < K; ++c) {
        d_.q[i * K + c] = s[c];
        spq[c] += d_.p[i * K + c] * s[c];
      }
    }
    for (int c = 0; c < K; ++c) d_.part0[d_.stride * t_ + c] = spq[c];
  }
  // x += alpha p, r -= alpha q, z = M^-1 r; this thread's partials of r . z, r . r (part1) and,
  // deflated, of (A Z)^T z.
  void update(const Sums& alpha) {
    Sums rz_new{}, rr_new{};
    for (int i = lo_; i < hi_; ++i)
      for (int c = 0; c < K; ++c) {
        d_.x[i * K + c] += alpha[c] * d_.p[i * K + c];
        const double ri = d_.r[i * K + c] - alpha[c] * d_.q[i * K + c];
        d_.r[i * K + c] = ri;
        if constexpr (!Ichol) rz_new[c] += ri * d_.inv_diag[i] * ri;
        rr_new[c] += ri * ri;
      }
    precondition(rz_new);
    if (deflated()) add_az_transpose_z();
    for (int c = 0; c < K; ++c) {
      d_.part1[d_.stride * t_ + c] = rz_new[c];
      d_.part1[d_.stride * t_ + K + c] = rr_new[c];
    }
  }
  // p = z + beta p (- Z y, deflated: in one pass) for the active columns.
  void next_direction(const Sums& beta, const std::array<bool, K>& active) {
    double* p = d_.p;
    const auto new_direction = [&](int i, int c) {
      return (Ichol ? d_.z[i * K + c] : d_.inv_diag[i] * d_.r[i * K + c]) + beta[c] * p[i * K + c];
    };
    if (deflated()) {
      solve_coarse();
      for (int i = lo_; i < hi_; ++i) {
        const double* yi = y_ + static_cast<std::size_t>(group_[i]) * K;
        for (int c = 0; c < K; ++c)
          p[i * K + c] = active[c] ? new_direction(i, c) - yi[c] : p[i * K + c] - yi[c];
      }
    } else {
      for (int i = lo_; i < hi_; ++i)
        for (int c = 0; c < K; ++c)
          if (active[c]) p[i * K + c] = new_direction(i, c);
    }
  }
  bool first_thread() const { return t_ == 0; }

 private:
  // This thread's partial sums of a coarse vector Z^T v. Row i adds into copy i mod copies, so
  // that consecutive rows, which mostly add into the same groups, do not wait on each other's
  // additions.
  void zero_coarse_part() {
    std::fill(coarse_part_, coarse_part_ + CoarseSpace::copies * d_.coarse_len, 0.0);
  }
  double* part_of_row(int i) {
    return coarse_part_ + static_cast<std::size_t>(i % CoarseSpace::copies) * d_.coarse_len;
  }
  // Adds row i's share of (A Z)^T v, for v_i = vi.
  void add_az_transpose(int i, const Sums& vi) {
    double* part_i = part_of_row(i);
    const auto az = d_.dfl->az_row(i, *my_az_);
    for (int e = 0; e < az.count; ++e) {
      const auto h = static_cast<std::size_t>(az.group[e]);
      for (int c = 0; c < K; ++c) part_i[h * K + c] += az.val[e] * vi[c];
    }
  }
  Sums z_of(int i) const {
    Sums zi;
    for (int c = 0; c < K; ++c) zi[c] = Ichol ? d_.z[i * K + c] : d_.inv_diag[i] * d_.r[i * K + c];
    return zi;
  }

  const CgData<K, Ichol, T>& d_;
  int nt_, t_, lo_ = 0, hi_ = 0;
  double* coarse_part_ = nullptr;  // this thread's coarse partials
  double* y_ = nullptr;            // and its coarse solution
  const int* group_ = nullptr;
  const CoarseSpace::ThreadPart* my_az_ = nullptr;
};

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
  const CgData<K, Ichol, T> data(A, inv_diag, start.coarse, b, x, work, iwork);
  const double* part0 = data.part0;
  const double* part1 = data.part1;
#pragma omp parallel
  {
    CgThread<K, Ichol, T> th(data);
    th.factor_and_residual(start.residual_given);
    if (th.deflated()) {  // x += Z E^-1 Z^T r, r -= A Z E^-1 Z^T r
      th.add_coarse_residual();
#pragma omp barrier
      th.correct_start();
#pragma omp barrier  // every thread has read the partials before they are written again
    }
    std::array<double, K> srz{};
    th.precondition(srz);
    if (th.deflated()) {  // p = z - Z E^-1 (A Z)^T z
      th.add_az_transpose_z();
#pragma omp barrier
      th.solve_coarse();
    }
    th.first_direction(srz);
#pragma omp barrier
    std::array<double, K> target{}, rz{}, res2{};
    std::array<bool, K> active{};
    std::array<int, K> iterations{};
    bool any = false;
    for (int c = 0; c < K; ++c) {
      target[c] = tol * tol * th.total(part0, c);
      rz[c] = th.total(part0, K + c);
      res2[c] = th.total(part1, c);
      active[c] = res2[c] > target[c];
      if (target[c] == 0.0) {  // b_c = 0: the solution is 0
        th.zero_solution(c);
        res2[c] = 0.0;
        active[c] = false;
      }
      any = any || active[c];
    }
    for (int it = 0; any && it < max_iter; ++it) {
#pragma omp barrier  // every thread has read the buffers before they are written again
      th.product();
#pragma omp barrier
      std::array<double, K> alpha{};
      for (int c = 0; c < K; ++c) alpha[c] = active[c] ? rz[c] / th.total(part0, c) : 0.0;
      th.update(alpha);
#pragma omp barrier
      std::array<double, K> beta{};
      any = false;
      for (int c = 0; c < K; ++c) {
        if (!active[c]) continue;
        ++iterations[c];
        res2[c] = th.total(part1, K + c);
        const double rz_next = th.total(part1, c);
        beta[c] = rz_next / rz[c];
        rz[c] = rz_next;
        active[c] = res2[c] > target[c];
        any = any || active[c];
      }
      if (!any || it + 1 == max_iter) break;
      th.next_direction(beta, active);
#pragma omp barrier  // the product reads p of other threads' rows
    }
    if (th.first_thread())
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
