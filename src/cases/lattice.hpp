// The lattice that every case type fills: fluid blocks, tank walls with their dummy layers, and
// gates, on sites (i + 1/2) l0 from an origin, with a guard against more particles than this
// machine's memory holds.
#pragma once
#include <cstddef>
#include <functional>
#include <string>

#include "config/case_params.hpp"
#include "core/particles.hpp"
#include "solver/settings.hpp"

namespace granmps {

// The memory a particle may take at most, bytes: the peak per particle with AMG at 1e6 particles
// in 2D, with room (docs/performance.md).
inline constexpr double bytes_per_particle_budget = 2500.0;

// The largest particle count this machine can hold: its memory over bytes_per_particle_budget,
// and never beyond the 32-bit particle ids.
double max_particles();

// Thrown by the generators before they allocate more than max_particles(); build_case turns it
// into a CaseError on numerics.spacing.
struct TooManyParticles {
  double sites;
};

// Throws TooManyParticles when `existing` particles and `more` would exceed max_particles().
void check_room(std::size_t existing, double more);

// Lattice cells in a length (rounded up), refused beyond what any case could hold.
int cells(double length, double l0);

// Number of lattice spacings in a length that must be a whole number of them; fails on `key`.
int whole_spacings(const CaseParams& p, const std::string& key, double length, double l0);

// The walls of a tank whose inner region is x in [x_lo, x_lo + nx l0], y >= 0 (and z in
// [0, nz l0] in 3D), up to y = ny l0, with `layers` layers of which the first wall_layers are
// wall particles (TankLattice): recorded in the settings, whose solver makes their sites
// particles within reach of the material (docs/method.md, Walls).
template <int D>
void add_tank_walls(SolverSettings<D>& s, double x_lo, int nx, int ny, int nz, bool left,
                    bool right, int layers, int wall_layers, double l0);

// A gate: a wall of `layers` lattice columns starting at x_face and extending away from the
// column (direction +1 or -1), from the floor to height ny l0; wall group gate_walls.
template <int D>
void add_gate(ParticleSet<D>& ps, double x_face, int direction, int ny, int nz, int layers,
              int wall_layers, double l0);

// Fluid on the lattice sites whose centres lie in the box [lo, hi] (and inside(x), where
// given: a cylinder), with hydrostatic pressure rho |g| (top - y) below the block's top; returns
// how many.
template <int D>
int add_fluid_block(ParticleSet<D>& ps, const Vec<D>& lo, const Vec<D>& hi, double x_origin,
                    double l0, double rho_g,
                    const std::function<bool(const Vec<D>&)>& inside = nullptr);

}  // namespace granmps
