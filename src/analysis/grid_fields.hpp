// Particle fields coarse-grained onto a regular grid, as PIV measures a flow (docs/method.md,
// Fields on a grid): the standard coarse-graining of discrete data (Goldhirsch 2010, Granular
// Matter 12:239; Weinhart et al. 2012, Granular Matter 14:289) with a tensor-product cubic
// B-spline kernel. The density is rho(r) = sum_i m_i phi(r - r_i), the velocity the momentum
// density sum_i m_i u_i phi over rho, every other field f the mass-weighted average
// sum_i m_i f_i phi / rho; only the material's particles count. Within 2 w of a tank wall a
// particle's kernel mass beyond the wall folds back inside (its mirror image counts too), so that
// the density over the tank integrates to the material's mass and is rho_material up to a wall.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/particles.hpp"

namespace granmps {

// The centred cardinal cubic B-spline of unit knot spacing: support [-2, 2], unit integral.
// Its Fourier transform is sinc^4 (sinc(s) = sin(pi s)/(pi s)), which vanishes with its first
// three derivatives at every non-zero integer. By Poisson summation, sum_j B3(t - j/k) over a
// lattice of spacing 1/k (k a positive integer) is then the constant k for every t, and
// sum_j (t - j/k) B3(t - j/k) vanishes: the kernel phi of width w = k l0 gives a particle lattice
// of spacing l0 exactly the density rho_material and reproduces constant and linear fields. The
// same holds for the nodes: with w = m h (node spacing h), h^D sum_nodes phi(node - r) = 1 for
// every r, and the grid's sum of rho h^D is the material's mass (docs/method.md, Fields on a
// grid). At h = 2 w it is not: sinc^4(1/2) = 0.16 aliases, by 1% on a flowing column.
inline double cubic_bspline(double t) {
  t = std::abs(t);
  if (t >= 2.0) return 0.0;
  if (t >= 1.0) {
    const double s = 2.0 - t;
    return s * s * s / 6.0;
  }
  return 2.0 / 3.0 - t * t + 0.5 * t * t * t;
}

// A node is in the material where its fill fraction is at least this. Above a flat surface of a
// lattice the fill is 0.5 at the particles' edge (by the kernel's symmetry) and falls to 0.1 at
// 0.7 w above it: below, the averages rest on the kernels' tails of the top row or of loose
// particles. A lone particle's peak fill is (2/3)^D (l0/w)^D: 0.11 in 2D and 0.04 in 3D at the
// default w = 2 l0, so that loose grains hardly show.
inline constexpr double grid_material_fill = 0.1;

// The grid: nodes origin + i * spacing (i_a = 0 ... count[a] - 1), numbered x fastest, then y,
// then z, as VTK image data numbers them; the kernel phi(r) = prod_a B3(r_a / w) / w.
template <int D>
struct GridSpec {
  Vec<D> origin = Vec<D>::zero();  // the first node, m
  std::array<int, D> count{};      // nodes along each axis
  double spacing = 0.0;            // between nodes, m
  double kernel_width = 0.0;       // w, the B-spline's knot spacing, m: support +-2 w
  double material_density = 0.0;   // rho_material, kg/m^3
  double particle_mass = 0.0;      // m_i = rho_material l0^D: kg (2D: kg per metre of depth)
  double period_x = 0.0;           // > 0: x wraps with this period (an incline), m
  // The tank's walls, the planes x_a = wall_lo[a] (where has_wall_lo[a]) and x_a = wall_hi[a]:
  // the kernel mass of a particle beyond them folds back inside, as that of its mirror image.
  Vec<D> wall_lo = Vec<D>::zero(), wall_hi = Vec<D>::zero();
  std::array<bool, D> has_wall_lo{}, has_wall_hi{};

  std::size_t nodes() const {
    std::size_t n = 1;
    for (int a = 0; a < D; ++a) n *= static_cast<std::size_t>(count[a]);
    return n;
  }
  Vec<D> node(std::size_t n) const {
    Vec<D> x = origin;
    for (int a = 0; a < D; ++a) {
      const auto c = static_cast<std::size_t>(count[a]);
      x[a] += static_cast<double>(n % c) * spacing;
      n /= c;
    }
    return x;
  }
};

// The particle scalars averaged on the grid, in the order of their sums.
inline constexpr std::array<const char*, 6> grid_particle_scalars = {
    "pressure", "tau_xy", "shear_rate", "I", "mu", "phi"};
// The sums of a node: rho, the momentum density rho u (D components), rho f of each scalar.
template <int D>
inline constexpr std::size_t grid_sums_per_node = 1 + D + grid_particle_scalars.size();

// The coarse-grained sums at every node into sums (resized; node n at n * grid_sums_per_node).
// A gather over the nodes (OpenMP) from a binning of the material's particles in cells 2 w wide,
// each node summing its cells in a fixed order: the result does not depend on the thread count.
// The particles need the fields of grid_particle_scalars (the solver registers them).
template <int D>
void coarse_grain(const ParticleSet<D>& particles, const GridSpec<D>& grid,
                  std::vector<double>& sums);

// The fields of the nodes; NaN, except fill and density, where the fill is below
// grid_material_fill (material = 0 there, 1 elsewhere).
template <int D>
struct GridFields {
  std::vector<Vec<D>> velocity;                             // momentum / rho, m/s
  std::vector<double> speed;                                // |velocity|, m/s
  std::vector<double> pressure, tau_xy, shear_rate, I, mu;  // Pa, Pa, 1/s, -, -
  std::vector<double> solid_fraction;                       // fill * the mass-weighted mean of phi
  std::vector<double> fill;            // rho / rho_material: 1 in the material, to the walls
  std::vector<double> density;         // rho, kg/m^3: its integral is the material's mass
  std::vector<std::uint8_t> material;  // fill >= grid_material_fill
};

// The fields from sums: those of coarse_grain (weight 1), or their time integral over a window
// (sum over steps of dt * sums, weight = sum of dt): then rho is the time average of the density
// and every other field the mass-weighted time average, momentum / rho and (rho f) / rho.
template <int D>
GridFields<D> grid_fields(const GridSpec<D>& grid, const std::vector<double>& sums, double weight);

}  // namespace granmps
