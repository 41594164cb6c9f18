#include "physics/wall_lattice.hpp"

#include <algorithm>
#include <cmath>

namespace granmps {

template <int D>
std::int32_t TankLattice<D>::faces(const Index& s) const {
  const auto [i, j, k] = s;
  // The walls behind whose faces the site lies: their depths and face bits.
  const std::array<std::pair<int, std::int32_t>, 5> walls = {
      {{j < 0 ? -j - 1 : -1, wall_face(1, +1)},
       {i < 0 ? -i - 1 : -1, wall_face(0, +1)},
       {i >= nx ? i - nx : -1, wall_face(0, -1)},
       {D == 3 && k < 0 ? -k - 1 : -1, wall_face(2, +1)},
       {D == 3 && k >= nz ? k - nz : -1, wall_face(2, -1)}}};
  std::int32_t f = 0;
  for (const auto& [depth, face] : walls)
    if (depth >= 0) f |= face;
  return f;
}

template <int D>
Kind TankLattice<D>::kind(const Index& s) const {
  const auto [i, j, k] = s;
  const int depth = std::max({j < 0 ? -j - 1 : -1, i < 0 ? -i - 1 : -1, i >= nx ? i - nx : -1,
                              D == 3 && k < 0 ? -k - 1 : -1, D == 3 && k >= nz ? k - nz : -1});
  return depth < wall_layers ? Kind::wall : Kind::dummy;
}

template <int D>
Vec<D> TankLattice<D>::position(const Index& s) const {
  Vec<D> x = Vec<D>::zero();
  x[0] = x_lo + (s[0] + 0.5) * l0;
  x[1] = (s[1] + 0.5) * l0;
  if constexpr (D == 3) x[2] = (s[2] + 0.5) * l0;
  return x;
}

template <int D>
typename TankLattice<D>::Index TankLattice<D>::nearest(const Vec<D>& x) const {
  const Index a = lo(), b = hi();
  Index s{0, 0, 0};
  const double origin[3] = {x_lo, 0.0, 0.0};
  for (int k = 0; k < D; ++k) {
    const double c = std::floor((x[k] - origin[k]) / l0);
    // NaN and far strays clamp into the box too (the comparisons are false for a NaN).
    s[static_cast<std::size_t>(k)] = c >= a[k] ? (c < b[k] ? static_cast<int>(c) : b[k] - 1) : a[k];
  }
  return s;
}

template <int D>
std::int32_t TankLattice<D>::id(const Index& s) const {
  const Index a = lo(), b = hi();
  const long linear =
      (s[0] - a[0]) + static_cast<long>(b[0] - a[0]) *
                          ((s[1] - a[1]) + static_cast<long>(b[1] - a[1]) * (s[2] - a[2]));
  return first_id + static_cast<std::int32_t>(linear);
}

template <int D>
double TankLattice<D>::box_sites() const {
  const Index a = lo(), b = hi();
  return double(b[0] - a[0]) * double(b[1] - a[1]) * double(b[2] - a[2]);
}

template <int D>
double TankLattice<D>::wall_sites() const {
  const double inside = double(nx) * double(ny) * (D == 3 ? double(nz) : 1.0);
  return box_sites() - inside;
}

template <int D>
std::size_t add_lattice_sites(
    ParticleSet<D>& ps, const TankLattice<D>& t,
    const std::vector<std::array<typename TankLattice<D>::Index, 2>>& boxes) {
  using Index = typename TankLattice<D>::Index;
  const auto for_each_site = [&](auto&& f) {
    for (const auto& [lo, hi] : boxes)
      for (int k = lo[2]; k < hi[2]; ++k)
        for (int j = lo[1]; j < hi[1]; ++j)
          for (int i = lo[0]; i < hi[0]; ++i)
            if (const Index s{i, j, k}; t.faces(s) != 0) f(s);
  };
  std::size_t count = 0;
  for_each_site([&](const Index&) { ++count; });
  std::size_t at = ps.size();
  ps.resize(at + count);  // every other field of the new particles is zero
  auto& x = ps.position();
  auto& kind = ps.kind();
  auto& id = ps.integer("id");
  auto& group = ps.integer("group");
  auto& faces = ps.integer("wall_faces");
  for_each_site([&](const Index& s) {
    x[at] = t.position(s);
    kind[at] = static_cast<std::int32_t>(t.kind(s));
    id[at] = t.id(s);
    group[at] = tank_walls;
    faces[at] = t.faces(s);
    ++at;
  });
  return count;
}

template <int D>
std::size_t WallSites<D>::brick_of(const TankLattice<D>& t,
                                   const typename TankLattice<D>::Index& s) const {
  const auto lo = t.lo();
  std::size_t b = 0;
  for (int a = 2; a >= 0; --a)
    b = b * static_cast<std::size_t>(bricks_[a]) + static_cast<std::size_t>((s[a] - lo[a]) / brick);
  return b;
}

// Marks every brick within `by` bricks of a marked one along `axis` (wrapping where periodic):
// applied along each axis in turn, within `by` bricks along all of them (a cube).
template <int D>
void WallSites<D>::dilate(std::vector<char>& v, int axis, int by, bool periodic) {
  const int n = bricks_[axis];
  std::size_t stride = 1;
  for (int a = 0; a < axis; ++a) stride *= static_cast<std::size_t>(bricks_[a]);
  const std::size_t lines = v.size() / static_cast<std::size_t>(n);
  line_.resize(static_cast<std::size_t>(n));
  for (std::size_t l = 0; l < lines; ++l) {
    const std::size_t start = (l / stride) * stride * static_cast<std::size_t>(n) + l % stride;
    const auto at = [&](int b) -> char& { return v[start + static_cast<std::size_t>(b) * stride]; };
    for (int b = 0; b < n; ++b) line_[static_cast<std::size_t>(b)] = at(b);
    for (int b = 0; b < n; ++b) {
      char any = 0;
      for (int d = -by; d <= by && !any; ++d) {
        int c = b + d;
        if (periodic) c = ((c % n) + n) % n;
        if (c >= 0 && c < n) any = line_[static_cast<std::size_t>(c)];
      }
      at(b) = any;
    }
  }
}

template <int D>
bool WallSites<D>::update(ParticleSet<D>& ps, const TankLattice<D>& t, double reach, bool all) {
  using Index = typename TankLattice<D>::Index;
  const Index lo = t.lo(), hi = t.hi();
  std::size_t total = 1;
  for (int a = 0; a < 3; ++a) {
    bricks_[a] = (hi[a] - lo[a] + brick - 1) / brick;
    total *= static_cast<std::size_t>(bricks_[a]);
  }
  const auto& x = ps.position();
  const auto& kind = ps.kind();
  const auto& group = ps.integer("group");
  const std::size_t n = ps.size();
  needed_.assign(total, all ? 1 : 0);
  if (!all) {
    for (std::size_t i = 0; i < n; ++i)
      if (is_fluid(kind[i])) needed_[brick_of(t, t.nearest(x[i]))] = 1;
    const int by = static_cast<int>(std::ceil(reach / (brick * t.l0) - 1e-9));
    for (int a = 0; a < D; ++a) dilate(needed_, a, by, a == 0 && t.periodic_x);
  }
  const auto lattice_particle = [&](std::size_t i) {
    return !is_fluid(kind[i]) && group[i] == tank_walls;
  };
  present_.assign(total, 0);
  std::size_t lattice_particles = 0, beyond = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!lattice_particle(i)) continue;
    const std::size_t b = brick_of(t, t.nearest(x[i]));
    present_[b] = 1;
    ++lattice_particles;
    beyond += needed_[b] ? 0 : 1;
  }
  bool changed = false;
  if (beyond > 0 &&
      static_cast<double>(beyond) > drop_share * static_cast<double>(lattice_particles)) {
    std::vector<std::uint32_t> keep;
    keep.reserve(n - beyond);
    for (std::size_t i = 0; i < n; ++i)
      if (!lattice_particle(i) || needed_[brick_of(t, t.nearest(x[i]))])
        keep.push_back(static_cast<std::uint32_t>(i));
    ps.permute(keep);
    changed = true;
  }
  std::vector<std::array<Index, 2>> boxes;
  for (int bk = 0; bk < bricks_[2]; ++bk)
    for (int bj = 0; bj < bricks_[1]; ++bj)
      for (int bi = 0; bi < bricks_[0]; ++bi) {
        const Index b{bi, bj, bk};
        const std::size_t linear =
            static_cast<std::size_t>(bi + bricks_[0] * (bj + static_cast<long>(bricks_[1]) * bk));
        if (!needed_[linear] || present_[linear]) continue;
        Index a{}, z{};
        bool inside = true;  // the brick holds no wall site
        for (int ax = 0; ax < 3; ++ax) {
          a[ax] = lo[ax] + b[ax] * brick;
          z[ax] = std::min(a[ax] + brick, hi[ax]);
          const int inner_hi = ax == 0 ? t.nx : ax == 1 ? t.ny : (D == 3 ? t.nz : 1);
          inside = inside && a[ax] >= 0 && z[ax] <= inner_hi;
        }
        if (!inside) boxes.push_back({a, z});
      }
  if (!boxes.empty()) changed |= add_lattice_sites(ps, t, boxes) > 0;
  return changed;
}

template struct TankLattice<2>;
template struct TankLattice<3>;
template class WallSites<2>;
template class WallSites<3>;
template std::size_t add_lattice_sites(ParticleSet<2>&, const TankLattice<2>&,
                                       const std::vector<std::array<TankLattice<2>::Index, 2>>&);
template std::size_t add_lattice_sites(ParticleSet<3>&, const TankLattice<3>&,
                                       const std::vector<std::array<TankLattice<3>::Index, 2>>&);

}  // namespace granmps
