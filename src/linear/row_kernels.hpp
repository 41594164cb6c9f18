// Loops over the rows of a CSR matrix shared by the CG, its preconditioners and the deflation
// (internal to src/linear/).
#pragma once
#include <algorithm>
#include <array>
#include <utility>

namespace granmps::linear_detail {

// Rows [lo, hi) of thread t of nt: equal shares of the stored entries (wall and surface rows are
// short), fixed for a matrix and a thread count.
inline std::pair<int, int> rows_of_thread(const int* outer, int n, int t, int nt) {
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

}  // namespace granmps::linear_detail
