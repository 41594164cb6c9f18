// The coarse space of deflated CG: the groups of rows, A Z, and the factor of E = Z^T A Z that
// the CG's threads apply themselves (internal to src/linear/; docs/method.md, Linear solves).
#pragma once
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

#include "linear/csr.hpp"
#include "linear/deflation.hpp"
#include "linear/row_kernels.hpp"

namespace granmps {

// The coarse space of deflated CG (linear/deflation.hpp): the columns of Z are the indicator
// vectors of groups of rows.
struct CoarseSpace {
  int groups = 0;
  int slots = 27;          // coupled groups per group at most: 3^D (adjacent cells)
  std::vector<int> group;  // of each row

  // Takes the request up for the matrix as it is (its groups and slots): a pending deflation.
  PreparedDeflation prepare(const CoarseRequest& request);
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
  // contiguous copy would cost 12 bytes an entry more at its peak.
  struct alignas(64) ThreadPart {
    int first_row = 0, end_row = 0, base = 0;
    std::vector<int> az_group, e_col;
    std::vector<double> az_val, e_val;
    std::vector<int> slot_of_group;  // assemble()'s work: where a group's sum is in its row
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
  // factorisation, see PreparedDeflation::start).
  template <typename T>
  void assemble(const CsrMatrix<T>& A);
  // E's factor, from E's ordering and symbolic factor where its pattern has not changed. Serial.
  void factorize();
  // E from the threads' partial sums that assemble() left in their slots.
  void gather_e();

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
      const auto sum = linear_detail::row_dot<K>(l_val, l_row, l_outer[j] + 1, l_outer[j + 1], t);
      for (int c = 0; c < K; ++c)
        t[j * K + c] = (t[j * K + c] - sum[c]) * l_inv_diag[static_cast<std::size_t>(j)];
    }
    for (int g = 0; g < m; ++g)
      for (int c = 0; c < K; ++c) y[g * K + c] = t[perm[g] * K + c];
  }
};

}  // namespace granmps
