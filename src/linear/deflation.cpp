#include "linear/deflation.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <exception>
#include <stdexcept>

#include "linear/coarse_space.hpp"
#include "linear/row_kernels.hpp"

namespace granmps {

using linear_detail::row_dot;
using linear_detail::rows_of_thread;

template <typename T>
void CoarseSpace::assemble(const CsrMatrix<T>& A) {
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
    // Where each group's sum sits in g and v for the row at hand (-1: not yet in the row), so
    // that a group is found without a search (in 3D a row meets some ten groups, and the
    // search's exit was mispredicted at most changes of group).
    tp.slot_of_group.assign(static_cast<std::size_t>(groups), -1);
    int* slot_of = tp.slot_of_group.data();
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
          e = slot_of[h];
          if (e < 0) {
            if (c == slots) {
              overflow = true;
              break;
            }
            e = slot_of[h] = c;
            g[c] = h;
            v[c++] = 0.0;
          }
        }
        run += val[k];
      }
      if (c > 0 && !overflow) v[e] += run;
      for (int f = 0; f < c; ++f) slot_of[g[f]] = -1;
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
  gather_e();
}

void CoarseSpace::gather_e() {
  const auto slot_len = static_cast<std::size_t>(groups) * static_cast<std::size_t>(slots);
  // The threads' slots added in thread order into thread 0's, then each column sorted.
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
void CoarseSpace::factorize() {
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

template void CoarseSpace::assemble<float>(const CsrMatrix<float>&);
template void CoarseSpace::assemble<double>(const CsrMatrix<double>&);

PreparedDeflation CoarseSpace::prepare(const CoarseRequest& request) {
  groups = request.groups;
  slots = request.slots;
  return PreparedDeflation(*this, request.build);
}

template <int K, typename T>
CgStart PreparedDeflation::start(const CsrMatrix<T>& A, const double* b, const double* x,
                                 double tolerance, std::vector<double>& work) {
  if (state_ == State::off) return {};
  if (state_ == State::built) return {space_, false};
  // A warm start that already meets the tolerance in every column (the viscous prediction of
  // water, step after step) needs no coarse space, which costs several products to build.
  // The residual is left in r, where the CG takes it up instead of computing it again (a
  // product per solve). Beside the check (CoarseBuild::beside_check), the coarse matrix is
  // assembled first, and thread 0 factorises it (serial work) while the other threads compute
  // the residual.
  const bool beside = build_ == CoarseBuild::beside_check;
  if (beside) space_->assemble(A);
  const int n = static_cast<int>(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* col = A.innerIndexPtr();
  const auto len = static_cast<std::size_t>(K) * static_cast<std::size_t>(n);
  if (work.size() < len) work.resize(len);
  double* r = work.data();
  // Partial sums per thread, added in thread order: the same decision on every run.
  std::vector<std::array<double, 2 * K>> part(static_cast<std::size_t>(omp_get_max_threads()));
  std::exception_ptr failure;
  {
    const T* val = A.valuePtr();
#pragma omp parallel
    {
      const int t = omp_get_thread_num(), nt = omp_get_num_threads();
      if (beside && t == 0) {
        try {
          space_->factorize();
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
  }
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
  if (converged) return {nullptr, true};
  if (!beside) {
    space_->assemble(A);
    space_->factorize();
  }
  state_ = State::built;
  return {space_, true};
}

#define GRANMPS_START(K, T)                                                           \
  template CgStart PreparedDeflation::start<K, T>(const CsrMatrix<T>&, const double*, \
                                                  const double*, double, std::vector<double>&);
GRANMPS_START(1, float)
GRANMPS_START(2, float)
GRANMPS_START(3, float)
GRANMPS_START(1, double)
GRANMPS_START(2, double)
GRANMPS_START(3, double)
#undef GRANMPS_START

}  // namespace granmps
