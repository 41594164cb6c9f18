// The grid of a run (the [grid] keys; docs/method.md, Fields on a grid): its nodes over the
// tank, the writers of its fields (grid/grid_NNNNN.vti and .csv, grid.pvd) and the time window
// over which a frame averages them, as PIV averages its image pairs.
#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "analysis/grid_fields.hpp"
#include "cases/builder.hpp"
#include "config/case_params.hpp"
#include "io/checkpoint.hpp"
#include "io/pvd.hpp"

namespace granmps {

// The grid of a case: spacing grid.spacing and kernel width grid.kernel_width; nodes from the
// back wall to the end wall of the tank (CaseInfo domain_x_lo, domain_x_hi; over one period
// where x is periodic, x wrapping), from the floor y = 0 to the top of the material as built
// plus the kernel's support 2 w (so that the fill falls to zero inside the grid), and in 3D across
// the width from z = 0 to the tank's width. The first node lies on the back wall and on the floor.
// particles: the case as built (its material's top). Throws CaseError naming the key when the
// grid would be too large or the kernel wider than a quarter of the period.
template <int D>
GridSpec<D> case_grid(const CaseParams& params, const CaseInfo& info,
                      const ParticleSet<D>& particles, double material_density, bool periodic_x);

// grid.write, or where the case does not give it, whether it is a 2D column or incline.
bool case_writes_grid(const CaseParams& params);

// A warning where the kernel width is not a whole number of particle spacings (a lattice's
// constant and linear fields are then not reproduced exactly); empty otherwise.
std::string kernel_width_warning(double kernel_width, double spacing);

// The CSV columns of a grid: x_m, y_m (, z_m), u_m_s, v_m_s (, w_m_s), speed_m_s, p_Pa,
// tau_xy_Pa, shear_rate_1_s, I, mu, solid_fraction, fill, density_kg_m3; one row a node, in the
// node order of GridSpec; NaN ("nan") where the node is not in the material.
template <int D>
std::vector<std::string> grid_csv_columns();
template <int D>
void write_grid_csv(const std::filesystem::path& file, const GridSpec<D>& grid,
                    const GridFields<D>& fields);
// The same fields as VTK image data: velocity (3 components), speed, pressure, tau_xy,
// shear_rate, I, mu, solid_fraction, fill, density and the mask material (UInt8: 1 where the
// node is in the material).
template <int D>
void write_grid_vti(const std::filesystem::path& file, const GridSpec<D>& grid,
                    const GridFields<D>& fields, double time);

// A run's grid output: at each frame grid/grid_<frame>.vti, grid/grid_<frame>.csv and an entry
// of grid.pvd. With a time window W > 0 the frame at t_k averages the steps ending in
// (t_k - W, t_k], each weighted by its part of the window (its dt, the first one clipped): the
// time average of the density, and the mass-weighted time average of every other field.
template <int D>
class GridSeries {
 public:
  GridSeries(GridSpec<D> spec, double time_window, std::filesystem::path run_dir);

  // Creates grid/; a restart continues the series and the window's sums from the checkpoint (a
  // checkpoint without them, or of another grid, starts them afresh).
  void open(const Checkpoint* resume);
  // Whether a step ending at t_end counts towards the frame at t_out (a window is open then).
  bool in_window(double t_end, double t_out) const {
    return window_ > 0.0 && t_end > t_out - window_ + 1e-12 * t_out;
  }
  // After a step of dt ending at t, before the frame at t_out: adds the step to the window.
  void after_step(const ParticleSet<D>& particles, double t, double dt, double t_out);
  // The frame at time t: the window's average, or the instant's fields when no step is in it
  // (the frame at t = 0, or no window).
  void write_frame(const ParticleSet<D>& particles, double t, long frame);

  void store(Checkpoint& c) const;
  // Adds "grid" to a run's summary: the spec, the node counts and the wall seconds spent.
  void summarize(nlohmann::json& summary) const;
  const GridSpec<D>& spec() const { return spec_; }

 private:
  GridSpec<D> spec_;
  double window_;
  std::filesystem::path dir_;
  PvdSeries pvd_;
  std::vector<double> sums_, scratch_;  // the window's sum of weight * sums; one instant's
  double weight_ = 0.0;                 // the window's sum of weights, s
  double seconds_ = 0.0;                // wall seconds spent on the grid
};

// The grid output of a run where case_writes_grid says so (case_grid's spec, grid.time_window),
// into run_dir; none otherwise.
template <int D>
std::optional<GridSeries<D>> case_grid_series(const CaseParams& params, const CaseInfo& info,
                                              const ParticleSet<D>& particles,
                                              double material_density, bool periodic_x,
                                              const std::filesystem::path& run_dir);

}  // namespace granmps
