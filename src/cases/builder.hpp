// From a checked case file to particles, solver settings and the geometry the analysis needs.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "cases/params.hpp"
#include "core/particles.hpp"
#include "physics/rheology.hpp"
#include "solver/settings.hpp"

namespace granmps {

struct CaseInfo {
  std::string name;
  std::string type;  // tank, column, incline
  int dimension = 2;
  double end_time = 0.0;           // s
  double output_interval = 0.0;    // s
  double progress_interval = 2.0;  // wall s
  int timeseries_every = 1;
  bool write_vtu = true;
  // The flow regimes (output.regimes, for a mu(I) material) and their thresholds (regimes.*).
  bool regimes = false;
  double quasi_static_inertial_number = 1e-3, free_fall_pressure_fraction = 0.1,
         free_fall_acceleration_tolerance = 0.5;
  double regime_averaging_time = -1.0;     // s; negative: 0.02 sqrt(H/g) (RegimeOutputs)
  double checkpoint_wall_interval = 60.0;  // wall s; 0: off
  long checkpoint_every = 0;               // steps; 0: off
  int max_retries = 4;                     // retries of a failed step, halving dt each time
  double spacing = 0.0;                    // m
  double gravity = 9.81;                   // |g|, m/s^2

  // Column (or, for a tank case, its first block): x = 0 at the back wall, or on the axis of a
  // symmetric column.
  double L0 = 0.0, H0 = 0.0, aspect_ratio = 0.0;  // m, m, -
  bool symmetric = false;
  bool settle = false;
  double settle_time = 0.0;           // s
  std::vector<double> sections_x;     // m
  std::vector<double> lines_y;        // m
  std::vector<double> profile_times;  // s
  double front_thickness = 0.0;       // m: h_f of the front (docs/method.md, Quantities)

  double incline_angle = 0.0;                   // rad
  double incline_depth = 0.0;                   // m
  double domain_x_lo = 0.0, domain_x_hi = 0.0;  // inner tank extent along x, m
  double width = 0.0;  // inner tank extent along z (3D: between the side walls), m; 0 in 2D
  // A cylinder (column.shape = "cylinder", 3D): its axis at (axis_x, axis_z), m, and whether the
  // domain is the quarter x, z >= axis between two symmetry planes. L0 is its radius R0.
  bool cylinder = false, quarter = false;
  double axis_x = 0.0, axis_z = 0.0;
};

template <int D>
struct BuiltCase {
  SolverSettings<D> settings;
  std::unique_ptr<Rheology> rheology;
  CaseInfo info;
};

// Fills particles (fluid; a gate as wall group gate_walls) and returns the settings, with the
// tank's walls as a lattice (SolverSettings::tank_walls).
// Throws CaseError naming the key for inconsistent geometry.
template <int D>
BuiltCase<D> build_case(const CaseParams& params, ParticleSet<D>& particles);

// Builds the case in its dimension as a run would, only to check it (CaseError on bad geometry,
// too many particles); returns its particles: material and all, and the sites of the tank's
// walls (of which the solver makes particles those within reach of the material).
struct BuildCount {
  std::size_t material = 0, total = 0;
  double wall_sites = 0.0;
};
BuildCount check_build(const CaseParams& params);

// Removes the particles of a wall group (the gate of a settled column at release).
template <int D>
void remove_group(ParticleSet<D>& particles, int group);

}  // namespace granmps
