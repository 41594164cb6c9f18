// The MPS kernel and its lattice reference values (Koshizuka & Oka 1996; the specification
// that docs/method.md names).
#pragma once
#include <cmath>

namespace granmps {

// w(r) = re/r - 1 for 0 < r < re, else 0.
inline double kernel_weight(double r, double re) {
  return (r > 0.0 && r < re) ? re / r - 1.0 : 0.0;
}

// An operator's radius with the values of a perfect lattice of spacing l0 at that radius.
struct KernelRadius {
  double re = 0.0;      // m
  double n0 = 0.0;      // reference number density (dimensionless)
  double lambda = 0.0;  // Laplacian coefficient, m^2
  int lattice_neighbors = 0;
  // Over a flat wall of lattice particles, the Laplacian's wall pairs of one column of particles
  // add up to 2d/(lambda n0) sum r w = wall_pair_sum (in spacings): Coulomb friction divides
  // the wall's shear stress among the column's particles by their share of it.
  double wall_pair_sum = 0.0;
};

// n0, lambda and the neighbour count from the square (D = 2) or cubic (D = 3) lattice.
KernelRadius lattice_reference(int dimension, double re_over_l0, double l0);

}  // namespace granmps
