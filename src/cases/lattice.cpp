#include "cases/lattice.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include <unistd.h>

namespace granmps {

double max_particles() {
  const double memory = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) *
                        static_cast<double>(::sysconf(_SC_PAGE_SIZE));
  return std::min(memory / bytes_per_particle_budget, 2.0e9);
}

void check_room(std::size_t existing, double more) {
  if (static_cast<double>(existing) + more > max_particles())
    throw TooManyParticles{static_cast<double>(existing) + more};
}

int cells(double length, double l0) {
  const double n = std::ceil(length / l0 - 1e-9);
  check_room(0, n);
  return static_cast<int>(n);
}

int whole_spacings(const CaseParams& p, const std::string& key, double length, double l0) {
  const double n = length / l0;
  check_room(0, n);
  const long long k = std::llround(n);
  if (k < 1 || std::abs(n - static_cast<double>(k)) > 1e-6 * std::max(1.0, n))
    p.fail(key, fmt::format("must be a whole number of spacings (l0 = {} m gives {:.4f})", l0, n));
  return static_cast<int>(k);
}

template <int D>
void add_tank_walls(SolverSettings<D>& s, double x_lo, int nx, int ny, int nz, bool left,
                    bool right, int layers, int wall_layers, double l0) {
  TankLattice<D> t;
  t.x_lo = x_lo;
  t.nx = nx;
  t.ny = ny;
  t.nz = D == 3 ? nz : 0;
  t.left = left;
  t.right = right;
  t.layers = layers;
  t.wall_layers = wall_layers;
  t.l0 = l0;
  s.tank_walls = t;
}

template <int D>
void add_gate(ParticleSet<D>& ps, double x_face, int direction, int ny, int nz, int layers,
              int wall_layers, double l0) {
  for (int k = 0; k < (D == 3 ? nz : 1); ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < layers; ++i) {
        Vec<D> x = Vec<D>::zero();
        x[0] = x_face + direction * (i + 0.5) * l0;
        x[1] = (j + 0.5) * l0;
        if constexpr (D == 3) x[2] = (k + 0.5) * l0;
        const std::size_t id = ps.add(x, i < wall_layers ? Kind::wall : Kind::dummy, gate_walls);
        ps.integer("wall_faces")[id] = wall_face(0, -direction);  // facing the column
      }
}

template <int D>
int add_fluid_block(ParticleSet<D>& ps, const Vec<D>& lo, const Vec<D>& hi, double x_origin,
                    double l0, double rho_g, const std::function<bool(const Vec<D>&)>& inside) {
  // Sites are at x_origin + (i + 0.5) l0 along x and (j + 0.5) l0 along y and z.
  const auto first = [&](double a, double origin) {
    return std::ceil((a - origin) / l0 - 0.5 - 1e-9);
  };
  const auto last = [&](double b, double origin) {
    return std::floor((b - origin) / l0 - 0.5 + 1e-9);
  };
  double sites = 1.0;
  for (int d = 0; d < D; ++d) {
    const double origin = d == 0 ? x_origin : 0.0;
    sites *= std::max(0.0, last(hi[d], origin) - first(lo[d], origin) + 1.0);
  }
  check_room(ps.size(), sites);  // before any index below is cast to int
  int count = 0;
  const auto index = [](double v) { return static_cast<int>(v); };
  const int k0 = D == 3 ? index(first(lo[D - 1], 0.0)) : 0;
  const int k1 = D == 3 ? index(last(hi[D - 1], 0.0)) : 0;
  for (int k = k0; k <= k1; ++k)
    for (int j = index(first(lo[1], 0.0)); j <= index(last(hi[1], 0.0)); ++j)
      for (int i = index(first(lo[0], x_origin)); i <= index(last(hi[0], x_origin)); ++i) {
        Vec<D> x = Vec<D>::zero();
        x[0] = x_origin + (i + 0.5) * l0;
        x[1] = (j + 0.5) * l0;
        if constexpr (D == 3) x[2] = (k + 0.5) * l0;
        if (inside && !inside(x)) continue;
        const std::size_t id = ps.add(x, Kind::fluid);
        ps.pressure()[id] = rho_g * std::max(0.0, hi[1] - x[1]);
        ++count;
      }
  return count;
}

template void add_tank_walls(SolverSettings<2>&, double, int, int, int, bool, bool, int, int,
                             double);
template void add_tank_walls(SolverSettings<3>&, double, int, int, int, bool, bool, int, int,
                             double);
template void add_gate(ParticleSet<2>&, double, int, int, int, int, int, double);
template void add_gate(ParticleSet<3>&, double, int, int, int, int, int, double);
template int add_fluid_block(ParticleSet<2>&, const Vec<2>&, const Vec<2>&, double, double, double,
                             const std::function<bool(const Vec<2>&)>&);
template int add_fluid_block(ParticleSet<3>&, const Vec<3>&, const Vec<3>&, double, double, double,
                             const std::function<bool(const Vec<3>&)>&);

}  // namespace granmps
