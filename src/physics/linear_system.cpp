#include "physics/linear_system.hpp"

#include <HYPRE.h>
#include <HYPRE_krylov.h>
#include <HYPRE_parcsr_ls.h>
#include <mpi.h>
#include <omp.h>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <type_traits>

namespace granmps {

namespace {

// Rows [lo, hi) of thread t of nt: equal shares of the stored entries (wall and surface rows are
// short), fixed for a matrix and a thread count.
std::pair<int, int> rows_of_thread(const int* outer, int n, int t, int nt) {
  const auto first_row_at = [&](int share) {
    const long target = static_cast<long>(outer[n]) * share / nt;
    return static_cast<int>(std::lower_bound(outer, outer + n, target) - outer);
  };
  return {first_row_at(t), t + 1 == nt ? n : first_row_at(t + 1)};
}

// sum_k a[k] v[col[k]] over k0 <= k < k1 for K interleaved columns of v, in four interleaved
// parts: a row's multiply-adds then form four short dependency chains instead of one long one
// (the triangular solves are a recurrence from row to row, and wait on each row's sum).
template <int K, typename T>
std::array<double, K> row_dot(const T* a, const int* col, int k0, int k1, const double* v) {
  std::array<std::array<double, K>, 4> part{};
  int k = k0;
  for (; k + 3 < k1; k += 4)
    for (int h = 0; h < 4; ++h)
      for (int c = 0; c < K; ++c) part[h][c] += a[k + h] * v[col[k + h] * K + c];
  for (; k < k1; ++k)
    for (int c = 0; c < K; ++c) part[0][c] += a[k] * v[col[k] * K + c];
  std::array<double, K> s;
  for (int c = 0; c < K; ++c) s[c] = (part[0][c] + part[1][c]) + (part[2][c] + part[3][c]);
  return s;
}

}  // namespace

// The coarse space of deflated CG: the columns of Z are the indicator vectors of groups of rows.
struct Deflation {
  int groups = 0;
  int slots = 27;          // coupled groups per group at most: 3^D (adjacent cells)
  bool pending = false;    // groups set for the next prepare()
  std::vector<int> group;  // of each row
  // A Z in CSR: row r's entries are (group h, the sum of A_rj over the rows j of group h), at
  // az_outer[r] .. az_outer[r + 1] of the concatenated threads' parts (ThreadPart::az_*).
  std::vector<int> az_outer;
  // E = Z^T A Z, factorised by Eigen as P E P^-1 = L L^T (L in CSC, its diagonal first in each
  // column), and solved by the CG's threads themselves, each into its own buffers.
  Eigen::SparseMatrix<double> E;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> llt;
  std::vector<int> analysed_outer, analysed_inner;  // the pattern of E that llt was analysed for
  const int* l_outer = nullptr;
  const int* l_row = nullptr;
  const double* l_val = nullptr;
  const int* perm = nullptr;
  std::vector<double> l_inv_diag;  // 1 / L_jj
  // Per thread: the entries of A Z of its rows [first_row, end_row) (the CG's rows of the same
  // thread: rows_of_thread), which start at az_outer[first_row] = base, and its partial sums of E
  // in `slots` (column, value) pairs per group (column -1: free). A Z stays in the parts: one
  // contiguous copy would cost 12 bytes an entry more at its peak (about 100 bytes a particle).
  struct alignas(64) ThreadPart {
    int first_row = 0, end_row = 0, base = 0;
    std::vector<int> az_group, e_col;
    std::vector<double> az_val, e_val;
  };
  std::vector<ThreadPart> parts;
  const ThreadPart& az_part_of_row(int r) const {
    for (const auto& p : parts)
      if (r >= p.first_row && r < p.end_row) return p;
    return parts.front();  // a thread without rows never reads A Z
  }
  // Row r's entries of A Z: its groups, their values and how many; `mine` is tried first.
  struct AzRow {
    const int* group;
    const double* val;
    int count;
  };
  AzRow az_row(int r, const ThreadPart& mine) const {
    const ThreadPart& p = r >= mine.first_row && r < mine.end_row ? mine : az_part_of_row(r);
    const auto at = static_cast<std::size_t>(az_outer[static_cast<std::size_t>(r)] - p.base);
    return {p.az_group.data() + at, p.az_val.data() + at,
            az_outer[static_cast<std::size_t>(r) + 1] - az_outer[static_cast<std::size_t>(r)]};
  }
  // Per thread: the partial sums of Z^T v in `copies` interleaved copies, then the coarse
  // solution and a work vector (groups K entries each).
  static constexpr int copies = 4;
  std::vector<double> scratch;

  static constexpr int max_slots = 27;

  // Adds v to entry (row, col) of slot storage with `slots` places per row; false if full.
  bool add_to_slot(int* cols, double* vals, int col, double v) const {
    for (int e = 0; e < slots; ++e) {
      if (cols[e] == col) {
        vals[e] += v;
        return true;
      }
      if (cols[e] < 0) {
        cols[e] = col;
        vals[e] = v;
        return true;
      }
    }
    return false;
  }

  // A Z and E = Z^T A Z = Z^T (A Z) in one parallel pass over the rows (factorize() then
  // factorises E: the two are apart so that another thread's work can run beside the serial
  // factorisation, see SpdSystem::deflation_for).
  template <typename T>
  void assemble(const CsrMatrix<T>& A) {
    const int n = static_cast<int>(A.rows());
    const int* outer = A.outerIndexPtr();
    const int* col = A.innerIndexPtr();
    const T* val = A.valuePtr();
    const auto slot_len = static_cast<std::size_t>(groups) * static_cast<std::size_t>(slots);
    parts.resize(static_cast<std::size_t>(omp_get_max_threads()));
    for (auto& p : parts) p.first_row = p.end_row = n;  // a thread that does not run
    az_outer.resize(static_cast<std::size_t>(n) + 1);
    az_outer[0] = 0;
    bool overflow = false;
#pragma omp parallel reduction(|| : overflow)
    {
      const int t = omp_get_thread_num(), nt = omp_get_num_threads();
      const auto [lo, hi] = rows_of_thread(outer, n, t, nt);
      ThreadPart& tp = parts[static_cast<std::size_t>(t)];
      tp.first_row = lo;
      tp.end_row = hi;
      tp.az_group.clear();
      tp.az_val.clear();
      tp.e_col.assign(slot_len, -1);
      tp.e_val.assign(slot_len, 0.0);
      std::array<int, max_slots> g;
      std::array<double, max_slots> v;
      for (int r = lo; r < hi && !overflow; ++r) {
        // Row r's (group, sum) pairs, gathered in small arrays. Columns come in particle order,
        // sorted by cell, so a column's group is most often the previous column's: a run of
        // columns in one group is summed in a register and added to its group's sum when the
        // group changes (adding each entry to the array waited on the store of the last one).
        int c = 0, e = 0;
        double run = 0.0;
        for (int k = outer[r]; k < outer[r + 1]; ++k) {
          const int h = group[static_cast<std::size_t>(col[k])];
          if (c == 0 || g[e] != h) {
            if (c > 0) v[e] += run;
            run = 0.0;
            e = 0;
            while (e < c && g[e] != h) ++e;
            if (e == c) {
              if (c == slots) {
                overflow = true;
                break;
              }
              g[c] = h;
              v[c++] = 0.0;
            }
          }
          run += val[k];
        }
        if (c > 0 && !overflow) v[e] += run;
        az_outer[static_cast<std::size_t>(r) + 1] = c;
        const auto row_slots = static_cast<std::size_t>(group[static_cast<std::size_t>(r)]) *
                               static_cast<std::size_t>(slots);
        for (int f = 0; f < c && !overflow; ++f) {
          tp.az_group.push_back(g[f]);
          tp.az_val.push_back(v[f]);
          overflow =
              !add_to_slot(tp.e_col.data() + row_slots, tp.e_val.data() + row_slots, g[f], v[f]);
        }
      }
    }
    if (overflow)
      throw std::logic_error(
          "deflation: a row or group couples to more groups than adjacent cells allow (cells "
          "narrower than the coupling radius)");
    for (int r = 0; r < n; ++r) az_outer[static_cast<std::size_t>(r) + 1] += az_outer[r];
    for (auto& p : parts) p.base = az_outer[static_cast<std::size_t>(p.first_row)];
    // E: the threads' slots added in thread order into thread 0's, then each column sorted.
    ThreadPart& e0 = parts[0];
    for (std::size_t t = 1; t < parts.size(); ++t) {
      if (parts[t].first_row >= parts[t].end_row) continue;  // did not run, or had no rows
      for (std::size_t k = 0; k < slot_len; ++k) {
        const int c = parts[t].e_col[k];
        if (c < 0) continue;
        const std::size_t row = k / static_cast<std::size_t>(slots) * slots;
        if (!add_to_slot(e0.e_col.data() + row, e0.e_val.data() + row, c, parts[t].e_val[k]))
          throw std::logic_error("deflation: a group couples to more groups than adjacent cells");
      }
    }
    E.resize(groups, groups);
    E.resizeNonZeros(0);
    std::size_t entries = 0;
    for (int c : e0.e_col) entries += c >= 0;
    E.resizeNonZeros(static_cast<Eigen::Index>(entries));
    int* e_outer = E.outerIndexPtr();
    int* e_inner = E.innerIndexPtr();
    double* e_val = E.valuePtr();
    int at = 0;
    for (int h = 0; h < groups; ++h) {
      e_outer[h] = at;
      const int first = at;
      for (int s = 0; s < slots; ++s) {
        const std::size_t k = static_cast<std::size_t>(h) * slots + static_cast<std::size_t>(s);
        if (e0.e_col[k] < 0) break;
        // insertion in column order (E is symmetric: its CSC and CSR are the same)
        int q = at++;
        while (q > first && e_inner[q - 1] > e0.e_col[k]) {
          e_inner[q] = e_inner[q - 1];
          e_val[q] = e_val[q - 1];
          --q;
        }
        e_inner[q] = e0.e_col[k];
        e_val[q] = e0.e_val[k];
      }
    }
    e_outer[groups] = at;
  }

  // E's factor, from E's ordering and symbolic factor where its pattern has not changed. Serial.
  void factorize() {
    const int* e_outer = E.outerIndexPtr();
    const int* e_inner = E.innerIndexPtr();
    const int at = e_outer[groups];
    // The ordering and symbolic factor (AMD: a third of the factorisation's time) depend on E's
    // pattern only, which changes when a coarse cell fills or empties: redone then.
    const bool same_pattern =
        analysed_outer.size() == static_cast<std::size_t>(groups) + 1 &&
        std::equal(e_outer, e_outer + groups + 1, analysed_outer.begin()) &&
        std::equal(e_inner, e_inner + at, analysed_inner.begin(), analysed_inner.end());
    if (!same_pattern) {
      llt.analyzePattern(E);
      analysed_outer.assign(e_outer, e_outer + groups + 1);
      analysed_inner.assign(e_inner, e_inner + at);
    }
    llt.factorize(E);
    if (llt.info() != Eigen::Success)
      throw std::runtime_error("deflation: the coarse matrix Z^T A Z is not positive definite");
    const auto& L = llt.matrixL().nestedExpression();
    l_outer = L.outerIndexPtr();
    l_row = L.innerIndexPtr();
    l_val = L.valuePtr();
    perm = llt.permutationP().indices().data();
    l_inv_diag.resize(static_cast<std::size_t>(groups));
    for (int j = 0; j < groups; ++j)
      l_inv_diag[static_cast<std::size_t>(j)] = 1.0 / l_val[l_outer[j]];
  }

  // y = E^-1 s for K interleaved columns; t is a work vector of the same size.
  template <int K>
  void coarse_solve(const double* s, double* y, double* t) const {
    const int m = groups;
    for (int g = 0; g < m; ++g)
      for (int c = 0; c < K; ++c) t[perm[g] * K + c] = s[g * K + c];
    // Both solves are recurrences from column to column: the diagonal is applied by a product
    // with its stored inverse, and the sums of L^T's rows run in row_dot's four parts, so that
    // neither a division nor one long chain of multiply-adds sits on the recurrence.
    for (int j = 0; j < m; ++j) {  // L u = t, column by column
      for (int c = 0; c < K; ++c) t[j * K + c] *= l_inv_diag[static_cast<std::size_t>(j)];
      for (int k = l_outer[j] + 1; k < l_outer[j + 1]; ++k)
        for (int c = 0; c < K; ++c) t[l_row[k] * K + c] -= l_val[k] * t[j * K + c];
    }
    for (int j = m - 1; j >= 0; --j) {  // L^T v = u
      const auto sum = row_dot<K>(l_val, l_row, l_outer[j] + 1, l_outer[j + 1], t);
      for (int c = 0; c < K; ++c)
        t[j * K + c] = (t[j * K + c] - sum[c]) * l_inv_diag[static_cast<std::size_t>(j)];
    }
    for (int g = 0; g < m; ++g)
      for (int c = 0; c < K; ++c) y[g * K + c] = t[perm[g] * K + c];
  }
};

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

// Preconditioned conjugate gradients on a CSR matrix for K right-hand sides at once, in one
// parallel region, with granmps' two preconditioners: Jacobi, or IC(0) of each thread's diagonal
// block of rows (block Jacobi with incomplete Cholesky blocks, factorised at the start of the
// solve by the thread that applies it), and optionally deflated by a coarse space (dfl, see
// SpdSystem::set_coarse_groups). The K systems share the matrix, so the product reads it once
// for all of them (the viscous prediction solves one per velocity component); each keeps its
// own CG coefficients and stops on its own. b, x, r, p, q (and z for IC) hold the K columns
// interleaved (entry i of column c at i K + c). The product q = A p is fused with p . q, the
// updates of x and r with the preconditioner and r . z and r . r (with Jacobi z = D^-1 r is never
// stored): three barriers per iteration. Partial sums are added in thread order, so the result
// is the same on every run with the same thread count. Column c stops at |b_c - A x_c| <= tol
// |b_c| (the recursive residual, as in Eigen's CG). residual_given: work already starts with
// r = b - A x (SpdSystem::deflation_for computed it).
//
// Deflated CG (Saad, Yeung, Erhel & Guyomarc'h 2000, Algorithm 3.1 with a preconditioner): the
// start is corrected by x += Z E^-1 Z^T r, so that Z^T r = 0, and every direction by
// p -= Z E^-1 (A Z)^T z, so that Z^T A p = 0 and the residuals stay orthogonal to Z. The coarse
// vector's partial sums ride on the update loop's barrier; each thread then solves the small
// coarse system itself, which costs no extra barrier in the iterations.
template <int K, bool Ichol, typename T>
void pcg(const CsrMatrix<T>& A, const double* inv_diag, Deflation* dfl, const double* b, double* x,
         double tol, int max_iter, std::vector<double>& work, std::vector<int>& iwork,
         bool residual_given, SolveStats* stats) {
  const int n = static_cast<int>(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* col = A.innerIndexPtr();
  const T* val = A.valuePtr();
  const int max_threads = omp_get_max_threads();
  // work: the residual, direction and product vectors, then two buffers of per-thread partials
  // (2 K each), used in turn, so that one barrier per reduction suffices; for IC also z, the
  // factor's values (one per stored entry of A) and a zeroed scatter array.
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
  // Per thread: the partials in Deflation::copies copies, the coarse solution, a work vector.
  const std::size_t coarse_block = (Deflation::copies + 2) * coarse_len;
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
    // do not wait on each other's additions (no difference measured on the 2e4-unknown dam
    // break, 2026-12-16; the copies cost 4 coarse vectors a thread).
    double* coarse_part =
        dfl ? dfl->scratch.data() + coarse_block * static_cast<std::size_t>(t) : nullptr;
    double* y = dfl ? coarse_part + Deflation::copies * coarse_len : nullptr;
    const int* group = dfl ? dfl->group.data() : nullptr;
    const auto zero_coarse_part = [&] {
      std::fill(coarse_part, coarse_part + Deflation::copies * coarse_len, 0.0);
    };
    const auto part_of_row = [&](int i) {
      return coarse_part + static_cast<std::size_t>(i % Deflation::copies) * coarse_len;
    };
    // Adds row i's share of (A Z)^T v, for v_i = vi.
    const Deflation::ThreadPart* my_az = dfl ? &dfl->az_part_of_row(lo) : nullptr;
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
          for (int copy = 0; copy < Deflation::copies; ++copy)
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
    // r = b - A x (unless given: the first len entries of work), p = z = M^-1 r; partials of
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

  template <typename T>
  void setup(const CsrMatrix<T>& A) {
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
    // hypre takes double values: a copy for the call (AMG holds its own copy of A anyway)
    const std::vector<double> values(A.valuePtr(), A.valuePtr() + A.nonZeros());
    HYPRE_IJMatrixSetValues(A_, n_, sizes.data(), rows_.data(), A.innerIndexPtr(), values.data());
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
  if (precision_ != stored_) {  // the matrix of the other precision is freed
    As_ = CsrMatrix<float>();
    Ad_ = CsrMatrix<double>();
    stored_ = precision_;
  }
  const int n = static_cast<int>(sizes.size());
  long nnz = 0;
  for (int s : sizes) nnz += s;
  // The entries are refilled by the caller, so a matrix that must grow is freed before the new
  // one is allocated (Eigen's growth copies, holding both: at 1e6 particles 350 bytes a particle),
  // with 5% to spare so that the slow growth of the neighbour counts does not reallocate each step.
  const auto allocate = [&](auto& A) {
    if (nnz > A.data().allocatedSize()) {
      A = std::remove_reference_t<decltype(A)>();
      A.resize(n, n);
      A.reserve(nnz + nnz / 20);
    } else {
      A.resize(n, n);
    }
    A.makeCompressed();
    A.resizeNonZeros(nnz);
  };
  if (single())
    allocate(As_);
  else
    allocate(Ad_);
  int* out = outer();
  out[0] = 0;
  for (int r = 0; r < n; ++r) out[r + 1] = out[r] + sizes[static_cast<std::size_t>(r)];
}

bool SpdSystem::finite(int r) const {
  return with_matrix([&](const auto& A) {
    const auto* val = A.valuePtr();
    const int k0 = r < 0 ? 0 : outer()[r], k1 = r < 0 ? outer()[rows()] : outer()[r + 1];
    // |v| <= max is false for an infinity and for a NaN; without a branch the loop vectorises
    // (with `ok && isfinite(v)` it took about half a product's time, before every solve).
    using T = std::decay_t<decltype(*val)>;
    int ok = 1;
#pragma omp parallel for schedule(static) reduction(& : ok) if (r < 0)
    for (int k = k0; k < k1; ++k) ok &= std::abs(val[k]) <= std::numeric_limits<T>::max();
    return ok != 0;
  });
}

CsrMatrix<double> SpdSystem::matrix_in_double() const {
  return with_matrix([](const auto& A) { return CsrMatrix<double>(A.template cast<double>()); });
}

std::vector<int>& SpdSystem::coarse_group_of_row() {
  if (!deflation_) deflation_ = std::make_unique<Deflation>();
  return deflation_->group;
}

void SpdSystem::set_coarse_groups(int groups, int dimension, CoarseBuild build) {
  coarse_build_ = build;
  if (groups == 0) {
    if (deflation_) deflation_->pending = false;
    return;
  }
  if (!deflation_ || deflation_->group.size() != static_cast<std::size_t>(rows()))
    throw std::invalid_argument("set_coarse_groups: one group per row of the matrix");
  deflation_->groups = groups;
  deflation_->slots = dimension == 3 ? 27 : dimension == 2 ? 9 : 3;
  deflation_->pending = true;
}

void SpdSystem::prepare(Preconditioner pc) {
  // auto: Jacobi when deflated (the coarse space does what AMG's levels would, at a fraction of
  // the setup), else AMG above amg_threshold unknowns.
  const bool deflation_set = deflation_ && deflation_->pending;
  if (pc == Preconditioner::automatic)
    pc = rows() > amg_threshold && !deflation_set ? Preconditioner::amg : Preconditioner::jacobi;
  prepared_ = pc;
  // The coarse space is built for this matrix (A Z and the factor of Z^T A Z) when the groups
  // were set for it, by the first solve that does not already start converged; hypre's AMG has
  // its own coarse levels.
  deflate_ = pc != Preconditioner::amg && deflation_set;
  deflation_built_ = false;
  if (deflation_) deflation_->pending = false;
  if (pc == Preconditioner::jacobi) {
    with_matrix([&](const auto& A) {
      const int n = static_cast<int>(A.rows());
      inverse_diagonal_.resize(n);
      const int* outer = A.outerIndexPtr();
      const int* col = A.innerIndexPtr();
      const auto* val = A.valuePtr();
#pragma omp parallel for schedule(static)
      for (int i = 0; i < n; ++i) {
        double d = 0.0;
        for (int k = outer[i]; k < outer[i + 1]; ++k)
          if (col[k] == i) d = val[k];
        inverse_diagonal_[i] = d != 0.0 ? 1.0 / d : 1.0;
      }
    });
  } else if (pc == Preconditioner::ichol) {
    // factorised inside the solve, block by block, by the thread that applies it
  } else {
    if (!amg_) amg_ = std::make_unique<AmgSolver>();
    with_matrix([&](const auto& A) { amg_->setup(A); });
  }
}

template <int K>
Deflation* SpdSystem::deflation_for(const double* b, const double* x, double tolerance,
                                    bool& residual_given) {
  residual_given = false;
  if (!deflate_) return nullptr;
  if (deflation_built_) return deflation_.get();
  // A warm start that already meets the tolerance in every column (the viscous prediction of
  // water, step after step) needs no coarse space, which costs about ten products to build.
  // The residual is left at the start of work_, where the CG takes it up instead of computing
  // it again (a product per solve). Beside the check (CoarseBuild::beside_check), the coarse
  // matrix is assembled first, and thread 0 factorises it, serial work of about a product's
  // time on one thread, while the other threads compute the residual.
  const bool beside = coarse_build_ == CoarseBuild::beside_check;
  if (beside) with_matrix([&](const auto& A) { deflation_->assemble(A); });
  const int n = rows();
  const int* outer = this->outer();
  const int* col = inner();
  const auto len = static_cast<std::size_t>(K) * static_cast<std::size_t>(n);
  if (work_.size() < len) work_.resize(len);
  double* r = work_.data();
  residual_given = true;
  // Partial sums per thread, added in thread order: the same decision on every run.
  std::vector<std::array<double, 2 * K>> part(static_cast<std::size_t>(omp_get_max_threads()));
  std::exception_ptr failure;
  with_matrix([&](const auto& A) {
    const auto* val = A.valuePtr();
#pragma omp parallel
    {
      const int t = omp_get_thread_num(), nt = omp_get_num_threads();
      if (beside && t == 0) {
        try {
          deflation_->factorize();
        } catch (...) {
          failure = std::current_exception();
        }
      }
      // The threads that share the rows: all, or all but the factorising one (one thread alone
      // does both, one after the other).
      const int first = beside && nt > 1 ? 1 : 0;
      std::array<double, 2 * K> sums{};
      if (t >= first) {
        const auto [lo, hi] = rows_of_thread(outer, n, t - first, nt - first);
        for (int i = lo; i < hi; ++i) {
          const auto ax = row_dot<K>(val, col, outer[i], outer[i + 1], x);
          for (int c = 0; c < K; ++c) {
            const double ri = b[i * K + c] - ax[c];
            r[i * K + c] = ri;
            sums[c] += ri * ri;
            sums[K + c] += b[i * K + c] * b[i * K + c];
          }
        }
      }
      part[static_cast<std::size_t>(t)] = sums;
    }
  });
  if (failure) std::rethrow_exception(failure);
  std::array<double, K> rr{}, bb{};
  for (const auto& sums : part)
    for (int c = 0; c < K; ++c) {
      rr[c] += sums[c];
      bb[c] += sums[K + c];
    }
  bool converged = true;
  for (int c = 0; c < K; ++c)
    converged = converged && bb[c] > 0.0 && rr[c] <= tolerance * tolerance * bb[c];
  if (converged) return nullptr;
  if (!beside) {
    with_matrix([&](const auto& A) { deflation_->assemble(A); });
    deflation_->factorize();
  }
  deflation_built_ = true;
  return deflation_.get();
}

SolveStats SpdSystem::solve_prepared(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                                     int max_iter) {
  SolveStats st;
  if (rows() == 0) return st;
  if (b.norm() == 0.0) {
    x.setZero();
    return st;
  }
  if (prepared_ == Preconditioner::amg) return amg_->solve(b, x, tolerance, max_iter);
  bool residual_given = false;
  Deflation* dfl = deflation_for<1>(b.data(), x.data(), tolerance, residual_given);
  with_matrix([&](const auto& A) {
    using T = typename std::decay_t<decltype(A)>::Scalar;
    (prepared_ == Preconditioner::ichol ? pcg<1, true, T>
                                        : pcg<1, false, T>)(A, inverse_diagonal_.data(), dfl,
                                                            b.data(), x.data(), tolerance, max_iter,
                                                            work_, iwork_, residual_given, &st);
  });
  return st;
}

template <int K>
std::array<SolveStats, K> SpdSystem::solve_prepared_interleaved(const std::vector<double>& b,
                                                                std::vector<double>& x,
                                                                double tolerance, int max_iter) {
  std::array<SolveStats, K> st{};
  const auto n = static_cast<std::size_t>(rows());
  if (n == 0) return st;
  if (prepared_ != Preconditioner::amg) {
    bool residual_given = false;
    Deflation* dfl = deflation_for<K>(b.data(), x.data(), tolerance, residual_given);
    with_matrix([&](const auto& A) {
      using T = typename std::decay_t<decltype(A)>::Scalar;
      (prepared_ == Preconditioner::ichol
           ? pcg<K, true, T>
           : pcg<K, false, T>)(A, inverse_diagonal_.data(), dfl, b.data(), x.data(), tolerance,
                               max_iter, work_, iwork_, residual_given, st.data());
    });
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
