// Quantities that users read in the time series and summary.json: front position, height at the
// wall or on the axis, kinetic energy, peak speed.
#pragma once
#include <vector>

#include "cases/builder.hpp"
#include "core/particles.hpp"

namespace granmps {

struct FlowMeasures {
  double front = 0.0;           // m: x of the leading edge (right-hand front if symmetric)
  double height = 0.0;          // m: height at the back wall, or on the axis (no droplets)
  double kinetic_energy = 0.0;  // J (per metre of depth in 2D)
  double max_speed = 0.0;       // m/s
};

// The front is the furthest point where the deposit is at least 2 l0 thick, reached from the
// column through occupied columns only, so that single saltating particles and detached drops
// do not count. Thickness is measured in bins of one spacing along x.
template <int D>
FlowMeasures measure_flow(const ParticleSet<D>& particles, const CaseInfo& info, double density);

}  // namespace granmps
