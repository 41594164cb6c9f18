// Numerical settings of one run, resolved from the case file (units in comments).
#pragma once
#include <algorithm>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/vec.hpp"
#include "linear/options.hpp"
#include "mps/operators.hpp"
#include "physics/wall_lattice.hpp"

namespace granmps {

enum class ViscosityScheme { implicit, explicit_ };
enum class PpeSource { mixed, pnd };
enum class WallFriction { no_slip, coulomb };

// A wall group moves with a prescribed velocity between start and stop times (a lifted gate).
template <int D>
struct WallMotion {
  int group = gate_walls;
  Vec<D> velocity = Vec<D>::zero();  // m/s
  double start = 0.0;                // s
  double stop = 1e300;               // s
};

template <std::size_t N>
constexpr std::array<double, N> filled(double v) {
  std::array<double, N> a{};
  a.fill(v);
  return a;
}

template <int D>
struct SolverSettings {
  double spacing = 0.0;                                            // l0, m
  double density = 1000.0;                                         // rho (bulk), kg/m^3
  Vec<D> gravity = Vec<D>::zero();                                 // m/s^2
  double re_density = 2.1, re_gradient = 2.1, re_laplacian = 3.1;  // in l0
  double neighbor_skin = 0.5;  // in l0: list radius = largest re + skin, valid at r*
  // Lists kept from step to step while every particle lies within skin/2 of where they were
  // built (numerics.neighbor_lists; docs/method.md, Neighbours and memory); else built every step.
  bool keep_neighbor_lists = true;
  // The largest radius an operator uses, in l0, and the neighbour lists' radius, it plus the
  // skin, in m (the lists, the halo of a distributed run and the wall sites follow them).
  double largest_re() const { return std::max({re_density, re_gradient, re_laplacian}); }
  double list_radius() const { return (largest_re() + neighbor_skin) * spacing; }

  double courant = 0.2;
  double courant_limit = 1.0;           // a step with u_max dt / l0 above this fails
  bool remove_escaped = false;          // remove material that leaves the domain, not fail
  double force_number = 0.025;          // dt <= force_number sqrt(l0/|g|)
  double dt_max = 1e-2, dt_min = 1e-9;  // s
  double dt_initial = 0.0;              // s; 0 = from the limits above

  ViscosityScheme viscosity_scheme = ViscosityScheme::implicit;
  bool corrected_velocity_gradient = true;
  GradientForm gradient_form = GradientForm::corrected;
  bool corrected_divergence = true;  // the PPE source's divergence

  PpeSource source = PpeSource::mixed;
  double gamma_s = 0.01;  // weight of the number-density term of the mixed source
  // tau, s: the number-density term's time is max(dt, tau), so that its stiffness stays
  // gamma_s / tau^2 as dt falls (docs/method.md, Pressure); 0: dt itself.
  double density_relaxation_time = 0.0;
  double compressibility = 1e-8;  // alpha, 1/Pa
  double pnd_relaxation = 0.2;
  bool clamp_negative_pressure = true;

  double surface_beta = 0.97;
  double surface_count_ratio = 0.85;

  bool collision = true;
  double collision_distance = 0.7;  // in l0
  double restitution = 0.2;
  double shifting = 0.0;             // particle-shifting coefficient C (0: off)
  bool shift_zero_pressure = false;  // shift the particles at p = 0, not the interior ones

  double ppe_tolerance = 1e-6;  // residual over the norm of the PPE's source term
  int ppe_max_iterations = 2000;
  double viscosity_tolerance = 1e-6;  // relative residual
  int viscosity_max_iterations = 2000;
  Preconditioner preconditioner = Preconditioner::jacobi;  // of the PPE
  double ppe_deflation_cell = 1.6;        // in re_laplacian: cells of the PPE's deflation (0: off)
  double viscosity_deflation_cell = 1.6;  // the same for the implicit viscous solves
  Preconditioner viscosity_preconditioner = Preconditioner::jacobi;  // of the viscous solves
  MatrixPrecision matrix_precision = MatrixPrecision::single;        // of both systems' entries

  // The side walls of a channel (docs/method.md, Channels): in 2D the drag 2 mu_w p+ / W against
  // the velocity, in 3D Coulomb friction on the side walls' faces; width 0: none.
  double channel_width = 0.0;          // W, m
  double channel_wall_friction = 0.0;  // mu_w of the material on the side walls

  // Coulomb friction mu_w on the lattice's wall faces, indexed as the bits of wall_faces
  // (wall_face_index: 2a for the face with inward normal +e_a, 2a + 1 for -e_a); negative where
  // the face holds (no slip). The builder fills it from material.wall_friction, a 3D channel's
  // side walls and the symmetry planes of a cylinder; a gate always holds.
  std::array<double, 2 * D> face_friction = filled<2 * D>(-1.0);
  std::vector<WallMotion<D>> wall_motions;
  // The tank's walls, whose sites the solver makes particles within reach of the material, or
  // everywhere where all_wall_sites (numerics.wall_sites; docs/method.md, Walls).
  std::optional<TankLattice<D>> tank_walls;
  bool all_wall_sites = false;

  Box<D> domain;  // particles leaving it stop the run
};

}  // namespace granmps
