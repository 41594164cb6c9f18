// |gamma| from the MPS velocity gradient (issue #3): simple shear u_x = s y must give |gamma| = s
// at interior particles, with and without the corrective matrix. One open MPS code uses
// sqrt(0.5 D:D), half of this, which halves I (docs/method.md, Rheology).
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "mps/operators.hpp"

namespace granmps {
namespace {

struct Lattice {
  ParticleSet<2> ps;
  NeighborList<2> list;
  Box<2> box;
  int n = 30;
  double l0 = 0.01;
};

void build_lattice(Lattice& L, double jitter) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  for (int j = 0; j < L.n; ++j)
    for (int i = 0; i < L.n; ++i)
      L.ps.add({{(i + 0.5) * L.l0 + u(rng) * L.l0, (j + 0.5) * L.l0 + u(rng) * L.l0}}, Kind::fluid);
  L.box.lo = {{-L.l0, -L.l0}};
  L.box.hi = {{(L.n + 1) * L.l0, (L.n + 1) * L.l0}};
  L.list.build(L.ps, L.box, 3.2 * L.l0, false);
}

double max_error(Lattice& L, double s, bool corrected) {
  const KernelRadius kr = lattice_reference(2, 2.1, L.l0);
  auto& u = L.ps.velocity();
  const auto& x = L.ps.position();
  for (std::size_t i = 0; i < L.ps.size(); ++i) u[i] = {{s * x[i][1], 0.0}};
  const Neighborhood<2> nb{L.list, x};
  double worst = 0.0;
  for (std::size_t i = 0; i < L.ps.size(); ++i) {
    const double margin = 4 * L.l0;  // interior: the full stencil fits
    if (x[i][0] < margin || x[i][1] < margin || x[i][0] > L.n * L.l0 - margin ||
        x[i][1] > L.n * L.l0 - margin)
      continue;
    const double rate = shear_rate(velocity_gradient(nb, i, kr, u, corrected, all_neighbors));
    worst = std::max(worst, std::abs(rate - s) / s);
  }
  return worst;
}

TEST(ShearRate, SimpleShearOnLatticeGivesS) {
  Lattice L;
  build_lattice(L, 0.0);
  // Exact to round-off on a lattice: the MPS gradient is exact for linear fields there.
  EXPECT_LT(max_error(L, 3.7, false), 1e-10);
  EXPECT_LT(max_error(L, 3.7, true), 1e-10);
}

TEST(ShearRate, SimpleShearOnDisorderedParticlesWithCorrection) {
  Lattice L;
  build_lattice(L, 0.2);
  // The corrective matrix keeps it exact for linear fields on disordered particles.
  EXPECT_LT(max_error(L, 3.7, true), 1e-10);
}

// Shear u_x = s y over a no-slip wall whose face is y = 0 (four rows of wall particles at rest
// below, at y = -l0/2 ... -7 l0/2): the rows next to the wall must read s, as the viscous term's
// mirrored wall velocity 2 u_w - u_i implies. Read with the wall at rest instead (u = 0 at the
// wall particles' centres), the first row gets 0.75 s (computed on this lattice).
TEST(ShearRate, RowsNextToANoSlipWallReadTheShearOfTheFace) {
  const double l0 = 0.01, s = 3.7;
  const int nx = 30;
  ParticleSet<2> ps;
  for (int j = -4; j < 10; ++j)
    for (int i = 0; i < nx; ++i) {
      const std::size_t k =
          ps.add({{(i + 0.5) * l0, (j + 0.5) * l0}}, j < 0 ? Kind::wall : Kind::fluid);
      ps.velocity()[k] = {{j < 0 ? 0.0 : s * (j + 0.5) * l0, 0.0}};
    }
  NeighborList<2> list;
  Box<2> box;
  box.lo = {{-l0, -5 * l0}};
  box.hi = {{(nx + 1) * l0, 11 * l0}};
  list.build(ps, box, 3.2 * l0, false);
  const KernelRadius kr = lattice_reference(2, 2.1, l0);
  const Neighborhood<2> nb{list, ps.position()};
  const auto wall = [&](std::size_t j) { return !is_fluid(ps.kind()[j]); };
  for (int row = 0; row < 3; ++row) {
    const std::size_t i = static_cast<std::size_t>((4 + row) * nx + nx / 2);  // mid-span
    const double mirrored =
        shear_rate(velocity_gradient(nb, i, kr, ps.velocity(), true, all_neighbors, wall));
    const double at_rest =
        shear_rate(velocity_gradient(nb, i, kr, ps.velocity(), true, all_neighbors));
    std::printf("  row %d above the face: |gamma|/s = %.4f mirrored, %.4f with the wall at rest\n",
                row, mirrored / s, at_rest / s);
    // The mirror is exact for the wall particle straight below (its image is the particle
    // itself), not for those further off: 0.992 s on the first row, 1.008 s on the second
    // (computed); 2% bounds that.
    EXPECT_NEAR(mirrored / s, 1.0, 0.02);
  }
}

TEST(ShearRate, InvariantIsNotHalved) {
  // gamma = [[0, s], [s, 0]] for G = [[0, s], [0, 0]]: sqrt(0.5 * 2 s^2) = s, not s/2.
  Mat<2> G = Mat<2>::zero();
  G(0, 1) = 2.0;
  EXPECT_DOUBLE_EQ(shear_rate(G), 2.0);
}

}  // namespace
}  // namespace granmps
