// The time loop of docs/method.md, Time step: a semi-implicit projection step for a Newtonian or
// a granular (mu(I)) material with walls and a free surface. The step and its smaller phases are
// in solver.cpp, the viscous prediction in viscosity.cpp, the pressure Poisson equation in
// pressure.cpp.
#pragma once
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/particles.hpp"
#include "linear/linear_system.hpp"
#include "mps/kernel.hpp"
#include "mps/operators.hpp"
#include "neighbors/migrate.hpp"
#include "neighbors/neighbor_list.hpp"
#include "physics/rheology.hpp"
#include "physics/wall_lattice.hpp"
#include "solver/settings.hpp"

namespace granmps {

// Raised when a step cannot be completed (a solve that does not converge, a particle that leaves
// the domain, a non-finite value). The message says what, where and when.
class StepFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Phases of a step whose wall time is measured (the benchmark reports their shares).
enum Phase : int {
  phase_neighbors,
  phase_rheology,
  phase_viscosity,  // assembly and solves of the implicit viscous prediction
  phase_advection,  // r*, collisions, shifting
  phase_free_surface,
  phase_ppe_assembly,
  phase_ppe_solve,
  phase_correction,  // u^{n+1}, r^{n+1} and the state checks
  phase_count
};
inline constexpr const char* phase_names[phase_count] = {
    "neighbors",    "rheology",     "viscosity", "advection",
    "free_surface", "ppe_assembly", "ppe_solve", "correction"};

struct StepStats {
  int ppe_iterations = 0;
  double ppe_residual = 0.0;
  int viscosity_iterations = 0;  // summed over the velocity components
  int surface_particles = 0;
  int pinned_clusters = 0;
  int collisions = 0;
  int escaped = 0;  // material particles removed after leaving the domain (remove_escaped)
  // 1 where the step built its neighbour lists at its positions, 0 where it kept earlier ones
  // (lists rebuilt where they were for a restored state count as kept).
  int neighbor_builds = 0;
  std::array<double, phase_count> phase_seconds{};  // wall s of this step per phase
  // The step's work, all and the walls' (wall and dummy particles): particles, neighbour-list
  // entries of their own lists, and PPE matrix entries of their rows.
  struct Work {
    double particles = 0, list_entries = 0, ppe_entries = 0;
  };
  Work work, wall_work;
};

template <int D>
class Solver {
 public:
  Solver(ParticleSet<D>& particles, SolverSettings<D> settings, std::unique_ptr<Rheology> rheology);

  // Advances one time step of size dt() and chooses the next dt.
  void step();

  double time() const { return time_; }
  double dt() const { return dt_; }
  void set_time(double t) { time_ = t; }
  // The step to take next: shorter than the stability limit to land on an output time or to
  // retry a failed step.
  void set_dt(double dt) { dt_ = dt; }
  // The stability limit that the last step chose (stable_dt() at its end), which the
  // number-density term relaxes over; a restart or a release sets it with the clock.
  double step_limit() const { return step_limit_; }
  void set_clock(double time, double dt, double step_limit) {
    time_ = time;
    dt_ = dt;
    step_limit_ = step_limit;
  }
  // Whether the next step's state will be written: a constant-viscosity run computes its
  // diagnostic fields (|gamma|, tau_xy, p+) only then.
  void set_diagnostics_due(bool due) { diagnostics_due_ = due; }
  const StepStats& last_stats() const { return stats_; }
  const SolverSettings<D>& settings() const { return s_; }
  const Rheology& rheology() const { return *rheology_; }
  ParticleSet<D>& particles() { return ps_; }
  const KernelRadius& density_radius() const { return k_density_; }
  const KernelRadius& gradient_radius() const { return k_gradient_; }
  const KernelRadius& laplacian_radius() const { return k_laplacian_; }
  const NeighborList<D>& neighbors() const { return neighbors_; }

  // Fills the output fields (number density, surface flags, rheology diagnostics) at the
  // current positions without advancing, for the first output frame.
  void refresh_diagnostics();

  // Steps this process's share of a run distributed over the processes of comm (issue #26;
  // docs/method.md, Distributed runs): the particles it holds are its own (the walls and dummies
  // among them: all the tank's sites, numerics.wall_sites = "all", split with the rest); each
  // step appends the ghosts of a halo of the neighbour radius, refreshes their values between
  // the phases that read them, assembles the systems on the own rows with global numbers and
  // solves them across the processes with hypre (PCG + BoomerAMG), reduces dt over them, and
  // drops the ghosts again. Every process calls step() together; the clock must be the same on
  // all (set_clock). A PPE cluster that touches no surface is pinned where it lies on one
  // process; one across processes is taken to touch it.
  void distribute(MPI_Comm comm);
  bool distributed() const { return dist_ != nullptr; }
  // Makes the tank's sites particles as the settings say (every one where all_wall_sites): for
  // particles read from a checkpoint written with other sites, before distribute().
  void update_walls() { update_wall_sites(); }
  const Halo<D>* halo() const { return dist_ ? &dist_->halo : nullptr; }  // null on one process

  // Largest dt that the stability limits allow at the current velocities.
  double stable_dt() const;
  double max_fluid_speed() const;  // m/s

 private:
  // The tank's wall sites within reach of the material made particles (WallSites), then the
  // neighbour lists, at the current positions (recorded in the field list_position).
  void build_neighbors();
  // The step's lists: those of an earlier step while they hold, else build_neighbors().
  void update_neighbors();
  void build_lists(typename NeighborList<D>::Sort sort);  // at the current positions
  // Throws StepFailure where a step that kept its lists has moved a particle half the skin from
  // list_position: they would then miss pairs (the retry's shorter step moves it less).
  void check_lists_hold() const;
  // The largest distance of a particle from its list_position, and the largest speed, m and m/s.
  std::pair<double, double> list_motion() const;
  // A digest of the particles' order (ids) and list_position: lists built for another order,
  // count or positions (a retry's restored state, a restart, removed particles) do not match.
  std::uint64_t layout_stamp() const;
  void update_wall_sites();
  void count_work();  // StepStats::work and wall_work, after the PPE
  void update_rheology();
  // u* (viscosity.cpp): explicit, or implicit with one SPD solve for the D components, with the
  // pair viscosity viscosity(i, j) and the side walls' drag coefficient drag(i); then the
  // Coulomb walls' friction on u* (apply_wall_friction).
  void predict_velocity();
  template <typename PairViscosity, typename Drag>
  void predict_explicit(const Neighborhood<D>& nb, const PairViscosity& viscosity,
                        const Drag& drag);
  template <typename PairViscosity, typename Drag>
  void predict_implicit(const Neighborhood<D>& nb, const PairViscosity& viscosity,
                        const Drag& drag);
  void apply_wall_friction(const Neighborhood<D>& nb);
  void advect_predicted();
  void collide();
  void detect_free_surface();
  // The pressure Poisson equation (pressure.cpp), in its steps: which particles are unknowns
  // (unknown_state_, and the divergence's velocities u_div_), the rows, a second assembly where
  // a cluster of unknowns touches no surface (pin_ungrounded_clusters: whether it pinned one),
  // and the solve, which writes the pressure.
  void solve_pressure();
  void select_ppe_unknowns();
  void assemble_ppe();
  bool pin_ungrounded_clusters();
  void solve_ppe();
  void correct();
  void record_acceleration();  // the "acceleration" field from u^n (kept there) and u^{n+1}
  void move_walls();
  void shift();
  void check_state() const;
  void remove_escaped();
  // A distributed step's ghosts (distribute): appended at its start, dropped at its end, and
  // refreshed with their owners' values of the named fields or of a solver array in between.
  // No-ops on one process.
  void add_ghosts();
  void drop_ghosts();
  void sync(const std::vector<std::string>& fields) {
    if (dist_) dist_->halo.refresh(ps_, fields);
  }
  template <typename T>
  void sync(std::vector<T>& values) {
    if (dist_) dist_->halo.refresh(values);
  }
  // Runs a check that may throw StepFailure on this process alone (a non-finite value, a
  // particle out of the domain): distributed, every process then throws it, with the message of
  // the lowest process that failed and its number, so that none waits in a collective call for
  // one that stopped. On one process: check().
  template <typename Check>
  void agreed(Check&& check) {
    if (!dist_) return check();
    std::string failure;
    try {
      check();
    } catch (const StepFailure& e) {
      failure = e.what();
    }
    fail_together(failure);
  }
  void fail_together(const std::string& failure) const;
  // The particles this process owns: all but the ghosts.
  std::size_t own_count() const { return dist_ ? dist_->halo.own() : ps_.size(); }
  // The particles whose pressure the fluid reads (pressure gradient, rheology pressure): fluid
  // particles, and wall particles below the free surface. Wall particles on the surface (above
  // the material) stand for air at p = 0 and would bend the gradient at the material's surface.
  auto pressure_carrier() {
    return [&kind = ps_.kind(), &surface = ps_.integer("free_surface")](std::size_t j) {
      return is_fluid(kind[j]) || (is_wall(kind[j]) && !surface[j]);
    };
  }
  // Whether particle j is a wall particle on which the material slips: every face it lies behind
  // slips (a gate holds). A slipping wall carries friction instead of viscous stress
  // (apply_wall_friction), and |gamma| does not mirror it.
  auto slipping_wall() {
    return [&mu = s_.face_friction, &kind = ps_.kind(), &group = ps_.integer("group"),
            &faces = ps_.integer("wall_faces")](std::size_t j) {
      if (is_fluid(kind[j]) || group[j] == gate_walls || faces[j] == 0) return false;
      for (std::size_t f = 0; f < mu.size(); ++f)
        if ((faces[j] >> f & 1) && mu[f] < 0.0) return false;
      return true;
    };
  }
  // Whether any wall face slips (SolverSettings::face_friction).
  bool walls_slip() const {
    return std::any_of(s_.face_friction.begin(), s_.face_friction.end(),
                       [](double mu) { return mu >= 0.0; });
  }
  // Runs one phase of the step and adds its wall time to stats_.phase_seconds.
  template <typename F>
  void timed(Phase phase, F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    stats_.phase_seconds[phase] +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  // The first non-finite value of any registered field of a fluid particle, as "velocity of
  // particle 12 at (x, y) m"; empty when every value is finite.
  std::string first_non_finite() const;
  // Fills the rows of system_ in parallel over the neighbour list's blocks: for each particle i
  // with a row r, diagonal = row(i, r, add), where add(column, value) appends an off-diagonal
  // entry (in ascending column order), the diagonal in its place among them.
  template <typename Row>
  void fill_rows(Row&& row);
  // Numbers the unknowns of a system and sizes its rows (diagonal and unknown neighbours).
  template <typename IsUnknown>
  int number_rows(const Neighborhood<D>& nb, IsUnknown&& is_unknown, SpdSystem& system);
  // The groups of a deflated solve: the particles of the rows binned by equal cells at least
  // `size` wide over the domain, the occupied cells numbered in row order (into the system's
  // coarse_group_of_row()); returns how many.
  int group_rows_by_cell(double size);
  // Deflates the next solve of system_ by cells `cell` Laplacian radii wide (0: not), its coarse
  // space built as `build` says.
  void deflate_by_cells(double cell, SpdSystem::CoarseBuild build);
  // Stops a solve before it starts when its matrix or right-hand side holds a NaN or Inf, naming
  // the particle of the first such row and the first non-finite field (b holds per_row
  // right-hand sides per row, interleaved).
  void check_finite_system(const SpdSystem& system, const double* b, int per_row,
                           const char* solve) const;

  ParticleSet<D>& ps_;
  SolverSettings<D> s_;
  std::unique_ptr<Rheology> rheology_;
  KernelRadius k_density_, k_gradient_, k_laplacian_;
  NeighborList<D> neighbors_;
  WallSites<D> wall_sites_;
  bool walls_changed_ = false;    // since the last neighbour build: sort the particles
  std::uint64_t list_stamp_ = 0;  // layout_stamp() of the particles the lists were built for
  double time_ = 0.0, dt_ = 0.0, step_limit_ = 0.0;
  StepStats stats_;

  // Solve workspaces, reused every step.
  // The viscous prediction's system, then the PPE's: solved one after the other, they share
  // storage (at 1e6 particles the second matrix would cost 100 bytes a particle).
  SpdSystem system_;
  // row_of_: each own unknown's row of this process's block (-1: none, and every ghost);
  // column_of_: each particle's column, its global row where distributed (ghosts too).
  std::vector<int> row_of_, column_of_, row_sizes_, unknown_state_;
  std::vector<int> coarse_cell_;  // deflation: the group of each cell of the grid, or -1
  std::vector<char> grounded_;    // PPE rows that touch a surface particle
  std::vector<int> cluster_of_row_, cluster_work_;  // the PPE's clusters of coupled rows
  std::vector<int> local_outer_, local_inner_;      // distributed: the own rows' graph
  Eigen::VectorXd rhs_, sol_, source_;
  std::vector<double> b_visc_, x_visc_;  // viscous right-hand sides and solutions, interleaved
  std::vector<Vec<D>> u_star_, scratch_, u_div_;
  std::vector<double> pmin_;
  bool diagnostics_due_ = true;
  struct Distribution {
    MPI_Comm comm;
    Halo<D> halo;
  };
  std::unique_ptr<Distribution> dist_;  // null on one process
};

extern template class Solver<2>;
extern template class Solver<3>;

}  // namespace granmps
