// The neighbour lists of the step (docs/method.md, Neighbours and memory): built, or kept from an
// earlier step while they hold, with the wall sites within reach of the material.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <utility>

#include "solver/solver.hpp"

namespace granmps {

template <int D>
void Solver<D>::build_neighbors() {
  // Wall particles added or removed sit out of cell order: sorted now, so that the lists and the
  // loops over them read the neighbours near each other in memory.
  update_wall_sites();
  // Distributed, the own particles and the ghosts after them keep their places (the halo's
  // lists name them).
  build_lists(dist_            ? NeighborList<D>::Sort::never
              : walls_changed_ ? NeighborList<D>::Sort::always
                               : NeighborList<D>::Sort::when_disordered);
  walls_changed_ = false;
  ps_.vector("list_position") = ps_.position();
  list_stamp_ = layout_stamp();
  ++stats_.neighbor_builds;
}

// Verlet lists (Verlet 1967; docs/method.md, Neighbours and memory): a list of all pairs within
// rmax + skin at list_position holds every pair within rmax while each particle lies within skin/2
// of its list_position. This step moves a particle to r* and r^{n+1} by at most dt |u|, which
// is bounded here by twice dt (max |u^n| + dt |g|); check_lists_hold makes sure. While they hold,
// a list built for other particles (a retry's restored state, a restart) is built again at
// list_position in the particles' order: the lists the run that kept them holds.
template <int D>
void Solver<D>::update_neighbors() {
  if (dist_ || !s_.keep_neighbor_lists || walls_changed_) {
    build_neighbors();
    return;
  }
  const auto [moved, speed] = list_motion();
  const double ahead = 2.0 * dt_ * (speed + dt_ * norm(s_.gravity));
  if (moved + ahead >= 0.5 * s_.neighbor_skin * s_.spacing) {
    build_neighbors();
    return;
  }
  if (layout_stamp() == list_stamp_) return;
  auto& x = ps_.position();
  auto& built_at = ps_.vector("list_position");
  x.swap(built_at);
  build_lists(NeighborList<D>::Sort::never);
  x.swap(built_at);
  list_stamp_ = layout_stamp();
}

// The lists of all pairs within the largest radius plus the skin, at the particles' positions,
// the particles in rows of the lattice's spacing (NeighborList::build).
template <int D>
void Solver<D>::build_lists(typename NeighborList<D>::Sort sort) {
  neighbors_.build(ps_, s_.domain, s_.list_radius(), sort, s_.spacing);
}

// Only where this step kept the lists of an earlier one: lists built at its start hold as in a
// run that builds them every step (the skin covers a step at the Courant number).
template <int D>
void Solver<D>::check_lists_hold() const {
  if (dist_ || !s_.keep_neighbor_lists || stats_.neighbor_builds > 0) return;
  const double moved = list_motion().first;
  const double half_skin = 0.5 * s_.neighbor_skin * s_.spacing;
  if (moved >= half_skin)
    throw StepFailure(fmt::format(
        "a particle moved {:.3g} l0 from where the neighbour lists were built, half the skin "
        "(numerics.neighbor_skin = {:g} l0) or more, at t = {:.6g} s with dt = {:.3g} s",
        moved / s_.spacing, s_.neighbor_skin, time_, dt_));
}

template <int D>
std::pair<double, double> Solver<D>::list_motion() const {
  const auto& x = ps_.position();
  const auto& built_at = ps_.vector("list_position");
  const auto& u = ps_.velocity();
  const Box<D>& box = s_.domain;
  const std::size_t n = ps_.size();
  double moved2 = 0.0, speed2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : moved2, speed2)
  for (std::size_t i = 0; i < n; ++i) {
    moved2 = std::max(moved2, norm2(box.displacement(built_at[i], x[i])));
    speed2 = std::max(speed2, norm2(u[i]));
  }
  return {std::sqrt(moved2), std::sqrt(speed2)};
}

template <int D>
std::uint64_t Solver<D>::layout_stamp() const {
  const auto& id = ps_.integer("id");
  const auto& built_at = ps_.vector("list_position");
  const std::size_t n = ps_.size();
  // splitmix64's finaliser over each particle's id and coordinates, folded in fixed chunks (the
  // same digest on any thread count) and then in chunk order.
  const auto mix = [](std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  constexpr std::size_t chunks = 64;
  std::array<std::uint64_t, chunks> part{};
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    std::uint64_t h = c;
    for (std::size_t i = n * c / chunks; i < n * (c + 1) / chunks; ++i) {
      h = mix(h ^ static_cast<std::uint64_t>(static_cast<std::uint32_t>(id[i])));
      for (int k = 0; k < D; ++k) h = mix(h ^ std::bit_cast<std::uint64_t>(built_at[i][k]));
    }
    part[c] = h;
  }
  std::uint64_t h = mix(n);
  for (const std::uint64_t v : part) h = mix(h ^ v);
  return h;
}

template <int D>
void Solver<D>::update_wall_sites() {
  if (!s_.tank_walls) return;
  // A wall particle enters the step through a material particle's list (radius rmax + skin)
  // and reads, for its own number density and PPE row, the sites within rmax of it: sites
  // farther than their sum from all the material take part in nothing (docs/method.md, Walls).
  walls_changed_ |= wall_sites_.update(ps_, *s_.tank_walls,
                                       (2.0 * s_.largest_re() + s_.neighbor_skin) * s_.spacing,
                                       s_.all_wall_sites);
}

#define GRANMPS_SOLVER_NEIGHBORS(D)                                     \
  template void Solver<D>::build_neighbors();                           \
  template void Solver<D>::update_neighbors();                          \
  template void Solver<D>::build_lists(typename NeighborList<D>::Sort); \
  template void Solver<D>::check_lists_hold() const;                    \
  template std::pair<double, double> Solver<D>::list_motion() const;    \
  template std::uint64_t Solver<D>::layout_stamp() const;               \
  template void Solver<D>::update_wall_sites();
GRANMPS_SOLVER_NEIGHBORS(2)
GRANMPS_SOLVER_NEIGHBORS(3)
#undef GRANMPS_SOLVER_NEIGHBORS

}  // namespace granmps
