// The seed paper's three regions of a collapsing column, per particle: the quasi-static core, the
// flowing layer and the free-falling top; their statistics over time, the static-flowing
// interface along x and the fit of the flowing layer's velocity profile (docs/method.md, Flow
// regimes).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "core/particles.hpp"

namespace granmps {

// The values of the "regime" particle field; walls and dummies are none.
enum class Regime : std::int32_t { none = 0, quasi_static = 1, flowing = 2, free_fall = 3 };
inline constexpr int regime_count = 3;                 // quasi_static, flowing, free_fall
std::string regime_name(int r);                        // r = 1..3: "quasi_static", ...
inline constexpr const char* regime_field = "regime";  // the particle field
inline constexpr const char* acceleration_field = "acceleration";
// The averages over time that the classification reads (advance_regime_averages).
inline constexpr const char* averaged_pressure_field = "regime_pressure";
inline constexpr const char* averaged_inertial_number_field = "regime_I";
inline constexpr const char* averaged_acceleration_field = "regime_acceleration";

// The thresholds of the classification (case keys regimes.*; docs/method.md, Flow regimes).
struct RegimeThresholds {
  // Quasi-static below this inertial number: GDR MiDi (2004, Eur. Phys. J. E 14:341) places the
  // quasi-static regime at I < 1e-3, where grain inertia is negligible.
  double quasi_static_inertial_number = 1e-3;
  // Free fall where the contacts carry little of the weight above, p < this fraction of the
  // overburden rho |g_y| (h - y) ...
  double free_fall_pressure_fraction = 0.1;
  // ... and the acceleration is within this fraction of |g| of g: a grain held by its contacts
  // (quasi-static or flowing) accelerates at a small fraction of g, a falling one at most g; the
  // midpoint also takes the top of a tall column, which falls at 0.6-0.7 g in the MPS solution
  // while the material below starts to give way (docs/method.md, Flow regimes).
  double free_fall_acceleration_tolerance = 0.5;
  // The averaging time of the fields the classification reads (advance_regime_averages), s.
  double averaging_time = 0.0;
};

// Registers the averaged fields (state: carried from step to step, in checkpoints), before a run
// loads a checkpoint.
template <int D>
void register_regime_averages(ParticleSet<D>& particles);

// After a step of dt: each average moves towards the step's pressure, I and acceleration by
// min(1, dt / tau), an exponential average over the time tau (tau = 0: the step's own values).
// The MPS pressure, and I and the acceleration with it, swing from step to step (in the a = 7
// collapse at 20 across L0 the pressure of a step at t = 0.2 s was positive on 45% of the grains
// against 88-93% in the frames either side), which would flip the regimes with them.
template <int D>
void advance_regime_averages(ParticleSet<D>& particles, double dt, double tau);

// Sets the "regime" field (registering it, Output::yes, when missing) of every particle from
// the averages of its pressure, I and acceleration (advance_regime_averages): free fall first,
// then quasi-static or flowing by I.
// The overburden's h is the top of the material in the particle's column of the floor (bins one
// spacing wide along x, and z in 3D).
template <int D>
void classify_regimes(ParticleSet<D>& particles, const Vec<D>& gravity, double density,
                      double spacing, const RegimeThresholds& thresholds);

// One region's statistics over its particles: area (2D, m^2 per metre of depth) or volume (3D,
// m^3) as particles times spacing^D; mean and standard deviation of tau_xy (Pa), of |tau_xy| (Pa),
// of the mobilised friction |tau_xy|/p (over the particles with p > 0) and of |u| (m/s).
struct RegionStats {
  std::size_t particles = 0;
  double size = 0.0;
  double tau_mean = 0.0, tau_std = 0.0, abs_tau_mean = 0.0, abs_tau_std = 0.0;
  double friction_mean = 0.0, friction_std = 0.0, speed_mean = 0.0, speed_std = 0.0;
};

template <int D>
std::vector<RegionStats> region_stats(const ParticleSet<D>& particles, double spacing);

// The regimes.csv columns (t_s, t_star, then each region's RegionStats) and one row's values.
// tau_xy is the stress of the step (a snapshot, with the pressure's step-to-step noise):
// regime_table averages the rows over a window of time.
std::vector<std::string> regime_columns(int dimension);
std::vector<double> regime_row(double time, double t_star, const std::vector<RegionStats>& stats);

// The static-flowing interface along x, in bins one spacing wide from x_lo (all z in 3D): h is
// the surface (surface_profile of measures.hpp); y_interface the top of the quasi-static layer
// on the floor: cells one spacing high from y = 0 up, the cells where quasi-static particles are
// the majority, to the first that is not. Bins without material are left out.
struct InterfaceProfile {
  std::vector<double> x, h, y_interface;  // m
};

template <int D>
InterfaceProfile static_interface(const ParticleSet<D>& particles, double x_lo, double x_hi,
                                  double spacing);

// The straight-line fit u(y) of the flowing layer on a vertical section at x_s: the mean
// horizontal velocity of the flowing particles within one spacing of the section, in bins one
// spacing high, fitted by least squares between the interface and the surface there.
struct FlowingFit {
  double y_interface = 0.0, h = 0.0;    // m
  int bins = 0;                         // bins fitted; fewer than 3: no fit (NaN figures)
  double slope = 0.0, intercept = 0.0;  // 1/s, m/s: u = intercept + slope * y
  double r_squared = 0.0;               // coefficient of determination of the bin means
};

template <int D>
FlowingFit fit_flowing_layer(const ParticleSet<D>& particles, const InterfaceProfile& interface,
                             double x_s, double spacing);

}  // namespace granmps
