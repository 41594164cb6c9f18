#include "analysis/grid_fields.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace granmps {

namespace {

// A material particle (or its mirror image across a wall) as the gather reads it, packed in the
// order of its cell.
template <int D>
struct Packed {
  Vec<D> x;  // x wrapped into the period where x is periodic
  Vec<D> u;
  std::array<double, grid_particle_scalars.size()> f;
};

// The material's particles and their images binned in cells at least 2 w wide (a counting sort,
// in particle order within a cell): a node's support, +-2 w, then meets at most three cells along
// each axis.
template <int D>
struct Binning {
  Vec<D> lo;                       // corner of cell 0, m
  Vec<D> size;                     // cell widths, m
  std::array<int, D> cells{};      // along each axis
  std::vector<std::size_t> start;  // first packed particle of each cell; start[cells] = total
  std::vector<Packed<D>> particles;
};

// A particle or an image: its position and the particle it stands for.
template <int D>
struct Entry {
  Vec<D> x;
  std::size_t particle;
  std::size_t cell;
};

// The positions a particle's kernel mass is counted at: its own and, within 2 w of a wall, its
// mirror images across it (across two walls at an edge, three at a corner: every combination),
// so that the kernel mass beyond a wall folds back inside the tank (docs/method.md, Fields on a
// grid).
template <int D, typename Add>
void with_images(const GridSpec<D>& g, Vec<D> x, Add&& add) {
  const double reach = 2.0 * g.kernel_width;
  std::array<std::array<double, 3>, D> options{};  // per axis: the coordinates to take
  std::array<int, D> n{};
  int combinations = 1;
  for (int a = 0; a < D; ++a) {
    auto& o = options[static_cast<std::size_t>(a)];
    int& k = n[static_cast<std::size_t>(a)];
    o[static_cast<std::size_t>(k++)] = x[a];
    if (g.has_wall_lo[a] && x[a] - g.wall_lo[a] < reach)
      o[static_cast<std::size_t>(k++)] = 2.0 * g.wall_lo[a] - x[a];
    if (g.has_wall_hi[a] && g.wall_hi[a] - x[a] < reach)
      o[static_cast<std::size_t>(k++)] = 2.0 * g.wall_hi[a] - x[a];
    combinations *= k;
  }
  for (int c = 0; c < combinations; ++c) {
    int rest = c;
    for (int a = 0; a < D; ++a) {
      const int k = rest % n[static_cast<std::size_t>(a)];
      rest /= n[static_cast<std::size_t>(a)];
      x[a] = options[static_cast<std::size_t>(a)][static_cast<std::size_t>(k)];
    }
    add(x);
  }
}

template <int D>
Binning<D> bin_particles(const ParticleSet<D>& ps, const GridSpec<D>& g) {
  const double reach = 2.0 * g.kernel_width;
  const bool periodic = g.period_x > 0.0;
  Binning<D> b;
  for (int a = 0; a < D; ++a) {
    const double extent = (g.count[a] - 1) * g.spacing;
    if (a == 0 && periodic) {
      b.lo[a] = g.origin[a];
      b.cells[a] = std::max(1, static_cast<int>(std::floor(g.period_x / reach)));
      b.size[a] = g.period_x / b.cells[a];
    } else {
      b.lo[a] = g.origin[a] - reach;
      b.size[a] = reach;
      b.cells[a] = std::max(1, static_cast<int>(std::ceil((extent + 2.0 * reach) / reach)));
    }
  }
  std::size_t total_cells = 1;
  for (int a = 0; a < D; ++a) total_cells *= static_cast<std::size_t>(b.cells[a]);

  // The cell of a position; total_cells beyond every node's support.
  const auto cell_of = [&](const Vec<D>& x) {
    std::size_t c = 0, stride = 1;
    for (int a = 0; a < D; ++a) {
      double k = std::floor((x[a] - b.lo[a]) / b.size[a]);
      if (a == 0 && periodic)
        k = std::clamp(k, 0.0, b.cells[a] - 1.0);  // the wrapped x, at the upper edge by round-off
      else if (k < 0.0 || k >= b.cells[a])
        return total_cells;
      c += static_cast<std::size_t>(k) * stride;
      stride *= static_cast<std::size_t>(b.cells[a]);
    }
    return c;
  };
  const auto& x = ps.position();
  const auto& kind = ps.kind();
  std::vector<Entry<D>> entries;
  entries.reserve(ps.size());
  std::vector<std::size_t> count(total_cells + 1, 0);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (!is_fluid(kind[i])) continue;
    Vec<D> xi = x[i];
    if (periodic) xi[0] -= std::floor((xi[0] - g.origin[0]) / g.period_x) * g.period_x;
    with_images(g, xi, [&](const Vec<D>& at) {
      const std::size_t c = cell_of(at);
      if (c == total_cells) return;
      entries.push_back(Entry<D>{at, i, c});
      ++count[c];
    });
  }
  b.start.assign(total_cells + 1, 0);
  for (std::size_t c = 0; c < total_cells; ++c) b.start[c + 1] = b.start[c] + count[c];
  b.particles.resize(entries.size());
  std::vector<std::size_t> next(b.start.begin(), b.start.end() - 1);
  const auto& u = ps.velocity();
  std::array<const std::vector<double>*, grid_particle_scalars.size()> f{};
  for (std::size_t k = 0; k < f.size(); ++k) f[k] = &ps.scalar(grid_particle_scalars[k]);
  for (const Entry<D>& e : entries) {
    Packed<D>& p = b.particles[next[e.cell]++];
    p.x = e.x;
    p.u = u[e.particle];
    for (std::size_t k = 0; k < f.size(); ++k) p.f[k] = (*f[k])[e.particle];
  }
  return b;
}

}  // namespace

template <int D>
void coarse_grain(const ParticleSet<D>& ps, const GridSpec<D>& g, std::vector<double>& sums) {
  if (!(g.kernel_width > 0.0) || !(g.spacing > 0.0))
    throw std::logic_error("coarse_grain: the grid needs a spacing and a kernel width");
  if (g.period_x > 0.0 && g.period_x < 4.0 * g.kernel_width)
    throw std::logic_error("coarse_grain: the period is below the kernel's support");
  constexpr std::size_t per = grid_sums_per_node<D>;
  const Binning<D> b = bin_particles(ps, g);
  const std::size_t nodes = g.nodes();
  sums.assign(nodes * per, 0.0);
  const double w = g.kernel_width, inv_w = 1.0 / w, reach = 2.0 * w;
  double norm = g.particle_mass;
  for (int a = 0; a < D; ++a) norm *= inv_w;
  const bool periodic = g.period_x > 0.0;

  // Each node sums its own cells: any schedule gives the same sums.
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t n = 0; n < nodes; ++n) {
    const Vec<D> X = g.node(n);
    std::array<long, D> k0{}, span{};
    long cells_to_visit = 1;
    for (int a = 0; a < D; ++a) {
      long first = static_cast<long>(std::floor((X[a] - reach - b.lo[a]) / b.size[a]));
      long last = static_cast<long>(std::floor((X[a] + reach - b.lo[a]) / b.size[a]));
      if (a == 0 && periodic) {
        last = std::min(last, first + b.cells[a] - 1);  // each cell once
      } else {
        first = std::max(first, 0L);
        last = std::min(last, static_cast<long>(b.cells[a]) - 1);
      }
      k0[a] = first;
      span[a] = std::max(0L, last - first + 1);
      cells_to_visit *= span[a];
    }
    std::array<double, per> acc{};
    for (long v = 0; v < cells_to_visit; ++v) {
      std::size_t cell = 0, stride = 1;
      long rest = v;
      for (int a = 0; a < D; ++a) {
        long k = k0[a] + rest % span[a];
        rest /= span[a];
        if (a == 0 && periodic) k = ((k % b.cells[0]) + b.cells[0]) % b.cells[0];
        cell += static_cast<std::size_t>(k) * stride;
        stride *= static_cast<std::size_t>(b.cells[a]);
      }
      for (std::size_t j = b.start[cell]; j < b.start[cell + 1]; ++j) {
        const Packed<D>& p = b.particles[j];
        double phi = norm;
        for (int a = 0; a < D; ++a) {
          double d = p.x[a] - X[a];
          if (a == 0 && periodic) d -= g.period_x * std::round(d / g.period_x);
          phi *= cubic_bspline(d * inv_w);
        }
        if (phi == 0.0) continue;
        acc[0] += phi;
        for (int a = 0; a < D; ++a) acc[1 + static_cast<std::size_t>(a)] += phi * p.u[a];
        for (std::size_t k = 0; k < p.f.size(); ++k) acc[1 + D + k] += phi * p.f[k];
      }
    }
    std::copy(acc.begin(), acc.end(), sums.begin() + static_cast<std::ptrdiff_t>(n * per));
  }
}

template <int D>
GridFields<D> grid_fields(const GridSpec<D>& g, const std::vector<double>& sums, double weight) {
  constexpr std::size_t per = grid_sums_per_node<D>;
  const std::size_t nodes = g.nodes();
  if (sums.size() != nodes * per || !(weight > 0.0))
    throw std::logic_error("grid_fields: the sums do not match the grid");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  GridFields<D> f;
  f.velocity.assign(nodes, Vec<D>::zero());
  for (auto* v : {&f.speed, &f.pressure, &f.tau_xy, &f.shear_rate, &f.I, &f.mu, &f.solid_fraction,
                  &f.fill, &f.density})
    v->assign(nodes, nan);
  f.material.assign(nodes, 0);
  for (std::size_t n = 0; n < nodes; ++n) {
    const double* s = sums.data() + n * per;
    const double rho = s[0] / weight;
    f.density[n] = rho;
    f.fill[n] = rho / g.material_density;
    if (!(f.fill[n] >= grid_material_fill)) {
      for (int a = 0; a < D; ++a) f.velocity[n][a] = nan;
      continue;
    }
    f.material[n] = 1;
    // The weight cancels in every ratio: momentum / rho and (rho f) / rho.
    const double inv = 1.0 / s[0];
    for (int a = 0; a < D; ++a) f.velocity[n][a] = s[1 + a] * inv;
    f.speed[n] = norm(f.velocity[n]);
    f.pressure[n] = s[1 + D] * inv;
    f.tau_xy[n] = s[2 + D] * inv;
    f.shear_rate[n] = s[3 + D] * inv;
    f.I[n] = s[4 + D] * inv;
    f.mu[n] = s[5 + D] * inv;
    f.solid_fraction[n] = f.fill[n] * s[6 + D] * inv;
  }
  return f;
}

template void coarse_grain<2>(const ParticleSet<2>&, const GridSpec<2>&, std::vector<double>&);
template void coarse_grain<3>(const ParticleSet<3>&, const GridSpec<3>&, std::vector<double>&);
template GridFields<2> grid_fields<2>(const GridSpec<2>&, const std::vector<double>&, double);
template GridFields<3> grid_fields<3>(const GridSpec<3>&, const std::vector<double>&, double);

}  // namespace granmps
