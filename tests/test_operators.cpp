// MPS operators (docs/method.md, Pressure) on perfect and jittered square / cubic lattices: the
// plain operators are exact for linear (gradient, divergence) and quadratic (Laplacian) fields on a
// perfect lattice, and the corrected velocity gradient stays exact for linear fields on
// disordered particles where the plain one does not.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "core/particles.hpp"
#include "core/vec.hpp"
#include "mps/kernel.hpp"
#include "mps/operators.hpp"
#include "neighbors/neighbor_list.hpp"

namespace granmps {
namespace tests {
namespace {

// Exactness "to round-off": positions are up to ~30 l0 from the origin, so each difference
// x_j - x_i (and p_j - p_i) carries a relative error of about eps * 30 ~ 1e-14, summed over at
// most ~120 neighbours; 1e-10 leaves a factor >100 above that, while any discretisation error
// (wrong d/n0, a missing or doubled term, a wrong lambda) is 1e-3 or larger.
constexpr double kRoundOff = 1e-10;

constexpr double kL0 = 0.01;  // m, lattice spacing

// A square (D = 2) or cubic (D = 3) lattice of n^D particles with spacing l0, optionally jittered
// by uniform displacements in [-jitter, jitter] l0 per axis, or with the rows of constant y slid
// along x by frac(row_slide k) l0 (row k), sorted and listed at list_radius.
template <int D>
class Lattice {
 public:
  Lattice(int n, double l0, double jitter, unsigned seed, double list_radius,
          double row_slide = 0.0)
      : n_(n) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    int total = 1;
    for (int k = 0; k < D; ++k) total *= n;
    for (int id = 0; id < total; ++id) {
      const std::array<int, D> idx = split(id);
      Vec<D> x;
      for (int k = 0; k < D; ++k) x[k] = (idx[k] + jitter * unit(rng)) * l0;
      const double slide = row_slide * idx[1];
      x[0] += (slide - std::floor(slide)) * l0;
      ps.add(x, Kind::fluid);
    }
    Box<D> box;
    for (int k = 0; k < D; ++k) {
      box.lo[k] = -2.0 * l0;
      box.hi[k] = (n + 1) * l0;
    }
    list.build(ps, box, list_radius);
  }

  // Lattice index of (sorted) particle i, from its id.
  std::array<int, D> index(std::size_t i) { return split(ps.integer("id")[i]); }
  // At least `margin` lattice spacings from every edge of the lattice.
  bool interior(std::size_t i, int margin) {
    const auto idx = index(i);
    for (int k = 0; k < D; ++k)
      if (idx[k] < margin || idx[k] >= n_ - margin) return false;
    return true;
  }
  Neighborhood<D> neighborhood() const { return Neighborhood<D>{list, ps.position()}; }

  ParticleSet<D> ps;
  NeighborList<D> list;

 private:
  std::array<int, D> split(int id) const {
    std::array<int, D> idx{};
    for (int k = D - 1; k >= 0; --k) {
      idx[k] = id % n_;
      id /= n_;
    }
    return idx;
  }
  int n_;
};

// Interior margin for radius re: every lattice site within re of the particle exists.
int margin_for(double re_over_l0) {
  return static_cast<int>(std::ceil(re_over_l0)) + 1;
}

template <int D>
double frobenius(const Mat<D>& M) {
  double s = 0.0;
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) s += M(a, b) * M(a, b);
  return std::sqrt(s);
}
template <int D>
double frobenius_diff(const Mat<D>& A, const Mat<D>& B) {
  Mat<D> d;
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) d(a, b) = A(a, b) - B(a, b);
  return frobenius(d);
}
template <int D>
Vec<D> apply(const Mat<D>& A, const Vec<D>& x) {
  Vec<D> y = Vec<D>::zero();
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) y[a] += A(a, b) * x[b];
  return y;
}

const Vec<2> kGrad2{{3.0, -1.5}};
const Mat<2> kA2{{{0.8, -2.0}, {1.3, 0.5}}};
const Vec<2> kB2{{0.2, -0.1}};
const Vec<3> kGrad3{{-1.0, 2.5, 0.7}};
const Mat<3> kA3{{{0.8, -2.0, 0.3}, {1.3, 0.5, -0.9}, {-0.4, 1.1, -1.6}}};
const Vec<3> kB3{{0.2, -0.1, 0.05}};

// Largest re any test uses is 4.0 l0; the list radius sits slightly above it.
constexpr double kListRadius = 4.05 * kL0;

class Operators2D : public ::testing::Test {
 protected:
  Operators2D() : lat(30, kL0, 0.0, 1u, kListRadius) {
    const auto& x = lat.ps.position();
    p.resize(x.size());
    q.resize(x.size());
    u.resize(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      p[i] = dot(kGrad2, x[i]) + 7.0;                // linear
      q[i] = x[i][0] * x[i][0] + x[i][1] * x[i][1];  // lap = 4
      u[i] = apply(kA2, x[i]) + kB2;                 // grad u = A
    }
  }
  Lattice<2> lat;
  std::vector<double> p, q;
  std::vector<Vec<2>> u;
};

TEST_F(Operators2D, NumberDensityIsN0OnLatticeInterior) {
  const auto nb = lat.neighborhood();
  for (double re : {2.1, 3.1, 4.0}) {
    const KernelRadius kr = lattice_reference(2, re, kL0);
    std::size_t checked = 0;
    for (std::size_t i = 0; i < lat.ps.size(); ++i) {
      if (!lat.interior(i, margin_for(re))) continue;
      int count = 0;
      const double n = number_density_at(nb, i, kr.re, count);
      EXPECT_NEAR(n, kr.n0, kRoundOff * kr.n0);
      // At re = 4.0 l0 the sites at exactly 4 l0 sit on the kernel's edge (w = 0): round-off in
      // r^2 may list them or not, so only the count at the other radii is exact.
      if (re != 4.0) {
        EXPECT_EQ(count, kr.lattice_neighbors);
      }
      ++checked;
    }
    EXPECT_GT(checked, 100u);
  }
}

TEST_F(Operators2D, PressureGradientExactForLinearField) {
  const auto nb = lat.neighborhood();
  for (double re : {2.1, 3.1, 4.0}) {
    const KernelRadius kr = lattice_reference(2, re, kL0);
    std::vector<double> pmin_local(p.size()), zero(p.size(), 0.0), shifted(p.size(), -3.0);
    for (std::size_t i = 0; i < p.size(); ++i)
      pmin_local[i] = neighborhood_minimum(nb, i, kr.re, p, all_neighbors);
    std::size_t checked = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!lat.interior(i, margin_for(re))) continue;
      ++checked;
      const double scale = norm(kGrad2);
      // Minimum form with pmin = p: (d/n0) sum (p_j - p_i) r w / r^2, the plain MPS gradient.
      const Vec<2> g_plain =
          pressure_gradient(nb, i, kr, p, p, GradientForm::minimum, all_neighbors);
      EXPECT_LT(norm(g_plain - kGrad2), kRoundOff * scale) << "minimum, pmin = p, re " << re;
      // Minimum form with the real neighbourhood minimum: the shift (p_i - p^_i) multiplies
      // sum r w / r^2, which is zero on a symmetric lattice, so the result is still exact.
      const Vec<2> g_min =
          pressure_gradient(nb, i, kr, p, pmin_local, GradientForm::minimum, all_neighbors);
      EXPECT_LT(norm(g_min - kGrad2), kRoundOff * scale) << "minimum, local pmin, re " << re;
      // corrected_minimum: C d I = I on the lattice, and the same vanishing repulsion.
      const Vec<2> g_cmin = pressure_gradient(nb, i, kr, p, pmin_local,
                                              GradientForm::corrected_minimum, all_neighbors);
      EXPECT_LT(norm(g_cmin - kGrad2), kRoundOff * scale) << "corrected_minimum, re " << re;
      // CMPS with a constant pmin c: (d/n0) sum ((p_i + p_j) - 2c) r w / r^2 = plain gradient
      // + (2 p_i - 2c) sum r w / r^2 = plain gradient on the lattice.
      for (const auto* pm : {&zero, &shifted}) {
        const Vec<2> g_cmps =
            pressure_gradient(nb, i, kr, p, *pm, GradientForm::cmps, all_neighbors);
        EXPECT_LT(norm(g_cmps - kGrad2), kRoundOff * scale) << "cmps, constant pmin, re " << re;
      }
      // CMPS with pmin = p: every pair term (p_i + p_j) - (pmin_i + pmin_j) vanishes identically,
      // which pins the pair form (a p_j - pmin_i form would give the full gradient here).
      const Vec<2> g_zero = pressure_gradient(nb, i, kr, p, p, GradientForm::cmps, all_neighbors);
      EXPECT_LT(norm(g_zero), kRoundOff * scale) << "cmps, pmin = p, re " << re;
    }
    EXPECT_GT(checked, 100u);
  }
}

TEST_F(Operators2D, NeighborhoodMinimumIsMinimumOverNeighbours) {
  const auto nb = lat.neighborhood();
  const KernelRadius kr = lattice_reference(2, 2.1, kL0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!lat.interior(i, margin_for(2.1))) continue;
    // Linear field on the lattice: the minimum over i and its sites within 2.1 l0 is attained at
    // the site -2 l0 along x (a_x = 3 dominates), i.e. p_i - 2 l0 a_x, up to round-off.
    const double expected = p[i] - 2.0 * kL0 * kGrad2[0];
    EXPECT_NEAR(neighborhood_minimum(nb, i, kr.re, p, all_neighbors), expected,
                kRoundOff * std::abs(p[i]));
  }
}

TEST_F(Operators2D, DivergenceOfLinearFieldIsTrace) {
  const auto nb = lat.neighborhood();
  const double trace = kA2(0, 0) + kA2(1, 1);
  for (double re : {2.1, 3.1, 4.0}) {
    const KernelRadius kr = lattice_reference(2, re, kL0);
    std::size_t checked = 0;
    for (std::size_t i = 0; i < u.size(); ++i) {
      if (!lat.interior(i, margin_for(re))) continue;
      ++checked;
      for (bool corrected : {false, true})
        EXPECT_NEAR(divergence(nb, i, kr, u, corrected, all_neighbors), trace,
                    kRoundOff * frobenius(kA2))
            << "re " << re << (corrected ? ", corrected" : ", plain");
    }
    EXPECT_GT(checked, 100u);
  }
}

TEST_F(Operators2D, VelocityGradientOfLinearFieldIsExact) {
  const auto nb = lat.neighborhood();
  for (double re : {2.1, 3.1, 4.0}) {
    const KernelRadius kr = lattice_reference(2, re, kL0);
    for (std::size_t i = 0; i < u.size(); ++i) {
      if (!lat.interior(i, margin_for(re))) continue;
      const Mat<2> plain = velocity_gradient(nb, i, kr, u, false, all_neighbors);
      const Mat<2> corr = velocity_gradient(nb, i, kr, u, true, all_neighbors);
      EXPECT_LT(frobenius_diff(plain, kA2), kRoundOff * frobenius(kA2)) << "plain, re " << re;
      EXPECT_LT(frobenius_diff(corr, kA2), kRoundOff * frobenius(kA2)) << "corrected, re " << re;
      // On the lattice the moment matrix is (1/d) I, so C = d I.
      const Mat<2> C = corrective_matrix(nb, i, kr, all_neighbors);
      Mat<2> dI = Mat<2>::identity();
      dI(0, 0) = dI(1, 1) = 2.0;
      EXPECT_LT(frobenius_diff(C, dI), kRoundOff * 2.0);
    }
  }
}

TEST_F(Operators2D, LaplacianOfQuadraticIsExact) {
  const auto nb = lat.neighborhood();
  const auto& x = lat.ps.position();
  // A general quadratic a x^2 + b xy + c y^2 has Laplacian 2 (a + c); the xy term cancels by the
  // lattice's symmetry.
  const double qa = 1.7, qb = -0.6, qc = 0.4;
  std::vector<double> general(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    general[i] = qa * x[i][0] * x[i][0] + qb * x[i][0] * x[i][1] + qc * x[i][1] * x[i][1];
  for (double re : {2.1, 3.1, 4.0}) {
    const KernelRadius kr = lattice_reference(2, re, kL0);
    std::size_t checked = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!lat.interior(i, margin_for(re))) continue;
      ++checked;
      EXPECT_NEAR(laplacian(nb, i, kr, q, all_neighbors), 4.0, kRoundOff * 4.0) << "re " << re;
      EXPECT_NEAR(laplacian(nb, i, kr, general, all_neighbors), 2.0 * (qa + qc),
                  kRoundOff * 2.0 * (qa + qc))
          << "re " << re;
      // A linear field has zero Laplacian; its natural scale is |grad p| / l0.
      EXPECT_NEAR(laplacian(nb, i, kr, p, all_neighbors), 0.0, kRoundOff * norm(kGrad2) / kL0)
          << "re " << re;
    }
    EXPECT_GT(checked, 100u);
  }
}

TEST_F(Operators2D, KeepPredicateFiltersNeighbours) {
  const auto nb = lat.neighborhood();
  const KernelRadius kr = lattice_reference(2, 2.1, kL0);
  const auto none = [](std::size_t) { return false; };
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (!lat.interior(i, 3)) continue;
    const Vec<2> g = pressure_gradient(nb, i, kr, p, p, GradientForm::minimum, none);
    EXPECT_EQ(g[0], 0.0);
    EXPECT_EQ(g[1], 0.0);
    EXPECT_EQ(divergence(nb, i, kr, u, false, none), 0.0);
    EXPECT_EQ(divergence(nb, i, kr, u, true, none), 0.0);
    EXPECT_EQ(laplacian(nb, i, kr, q, none), 0.0);
  }
}

TEST(Operators, CorrectiveMatrixFallsBackToPlainWhenSingular) {
  // Two particles: the moment matrix r (x) r is rank one, so C falls back to d I (documented in
  // operators.hpp), which turns the corrected gradient into the plain one.
  ParticleSet<2> ps;
  ps.add(Vec<2>{{0.0, 0.0}}, Kind::fluid);
  ps.add(Vec<2>{{kL0, 0.0}}, Kind::fluid);
  Box<2> box;
  box.lo = Vec<2>{{-0.1, -0.1}};
  box.hi = Vec<2>{{0.1, 0.1}};
  NeighborList<2> list;
  list.build(ps, box, 2.2 * kL0);
  const Neighborhood<2> nb{list, ps.position()};
  const KernelRadius kr = lattice_reference(2, 2.1, kL0);
  const Mat<2> C = corrective_matrix(nb, 0, kr, all_neighbors);
  EXPECT_EQ(C(0, 0), 2.0);
  EXPECT_EQ(C(1, 1), 2.0);
  EXPECT_EQ(C(0, 1), 0.0);
  EXPECT_EQ(C(1, 0), 0.0);
  std::vector<Vec<2>> u(2);
  u[0] = Vec<2>{{0.0, 0.0}};
  u[1] = Vec<2>{{1.0, 2.0}};
  const Mat<2> plain = velocity_gradient(nb, 0, kr, u, false, all_neighbors);
  const Mat<2> corr = velocity_gradient(nb, 0, kr, u, true, all_neighbors);
  // Same sums, the corrected one multiplies by d / n0 in a different order: a few ulps.
  EXPECT_LT(frobenius_diff(plain, corr), 1e-14 * frobenius(plain));
}

// Mean and largest relative error ||G - A|| / ||A|| of the velocity gradient over the interior.
template <int D>
std::array<double, 2> gradient_errors(Lattice<D>& lat, const KernelRadius& kr, int margin,
                                      const std::vector<Vec<D>>& u, const Mat<D>& A, bool corrected,
                                      std::size_t& checked) {
  const auto nb = lat.neighborhood();
  double sum = 0.0, worst = 0.0;
  checked = 0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (!lat.interior(i, margin)) continue;
    const Mat<D> G = velocity_gradient(nb, i, kr, u, corrected, all_neighbors);
    const double e = frobenius_diff(G, A) / frobenius(A);
    sum += e;
    worst = std::max(worst, e);
    ++checked;
  }
  return {checked ? sum / static_cast<double>(checked) : 0.0, worst};
}

TEST(Operators, CorrectedGradientExactOnJitteredParticles2D) {
  // Lattice jittered by up to 0.2 l0 per axis (uniform), fixed seed.
  Lattice<2> lat(30, kL0, 0.2, 12345u, kListRadius);
  const auto& x = lat.ps.position();
  std::vector<Vec<2>> u(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) u[i] = apply(kA2, x[i]) + kB2;
  for (double re : {2.1, 3.1}) {
    SCOPED_TRACE(::testing::Message() << "re " << re);
    const KernelRadius kr = lattice_reference(2, re, kL0);
    std::size_t checked = 0;
    const auto corr = gradient_errors(lat, kr, margin_for(re), u, kA2, true, checked);
    EXPECT_GT(checked, 100u);
    // Still exact: C inverts the actual moment matrix; the moment matrix is well conditioned
    // (jitter 0.2 l0), so round-off stays at the lattice level.
    EXPECT_LT(corr[1], kRoundOff);
    const auto plain = gradient_errors(lat, kr, margin_for(re), u, kA2, false, checked);
    // The plain operator's error on this disorder is O(jitter) ~ 1e-1 (measured mean 0.15 at
    // re 2.1, 0.08 at 3.1); a mean above 1e-2 proves the correction is what makes it exact.
    EXPECT_GT(plain[0], 1e-2);
    EXPECT_GT(plain[1], 1e-3);
  }
}

// The corrected pressure gradient with its stabilisation against the formula of operators.hpp
// evaluated over every particle (brute force), for a quadratic pressure on jittered particles:
// at the lattice's spacing (about 13 pairs within 2.1 l0, read from the first pass's buffer by
// the stabilisation) and at a third of it (about 110 pairs, more than the buffer's 96: the list
// is filtered again). The sums run over the same pairs in the same order, so the two agree to
// round-off (kRoundOff relative to the gradient's scale); a pair dropped or counted twice, or a
// stale residual, moves the stabilisation by a few percent of it.
TEST(Operators, CorrectedPressureGradientMatchesItsFormula) {
  for (const double spacing : {kL0, kL0 / 3.0}) {
    SCOPED_TRACE(::testing::Message() << "spacing " << spacing);
    const KernelRadius kr = lattice_reference(2, 2.1, kL0);
    Lattice<2> lat(spacing == kL0 ? 20 : 60, spacing, 0.2, 777u, kListRadius);
    const auto& x = lat.ps.position();
    const std::size_t n = x.size();
    std::vector<double> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = 1e3 * (x[i][0] * x[i][0] + 2.0 * x[i][1]);
    const auto nb = lat.neighborhood();
    const Box<2>& box = lat.list.box();
    int checked = 0, largest = 0;
    for (std::size_t i = 0; i < n; i += 7) {
      Mat<2> M = Mat<2>::zero();
      Vec<2> g = Vec<2>::zero(), asym = Vec<2>::zero();
      std::vector<std::pair<std::size_t, Vec<2>>> pairs;
      for (std::size_t j = 0; j < n; ++j) {
        const Vec<2> rij = box.displacement(x[i], x[j]);
        const double r2 = norm2(rij);
        if (j == i || r2 >= kr.re * kr.re) continue;
        const double q = (kr.re / std::sqrt(r2) - 1.0) / r2;
        g += ((p[j] - p[i]) * q) * rij;
        asym += q * rij;
        add_outer(M, rij, rij, q);
        pairs.emplace_back(j, rij);
      }
      scale(M, 1.0 / kr.n0);
      const Mat<2> C = corrective_matrix(M);
      Vec<2> cg = Vec<2>::zero();
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) cg[a] += C(a, b) * g[b] / kr.n0;
      double rmin = 0.0;
      for (const auto& [j, rij] : pairs) rmin = std::min(rmin, p[j] - p[i] - dot(cg, rij));
      const Vec<2> expected = cg - (2.0 * rmin / kr.n0) * asym;
      const Vec<2> got = pressure_gradient(nb, i, kr, p, p, GradientForm::corrected, all_neighbors);
      const double scale_of = norm(cg) + std::abs(2.0 * rmin / kr.n0) * norm(asym);
      EXPECT_LT(norm(got - expected), kRoundOff * scale_of) << "particle " << i;
      largest = std::max(largest, static_cast<int>(pairs.size()));
      ++checked;
    }
    EXPECT_GT(checked, 50);
    if (spacing == kL0)
      EXPECT_LT(largest, 96);  // every particle took the buffer's path
    else
      EXPECT_GT(largest, 96);  // some took the second scan
  }
}

TEST(Operators, ShearedRowsCorrectedDivergenceAndPressureGradient) {
  // Rows slid along x to independent offsets, frac(0.37 k) l0: what a simple shear does to the
  // lattice of a granular layer on an incline (docs/method.md). The shear u_x = s y has no
  // divergence, and a hydrostatic p = p0 - G y has the gradient (0, -G).
  Lattice<2> lat(30, kL0, 0.0, 1u, kListRadius, 0.37);
  const auto nb = lat.neighborhood();
  const auto& x = lat.ps.position();
  const double s = 50.0, G = 1.47e4;  // 1/s; Pa/m (rho g of a glass-bead packing)
  std::vector<Vec<2>> u(x.size());
  std::vector<double> p(x.size()), pmin(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    u[i] = Vec<2>{{s * x[i][1], 0.0}};
    p[i] = 5000.0 - G * x[i][1];  // positive: p <= 0 is the free surface
  }
  const KernelRadius kr = lattice_reference(2, 2.1, kL0);
  for (std::size_t i = 0; i < x.size(); ++i)
    pmin[i] = neighborhood_minimum(nb, i, kr.re, p, all_neighbors);
  double plain_div = 0.0, moment_plain = 0.0, moment_cmin = 0.0;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!lat.interior(i, margin_for(2.1))) continue;
    ++checked;
    plain_div = std::max(plain_div, std::abs(divergence(nb, i, kr, u, false, all_neighbors)));
    EXPECT_NEAR(divergence(nb, i, kr, u, true, all_neighbors), 0.0, kRoundOff * s);
    moment_plain +=
        -pressure_gradient(nb, i, kr, p, pmin, GradientForm::minimum, all_neighbors)[1] / G;
    moment_cmin +=
        -pressure_gradient(nb, i, kr, p, pmin, GradientForm::corrected_minimum, all_neighbors)[1] /
        G;
  }
  ASSERT_GT(checked, 100u);
  moment_plain /= static_cast<double>(checked);
  moment_cmin /= static_cast<double>(checked);
  std::printf(
      "sheared rows: plain divergence up to %.4f s; vertical moment of the pressure "
      "gradient %.6f (minimum), %.6f (corrected_minimum)\n",
      plain_div / s, moment_plain, moment_cmin);
  // The corrected divergence is exact (above, to round-off), the plain one is not (measured up
  // to 0.018 s). As the PPE's source on the 25 deg incline, the plain one made the pressure
  // pulsate by 24-31% of the overburden (standard deviation), the corrected one by 6-9%.
  EXPECT_GT(plain_div, 0.01 * s);
  // The plain minimum form carries the weight with 1/0.954 of the pressure on these rows
  // (measured 0.9536); corrected_minimum's consistent part is exact and its repulsion
  // (p_i - p^_i) sum r w / r^2 averages out over the offsets (measured 1.000000).
  EXPECT_LT(moment_plain, 0.97);
  EXPECT_NEAR(moment_cmin, 1.0, 1e-3);
}

class Operators3D : public ::testing::Test {
 protected:
  // 14^3 lattice: the interior at re = 3.1 l0 (margin 5) is 4^3 = 64 particles.
  Operators3D() : lat(14, kL0, 0.0, 2u, 3.2 * kL0) {
    const auto& x = lat.ps.position();
    p.resize(x.size());
    q.resize(x.size());
    u.resize(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      p[i] = dot(kGrad3, x[i]) - 2.0;
      q[i] = norm2(x[i]);  // lap = 2 d = 6
      u[i] = apply(kA3, x[i]) + kB3;
    }
  }
  Lattice<3> lat;
  std::vector<double> p, q;
  std::vector<Vec<3>> u;
};

TEST_F(Operators3D, LatticeOperatorsExact) {
  const auto nb = lat.neighborhood();
  for (double re : {2.1, 3.1}) {
    const KernelRadius kr = lattice_reference(3, re, kL0);
    std::size_t checked = 0;
    for (std::size_t i = 0; i < u.size(); ++i) {
      if (!lat.interior(i, margin_for(re))) continue;
      ++checked;
      int count = 0;
      EXPECT_NEAR(number_density_at(nb, i, kr.re, count), kr.n0, kRoundOff * kr.n0);
      EXPECT_EQ(count, kr.lattice_neighbors);
      const Mat<3> corr = velocity_gradient(nb, i, kr, u, true, all_neighbors);
      const Mat<3> plain = velocity_gradient(nb, i, kr, u, false, all_neighbors);
      EXPECT_LT(frobenius_diff(corr, kA3), kRoundOff * frobenius(kA3)) << "corrected, re " << re;
      EXPECT_LT(frobenius_diff(plain, kA3), kRoundOff * frobenius(kA3)) << "plain, re " << re;
      for (bool corrected : {false, true})
        EXPECT_NEAR(divergence(nb, i, kr, u, corrected, all_neighbors),
                    kA3(0, 0) + kA3(1, 1) + kA3(2, 2), kRoundOff * frobenius(kA3));
      const Vec<3> g = pressure_gradient(nb, i, kr, p, p, GradientForm::minimum, all_neighbors);
      EXPECT_LT(norm(g - kGrad3), kRoundOff * norm(kGrad3));
      EXPECT_NEAR(laplacian(nb, i, kr, q, all_neighbors), 6.0, kRoundOff * 6.0) << "re " << re;
    }
    EXPECT_GE(checked, 64u);
  }
}

TEST(Operators, CorrectedGradientExactOnJitteredParticles3D) {
  Lattice<3> lat(12, kL0, 0.2, 999u, 2.2 * kL0);
  const auto& x = lat.ps.position();
  std::vector<Vec<3>> u(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) u[i] = apply(kA3, x[i]) + kB3;
  const KernelRadius kr = lattice_reference(3, 2.1, kL0);
  std::size_t checked = 0;
  const auto corr = gradient_errors(lat, kr, margin_for(2.1), u, kA3, true, checked);
  EXPECT_GE(checked, 64u);
  EXPECT_LT(corr[1], kRoundOff);  // see kRoundOff; C inverts the actual moment matrix
  const auto plain = gradient_errors(lat, kr, margin_for(2.1), u, kA3, false, checked);
  EXPECT_GT(plain[0], 1e-2);  // O(jitter) error of the plain operator, as in 2D
}

}  // namespace
}  // namespace tests
}  // namespace granmps
