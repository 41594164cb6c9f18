// Loops over the rows of a CSR matrix shared by the CG, its preconditioners and the deflation
// (internal to src/linear/).
#pragma once
#include <algorithm>
#include <array>
#include <type_traits>
#include <utility>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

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

#if defined(__AVX2__) && defined(__FMA__)
// Four consecutive matrix entries, widened to double.
template <typename T>
__m256d load4(const T* a) {
  if constexpr (std::is_same_v<T, float>)
    return _mm256_cvtps_pd(_mm_loadu_ps(a));
  else
    return _mm256_loadu_pd(a);
}
// The first K lanes of v into part.
template <int K>
void store_lanes(__m256d v, std::array<double, K>& part) {
  alignas(32) double lanes[4];
  _mm256_store_pd(lanes, v);
  for (int c = 0; c < K; ++c) part[c] = lanes[c];
}
#endif

// sum_k a[k] v[col[k]] over k0 <= k < k1 for K interleaved columns of v, in four interleaved
// parts: a row's multiply-adds then form four short dependency chains instead of one long one
// (the triangular solves are a recurrence from row to row, and wait on each row's sum). With
// AVX2 the parts are vectors: for K = 1 (the PPE) the four parts are the lanes of one vector,
// four entries widened by one instruction; for K = 3 (the 3D viscous solve's components) each
// part is a vector of the three values of an entry's column. The same multiply-adds, lane by
// lane, so the same sums bit for bit, in fewer instructions (docs/performance.md).
template <int K, typename T>
std::array<double, K> row_dot(const T* a, const int* col, int k0, int k1, const double* v) {
  std::array<std::array<double, K>, 4> part{};
  int k = k0;
#if defined(__AVX2__) && defined(__FMA__)
  if constexpr (K == 1) {
    __m256d acc = _mm256_setzero_pd();
    for (; k + 3 < k1; k += 4) {
      const __m256d x = _mm256_setr_pd(v[col[k]], v[col[k + 1]], v[col[k + 2]], v[col[k + 3]]);
      acc = _mm256_fmadd_pd(load4(a + k), x, acc);
    }
    std::array<double, 4> lanes;
    store_lanes<4>(acc, lanes);
    for (int h = 0; h < 4; ++h) part[h][0] = lanes[h];
  } else if constexpr (K == 3) {
    // The fourth lane masked off: read as zero, never past the end of v.
    const __m256i mask = _mm256_setr_epi64x(-1, -1, -1, 0);
    __m256d acc[4] = {_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd(),
                      _mm256_setzero_pd()};
    for (; k + 3 < k1; k += 4)
      for (int h = 0; h < 4; ++h)
        acc[h] = _mm256_fmadd_pd(_mm256_set1_pd(static_cast<double>(a[k + h])),
                                 _mm256_maskload_pd(v + col[k + h] * K, mask), acc[h]);
    for (int h = 0; h < 4; ++h) store_lanes<K>(acc[h], part[h]);
  }
#endif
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
