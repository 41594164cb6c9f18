// The viscous prediction of the step (docs/method.md, Time step: step 3): u* from u^n, the
// viscous term and gravity, explicit or implicit (one SPD solve for all velocity components).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "solver/assembly.hpp"
#include "solver/solver.hpp"

namespace granmps {

namespace {

inline double harmonic_mean(double a, double b) {
  // Equal viscosities (a Newtonian fluid, a granular layer at its cap) are the common case: their
  // mean is exact and costs no division.
  if (a == b) return a;
  return a + b > 0.0 ? 2.0 * a * b / (a + b) : 0.0;
}

// Viscosity of the pair (i, j): harmonic mean between particles (Shakibaeinia & Jin 2012). A
// wall particle counts twice, with the particle's own viscosity: it carries the mirrored
// velocity 2 u_wall - u_i, which puts the no-slip plane on the wall face rather than on the
// wall particles half a spacing inside it. A wall under Coulomb friction carries no viscous
// stress: its shear stress is the friction (apply_wall_friction), and the normal velocity is
// left to the pressure, which keeps the material out of the wall.
template <typename Slips>
auto pair_viscosity(const std::vector<std::int32_t>& kind, const Slips& slips,
                    const std::vector<double>& eta) {
  return [&kind, &slips, &eta](std::size_t i, std::size_t j) {
    if (is_fluid(kind[j])) return harmonic_mean(eta[i], eta[j]);
    return slips(j) ? 0.0 : 2.0 * eta[i];
  };
}

// The side walls of a 2D channel as a drag per unit volume, K u with K = 2 mu_w p+ / (W |u|)
// (Jop, Forterre & Pouliquen 2005; docs/method.md, Channels), taken implicitly so that it can
// stop a particle and never reverse it. Below the slip speed where K would exceed
// 4 eta_max / W^2 (the drag of a layer at eta_max sheared across the half-width) K stays there,
// the cap of the rheology's viscosity carried over to the walls. Zero without a channel and in
// 3D.
template <int D>
auto side_wall_drag(const std::vector<Vec<D>>& u, const std::vector<double>& p_plus,
                    const SolverSettings<D>& s, double max_viscosity) {
  const double W = D == 2 ? s.channel_width : 0.0;  // a 3D channel has its walls (slip_friction)
  const double coef = W > 0.0 ? 2.0 * s.channel_wall_friction / W : 0.0;  // 1/m
  const double cap = W > 0.0 ? 4.0 * max_viscosity / (W * W) : 0.0;       // kg/(m^3 s)
  return [&u, &p_plus, coef, cap](std::size_t i) {
    if (coef == 0.0) return 0.0;
    const double speed = norm(u[i]);
    const double stress = coef * p_plus[i];  // Pa/m; p+ is non-negative (update_rheology)
    return stress < cap * speed ? stress / speed : cap;
  };
}

}  // namespace

template <int D>
void Solver<D>::predict_velocity() {
  const Neighborhood<D> nb{neighbors_, ps_.position()};
  const auto slips = slipping_wall();
  const auto viscosity = pair_viscosity(ps_.kind(), slips, ps_.scalar("eta"));
  const auto drag =
      side_wall_drag<D>(ps_.velocity(), ps_.scalar("p_plus"), s_, rheology_->max_viscosity());
  u_star_.resize(ps_.size());  // every particle's is written below
  if (s_.viscosity_scheme == ViscosityScheme::explicit_)
    predict_explicit(nb, viscosity, drag);
  else
    predict_implicit(nb, viscosity, drag);
  if (walls_slip()) apply_wall_friction(nb);
}

// Coulomb friction on the slip walls (docs/method.md, Walls), after the viscous prediction: each
// particle within the Laplacian radius of a wall takes its share s_i of the wall's shear stress
// mu_w p_w, s_i = 2d/(lambda n0) sum_j w r / wall_pair_sum (1/m) over its pairs with that wall
// (the wall particles behind that face, wall_faces), so that over a flat lattice wall the shares
// s_i l0 of a column of particles add up to one. p_w is the pressure at the wall face: p+
// extrapolated over the distance to the face (half a spacing beyond the nearest wall layer) by the
// hydrostatic gradient rho g . n, as the pressure equation's boundary extrapolates. The impulse dt
// mu_w p_w s_i / rho opposes the slip, the velocity relative to the walls in the wall's tangent
// plane, and stops it at most: the implicit Coulomb law, which never reverses a particle. The
// normal velocity is the pressure's. In a corner the walls act one after the other, in the order
// of their axes. wall_shear_stress records the stress exerted (Pa).
template <int D>
void Solver<D>::apply_wall_friction(const Neighborhood<D>& nb) {
  const auto& kind = ps_.kind();
  const auto& u = ps_.velocity();
  const auto& p_plus = ps_.scalar("p_plus");
  const auto& faces = ps_.integer("wall_faces");
  const auto& friction = s_.face_friction;
  const auto slips = slipping_wall();
  const double share = 2.0 * D /
                       (k_laplacian_.lambda * k_laplacian_.n0 *
                        k_laplacian_.wall_pair_sum);  // s_i per unit sum_j w r, 1/m^2
  const double impulse_per_pressure = dt_ * share / s_.density;
  auto& wall_stress = ps_.scalar("wall_shear_stress");
  neighbors_.parallel_for_each([&](std::size_t i) {
    wall_stress[i] = 0.0;
    if (!is_fluid(kind[i])) return;
    // Most of the material lists no wall: the kinds alone tell, without the distances.
    if (std::all_of(neighbors_.begin(i), neighbors_.end(i),
                    [&](std::int32_t j) { return is_fluid(kind[static_cast<std::size_t>(j)]); }))
      return;
    // Per wall (by the axis of its normal): sum_j mu_w w r, the normal's sign, the distance to
    // its nearest layer, its mu_w.
    std::array<double, D> sum_mu_wr{}, nearest{}, sign{}, mu_w{};
    nearest.fill(k_laplacian_.re);
    double sum_w = 0.0;
    Vec<D> u_wall = Vec<D>::zero();
    nb.for_each(
        i, k_laplacian_.re, slips, [&](std::size_t j, const Vec<D>& rij, double r2, double w) {
          for (std::size_t a = 0; a < D; ++a) {  // the faces the wall particle is behind
            const int axis = static_cast<int>(a);
            const bool lower = faces[j] & wall_face(axis, +1);
            if (!lower && !(faces[j] & wall_face(axis, -1))) continue;
            const auto face = static_cast<std::size_t>(wall_face_index(axis, lower ? 1 : -1));
            mu_w[a] = friction[face];
            sum_mu_wr[a] += mu_w[a] * w * std::sqrt(r2);
            sign[a] = lower ? 1.0 : -1.0;
            nearest[a] = std::min(nearest[a], std::abs(rij[a]));
          }
          sum_w += w;
          u_wall += w * u[j];
        });
    if (sum_w == 0.0) return;
    u_wall = (1.0 / sum_w) * u_wall;
    Vec<D> relative = u_star_[i] - u_wall;
    for (std::size_t a = 0; a < D; ++a) {
      if (sum_mu_wr[a] == 0.0) continue;
      const double to_face = std::max(nearest[a] - 0.5 * s_.spacing, 0.0);
      const double p_wall =
          p_plus[i] + s_.density * std::max(-sign[a] * s_.gravity[a], 0.0) * to_face;
      Vec<D> slip = relative;
      slip[a] = 0.0;
      const double speed = norm(slip);
      const double impulse = impulse_per_pressure * p_wall * sum_mu_wr[a];  // m/s
      const double kept = speed > impulse ? 1.0 - impulse / speed : 0.0;
      // The stress the wall exerts here: mu_w p_w while sliding, less where it holds.
      if (impulse > 0.0) wall_stress[i] += std::min(speed / impulse, 1.0) * mu_w[a] * p_wall;
      slip = kept * slip;
      slip[a] = relative[a];
      relative = slip;
    }
    u_star_[i] = u_wall + relative;
  });
}

template <int D>
template <typename PairViscosity, typename Drag>
void Solver<D>::predict_explicit(const Neighborhood<D>& nb, const PairViscosity& viscosity,
                                 const Drag& drag) {
  const auto& kind = ps_.kind();
  const auto& u = ps_.velocity();
  const double rho = s_.density;
  const double coef = 2.0 * D / (k_laplacian_.lambda * k_laplacian_.n0);
  neighbors_.parallel_for_each([&](std::size_t i) {
    if (!is_fluid(kind[i])) {
      u_star_[i] = u[i];
      return;
    }
    Vec<D> lap = Vec<D>::zero();
    nb.for_each(i, k_laplacian_.re, all_neighbors,
                [&](std::size_t j, const Vec<D>&, double, double w) {
                  lap += (viscosity(i, j) * w) * (u[j] - u[i]);
                });
    // The drag implicit over the explicit prediction: (rho/dt + K) u* = (rho/dt) u^n + forces.
    u_star_[i] =
        (1.0 / (1.0 + dt_ * drag(i) / rho)) * (u[i] + dt_ * ((coef / rho) * lap + s_.gravity));
  });
}

template <int D>
template <typename PairViscosity, typename Drag>
void Solver<D>::predict_implicit(const Neighborhood<D>& nb, const PairViscosity& viscosity,
                                 const Drag& drag) {
  const auto& kind = ps_.kind();
  const auto& u = ps_.velocity();
  const std::size_t n = ps_.size();
  const double rho = s_.density;
  const double coef = 2.0 * D / (k_laplacian_.lambda * k_laplacian_.n0);
  auto& a_visc = ps_.vector("viscous_acceleration");
  // Implicit: (rho/dt + K) u* - div(eta grad u*) = (rho/dt) u^n + rho g, one SPD solve per
  // component, wall velocities as Dirichlet values; K is the side walls' drag.
  const int rows = number_rows(
      nb, [&](std::size_t i) { return is_fluid(kind[i]); }, system_);
  // The D right-hand sides and solutions interleaved (component a of row r at r D + a): one CG
  // solves them together, reading the shared matrix once per product for all components.
  b_visc_.resize(static_cast<std::size_t>(rows) * D);
  x_visc_.resize(static_cast<std::size_t>(rows) * D);
  fill_rows([&](std::size_t i, int r, const auto& add) {
    double diag = rho / dt_ + drag(i);
    Vec<D> rhs = (rho / dt_) * u[i] + rho * s_.gravity;
    nb.for_each(i, k_laplacian_.re, all_neighbors,
                [&](std::size_t j, const Vec<D>&, double, double w) {
                  const double a = coef * viscosity(i, j) * w;
                  diag += a;
                  if (column_of_[j] >= 0)
                    add(column_of_[j], -a);
                  else
                    rhs += a * u[j];
                });
    for (int a = 0; a < D; ++a) {
      b_visc_[static_cast<std::size_t>(r) * D + a] = rhs[a];
      // Warm start: u^n + dt times the last prediction's acceleration, which changes little
      // from step to step (docs/method.md, Time step).
      x_visc_[static_cast<std::size_t>(r) * D + a] = u[i][a] + dt_ * a_visc[i][a];
    }
    return diag;
  });
  agreed([&] { check_finite_system(system_, b_visc_.data(), D, "viscosity solve"); });
  // A viscosity that depends on the flow changes the matrix every step, and the prediction
  // iterates; a constant one (water) mostly starts converged from u^n.
  deflate_by_cells(s_.viscosity_deflation_cell, rheology_->depends_on_flow()
                                                    ? SpdSystem::CoarseBuild::beside_check
                                                    : SpdSystem::CoarseBuild::when_needed);
  system_.prepare(s_.viscosity_preconditioner);
  const auto st = system_.solve_prepared_interleaved<D>(b_visc_, x_visc_, s_.viscosity_tolerance,
                                                        s_.viscosity_max_iterations);
  for (int a = 0; a < D; ++a) {
    stats_.viscosity_iterations += st[a].iterations;
    if (!st[a].converged)
      throw StepFailure(fmt::format(
          "viscosity solve (component {}) did not converge at t = {:.6g} s: {} iterations, "
          "relative residual {:.3g} (tolerance {:.3g})",
          a, time_, st[a].iterations, st[a].residual, s_.viscosity_tolerance));
  }
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const int r = row_of_[i];
    if (r < 0) {
      u_star_[i] = u[i];
      continue;
    }
    for (int a = 0; a < D; ++a) u_star_[i][a] = x_visc_[static_cast<std::size_t>(r) * D + a];
    a_visc[i] = (1.0 / dt_) * (u_star_[i] - u[i]);
  }
}

template void Solver<2>::predict_velocity();
template void Solver<3>::predict_velocity();
template void Solver<2>::apply_wall_friction(const Neighborhood<2>&);
template void Solver<3>::apply_wall_friction(const Neighborhood<3>&);

}  // namespace granmps
