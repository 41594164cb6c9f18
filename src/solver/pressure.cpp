// The pressure Poisson equation of the step (docs/method.md, Time step: step 6, and Pressure):
// its unknowns, its rows, the pinning of clusters that touch no free surface, and its solve.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "physics/clusters.hpp"
#include "solver/assembly.hpp"
#include "solver/solver.hpp"

namespace granmps {

template <int D>
void Solver<D>::solve_pressure() {
  timed(phase_ppe_assembly, [&] {
    select_ppe_unknowns();
    assemble_ppe();
    // Distributed, every process assembles again where any pinned (the numbering is
    // collective), with the pinned particles' flags in their ghosts.
    bool pinned = pin_ungrounded_clusters();
    if (dist_) {
      int any = pinned ? 1 : 0;
      MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPI_INT, MPI_MAX, dist_->comm);
      pinned = any != 0;
      if (pinned) {
        sync(unknown_state_);
        sync({"free_surface"});
      }
    }
    if (pinned) assemble_ppe();
    agreed([&] { check_finite_system(system_, rhs_.data(), 1, "pressure Poisson solve"); });
    deflate_by_cells(s_.ppe_deflation_cell, SpdSystem::CoarseBuild::beside_check);  // new source
  });
  solve_ppe();
}

template <int D>
void Solver<D>::select_ppe_unknowns() {
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto& kind = ps_.kind();
  const auto& surface = ps_.integer("free_surface");
  const std::size_t n = ps_.size();
  const double dt = dt_;
  // Unknowns: fluid particles and the wall particles that a fluid particle sees, unless on the
  // surface (p = 0). Dummy and idle wall particles are left out: a zero-flux (Neumann) boundary.
  const auto fluid = [&](std::size_t j) { return is_fluid(kind[j]); };
  std::vector<int>& in_system =
      unknown_state_;  // reused: 1 unknown, 0 Dirichlet (p = 0), -1 left out
  in_system.assign(n, -1);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_dummy(kind[i])) continue;
    if (is_wall(kind[i])) {
      int c = 0;
      nb.for_each(i, k_laplacian_.re, fluid,
                  [&](std::size_t, const Vec<D>&, double, double) { ++c; });
      if (c == 0) continue;
    }
    in_system[i] = surface[i] ? 0 : 1;
  }
  sync(in_system);  // a ghost's, seen from its owner's neighbours

  // The divergence sees boundary particles moving at u_wall + dt g: gravity's push into a wall is
  // balanced by the hydrostatic extrapolation below, and only the flow's own motion relative to
  // the wall drives the pressure there. A fluid at rest is then an exact discrete equilibrium.
  u_div_.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    u_div_[i] = is_fluid(kind[i]) ? u_star_[i] : u_star_[i] + dt * s_.gravity;
  // A wall under Coulomb friction lets the material slide along it: the divergence sees each of
  // its particles moving, in the wall's tangent plane (of its wall_faces), with the material beside
  // it (the kernel-weighted mean of u* over its fluid neighbours), so that sliding over the
  // wall's lattice reads as neither compression nor expansion (docs/method.md, Walls).
  if (!walls_slip()) {
    sync(u_div_);
    return;
  }
  const auto slips = slipping_wall();
  const auto& faces = ps_.integer("wall_faces");
  neighbors_.parallel_for_each([&](std::size_t i) {
    if (!slips(i)) return;
    double sum_w = 0.0;
    Vec<D> mean = Vec<D>::zero();
    nb.for_each(i, k_gradient_.re, fluid, [&](std::size_t j, const Vec<D>&, double, double w) {
      sum_w += w;
      mean += w * u_star_[j];
    });
    if (sum_w == 0.0) return;
    for (int a = 0; a < D; ++a)  // the components along the normals of its faces stay the wall's
      if (!(faces[i] & (wall_face(a, +1) | wall_face(a, -1)))) u_div_[i][a] = mean[a] / sum_w;
  });
  sync(u_div_);
}

// Rows of the unknowns, with a flag on the rows that touch a Dirichlet (surface) particle.
template <int D>
void Solver<D>::assemble_ppe() {
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto& p = ps_.pressure();
  const auto& nd = ps_.scalar("number_density");
  const std::vector<int>& in_system = unknown_state_;
  const double rho = s_.density, dt = dt_;
  const double coef = 2.0 * D / (k_laplacian_.lambda * k_laplacian_.n0);
  const int rows = number_rows(
      nb, [&](std::size_t i) { return in_system[i] == 1; }, system_);
  rhs_.resize(rows);
  source_.resize(rows);
  grounded_.assign(static_cast<std::size_t>(rows), 0);
  sol_.resize(rows);
  const double n0 = k_density_.n0;
  // The number-density term relaxes over tau or the step's stability limit, the longer:
  // gamma_s rho / relax^2 times the compression, so that its kick does not grow as 1/dt when dt
  // falls, nor when a step is cut short to land on an output time or to retry (docs/method.md,
  // Pressure). Without a tau, over dt (Tanaka & Masunaga 2010 as printed).
  const double tau = s_.density_relaxation_time;
  const double relax = tau > 0.0 ? std::max(step_limit_, tau) : dt;
  fill_rows([&](std::size_t i, int r, const auto& add) {
    // -<lap p> + (alpha rho/dt^2) p = -source: symmetric positive definite.
    double diag = s_.source == PpeSource::mixed ? s_.compressibility * rho / (dt * dt) : 0.0;
    // Neighbours outside the system (dummy and idle wall particles) take the hydrostatic
    // extrapolation p_i + rho g . r_ij: the wall condition dp/dn = rho g . n, for walls at
    // rest. The rest of the wall condition, rho/dt (u - u_wall) . n, comes from the divergence
    // below.
    double boundary = 0.0;
    nb.for_each(i, k_laplacian_.re, all_neighbors,
                [&](std::size_t j, const Vec<D>& rij, double, double w) {
                  if (in_system[j] < 0) {
                    boundary += coef * w * rho * dot(s_.gravity, rij);
                    return;
                  }
                  diag += coef * w;
                  if (in_system[j] == 1) {
                    add(column_of_[j], -coef * w);
                  } else {
                    grounded_[static_cast<std::size_t>(r)] = 1;
                  }
                });
    const double compression = (nd[i] - n0) / n0;
    double source;
    if (s_.source == PpeSource::mixed) {
      const double div =
          divergence(nb, i, k_gradient_, u_div_, s_.corrected_divergence, all_neighbors);
      source = rho / dt * div - s_.gamma_s * rho / (relax * relax) * compression;
    } else {
      source = -s_.pnd_relaxation * rho / (dt * dt) * compression;
    }
    // The compressibility acts on the change of pressure over the step, (alpha rho/dt^2)
    // (p - p^n), so that it damps the solve without pulling a steady pressure towards zero.
    source_[r] = source;
    rhs_[r] = boundary - source +
              (s_.source == PpeSource::mixed ? s_.compressibility * rho / (dt * dt) * p[i] : 0.0);
    sol_[r] = p[i];  // warm start from the last pressure
    return diag;
  });
}

// A cluster of unknowns that touches no surface particle has a singular matrix: finds each (the
// connected components of the matrix's graph) and pins its particle of lowest number density
// (the first such row) to p = 0, for a second assembly (rare: a closed pocket of material).
// Whether it pinned any.
template <int D>
bool Solver<D>::pin_ungrounded_clusters() {
  auto& surface = ps_.integer("free_surface");
  const auto& nd = ps_.scalar("number_density");
  const std::size_t n = ps_.size();
  std::vector<int>& in_system = unknown_state_;
  const int rows = system_.rows();
  const int *outer = system_.outer(), *inner = system_.inner();
  // Distributed, the graph of the own rows, whose columns are global: a row coupled to another
  // process's counts as grounded (a cluster across processes is taken to touch the surface
  // there; those wholly on one process, the pockets that arise, are found).
  if (dist_) {
    const int first = system_.row_block().first;
    local_outer_.assign(static_cast<std::size_t>(rows) + 1, 0);
    local_inner_.clear();
    for (int r = 0; r < rows; ++r) {
      for (int k = outer[r]; k < outer[r + 1]; ++k) {
        const int c = inner[k] - first;
        if (c >= 0 && c < rows)
          local_inner_.push_back(c);
        else
          grounded_[static_cast<std::size_t>(r)] = 1;
      }
      local_outer_[static_cast<std::size_t>(r) + 1] = static_cast<int>(local_inner_.size());
    }
    outer = local_outer_.data();
    inner = local_inner_.data();
  }
  // Most steps: every cluster is shown to touch the surface at a fraction of the labelling's
  // cost.
  if (every_tree_marked(rows, outer, inner, grounded_, cluster_work_, cluster_of_row_))
    return false;
  std::vector<int>& cluster = cluster_of_row_;
  label_components(rows, outer, inner, cluster, cluster_work_);
  // Per cluster, at its lowest row: grounded, not seen yet, or the particle to pin so far.
  constexpr int grounded = -2, unseen = -1;
  std::vector<int>& pin = cluster_work_;  // label_components is done with it
  for (int r = 0; r < rows; ++r) pin[static_cast<std::size_t>(r)] = unseen;
  for (int r = 0; r < rows; ++r)
    if (grounded_[static_cast<std::size_t>(r)])
      pin[static_cast<std::size_t>(cluster[r])] = grounded;
  int pinned = 0;
  for (std::size_t i = 0; i < n; ++i) {  // rows are numbered in particle order
    const int r = row_of_[i];
    if (r < 0) continue;
    int& p_i = pin[static_cast<std::size_t>(cluster[static_cast<std::size_t>(r)])];
    if (p_i == grounded) continue;
    if (p_i == unseen) ++pinned;
    if (p_i == unseen || nd[i] < nd[static_cast<std::size_t>(p_i)]) p_i = static_cast<int>(i);
  }
  if (pinned == 0) return false;
  for (int r = 0; r < rows; ++r) {
    const int i = pin[static_cast<std::size_t>(r)];
    if (cluster[static_cast<std::size_t>(r)] != r || i < 0) continue;
    in_system[static_cast<std::size_t>(i)] = 0;
    surface[static_cast<std::size_t>(i)] = 1;
  }
  stats_.pinned_clusters += pinned;
  return true;
}

template <int D>
void Solver<D>::solve_ppe() {
  auto& p = ps_.pressure();
  const std::size_t n = ps_.size();
  // The tolerance is tied to the source: the solve stops when its residual is ppe_tolerance of
  // the source's norm, i.e. when all but that share of the divergence and compression that the
  // prediction made has been removed. (Relative to |b| instead, the criterion would tighten or
  // loosen with the hydrostatic boundary terms and the compressibility term, which grow with
  // depth and pressure but say nothing about the flow.) A floor of 1e-12 |b| keeps a source of
  // zero, a fluid at rest, solvable.
  // (Distributed: the norms over every process's rows, so that all solve to one tolerance.)
  double squares[2] = {rhs_.squaredNorm(), source_.squaredNorm()};
  if (dist_) MPI_Allreduce(MPI_IN_PLACE, squares, 2, MPI_DOUBLE, MPI_SUM, dist_->comm);
  const double b_norm = std::sqrt(squares[0]), source_norm = std::sqrt(squares[1]);
  const double tolerance =
      b_norm > 0.0 ? std::max(s_.ppe_tolerance * source_norm / b_norm, 1e-12) : 1.0;
  SolveStats st;
  timed(phase_ppe_solve, [&] {
    st = system_.solve(rhs_, sol_, tolerance, s_.ppe_max_iterations, s_.preconditioner);
  });
  stats_.ppe_iterations = st.iterations;
  stats_.ppe_residual = source_norm > 0.0 ? st.residual * b_norm / source_norm : st.residual;
  if (!st.converged)
    throw StepFailure(fmt::format(
        "pressure Poisson solve did not converge at t = {:.6g} s: {} iterations, residual "
        "{:.3g} of the source (tolerance {:.3g}), {} unknowns",
        time_, st.iterations, stats_.ppe_residual, s_.ppe_tolerance, system_.rows()));
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const int r = row_of_[i];
    double pi = r >= 0 ? sol_[r] : 0.0;
    if (s_.clamp_negative_pressure) pi = std::max(pi, 0.0);
    p[i] = pi;
  }
  sync(p);
}

#define GRANMPS_PRESSURE(D)                           \
  template void Solver<D>::solve_pressure();          \
  template void Solver<D>::select_ppe_unknowns();     \
  template void Solver<D>::assemble_ppe();            \
  template bool Solver<D>::pin_ungrounded_clusters(); \
  template void Solver<D>::solve_ppe();
GRANMPS_PRESSURE(2)
GRANMPS_PRESSURE(3)
#undef GRANMPS_PRESSURE

}  // namespace granmps
