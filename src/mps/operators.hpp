// MPS particle operators at one particle i (docs/method.md, Pressure). Each sums over the step's
// neighbour list, filtered by its own radius and by a predicate on the neighbour, so that one list
// serves all of them. Callers loop over particles under OpenMP.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>
#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "core/vec.hpp"
#include "mps/kernel.hpp"
#include "neighbors/neighbor_list.hpp"

namespace granmps {

template <int D>
struct Neighborhood {
  const NeighborList<D>& list;
  const std::vector<Vec<D>>& x;

  // Calls visit(j, r_ij vector, |r_ij|^2, w_ij) for every neighbour j within re that keep(j),
  // in list order.
  template <typename Keep, typename Visit>
  void for_each(std::size_t i, double re, Keep&& keep, Visit&& visit) const {
    const double re2 = re * re;
    // Local copies of the box, the positions' address and x_i: the visits store through
    // pointers (a char store may alias anything), which otherwise makes the compiler load them
    // again for every candidate.
    const Box<D> box = list.box();
    const Vec<D>* xs = x.data();
    const Vec<D> xi = xs[i];
    const std::int32_t* it = list.begin(i);
    const std::int32_t* const last = list.end(i);
#if defined(__AVX2__)
    // Four candidates at a time: their distances and weights in vectors, then the visits one by
    // one. A square root and a division per pair bound the scalar loop (one unit does both); in
    // vectors of four they cost about a quarter. The same operations lane by lane (IEEE square
    // root and division are exact to the rounding), so the same weights, bit for bit.
    using v4d = double __attribute__((vector_size(32)));
    for (; it + 4 <= last; it += 4) {
      std::array<v4d, D> d;
      v4d r2 = {0.0, 0.0, 0.0, 0.0};
      for (int k = 0; k < D; ++k) {
        d[k] = v4d{xs[it[0]][k], xs[it[1]][k], xs[it[2]][k], xs[it[3]][k]} - xi[k];
        if (box.periodic[k]) {  // Box::displacement's minimum image, lane by lane
          const double L = box.hi[k] - box.lo[k];
          d[k] = d[k] > 0.5 * L ? d[k] - L : (d[k] < -0.5 * L ? d[k] + L : d[k]);
        }
        r2 += d[k] * d[k];
      }
      const int in_range = _mm256_movemask_pd(reinterpret_cast<__m256d>(r2 < re2));
      if (in_range == 0) continue;
      const v4d w = re / reinterpret_cast<v4d>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(r2))) - 1.0;
      for (int lane = 0; lane < 4; ++lane) {
        if (!(in_range >> lane & 1)) continue;
        const auto j = static_cast<std::size_t>(it[lane]);
        if (!keep(j)) continue;
        Vec<D> rij;
        for (int k = 0; k < D; ++k) rij[k] = d[k][lane];
        visit(j, rij, r2[lane], w[lane]);
      }
    }
#endif
    for (; it != last; ++it) {
      const auto j = static_cast<std::size_t>(*it);
      if (!keep(j)) continue;
      const Vec<D> rij = box.displacement(xi, xs[j]);
      const double r2 = norm2(rij);
      if (r2 >= re2) continue;
      const double r = std::sqrt(r2);
      visit(j, rij, r2, re / r - 1.0);
    }
  }
};

inline constexpr auto all_neighbors = [](std::size_t) { return true; };

// n_i = sum_j w_ij over all neighbours within re; count receives their number.
template <int D>
double number_density_at(const Neighborhood<D>& nb, std::size_t i, double re, int& count) {
  double n = 0.0;
  count = 0;
  nb.for_each(i, re, all_neighbors, [&](std::size_t, const Vec<D>&, double, double w) {
    n += w;
    ++count;
  });
  return n;
}

// Corrective matrix C_i = M^-1 of the moment M = (1/n0) sum w r (x) r / r^2; exact gradients of
// linear fields. Where the moment matrix is singular (a particle with too few neighbours) it
// returns d * I, which turns the corrected operator back into the plain one.
template <int D>
Mat<D> corrective_matrix(const Mat<D>& M) {
  Mat<D> C;
  if (!invert_moment(M, C)) {
    C = Mat<D>::identity();
    for (int a = 0; a < D; ++a) C(a, a) = double(D);
  }
  return C;
}

// Pressure gradient. minimum: (d/n0) sum (p_j - p^_i) r_ij w / r^2 with p^_i the minimum over i
// and its neighbours. cmps: the conservative form (Khayyer & Gotoh 2008) that takes
// ((p_i + p_j) - (p^_i + p^_j)) with the neighbours' own minima pmin. corrected: C_i times the
// consistent part, stabilised by the most negative residual of the linear fit. corrected_minimum:
// C_i times the consistent part plus the minimum form's repulsion, (d/n0) (p_i - p^_i) sum r w/r^2.
enum class GradientForm { minimum, cmps, corrected, corrected_minimum };

template <int D, typename Keep>
Vec<D> pressure_gradient(const Neighborhood<D>& nb, std::size_t i, const KernelRadius& kr,
                         const std::vector<double>& p, const std::vector<double>& pmin,
                         GradientForm form, Keep&& keep) {
  Vec<D> g = Vec<D>::zero();
  if (form == GradientForm::corrected || form == GradientForm::corrected_minimum) {
    // Consistent part: C_i (1/n0) sum (p_j - p_i) r w / r^2, exact for linear fields also at the
    // surface and at walls, where the stencil is one-sided, and on rows sheared out of the
    // lattice, where the plain form's moment falls short of one.
    Mat<D> M = Mat<D>::zero();
    Vec<D> asym = Vec<D>::zero();
    // The pairs in range are kept for the stabilisation's pass below, which then reads them
    // instead of filtering the whole list again (one candidate in three is in range at 2.1 l0);
    // a particle with more of them than the buffer holds scans the list again.
    constexpr int max_kept = 96;
    std::array<std::uint32_t, max_kept> kept_j;
    std::array<Vec<D>, max_kept> kept_r;
    int kept = 0;
    bool all_kept = true;
    nb.for_each(i, kr.re, keep, [&](std::size_t j, const Vec<D>& rij, double r2, double w) {
      const double q = w / r2;
      g += ((p[j] - p[i]) * q) * rij;
      asym += q * rij;
      add_outer(M, rij, rij, q);
      if (kept < max_kept) {
        kept_j[static_cast<std::size_t>(kept)] = static_cast<std::uint32_t>(j);
        kept_r[static_cast<std::size_t>(kept++)] = rij;
      } else {
        all_kept = false;
      }
    });
    scale(M, 1.0 / kr.n0);
    const Mat<D> C = corrective_matrix(M);
    Vec<D> cg = Vec<D>::zero();
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b) cg[a] += C(a, b) * g[b] / kr.n0;
    // The minimum form's repulsion: p_i - p^_i >= 0 pushes i away from the side where its
    // neighbours crowd; zero in a lattice interior, so the consistent part stays exact there.
    if (form == GradientForm::corrected_minimum) {
      // At p_i = 0 (the free surface) the repulsion vanishes, and a consistent gradient holds a
      // surface particle wherever it sits over the row below: the surface row then drifts
      // together into clusters and breaks up (seen on the 25 deg incline). There the
      // plain gradient keeps the tangential part, which pushes the particle into the pocket
      // between the particles below, and the corrected one the normal part (n: away from the
      // neighbours), which carries the weight with the right pressure.
      const double a = norm(asym);
      if (p[i] <= 0.0 && a > 0.0) {
        const Vec<D> n = (-1.0 / a) * asym;
        const Vec<D> plain = (double(D) / kr.n0) * g;
        return dot(cg, n) * n + plain - dot(plain, n) * n;
      }
      return cg + (double(D) * (p[i] - pmin[i]) / kr.n0) * asym;
    }
    // Stabilisation: the minimum-pressure idea applied to what the linear fit leaves over. The
    // most negative residual p_j - p_i - G . r_ij pushes i away from the side where its
    // neighbours crowd; a linear field (hydrostatics, free fall) has no residual and so feels no
    // such force, which removes the shear instability that p_i - min p_j drives under gravity.
    double rmin = 0.0;
    const auto residual = [&](std::size_t j, const Vec<D>& rij) {
      rmin = std::min(rmin, p[j] - p[i] - dot(cg, rij));
    };
    if (all_kept)
      for (int k = 0; k < kept; ++k)
        residual(kept_j[static_cast<std::size_t>(k)], kept_r[static_cast<std::size_t>(k)]);
    else
      nb.for_each(i, kr.re, keep,
                  [&](std::size_t j, const Vec<D>& rij, double, double) { residual(j, rij); });
    return cg - (double(D) * rmin / kr.n0) * asym;
  }
  nb.for_each(i, kr.re, keep, [&](std::size_t j, const Vec<D>& rij, double r2, double w) {
    const double dp =
        form == GradientForm::minimum ? p[j] - pmin[i] : (p[i] + p[j]) - (pmin[i] + pmin[j]);
    g += (dp * w / r2) * rij;
  });
  return (double(D) / kr.n0) * g;
}

// Minimum of p over i and its neighbours within re.
template <int D, typename Keep>
double neighborhood_minimum(const Neighborhood<D>& nb, std::size_t i, double re,
                            const std::vector<double>& p, Keep&& keep) {
  double m = p[i];
  nb.for_each(i, re, keep,
              [&](std::size_t j, const Vec<D>&, double, double) { m = std::min(m, p[j]); });
  return m;
}

template <int D, typename Keep>
Mat<D> corrective_matrix(const Neighborhood<D>& nb, std::size_t i, const KernelRadius& kr,
                         Keep&& keep) {
  Mat<D> M = Mat<D>::zero();
  nb.for_each(i, kr.re, keep, [&](std::size_t, const Vec<D>& rij, double r2, double w) {
    add_outer(M, rij, rij, w / (r2 * kr.n0));
  });
  return corrective_matrix(M);
}

inline constexpr auto no_neighbor = [](std::size_t) { return false; };

// Velocity gradient G(a,b) = du_a/dx_b. Plain: (d/n0) sum (u_j - u_i) (x) r_ij w / r^2.
// Corrected: (1/n0) sum (u_j - u_i) (x) (C r_ij) w / r^2, its sums gathered pair by pair.
template <int D>
class VelocityGradientSums {
 public:
  explicit VelocityGradientSums(bool corrected) : corrected_(corrected) {}
  // The pair (i, j): du = u_j - u_i (times `factor`), r_ij, |r_ij|^2 and w_ij.
  void add(const Vec<D>& du, const Vec<D>& rij, double r2, double w, double factor = 1.0) {
    const double q = w / r2;  // one division a pair
    add_outer(S_, du, rij, factor * q);
    if (corrected_) add_outer(M_, rij, rij, q);
  }
  Mat<D> gradient(const KernelRadius& kr) const {
    Mat<D> S = S_;
    if (!corrected_) {
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b) S(a, b) *= double(D) / kr.n0;
      return S;
    }
    Mat<D> M = M_;
    scale(M, 1.0 / kr.n0);
    const Mat<D> C = corrective_matrix(M);
    // sum du (x) (C r) = S C^T
    Mat<D> G = Mat<D>::zero();
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b)
        for (int k = 0; k < D; ++k) G(a, b) += S(a, k) * C(b, k) / kr.n0;
    return G;
  }

 private:
  bool corrected_;
  Mat<D> S_ = Mat<D>::zero(), M_ = Mat<D>::zero();
};

inline constexpr auto no_pair_sums = [](std::size_t, double) {};

// Neighbours for which mirrored(j) holds (no-slip wall particles) carry the mirrored velocity
// 2 u_j - u_i, as in the viscous term: the no-slip plane then lies on the wall face, half a
// spacing from the first particle row, rather than on the wall particles' centres. also(j, w_ij)
// is called for every pair first, so that a caller gathers its own sums over the same pairs in
// the same pass (the rheology's p+).
template <int D, typename Keep, typename Mirrored = decltype(no_neighbor)&,
          typename Also = decltype(no_pair_sums)&>
Mat<D> velocity_gradient(const Neighborhood<D>& nb, std::size_t i, const KernelRadius& kr,
                         const std::vector<Vec<D>>& u, bool corrected, Keep&& keep,
                         Mirrored&& mirrored = no_neighbor, Also&& also = no_pair_sums) {
  VelocityGradientSums<D> sums(corrected);
  nb.for_each(i, kr.re, keep, [&](std::size_t j, const Vec<D>& rij, double r2, double w) {
    also(j, w);
    // (2 u_j - u_i) - u_i = 2 (u_j - u_i)
    sums.add(u[j] - u[i], rij, r2, w, mirrored(j) ? 2.0 : 1.0);
  });
  return sums.gradient(kr);
}

// Divergence. Plain: (d/n0) sum (u_j - u_i) . r_ij w / r^2. Corrected: the trace of the
// corrected velocity gradient, zero for every divergence-free linear field. On rows sheared out
// of the lattice the plain form reads a simple shear u_x = s y as s times the moment
// (d/n0) sum x y w / r^2, which swings with the rows' offset: as the PPE's source it makes the
// pressure of a granular incline pulsate several times more than the corrected form does
// (docs/method.md, Pressure).
template <int D, typename Keep>
double divergence(const Neighborhood<D>& nb, std::size_t i, const KernelRadius& kr,
                  const std::vector<Vec<D>>& u, bool corrected, Keep&& keep) {
  if (corrected) {
    const Mat<D> G = velocity_gradient(nb, i, kr, u, true, keep);
    double s = 0.0;
    for (int a = 0; a < D; ++a) s += G(a, a);
    return s;
  }
  double s = 0.0;
  nb.for_each(i, kr.re, keep, [&](std::size_t j, const Vec<D>& rij, double r2, double w) {
    s += dot(u[j] - u[i], rij) * w / r2;
  });
  return double(D) / kr.n0 * s;
}

// |gamma| = sqrt(0.5 gamma:gamma) with gamma_ab = G_ab + G_ba (seed Eq. 2; docs/method.md,
// Rheology): simple shear u_x = s y gives |gamma| = s.
template <int D>
double shear_rate(const Mat<D>& G) {
  double gg = 0.0;
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) {
      const double gab = G(a, b) + G(b, a);
      gg += gab * gab;
    }
  return std::sqrt(0.5 * gg);
}

// Laplacian (2d/(lambda n0)) sum (phi_j - phi_i) w.
template <int D, typename Keep>
double laplacian(const Neighborhood<D>& nb, std::size_t i, const KernelRadius& kr,
                 const std::vector<double>& phi, Keep&& keep) {
  double s = 0.0;
  nb.for_each(i, kr.re, keep,
              [&](std::size_t j, const Vec<D>&, double, double w) { s += (phi[j] - phi[i]) * w; });
  return 2.0 * D / (kr.lambda * kr.n0) * s;
}

}  // namespace granmps
