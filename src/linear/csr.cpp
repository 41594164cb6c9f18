#include "linear/csr.hpp"

#include <cmath>
#include <limits>
#include <type_traits>

namespace granmps {

void CsrRows::set_row_sizes(const std::vector<int>& sizes, int columns) {
  // Eigen 3.4's assignment of an empty matrix keeps the storage; a swap with one frees it.
  const auto release = [](auto& A) { std::remove_reference_t<decltype(A)>().swap(A); };
  if (precision_ != stored_) {  // the matrix of the other precision is freed
    release(As_);
    release(Ad_);
    stored_ = precision_;
  }
  const int n = static_cast<int>(sizes.size());
  const int m = columns < 0 ? n : columns;
  long nnz = 0;
  for (int s : sizes) nnz += s;
  // The entries are refilled by the caller, so a matrix that must grow is freed before the new
  // one is allocated (Eigen's growth copies, holding both; a block freed below later allocations
  // stays resident as a hole in the heap). The viscous system and the PPE share this storage and
  // the PPE's rows hold some 10-15% more entries (its wall rows), so a new matrix has 25% to
  // spare: the first step's PPE, and the slow growth of the neighbour counts, fit in it. Pages
  // of the spare that no row reaches are never touched and cost no resident memory.
  const auto allocate = [&](auto& A) {
    if (nnz > A.data().allocatedSize()) {
      release(A);
      A.resize(n, m);
      A.reserve(nnz + nnz / 4);
    } else {
      A.resize(n, m);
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

bool CsrRows::finite(int r) const {
  return with_matrix([&](const auto& A) {
    const auto* val = A.valuePtr();
    const int k0 = r < 0 ? 0 : outer()[r], k1 = r < 0 ? outer()[rows()] : outer()[r + 1];
    // |v| <= max is false for an infinity and for a NaN; without a branch the loop vectorises.
    using T = std::decay_t<decltype(*val)>;
    int ok = 1;
#pragma omp parallel for schedule(static) reduction(& : ok) if (r < 0)
    for (int k = k0; k < k1; ++k) ok &= std::abs(val[k]) <= std::numeric_limits<T>::max();
    return ok != 0;
  });
}

CsrMatrix<double> CsrRows::matrix_in_double() const {
  return with_matrix([](const auto& A) { return CsrMatrix<double>(A.template cast<double>()); });
}

}  // namespace granmps
