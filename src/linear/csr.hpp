// Storage and precision of the linear systems: the rows of a sparse matrix in CSR, their entries
// in single or double precision, written row by row by the assembly (docs/method.md, Linear
// solves).
#pragma once
#include <Eigen/SparseCore>
#include <vector>

#include "linear/options.hpp"

namespace granmps {

// The matrices' entries are stored in single or double precision (MatrixPrecision); the vectors,
// the preconditioners and every sum are double. Single precision stores an entry in 8 bytes
// instead of 12, which the assembly writes and every product of the CG reads. Rounding perturbs
// the MPS weights by 6e-8 of themselves, far below the solve's tolerance (1e-6); what the CG
// solves is the stored matrix. But the rounding is not mirror-exact: two weights that differ in
// their last double bit round to floats 6e-8 apart, now and then, and a symmetric collapse, whose
// symmetric state is unstable, then breaks its symmetry, where double precision keeps it.
template <typename T>
using CsrMatrix = Eigen::SparseMatrix<T, Eigen::RowMajor, int>;

// The stored values of one row, in the system's precision.
class RowValues {
 public:
  RowValues(float* single, double* dbl) : single_(single), double_(dbl) {}
  void set(int k, double v) const {
    if (single_)
      single_[k] = static_cast<float>(v);
    else
      double_[k] = v;
  }

 private:
  float* single_;
  double* double_;
};

// The rows of a square sparse matrix in CSR, in the precision chosen. Row r's entries are written
// by the caller after set_row_sizes, in ascending column order (rows in parallel).
class CsrRows {
 public:
  // The precision of the entries from the next set_row_sizes on (single by default).
  void set_precision(MatrixPrecision p) { precision_ = p; }
  // Allocates the rows with the given number of stored entries each (diagonal included), of a
  // matrix with `columns` columns (-1: square; more where the rows are a process's block of a
  // distributed system, their columns numbered globally).
  void set_row_sizes(const std::vector<int>& sizes, int columns = -1);
  int* columns(int row) { return inner() + outer()[row]; }
  RowValues values(int row) {
    return single() ? RowValues(As_.valuePtr() + outer()[row], nullptr)
                    : RowValues(nullptr, Ad_.valuePtr() + outer()[row]);
  }
  int rows() const { return static_cast<int>(single() ? As_.rows() : Ad_.rows()); }
  // The pattern: where each row starts (rows() + 1 offsets) and the entries' columns.
  const int* outer() const { return single() ? As_.outerIndexPtr() : Ad_.outerIndexPtr(); }
  const int* inner() const { return single() ? As_.innerIndexPtr() : Ad_.innerIndexPtr(); }
  int* outer() { return single() ? As_.outerIndexPtr() : Ad_.outerIndexPtr(); }
  int* inner() { return single() ? As_.innerIndexPtr() : Ad_.innerIndexPtr(); }
  // Whether row r's stored entries (every row's: r < 0) are finite.
  bool finite(int r = -1) const;
  // The stored matrix, widened to double (for checks).
  CsrMatrix<double> matrix_in_double() const;

 protected:
  bool single() const { return stored_ == MatrixPrecision::single; }
  // Calls f with the stored matrix.
  template <typename F>
  decltype(auto) with_matrix(F&& f) const {
    return single() ? f(As_) : f(Ad_);
  }

 private:
  MatrixPrecision precision_ = MatrixPrecision::single;  // for the next set_row_sizes
  MatrixPrecision stored_ = MatrixPrecision::single;     // of the matrix held
  CsrMatrix<float> As_;
  CsrMatrix<double> Ad_;
};

}  // namespace granmps
