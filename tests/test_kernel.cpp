// Lattice reference values of the MPS kernel (Koshizuka & Oka 1996; the specification
// that docs/method.md names).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "mps/kernel.hpp"

namespace granmps {
namespace tests {
namespace {

// Half a unit in the 4th significant digit of `value`: the specification's table is printed to 4
// significant digits, so a correct lattice sum lies within this of the printed number.
double half_unit_in_4th_digit(double value) {
  const double exponent = std::floor(std::log10(std::abs(value)));
  return 0.5 * std::pow(10.0, exponent - 3.0);
}

struct TableRow {
  int dim;
  double re_over_l0;
  double n0;
  double lambda_over_l0sq;
  int neighbors;  // lattice points with 0 < r < re (counted by hand from the lattice)
};

// The specification's table; neighbour counts: 2D 2.1: 4+4+4, 3.1: 4+4+4+8+4+4 (r = 1, sqrt2, 2,
// sqrt5, sqrt8, 3), 4.0: 44 (r = 4 itself is on the kernel's edge, w = 0); 3D 2.1: 6+12+8+6,
// 3D 3.1: sum of r3(n) for n = 1..9 = 6+12+8+6+24+24+0+12+30.
constexpr TableRow kTable[] = {
    {2, 2.1, 6.540, 1.388, 12}, {2, 3.1, 18.98, 2.448, 28},  {2, 4.0, 35.61, 3.707, 44},
    {3, 2.1, 14.42, 1.702, 32}, {3, 3.1, 54.32, 3.243, 122},
};

TEST(Kernel, WeightFunction) {
  // w(r) = re/r - 1 inside, zero outside and at r = 0 (the specification that docs/method.md
  // names).
  EXPECT_DOUBLE_EQ(kernel_weight(1.0, 2.1), 1.1);
  EXPECT_DOUBLE_EQ(kernel_weight(0.5, 2.0), 3.0);
  EXPECT_EQ(kernel_weight(2.1, 2.1), 0.0);
  EXPECT_EQ(kernel_weight(3.0, 2.1), 0.0);
  EXPECT_EQ(kernel_weight(0.0, 2.1), 0.0);
}

TEST(Kernel, LatticeReferenceMatchesMethodTable) {
  for (const auto& row : kTable) {
    SCOPED_TRACE(::testing::Message() << "dim " << row.dim << " re/l0 " << row.re_over_l0);
    const KernelRadius kr = lattice_reference(row.dim, row.re_over_l0, 1.0);
    // Table printed to 4 significant digits (see half_unit_in_4th_digit).
    EXPECT_NEAR(kr.n0, row.n0, half_unit_in_4th_digit(row.n0));
    EXPECT_NEAR(kr.lambda, row.lambda_over_l0sq, half_unit_in_4th_digit(row.lambda_over_l0sq));
    EXPECT_EQ(kr.lattice_neighbors, row.neighbors);
    EXPECT_DOUBLE_EQ(kr.re, row.re_over_l0);
  }
}

TEST(Kernel, LambdaScalesWithSpacingSquaredAndN0DoesNot) {
  for (const auto& row : kTable) {
    const KernelRadius unit = lattice_reference(row.dim, row.re_over_l0, 1.0);
    for (double l0 : {0.01, 2e-3, 0.37, 5.0}) {
      SCOPED_TRACE(::testing::Message()
                   << "dim " << row.dim << " re/l0 " << row.re_over_l0 << " l0 " << l0);
      const KernelRadius kr = lattice_reference(row.dim, row.re_over_l0, l0);
      // One extra multiplication by l0^2 (or l0) against the unit lattice: a few ulps at most.
      EXPECT_NEAR(kr.lambda / (l0 * l0), unit.lambda, 1e-14 * unit.lambda);
      EXPECT_NEAR(kr.re, row.re_over_l0 * l0, 1e-15 * kr.re);
      // n0 is dimensionless: the lattice sum does not depend on l0 at all, so bit-identical.
      EXPECT_EQ(kr.n0, unit.n0);
      EXPECT_EQ(kr.lattice_neighbors, unit.lattice_neighbors);
    }
  }
}

TEST(Kernel, InvalidDimensionOrRadiusThrows) {
  EXPECT_THROW(lattice_reference(1, 2.1, 0.01), std::invalid_argument);
  EXPECT_THROW(lattice_reference(4, 2.1, 0.01), std::invalid_argument);
  EXPECT_THROW(lattice_reference(0, 2.1, 0.01), std::invalid_argument);
  // re must exceed one spacing, otherwise the lattice has no neighbour and n0 = 0.
  EXPECT_THROW(lattice_reference(2, 1.0, 0.01), std::invalid_argument);
  EXPECT_THROW(lattice_reference(3, 0.5, 0.01), std::invalid_argument);
  EXPECT_THROW(lattice_reference(2, -2.1, 0.01), std::invalid_argument);
  EXPECT_THROW(lattice_reference(2, std::numeric_limits<double>::quiet_NaN(), 0.01),
               std::invalid_argument);
  EXPECT_NO_THROW(lattice_reference(2, 1.01, 0.01));
}

// A zero, negative or NaN spacing would give lambda = 0 and a division by zero in the Laplacian.
TEST(Kernel, InvalidSpacingThrows) {
  EXPECT_THROW(lattice_reference(2, 2.1, 0.0), std::invalid_argument);
  EXPECT_THROW(lattice_reference(2, 2.1, -0.01), std::invalid_argument);
  EXPECT_THROW(lattice_reference(3, 2.1, std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
}

}  // namespace
}  // namespace tests
}  // namespace granmps
