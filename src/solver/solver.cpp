#include "solver/solver.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>

#include "physics/free_surface.hpp"

namespace granmps {

namespace {

template <int D>
std::string where(const Vec<D>& x) {
  std::string s = "(";
  for (int k = 0; k < D; ++k) s += fmt::format("{}{:.6g}", k ? ", " : "", x[k]);
  return s + ") m";
}

}  // namespace

template <int D>
Solver<D>::Solver(ParticleSet<D>& particles, SolverSettings<D> settings,
                  std::unique_ptr<Rheology> rheology)
    : ps_(particles), s_(std::move(settings)), rheology_(std::move(rheology)) {
  k_density_ = lattice_reference(D, s_.re_density, s_.spacing);
  k_gradient_ = lattice_reference(D, s_.re_gradient, s_.spacing);
  k_laplacian_ = lattice_reference(D, s_.re_laplacian, s_.spacing);
  for (const char* name :
       {"number_density", "shear_rate", "I", "mu", "eta", "phi", "tau_xy", "p_plus"})
    if (!ps_.has(name)) ps_.add_scalar(name, Output::yes, Lifetime::step);
  if (!ps_.has("free_surface")) ps_.add_int("free_surface");
  // (u^{n+1} - u^n)/dt of the last step, m/s^2: what tells a free fall (analysis/regimes.hpp).
  if (!ps_.has("acceleration")) ps_.add_vector("acceleration", Output::yes, Lifetime::step);
  // (u* - u^n)/dt of the last implicit viscous prediction, m/s^2: the next one's warm start.
  if (!ps_.has("viscous_acceleration"))
    ps_.add_vector("viscous_acceleration", Output::no, Lifetime::state);
  // Where the neighbour lists were built, m: the lists hold while no particle is half the skin
  // from it (update_neighbors); in checkpoints, so that a restart keeps them as the run did.
  if (!ps_.has("list_position")) ps_.add_vector("list_position", Output::no, Lifetime::state);
  if (walls_slip() && !ps_.has("wall_shear_stress"))
    ps_.add_scalar("wall_shear_stress", Output::yes, Lifetime::step);
  dt_ = step_limit_ = s_.dt_initial > 0.0 ? s_.dt_initial : stable_dt();
  system_.set_precision(s_.matrix_precision);
  // The walls are particles from the start (frames, counts), and sorted with the material, so
  // that a run restarted from a checkpoint (whose particles replace these) steps as the one it
  // continues.
  build_neighbors();
}

template <int D>
double Solver<D>::max_fluid_speed() const {
  const auto& u = ps_.velocity();
  const auto& kind = ps_.kind();
  double umax = 0.0;
  const std::size_t n = own_count();
#pragma omp parallel for schedule(static) reduction(max : umax)
  for (std::size_t i = 0; i < n; ++i)
    if (is_fluid(kind[i])) umax = std::max(umax, norm(u[i]));
  if (dist_) MPI_Allreduce(MPI_IN_PLACE, &umax, 1, MPI_DOUBLE, MPI_MAX, dist_->comm);
  return umax;
}

template <int D>
double Solver<D>::stable_dt() const {
  const double umax = max_fluid_speed();
  double dt = s_.dt_max;
  if (umax > 0.0) dt = std::min(dt, s_.courant * s_.spacing / umax);
  const double g = norm(s_.gravity);
  if (g > 0.0) dt = std::min(dt, s_.force_number * std::sqrt(s_.spacing / g));
  if (s_.viscosity_scheme == ViscosityScheme::explicit_ && rheology_->max_viscosity() > 0.0)
    dt = std::min(dt, 0.2 * s_.density * s_.spacing * s_.spacing / rheology_->max_viscosity());
  return dt;
}

// ---------------------------------------------------------------------------------------------
// One step, docs/method.md, Time step.
template <int D>
void Solver<D>::step() {
  stats_ = StepStats{};
  move_walls();  // prescribed wall velocity for this step
  timed(phase_neighbors, [&] {
    add_ghosts();        // distributed: the halo's copies of the other processes' particles
    update_neighbors();  // 1. neighbour lists at r^n
  });
  // Distributed, each sync after a phase gives the ghosts their owners' values of what the
  // phase changed and the next one reads (no-ops on one process).
  ps_.vector("acceleration") = ps_.velocity();        // u^n, for the step's acceleration
  timed(phase_rheology, [&] { update_rheology(); });  // 2. |gamma|, p+, I, mu, eta from u^n
  sync({"eta"});
  timed(phase_viscosity, [&] { predict_velocity(); });  // 3. viscosity and gravity: u*
  sync(u_star_);
  timed(phase_advection, [&] {
    advect_predicted();  // 4. r* = r^n + dt u*
    check_lists_hold();
    if (s_.collision) collide();
  });
  if (s_.collision) {
    sync(u_star_);
    sync({"position"});
  }
  timed(phase_free_surface, [&] { detect_free_surface(); });  // 5. n* and surface flags
  sync({"number_density", "free_surface"});
  solve_pressure();  // 6. pressure Poisson equation (times its assembly and solve itself)
  count_work();
  timed(phase_correction, [&] {
    correct();  // 7. u^{n+1}, r^{n+1}
    record_acceleration();
  });
  if (s_.shifting > 0.0) {
    sync({"position", "velocity"});
    timed(phase_advection, [&] {
      check_lists_hold();  // shifting reads the lists at r^{n+1}
      shift();             // particle shifting: keeps the distribution regular
    });
  }
  drop_ghosts();
  time_ += dt_;
  timed(phase_correction, [&] {
    if (s_.remove_escaped) remove_escaped();
    agreed([&] { check_state(); });
  });
  dt_ = step_limit_ = stable_dt();  // 8. next dt
}

template <int D>
void Solver<D>::record_acceleration() {
  auto& a = ps_.vector("acceleration");  // u^n, set at the step's start
  const auto& u = ps_.velocity();
  const double inv_dt = 1.0 / dt_;
  const std::size_t n = ps_.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) a[i] = (u[i] - a[i]) * inv_dt;
}

template <int D>
void Solver<D>::refresh_diagnostics() {
  diagnostics_due_ = true;
  add_ghosts();
  build_neighbors();
  update_rheology();
  detect_free_surface();
  drop_ghosts();
}

template <int D>
void Solver<D>::count_work() {
  const auto& kind = ps_.kind();
  const int* ppe_outer = system_.outer();
  const std::size_t n = ps_.size();
  double walls = 0, lists = 0, wall_lists = 0, ppe = 0, wall_ppe = 0;
#pragma omp parallel for schedule(static) reduction(+ : walls, lists, wall_lists, ppe, wall_ppe)
  for (std::size_t i = 0; i < n; ++i) {
    const int r = row_of_[i];
    const double list = static_cast<double>(neighbors_.count(i));
    const double row = r >= 0 ? static_cast<double>(ppe_outer[r + 1] - ppe_outer[r]) : 0.0;
    lists += list;
    ppe += row;
    if (is_fluid(kind[i])) continue;
    walls += 1;
    wall_lists += list;
    wall_ppe += row;
  }
  stats_.work = {static_cast<double>(n), lists, ppe};
  stats_.wall_work = {walls, wall_lists, wall_ppe};
}

template <int D>
void Solver<D>::move_walls() {
  // Wall groups with a prescribed motion carry its velocity while it lasts and are moved by it;
  // the positions advance here at the start of the step, so walls and fluid see the same r^n.
  if (s_.wall_motions.empty()) return;
  auto& x = ps_.position();
  auto& u = ps_.velocity();
  const auto& kind = ps_.kind();
  const auto& group = ps_.integer("group");
  for (const auto& m : s_.wall_motions) {
    const bool active = time_ >= m.start && time_ < m.stop;
    const Vec<D> v = active ? m.velocity : Vec<D>::zero();
    for (std::size_t i = 0; i < ps_.size(); ++i) {
      if (is_fluid(kind[i]) || group[i] != m.group) continue;
      u[i] = v;
      x[i] += dt_ * v;
    }
  }
}

template <int D>
void Solver<D>::update_rheology() {
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto& kind = ps_.kind();
  const auto& u = ps_.velocity();
  const auto& p = ps_.pressure();
  auto& p_plus = ps_.scalar("p_plus");
  auto& shear_rate = ps_.scalar("shear_rate");
  auto& eta = ps_.scalar("eta");
  auto& I = ps_.scalar("I");
  auto& mu = ps_.scalar("mu");
  auto& phi = ps_.scalar("phi");
  auto& tau_xy = ps_.scalar("tau_xy");
  const auto pressure_carrier = this->pressure_carrier();
  const std::size_t n = ps_.size();
  // A constant viscosity needs neither |gamma| nor p+ (unless slipping walls read p+): they are
  // then computed only for the steps whose state is written.
  if (!rheology_->depends_on_flow() && !diagnostics_due_ && !walls_slip()) {
    const double eta_fluid = rheology_->evaluate(0.0, 0.0).eta;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) eta[i] = is_fluid(kind[i]) ? eta_fluid : 0.0;
    return;
  }
  // MPS puts p = 0 at the centres of surface particles, half a spacing below the material's
  // surface, where the overburden is rho |g_y| l0 / 2 (y: the normal of the base). With a pressure
  // gradient exact for linear fields (corrected, corrected_minimum) the PPE's pressure is the
  // overburden less that at every depth, and p+ adds it to every particle. The plain forms carry
  // the weight of the surface row with the pressure of a whole row more (their one-sided moment
  // at the surface is half the lattice's), so there p+ counts only the surface particles with
  // it, so that a layer one particle thick keeps the friction its weight gives it.
  const double surface_overburden = 0.5 * s_.density * std::abs(s_.gravity[1]) * s_.spacing;
  const bool consistent_gradient = s_.gradient_form == GradientForm::corrected ||
                                   s_.gradient_form == GradientForm::corrected_minimum;
  const auto& surface = ps_.integer("free_surface");
  const auto smoothing_pressure = [&](std::size_t j) {
    if (consistent_gradient) return std::max(p[j], 0.0) + surface_overburden;
    return is_fluid(kind[j]) && surface[j] ? surface_overburden : std::max(p[j], 0.0);
  };

  // In one pass over the pairs: the smoothed, non-negative rheology pressure p+ = sum p+_j w /
  // sum w over the neighbours that carry pressure, so that the PPE's particle noise does not
  // drive the viscosity, and the velocity gradient, for |gamma|. |gamma| sees the walls as the
  // viscous term does (predict_velocity): mirrored, except the base under Coulomb friction,
  // where the material may slip.
  const auto slips = slipping_wall();
  const auto no_slip_wall = [&](std::size_t j) { return !is_fluid(kind[j]) && !slips(j); };
  neighbors_.parallel_for_each([&](std::size_t i) {
    if (!is_fluid(kind[i])) {
      p_plus[i] = std::max(p[i], 0.0);
      shear_rate[i] = eta[i] = I[i] = mu[i] = phi[i] = tau_xy[i] = 0.0;
      return;
    }
    double sw = 0.0, swp = 0.0;
    const Mat<D> G = velocity_gradient(nb, i, k_gradient_, u, s_.corrected_velocity_gradient,
                                       all_neighbors, no_slip_wall, [&](std::size_t j, double w) {
                                         if (!pressure_carrier(j)) return;
                                         sw += w;
                                         swp += w * smoothing_pressure(j);
                                       });
    p_plus[i] = sw > 0.0 ? swp / sw : smoothing_pressure(i);
    const double rate = granmps::shear_rate(G);
    const RheologyState st = rheology_->evaluate(rate, p_plus[i]);
    shear_rate[i] = rate;
    eta[i] = st.eta;
    I[i] = st.I;
    mu[i] = st.mu;
    phi[i] = st.phi;
    tau_xy[i] = st.eta * (G(0, 1) + G(1, 0));
  });
}

template <int D>
void Solver<D>::deflate_by_cells(double cell, SpdSystem::CoarseBuild build) {
  if (cell > 0.0) system_.set_coarse_groups(group_rows_by_cell(cell * k_laplacian_.re), D, build);
}

template <int D>
int Solver<D>::group_rows_by_cell(double size) {
  const auto& x = ps_.position();
  const Box<D>& box = s_.domain;
  // Equal cells at least `size` wide: a narrower cell would let a row couple to four cells
  // along an axis (at a periodic seam), and equal cells over a box symmetric about the axis of a
  // symmetric collapse make the coarse space, and so every iterate, mirror-symmetric too.
  std::array<long, D> cells{};
  Vec<D> width;
  long total = 1;
  for (int k = 0; k < D; ++k) {
    const double extent = box.hi[k] - box.lo[k];
    cells[k] = std::max(1L, static_cast<long>(std::floor(extent / size)));
    width[k] = extent / static_cast<double>(cells[k]);
    total *= cells[k];
  }
  coarse_cell_.assign(static_cast<std::size_t>(total), -1);
  std::vector<int>& group_of_row = system_.coarse_group_of_row();
  group_of_row.resize(static_cast<std::size_t>(system_.rows()));
  int groups = 0;
  for (std::size_t i = 0; i < ps_.size(); ++i) {
    const int r = row_of_[i];
    if (r < 0) continue;
    long cell = 0;
    for (int k = D - 1; k >= 0; --k) {
      const long c = static_cast<long>(std::floor((x[i][k] - box.lo[k]) / width[k]));
      cell = cell * cells[k] + std::clamp(c, 0L, cells[k] - 1);
    }
    int& g = coarse_cell_[static_cast<std::size_t>(cell)];
    if (g < 0) g = groups++;
    group_of_row[static_cast<std::size_t>(r)] = g;
  }
  return groups;
}

template <int D>
void Solver<D>::advect_predicted() {
  auto& x = ps_.position();
  const auto& kind = ps_.kind();
  const std::size_t n = ps_.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    x[i] += dt_ * u_star_[i];
    s_.domain.wrap(x[i]);
  }
}

template <int D>
void Solver<D>::collide() {
  // Pairs closer than alpha l0 that approach each other exchange momentum along their line of
  // centres with restitution e (equal masses; walls as infinite mass). Jacobi style, so the result
  // does not depend on the particle order.
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto& kind = ps_.kind();
  auto& x = ps_.position();
  const std::size_t n = ps_.size();
  const double e = s_.restitution;
  scratch_.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) scratch_[i] = u_star_[i];
  const int hits = neighbors_.template parallel_sum<int>([&](std::size_t i, int& count) {
    if (!is_fluid(kind[i])) return;
    Vec<D> du = Vec<D>::zero();
    nb.for_each(i, s_.collision_distance * s_.spacing, all_neighbors,
                [&](std::size_t j, const Vec<D>& rij, double r2, double) {
                  const double approach = dot(scratch_[i] - scratch_[j], rij) / std::sqrt(r2);
                  if (approach <= 0.0) return;
                  const double share = is_fluid(kind[j]) ? 0.5 : 1.0;
                  du -= (share * (1.0 + e) * approach / std::sqrt(r2)) * rij;
                  ++count;
                });
    u_star_[i] = scratch_[i] + du;
  });
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    x[i] += dt_ * (u_star_[i] - scratch_[i]);
    s_.domain.wrap(x[i]);
  }
  stats_.collisions = hits;
}

template <int D>
void Solver<D>::detect_free_surface() {
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  stats_.surface_particles =
      mark_free_surface(nb, ps_.kind(), k_density_, s_.surface_beta, s_.surface_count_ratio,
                        ps_.scalar("number_density"), ps_.integer("free_surface"));
  if (!dist_) return;
  // The own particles' count: a ghost's flag is its owner's (the next sync), and counted there.
  const auto& kind = ps_.kind();
  const auto& surface = ps_.integer("free_surface");
  int own = 0;
  for (std::size_t i = 0; i < own_count(); ++i) own += is_fluid(kind[i]) && surface[i] ? 1 : 0;
  stats_.surface_particles = own;
}

template <int D>
void Solver<D>::correct() {
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto& kind = ps_.kind();
  const auto& p = ps_.pressure();
  auto& x = ps_.position();
  auto& u = ps_.velocity();
  const std::size_t n = ps_.size();
  const auto pressure_carrier = this->pressure_carrier();
  pmin_.resize(n);
  if (s_.gradient_form != GradientForm::corrected) {  // corrected: its own residual minimum
    neighbors_.parallel_for_each([&](std::size_t i) {
      pmin_[i] = is_dummy(kind[i])
                     ? 0.0
                     : neighborhood_minimum(nb, i, k_gradient_.re, p, pressure_carrier);
    });
  }
  sync(pmin_);  // the symmetric forms read the neighbours' minima
  // Gradients first (at r*), then the moves, so that no particle sees a neighbour already moved.
  scratch_.resize(n);
  neighbors_.parallel_for_each([&](std::size_t i) {
    if (!is_fluid(kind[i])) return;
    const Vec<D> g =
        pressure_gradient(nb, i, k_gradient_, p, pmin_, s_.gradient_form, pressure_carrier);
    scratch_[i] = u_star_[i] - (dt_ / s_.density) * g;
  });
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    x[i] += dt_ * (scratch_[i] - u_star_[i]);
    s_.domain.wrap(x[i]);
    u[i] = scratch_[i];
  }
}

template <int D>
void Solver<D>::shift() {
  // Particle shifting (Xu, Stansby & Laurence 2009): particles move a little away from close
  // neighbours, by C u_max dt sum (l0/r)^2 r_hat, capped at a tenth of a spacing. Either the
  // interior particles (not on the surface): long shear flows otherwise disorder and dilate the
  // particles until the number density flags interior particles as free surface. Or the
  // particles at p = 0, surface ones included: where no contact stress holds them (mu p = 0), a
  // falling column opens into vertical chains, whose landing the projection stops in one step
  // with an impact pressure that throws particles out (docs/method.md, Known limits); the
  // pressurised flow is left as it is.
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto& kind = ps_.kind();
  const auto& surface = ps_.integer("free_surface");
  const auto& p = ps_.pressure();
  auto& x = ps_.position();
  const std::size_t n = ps_.size();
  const double l0 = s_.spacing, scale = s_.shifting * max_fluid_speed() * dt_;
  const bool zero_pressure = s_.shift_zero_pressure;
  scratch_.assign(n, Vec<D>::zero());
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i]) || (zero_pressure ? p[i] > 0.0 : surface[i] != 0)) continue;
    Vec<D> d = Vec<D>::zero(), towards = Vec<D>::zero();
    bool near_surface = surface[i] != 0;
    nb.for_each(i, k_density_.re, all_neighbors,
                [&](std::size_t j, const Vec<D>& rij, double r2, double w) {
                  d -= (l0 * l0 / (r2 * std::sqrt(r2))) * rij;
                  towards += w * rij;
                  near_surface = near_surface || (is_fluid(kind[j]) && surface[j]);
                });
    // Next to the free surface the missing neighbours above would push the particle out along
    // the surface normal every step (Lind et al. 2012): only the tangential part is kept there.
    // With the normal part a layer on an incline keeps jittering (docs/method.md, Known limits).
    const double t2 = norm2(towards);
    if (near_surface && t2 > 0.0) d -= (dot(d, towards) / t2) * towards;
    d *= scale;
    const double len = norm(d);
    if (len > 0.1 * l0) d *= 0.1 * l0 / len;
    scratch_[i] = d;
  }
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    x[i] += scratch_[i];
    s_.domain.wrap(x[i]);
  }
}

template <int D>
std::string Solver<D>::first_non_finite() const {
  const auto& x = ps_.position();
  const auto& kind = ps_.kind();
  const auto& id = ps_.integer("id");
  const std::size_t n = ps_.size();
  // The lowest index, so that the message does not depend on the thread count.
  const auto first_bad = [&](const auto& finite_at) {
    std::size_t first = n;
#pragma omp parallel for schedule(static) reduction(min : first)
    for (std::size_t i = 0; i < n; ++i)
      if (is_fluid(kind[i]) && !finite_at(i)) first = std::min(first, i);
    return first;
  };
  const auto describe = [&](const std::string& field, std::size_t i) {
    return fmt::format("{} of particle {} at {}", field, id[i], where(x[i]));
  };
  // Velocity first, then the other vectors (position: x + dt u carries a NaN of u into x), then
  // the scalars derived from them: the first field named is where the NaN started.
  const auto first_bad_vector = [&](const std::vector<Vec<D>>& v) {
    return first_bad([&](std::size_t k) {
      for (int c = 0; c < D; ++c)
        if (!std::isfinite(v[k][c])) return false;
      return true;
    });
  };
  if (const std::size_t i = first_bad_vector(ps_.velocity()); i < n) return describe("velocity", i);
  for (const auto& f : ps_.vectors())
    if (&f.data != &ps_.velocity())
      if (const std::size_t i = first_bad_vector(f.data); i < n) return describe(f.name, i);
  for (const auto& f : ps_.scalars())
    if (const std::size_t i = first_bad([&](std::size_t k) { return std::isfinite(f.data[k]); });
        i < n)
      return describe(f.name, i);
  return {};
}

template <int D>
void Solver<D>::check_finite_system(const SpdSystem& system, const double* b, int per_row,
                                    const char* solve) const {
  const bool matrix_finite = system.finite();
  if (matrix_finite && Eigen::Map<const Eigen::VectorXd>(b, system.rows() * per_row).allFinite())
    return;
  // The particle of the first row with a NaN or Inf (coincident particles give an infinite
  // weight in the matrix; a NaN in the state reaches the right-hand side).
  const auto row_bad = [&](int r) {
    for (int c = 0; c < per_row; ++c)
      if (!std::isfinite(b[r * per_row + c])) return true;
    return !system.finite(r);
  };
  const auto& id = ps_.integer("id");
  std::size_t at = 0;
  while (at < ps_.size() && !(row_of_[at] >= 0 && row_bad(row_of_[at]))) ++at;
  const std::string cause = first_non_finite();
  throw StepFailure(fmt::format("non-finite {} of the {} at particle {} at {} at t = {:.6g} s{}",
                                matrix_finite   ? "right-hand side"
                                : cause.empty() ? "matrix (coincident particles?)"
                                                : "matrix",
                                solve, at < ps_.size() ? id[at] : -1,
                                at < ps_.size() ? where(ps_.position()[at]) : "?", time_,
                                cause.empty() ? "" : "; first non-finite field: " + cause));
}

template <int D>
void Solver<D>::remove_escaped() {
  const auto& x = ps_.position();
  const auto& kind = ps_.kind();
  const std::size_t n = ps_.size();
  const auto escaped = [&](std::size_t i) {
    return is_fluid(kind[i]) && !s_.domain.contains(x[i]);
  };
  // Counted first, in parallel: most steps remove nothing.
  int count = 0;
#pragma omp parallel for schedule(static) reduction(+ : count)
  for (std::size_t i = 0; i < n; ++i) count += escaped(i) ? 1 : 0;
  stats_.escaped = count;
  if (count == 0) return;
  std::vector<std::uint32_t> keep;
  keep.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (!escaped(i)) keep.push_back(static_cast<std::uint32_t>(i));
  ps_.permute(keep);
}

template <int D>
void Solver<D>::check_state() const {
  const auto& x = ps_.position();
  const auto& u = ps_.velocity();
  const auto& kind = ps_.kind();
  const auto& id = ps_.integer("id");
  const std::size_t n = ps_.size();
  // Every registered field of every fluid particle must be finite.
  if (const std::string bad = first_non_finite(); !bad.empty())
    throw StepFailure(fmt::format("non-finite {} at t = {:.6g} s", bad, time_));
  // The first particle (lowest index) outside the domain, and the fastest one (the lowest index
  // among equals): the same particles on any thread count.
  std::size_t first_out = n;
  double umax = -1.0;
#pragma omp parallel for schedule(static) reduction(min : first_out) reduction(max : umax)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    if (!s_.domain.contains(x[i])) first_out = std::min(first_out, i);
    umax = std::max(umax, norm(u[i]));
  }
  // Spray thrown over a wall leaves too, where no smaller step helps: the message names the
  // keys that let a run go on.
  if (first_out < n)
    throw StepFailure(fmt::format(
        "particle {} left the domain at {} at t = {:.6g} s (speed {:.3g} m/s), over or through "
        "a wall; numerics.escaped_particles = \"remove\" removes and counts such particles, a "
        "taller tank.height keeps spray in",
        id[first_out], where(x[first_out]), time_, norm(u[first_out])));
  // A particle that crossed more than courant_limit spacings in the step: the step was too long
  // for the flow it produced.
  std::size_t fastest = n;
  if (umax >= 0.0)
    for (std::size_t i = 0; i < n && fastest == n; ++i)
      if (is_fluid(kind[i]) && norm(u[i]) == umax) fastest = i;
  if (fastest < n) {
    const double courant = umax * dt_ / s_.spacing;
    if (courant > s_.courant_limit)
      throw StepFailure(fmt::format(
          "Courant number {:.3g} above its limit {:.3g} (numerics.courant_limit): particle {} at "
          "{} moves at {:.3g} m/s with dt = {:.3g} s at t = {:.6g} s",
          courant, s_.courant_limit, id[fastest], where(x[fastest]), umax, dt_, time_));
  }
}

template class Solver<2>;
template class Solver<3>;

}  // namespace granmps
