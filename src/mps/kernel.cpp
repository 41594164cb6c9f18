#include "mps/kernel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granmps {

KernelRadius lattice_reference(int dimension, double re_over_l0, double l0) {
  if (dimension != 2 && dimension != 3) throw std::invalid_argument("dimension must be 2 or 3");
  if (!(re_over_l0 > 1.0) || !(re_over_l0 < 16.0))
    throw std::invalid_argument("kernel radius must lie between 1 and 16 spacings");
  if (!(l0 > 0.0) || !std::isfinite(l0))
    throw std::invalid_argument("lattice spacing must be positive and finite");
  const int m = static_cast<int>(std::ceil(re_over_l0));
  double sum_w = 0.0, sum_r2w = 0.0;
  int count = 0;
  const int kmax = dimension == 3 ? m : 0;
  for (int i = -m; i <= m; ++i)
    for (int j = -m; j <= m; ++j)
      for (int k = -kmax; k <= kmax; ++k) {
        if (i == 0 && j == 0 && k == 0) continue;
        const double r = std::sqrt(double(i * i + j * j + k * k));
        const double w = kernel_weight(r, re_over_l0);
        if (w <= 0.0) continue;
        sum_w += w;
        sum_r2w += r * r * w;
        ++count;
      }
  // Particle rows at heights f + 1/2 above a wall face, wall rows at -(q + 1/2) below it.
  double sum_rw = 0.0;
  for (int f = 0; f <= m; ++f)
    for (int q = 0; q <= m; ++q)
      for (int i = -m; i <= m; ++i)
        for (int k = -kmax; k <= kmax; ++k) {
          const double dy = f + q + 1.0;
          const double r = std::sqrt(double(i * i + k * k) + dy * dy);
          sum_rw += r * std::max(kernel_weight(r, re_over_l0), 0.0);
        }
  KernelRadius kr;
  kr.re = re_over_l0 * l0;
  kr.n0 = sum_w;
  kr.lambda = sum_r2w / sum_w * l0 * l0;
  kr.lattice_neighbors = count;
  kr.wall_pair_sum = 2.0 * dimension * sum_rw / sum_r2w;  // 2d/(lambda n0) sum r w, lattice units
  return kr;
}

}  // namespace granmps
