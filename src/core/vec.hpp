// Small fixed-size vectors and matrices templated on the dimension. Plain aggregates so that
// particle fields are flat arrays of doubles that vectorise and copy with memcpy.
#pragma once
#include <cmath>
#include <cstddef>

namespace granmps {

template <int D>
struct Vec {
  double v[D];

  static constexpr Vec zero() {
    Vec r{};
    for (int a = 0; a < D; ++a) r.v[a] = 0.0;
    return r;
  }
  constexpr double& operator[](int a) { return v[a]; }
  constexpr double operator[](int a) const { return v[a]; }
  constexpr Vec& operator+=(const Vec& o) {
    for (int a = 0; a < D; ++a) v[a] += o.v[a];
    return *this;
  }
  constexpr Vec& operator-=(const Vec& o) {
    for (int a = 0; a < D; ++a) v[a] -= o.v[a];
    return *this;
  }
  constexpr Vec& operator*=(double s) {
    for (int a = 0; a < D; ++a) v[a] *= s;
    return *this;
  }
};

template <int D>
constexpr Vec<D> operator+(Vec<D> a, const Vec<D>& b) {
  return a += b;
}
template <int D>
constexpr Vec<D> operator-(Vec<D> a, const Vec<D>& b) {
  return a -= b;
}
template <int D>
constexpr Vec<D> operator*(double s, Vec<D> a) {
  return a *= s;
}
template <int D>
constexpr Vec<D> operator*(Vec<D> a, double s) {
  return a *= s;
}
template <int D>
constexpr double dot(const Vec<D>& a, const Vec<D>& b) {
  double s = 0.0;
  for (int k = 0; k < D; ++k) s += a.v[k] * b.v[k];
  return s;
}
template <int D>
constexpr double norm2(const Vec<D>& a) {
  return dot(a, a);
}
template <int D>
inline double norm(const Vec<D>& a) {
  return std::sqrt(dot(a, a));
}

// Row-major D x D matrix (velocity gradient, corrective matrix, strain rate).
template <int D>
struct Mat {
  double m[D][D];

  static constexpr Mat zero() {
    Mat r{};
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b) r.m[a][b] = 0.0;
    return r;
  }
  static constexpr Mat identity() {
    Mat r = zero();
    for (int a = 0; a < D; ++a) r.m[a][a] = 1.0;
    return r;
  }
  constexpr double& operator()(int a, int b) { return m[a][b]; }
  constexpr double operator()(int a, int b) const { return m[a][b]; }
};

// Outer product a (x) b scaled by s, accumulated into M.
template <int D>
constexpr void add_outer(Mat<D>& M, const Vec<D>& a, const Vec<D>& b, double s) {
  for (int p = 0; p < D; ++p)
    for (int q = 0; q < D; ++q) M.m[p][q] += s * a.v[p] * b.v[q];
}

template <int D>
constexpr void scale(Mat<D>& M, double s) {
  for (int p = 0; p < D; ++p)
    for (int q = 0; q < D; ++q) M.m[p][q] *= s;
}

template <int D>
constexpr Mat<D> matmul(const Mat<D>& A, const Mat<D>& B) {
  Mat<D> C = Mat<D>::zero();
  for (int p = 0; p < D; ++p)
    for (int k = 0; k < D; ++k)
      for (int q = 0; q < D; ++q) C.m[p][q] += A.m[p][k] * B.m[k][q];
  return C;
}

// Inverse of a small matrix; returns false (and leaves out untouched) if it is near singular.
template <int D>
bool invert(const Mat<D>& A, Mat<D>& out);

template <>
inline bool invert<2>(const Mat<2>& A, Mat<2>& out) {
  const double det = A.m[0][0] * A.m[1][1] - A.m[0][1] * A.m[1][0];
  const double scale = std::abs(A.m[0][0]) + std::abs(A.m[1][1]);
  if (!(std::abs(det) > 1e-8 * scale * scale)) return false;
  const double inv = 1.0 / det;
  out.m[0][0] = A.m[1][1] * inv;
  out.m[0][1] = -A.m[0][1] * inv;
  out.m[1][0] = -A.m[1][0] * inv;
  out.m[1][1] = A.m[0][0] * inv;
  return true;
}

template <>
inline bool invert<3>(const Mat<3>& A, Mat<3>& out) {
  const auto& m = A.m;
  const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
  const double scale = std::abs(m[0][0]) + std::abs(m[1][1]) + std::abs(m[2][2]);
  if (!(std::abs(det) > 1e-8 * scale * scale * scale)) return false;
  const double inv = 1.0 / det;
  out.m[0][0] = c00 * inv;
  out.m[1][0] = c01 * inv;
  out.m[2][0] = c02 * inv;
  out.m[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv;
  out.m[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv;
  out.m[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv;
  out.m[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv;
  out.m[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv;
  out.m[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv;
  return true;
}

// Inverse of a symmetric positive semi-definite moment matrix, refused (false) when it is poorly
// conditioned: det / (trace/D)^D, the D-th power of the ratio of the geometric to the arithmetic
// mean of the eigenvalues, below min_shape. A particle whose neighbours lie nearly on a line (a
// jet, a splash) then falls back to the plain operator instead of an inverse that amplifies noise.
template <int D>
bool invert_moment(const Mat<D>& A, Mat<D>& out, double min_shape = 0.3) {
  double trace = 0.0;
  for (int a = 0; a < D; ++a) trace += A.m[a][a];
  if (!(trace > 0.0)) return false;
  double det;
  if constexpr (D == 2) {
    det = A.m[0][0] * A.m[1][1] - A.m[0][1] * A.m[1][0];
  } else {
    const auto& m = A.m;
    det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
          m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
          m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  }
  double mean = trace / D, mean_pow = 1.0;
  for (int a = 0; a < D; ++a) mean_pow *= mean;
  if (!(det >= min_shape * mean_pow)) return false;
  return invert(A, out);
}

}  // namespace granmps
