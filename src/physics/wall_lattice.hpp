// A tank's walls as a lattice of sites, made particles only within reach of the material
// (docs/method.md, Walls): a wall or dummy particle that no material particle reaches through
// a pair of neighbour radii takes part in no operator of the step, so it need not exist.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "core/particles.hpp"

namespace granmps {

// The walls and dummy layers of a tank whose inner region is x in [x_lo, x_lo + nx l0], y >= 0
// (and z in [0, nz l0] in 3D), up to y = ny l0, on sites (i + 1/2, j + 1/2, k + 1/2) l0 from
// (x_lo, 0, 0). A site belongs to the wall whose depth (in layers, 0 at the inner face) is the
// largest that claims it; the first wall_layers are wall particles, the rest dummies. Each site
// records the faces it lies behind (wall_faces: a corner's two or three), by which the walls'
// laws tell the floor, the end walls and the side walls apart.
template <int D>
struct TankLattice {
  using Index = std::array<int, 3>;  // (i, j, k); k = 0 in 2D

  double x_lo = 0.0;
  int nx = 0, ny = 0, nz = 0;
  bool left = true, right = true;  // the end walls at x_lo and x_lo + nx l0
  bool periodic_x = false;         // the tank wraps along x (an incline): no end walls
  int layers = 0, wall_layers = 0;
  double l0 = 0.0;
  std::int32_t first_id = 0;  // the particle id of the site with linear index 0

  // The sites' index box [lo, hi) (walls and the tank's inside).
  Index lo() const { return {left ? -layers : 0, -layers, D == 3 ? -layers : 0}; }
  Index hi() const { return {right ? nx + layers : nx, ny, D == 3 ? nz + layers : 1}; }
  // The faces a site lies behind; 0: no site (inside the tank).
  std::int32_t faces(const Index& s) const;
  // Wall or dummy, for a site (faces(s) != 0).
  Kind kind(const Index& s) const;
  Vec<D> position(const Index& s) const;
  // The site nearest x (clamped into the index box).
  Index nearest(const Vec<D>& x) const;
  std::int32_t id(const Index& s) const;
  // Sites of the box, walls and inside: an upper bound of the walls' particle count.
  double box_sites() const;
  // The number of wall and dummy sites (all of the walls).
  double wall_sites() const;
};

// Adds the sites of each index box [lo, hi) as wall and dummy particles of wall group
// tank_walls (boxes must not overlap); returns how many.
template <int D>
std::size_t add_lattice_sites(
    ParticleSet<D>& ps, const TankLattice<D>& t,
    const std::vector<std::array<typename TankLattice<D>::Index, 2>>& boxes);

// Which of a lattice's sites are particles: those within `reach` of a material particle, found
// in bricks of brick^D sites (a site is kept when its brick is at most ceil(reach / (brick l0))
// bricks from a brick that holds material, so that every site within reach is kept), or all of
// them. Stateless between calls: it reads which bricks are particles from the particles
// themselves, so that a restart, a retried step or a removed particle need nothing of it.
template <int D>
class WallSites {
 public:
  static constexpr int brick = 2;  // sites a brick spans along each axis
  // Adds the sites of the bricks within reach that are not particles yet; when more than
  // drop_share of the lattice's particles lie in bricks beyond reach, removes those (a removal
  // permutes every field, so it waits until it pays). Returns whether it changed the particles.
  static constexpr double drop_share = 0.25;
  bool update(ParticleSet<D>& ps, const TankLattice<D>& t, double reach, bool all);

 private:
  std::array<int, 3> bricks_{};  // along each axis
  std::vector<char> needed_, present_, line_;
  std::size_t brick_of(const TankLattice<D>& t, const typename TankLattice<D>::Index& s) const;
  void dilate(std::vector<char>& v, int axis, int by, bool periodic);
};

extern template struct TankLattice<2>;
extern template struct TankLattice<3>;
extern template class WallSites<2>;
extern template class WallSites<3>;

}  // namespace granmps
