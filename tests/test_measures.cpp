// The front and the surface of analysis/measures.hpp on deposits of known shape (docs/method.md,
// Quantities): the front at a physical thickness h_f lies where the deposit is h_f thick at every
// spacing, which the former 2 l0 threshold did not.
#include <gtest/gtest.h>

#include <cmath>

#include "analysis/measures.hpp"

namespace granmps {
namespace {

// A wedge h(x) = H (1 - x / W) on the floor, filled on the lattice of spacing l0: a site (i + 1/2,
// j + 1/2) l0 is taken if its upper edge lies below h at the site's x. A particle thrown above
// the deposit and one beyond a gap of three empty bins must not count.
CaseInfo wedge(ParticleSet<2>& ps, double l0, double H, double W) {
  for (int i = 0; (i + 0.5) * l0 < W; ++i) {
    const double x = (i + 0.5) * l0, h = H * (1.0 - x / W);
    for (int j = 0; (j + 1) * l0 <= h + 1e-12; ++j) ps.add(Vec<2>{x, (j + 0.5) * l0}, Kind::fluid);
  }
  ps.add(Vec<2>{0.3 * W, H + 6.0 * l0}, Kind::fluid);   // saltating over the deposit
  ps.add(Vec<2>{W + 4.5 * l0, 0.5 * l0}, Kind::fluid);  // detached, beyond three empty bins
  CaseInfo info;
  info.spacing = l0;
  info.domain_x_lo = 0.0;
  info.domain_x_hi = 2.0 * W;
  return info;
}

TEST(Measures, FrontAtAPhysicalThicknessDoesNotMoveWithTheSpacing) {
  const double H = 0.04, W = 0.1;  // m: a wedge 4 cm high at the wall, 10 cm long
  for (const double h_f : {0.0025, 0.008}) {
    const double exact = W * (1.0 - h_f / H);  // where the wedge is h_f thick
    double previous = 0.0;
    for (const double l0 : {0.002, 0.001, 0.0005}) {
      ParticleSet<2> ps;
      CaseInfo info = wedge(ps, l0, H, W);
      info.front_thickness = h_f;
      const FlowMeasures m = measure_flow(ps, info, 1000.0);
      // The lattice's top steps by l0 below h(x), which moves the crossing by up to l0 W / H
      // along x; bins and the interpolation add half a spacing.
      const double tol = l0 * W / H + 0.5 * l0;
      EXPECT_NEAR(m.front, exact, tol) << "h_f = " << h_f << ", l0 = " << l0;
      // The tip: the last attached particle's leading edge; the wedge's last column one spacing
      // high stands l0 W / H short of W.
      EXPECT_LE(m.tip, W + 0.5 * l0);
      EXPECT_GE(m.tip, W - l0 * W / H - l0);
      // The height at the wall ignores the particle above the deposit.
      EXPECT_NEAR(m.height, H, l0 + 1e-12);
      if (previous > 0.0) {
        EXPECT_NEAR(m.front, previous, 2.0 * l0 * W / H + l0) << "h_f = " << h_f;
      }
      previous = m.front;
    }
  }
}

// The surface leaves the saltating particle out and keeps each bin's top; the bins without
// particles have no top.
TEST(Measures, SurfaceIgnoresWhatDoesNotStandOnTheFloor) {
  ParticleSet<2> ps;
  const double l0 = 0.001, H = 0.04, W = 0.1;
  wedge(ps, l0, H, W);
  const SurfaceProfile s = surface_profile(ps, 0.0, 2.0 * W, l0);
  const auto b = static_cast<std::size_t>(0.3 * W / l0);
  EXPECT_LE(s.top[b], H * (1.0 - s.centre(b) / W) + l0);
  EXPECT_GE(s.top[b], H * (1.0 - s.centre(b) / W) - l0);
  EXPECT_EQ(s.count[static_cast<std::size_t>(W / l0) + 2], 0);
}

// 3D between side walls (docs/method.md, Quantities): a wedge whose length falls linearly from W
// at mid-width to W/2 at the walls, of height H at the back wall. The front of the mean surface,
// at mid-width and at the walls must follow the wedge's own lengths there.
TEST(Measures, FrontAcrossTheWidthIsTheMeanStripsFront) {
  const double l0 = 0.002, H = 0.04, W = 0.1, width = 0.04, h_f = 0.0025;
  const int nz = static_cast<int>(std::lround(width / l0));
  ParticleSet<3> ps;
  // The length of strip k: W at the middle, W/2 at the walls.
  const auto length = [&](int k) {
    const double z = (k + 0.5) * l0, off = std::abs(z - 0.5 * width) / (0.5 * width);
    return W * (1.0 - 0.5 * off);
  };
  for (int k = 0; k < nz; ++k)
    for (int i = 0; (i + 0.5) * l0 < length(k); ++i) {
      const double x = (i + 0.5) * l0, h = H * (1.0 - x / length(k));
      for (int j = 0; (j + 1) * l0 <= h + 1e-12; ++j)
        ps.add(Vec<3>{x, (j + 0.5) * l0, (k + 0.5) * l0}, Kind::fluid);
    }
  CaseInfo info;
  info.spacing = l0;
  info.domain_x_hi = 2.0 * W;
  info.width = width;
  info.front_thickness = h_f;
  const FlowMeasures m = measure_flow(ps, info, 1000.0);
  // Each strip's front lies where its wedge is h_f thick, to a spacing times its slope plus half
  // a spacing (as in 2D above); the mean surface's front is where the strips' mean height is h_f.
  const auto front = [&](double L) { return L * (1.0 - h_f / H); };
  const double tol = l0 * W / H + 0.5 * l0;
  EXPECT_NEAR(m.front_mid, front(0.5 * (length(nz / 2 - 1) + length(nz / 2))), tol);
  EXPECT_NEAR(m.front_wall, front(length(0)), tol);
  EXPECT_GT(m.front, m.front_wall + 5.0 * l0);  // the mean lies between them
  EXPECT_LT(m.front, m.front_mid - 5.0 * l0);
  EXPECT_NEAR(m.height, H, l0 + 1e-12);
  EXPECT_NEAR(m.height_wall, H, l0 + 1e-12);
}

// A cylinder's deposit (docs/method.md, Quantities): a cone h(r) = H (1 - r / R) on the quarter
// x, z >= 0 about the axis at the origin. The front radius, the mean over the azimuthal sectors,
// lies where the cone is h_f thick, with a spread within the lattice's steps; the height is H on
// the axis.
TEST(Measures, CylinderFrontIsTheMeanOverTheAzimuth) {
  const double l0 = 0.002, H = 0.04, R = 0.1, h_f = 0.0025;
  ParticleSet<3> ps;
  for (int k = 0; (k + 0.5) * l0 < R; ++k)
    for (int i = 0; (i + 0.5) * l0 < R; ++i) {
      const double x = (i + 0.5) * l0, z = (k + 0.5) * l0, h = H * (1.0 - std::hypot(x, z) / R);
      for (int j = 0; (j + 1) * l0 <= h + 1e-12; ++j)
        ps.add(Vec<3>{x, (j + 0.5) * l0, z}, Kind::fluid);
    }
  CaseInfo info;
  info.spacing = l0;
  info.domain_x_hi = 1.5 * R;
  info.width = 1.5 * R;
  info.L0 = 0.4 * R;  // R0 of the cylinder it came from: the sectors' profiles start at R0/2
  info.cylinder = info.quarter = true;
  info.front_thickness = h_f;
  const FlowMeasures m = measure_flow(ps, info, 1000.0);
  // The tolerance of the 2D wedge above; the lattice's steps vary with the direction, within it.
  const double tol = l0 * R / H + 0.5 * l0;
  EXPECT_NEAR(m.front, R * (1.0 - h_f / H), tol);
  EXPECT_LT(m.front_spread, tol);
  // On the axis: the cone's top, to the lattice's step.
  EXPECT_NEAR(m.height, H, l0 + 1e-12);
}

}  // namespace
}  // namespace granmps
