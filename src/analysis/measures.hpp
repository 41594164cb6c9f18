// Quantities that users read in the time series and summary.json: the free surface h(x), the
// front and the tip, the height at the wall or on the axis, kinetic energy, peak speed
// (docs/method.md, Quantities).
#pragma once
#include <vector>

#include "cases/builder.hpp"
#include "core/particles.hpp"

namespace granmps {

// The free surface h(x) in bins one spacing wide from x_lo: in each bin the top (m above the
// floor, y = 0, to the particles' upper edge) of the material standing on the floor, up to the
// first gap of more than 2 l0 in the bin and its two neighbours, so that a saltating particle
// above the deposit does not count; with each bin's particle count and leading edge (the
// furthest particle's x + l0/2).
struct SurfaceProfile {
  double x_lo = 0.0, width = 0.0;  // m: the first bin's left edge, and the bins' width
  std::vector<int> count;
  std::vector<double> top, reach;  // m

  double centre(std::size_t b) const { return x_lo + (static_cast<double>(b) + 0.5) * width; }
};

// In 3D only the particles with z in [z_lo, z_hi) count (a strip along x).
template <int D>
SurfaceProfile surface_profile(const ParticleSet<D>& particles, double x_lo, double x_hi, double l0,
                               double z_lo = -1e300, double z_hi = 1e300);

// 3D: the surface in strips one spacing wide along x across the tank's width (info.width), from
// x_lo: the strips' mean, the middle strip's (the two middle ones averaged, for an even count)
// and the wall strips' (the two beside the side walls, averaged).
struct WidthSurfaces {
  SurfaceProfile mean, mid, wall;
};

template <int D>
WidthSurfaces width_surfaces(const ParticleSet<D>& particles, const CaseInfo& info, double x_lo);

// A cylinder's collapse (info.cylinder): the surface h(r) in bins one spacing wide from r = R0/2,
// in each of the azimuthal sectors (at least two spacings wide at R0: 2 to 16 over a quarter,
// four times as many over the full circle), and their mean.
struct RadialSurfaces {
  std::vector<SurfaceProfile> sectors;
  SurfaceProfile mean;
};

template <int D>
RadialSurfaces radial_surfaces(const ParticleSet<D>& particles, const CaseInfo& info);

// In 3D the front and the height are those of the strips' mean surface (WidthSurfaces), and the
// same figures are given at mid-width and beside the side walls.
struct FlowMeasures {
  double front = 0.0;   // m: x_f, where the deposit thins to front_thickness
  double tip = 0.0;     // m: leading edge of the furthest particle of the deposit
  double height = 0.0;  // m: height at the back wall, or on the axis (no droplets)
  double front_mid = 0.0, front_wall = 0.0;    // m, 3D: at mid-width and beside the side walls
  double height_mid = 0.0, height_wall = 0.0;  // m, 3D: the same for the height
  // m, a cylinder: the standard deviation over the sectors of their fronts, whose mean is front;
  // height is then on the axis
  double front_spread = 0.0;
  double kinetic_energy = 0.0;  // J (per metre of depth in 2D)
  double max_speed = 0.0;       // m/s
};

// The front and the tip on the bins reached from the column (the axis of a symmetric collapse,
// the back wall otherwise) across gaps of at most one empty bin, so that detached particles do
// not count.
// The front is the furthest point where h(x), linear between bin centres and falling to zero at
// the tip, is at least h_f = info.front_thickness thick: a physical thickness, the same at every
// resolution. Below one spacing (what a layer of particles resolves) it lies between the last
// bin centre and the tip.
double front_position(const SurfaceProfile& profile, double h_f, double* tip);

template <int D>
FlowMeasures measure_flow(const ParticleSet<D>& particles, const CaseInfo& info, double density);

}  // namespace granmps
