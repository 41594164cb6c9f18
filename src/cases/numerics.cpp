#include "cases/numerics.hpp"

#include <algorithm>
#include <cmath>

namespace granmps {

namespace {

enum class ViscosityChoice { automatic, implicit, explicit_ };
enum class DivergenceForm { corrected, plain };
enum class Escaped { fail, remove };
enum class ShiftedParticles { interior, zero_pressure };
enum class WallSitesChoice { near_material, all };
enum class NeighborLists { kept, every_step };

// The registered preconditioners (linear/options.hpp) that a key offers: with automatic (the
// PPE's) or without (the viscous solves').
std::vector<std::pair<std::string, Preconditioner>> preconditioner_choices(bool with_auto) {
  std::vector<std::pair<std::string, Preconditioner>> c;
  for (const auto& [name, value] : preconditioner_names)
    if (with_auto || value != Preconditioner::automatic) c.emplace_back(name, value);
  return c;
}

// auto: explicit where its limit 0.2 rho l0^2 / eta_max never binds (water: 20 s at l0 = 1 cm,
// against the force-number limit of 8e-4 s), so that no solve is spent on a negligible term;
// implicit otherwise (a granular core, eta_max = 1e4 Pa s: 2e-6 s).
template <int D>
ViscosityScheme viscosity_scheme(const CaseParams& p, double max_viscosity,
                                 const SolverSettings<D>& s) {
  const ViscosityChoice choice = p.choice<ViscosityChoice>("numerics.viscosity");
  const double l0 = s.spacing;
  const double explicit_limit = 0.2 * s.density * l0 * l0 / max_viscosity;
  double g2 = 0.0;
  for (double c : p.numbers("gravity.vector")) g2 += c * c;
  const double force_limit = g2 > 0.0 ? s.force_number * std::sqrt(l0 / std::sqrt(g2)) : s.dt_max;
  return choice == ViscosityChoice::implicit ? ViscosityScheme::implicit
         : choice == ViscosityChoice::explicit_ || explicit_limit >= force_limit
             ? ViscosityScheme::explicit_
             : ViscosityScheme::implicit;
}

}  // namespace

std::vector<KeySpec> numerics_keys() {
  std::vector<KeySpec> k;
  k.push_back(positive_key("numerics.spacing", "m", std::nullopt, "initial particle spacing l0"));
  k.push_back(number_key("numerics.re_density", "l0", 2.1, 1.0, 6.0,
                         "kernel radius of the number density and free surface", true));
  k.push_back(number_key("numerics.re_gradient", "l0", 2.1, 1.0, 6.0,
                         "kernel radius of gradient, divergence and velocity gradient", true));
  k.push_back(number_key("numerics.re_laplacian", "l0", 3.1, 1.0, 6.0,
                         "kernel radius of the Laplacian (PPE, viscosity)", true));
  k.push_back(number_key("numerics.neighbor_skin", "l0", 0.5, 0.0, 3.0,
                         "extra radius of the neighbour list, so that it stays valid at r*"));
  k.push_back(number_key("numerics.courant", "", 0.2, 0.0, 1.0, "u_max dt / l0", true));
  k.push_back(number_key("numerics.force_number", "", 0.025, 0.0, 1.0,
                         "dt <= force_number sqrt(l0/|g|)", true));
  k.push_back(positive_key("numerics.dt_max", "s", 1.0e-2, "largest time step"));
  k.push_back(number_key("numerics.dt_initial", "s", 0.0, 0.0, unbounded,
                         "first time step; 0: from the limits"));
  k.push_back(choice_key<ViscosityChoice>(
      "numerics.viscosity", "auto",
      {{"auto", ViscosityChoice::automatic},
       {"implicit", ViscosityChoice::implicit},
       {"explicit", ViscosityChoice::explicit_}},
      "viscous term implicit (SPD solve) or explicit (dt <= 0.2 rho l0^2/eta_max); "
      "auto: explicit where that limit never binds (water), implicit otherwise"));
  k.push_back(flag_key("numerics.corrected_velocity_gradient", true,
                       "velocity gradient with the corrective matrix (exact for linear fields)"));
  k.push_back(choice_key<GradientForm>(
      "numerics.gradient", "corrected",
      {{"minimum", GradientForm::minimum},
       {"cmps", GradientForm::cmps},
       {"corrected", GradientForm::corrected},
       {"corrected_minimum", GradientForm::corrected_minimum}},
      "pressure gradient: minimum-pressure form, conservative CMPS form "
      "(Khayyer & Gotoh 2008), corrected (exact for linear fields, stabilised "
      "by the most negative residual), or corrected_minimum (exact for linear "
      "fields, stabilised by the minimum form's repulsion p_i - min p_j)"));
  k.push_back(choice_key<DivergenceForm>(
      "numerics.divergence", "corrected",
      {{"corrected", DivergenceForm::corrected}, {"plain", DivergenceForm::plain}},
      "divergence of the PPE source: corrected (trace of the corrected velocity "
      "gradient, zero for a shear on any particle arrangement) or plain"));
  k.push_back(choice_key<PpeSource>(
      "numerics.ppe_source", "mixed", {{"mixed", PpeSource::mixed}, {"pnd", PpeSource::pnd}},
      "PPE source: divergence plus number density (Tanaka & Masunaga 2010), or "
      "number density only (Koshizuka & Oka 1996)"));
  k.push_back(
      number_key("numerics.gamma_s", "", 0.01, 0.0, 1.0, "weight of the number-density term"));
  k.push_back(flag_key(
      "numerics.density_relaxation", true,
      "the number-density term relaxes over tau = courant l0 / U instead of over dt where dt is "
      "shorter, so that its stiffness gamma_s / tau^2 does not grow as dt falls; false: over dt "
      "(Tanaka & Masunaga 2010 as printed)"));
  k.push_back(number_key("numerics.reference_speed", "m/s", 0.0, 0.0, unbounded,
                         "U of the number-density term's relaxation time; 0: sqrt(2 |g| H), the "
                         "free-fall speed from the top of the material"));
  k.push_back(number_key("numerics.compressibility", "1/Pa", 1.0e-8, 0.0, 1.0e-3,
                         "alpha of the mixed source"));
  k.push_back(number_key("numerics.pnd_relaxation", "", 0.2, 0.0, 1.0,
                         "relaxation of the pnd source", true));
  k.push_back(flag_key("numerics.clamp_negative_pressure", true, "set negative pressures to zero"));
  k.push_back(number_key("numerics.surface_beta", "", 0.97, 0.0, 1.0,
                         "surface if n* < beta n0 (and the neighbour count test)", true));
  k.push_back(number_key("numerics.surface_count_ratio", "", 0.85, 0.0, 1.0,
                         "surface if the neighbour count < ratio times the lattice count", true));
  k.push_back(flag_key("numerics.collision", true, "collision model for close approaching pairs"));
  k.push_back(choice_key<Escaped>(
      "numerics.escaped_particles", "fail", {{"fail", Escaped::fail}, {"remove", Escaped::remove}},
      "a material particle that leaves the domain stops the run (fail), or is "
      "removed and counted (remove, as weakly compressible SPH codes do)"));
  k.push_back(number_key("numerics.collision_distance", "l0", 0.7, 0.0, 1.0,
                         "pairs closer than this collide", true));
  k.push_back(number_key(
      "numerics.shifting", "", 0.0, 0.0, 1.0,
      "particle-shifting coefficient C (Xu et al. 2009): the shifted particles move by C u_max dt "
      "sum (l0/r)^2 r_hat away from close neighbours (tangentially next to the free surface); 0 "
      "turns it off"));
  k.push_back(choice_key<ShiftedParticles>(
      "numerics.shifted_particles", "interior",
      {{"interior", ShiftedParticles::interior},
       {"zero_pressure", ShiftedParticles::zero_pressure}},
      "which particles shifting moves: the interior ones (not on the free surface), or those at "
      "p = 0 (the free surface, a free-falling top, spray), where no contact stress holds the "
      "particles' arrangement"));
  k.push_back(number_key("numerics.restitution", "", 0.2, 0.0, 1.0, "restitution of collisions"));
  k.push_back(
      number_key("numerics.ppe_tolerance", "", 1.0e-6, 1e-14, 1e-2,
                 "PPE residual over the norm of its source term (the divergence and compression to "
                 "remove)"));
  k.push_back(integer_key("numerics.ppe_max_iterations", 5000, 1, 1e7, "PPE iteration limit"));
  k.push_back(number_key("numerics.viscosity_tolerance", "", 1.0e-6, 1e-14, 1e-2,
                         "relative residual of the viscous solves"));
  k.push_back(integer_key("numerics.viscosity_max_iterations", 5000, 1, 1e7,
                          "viscous solve iteration limit"));
  k.push_back(choice_key<Preconditioner>(
      "numerics.preconditioner", "auto", preconditioner_choices(true),
      "preconditioner of the PPE's conjugate gradients: Jacobi, incomplete "
      "Cholesky IC(0) on each thread's block of rows, hypre's BoomerAMG algebraic "
      "multigrid, or auto (Jacobi, deflated by numerics.ppe_deflation_cell; "
      "without deflation AMG above 40,000 unknowns: measured by granmps bench)"));
  k.push_back(
      number_key("numerics.ppe_deflation_cell", "re_laplacian", 1.6, 0.0, 1000.0,
                 "deflated CG for the PPE with Jacobi or IC (Saad et al. 2000): the unknowns are "
                 "grouped by square cells this many Laplacian radii wide, and each solve removes "
                 "the groups' piecewise-constant error exactly; 0 turns it off, otherwise at "
                 "least 1"));
  k.push_back(number_key("numerics.viscosity_deflation_cell", "re_laplacian", 1.6, 0.0, 1000.0,
                         "deflated CG for the implicit viscous solves (Jacobi or IC), as "
                         "numerics.ppe_deflation_cell; 0 turns it off, otherwise at least 1"));
  k.push_back(choice_key<Preconditioner>("numerics.viscosity_preconditioner", "jacobi",
                                         preconditioner_choices(false),
                                         "preconditioner of the implicit viscous solves"));
  k.push_back(choice_key<MatrixPrecision>(
      "numerics.matrix_precision", "single",
      {{"single", MatrixPrecision::single}, {"double", MatrixPrecision::double_}},
      "how the PPE and viscous matrices store their entries (vectors and sums are "
      "double either way): single was about 10% faster at 1e5 particles and 114 bytes "
      "a particle smaller at 1e6; double keeps a symmetric collapse mirror-symmetric"));
  k.push_back(number_key("numerics.courant_limit", "", 1.0, 0.0, 10.0,
                         "a step whose u_max dt / l0 exceeds this fails (and is retried)", true));
  k.push_back(integer_key("numerics.max_retries", 4, 0, 20,
                          "retries of a failed step, each with half the previous dt"));
  k.push_back(integer_key("numerics.wall_layers", 2, 1, 4,
                          "layers of wall particles (in the PPE); dummy layers complete the "
                          "kernel radius"));
  k.push_back(choice_key<WallSitesChoice>(
      "numerics.wall_sites", "near_material",
      {{"near_material", WallSitesChoice::near_material}, {"all", WallSitesChoice::all}},
      "which sites of the tank's walls are particles: near_material, those within two "
      "neighbour radii of the material (no operator reads the others: the same flow at the "
      "walls' cost of what the material touches); all, the whole tank (frames that show it)"));
  k.push_back(choice_key<NeighborLists>(
      "numerics.neighbor_lists", "kept",
      {{"kept", NeighborLists::kept}, {"every_step", NeighborLists::every_step}},
      "kept: the neighbour lists are built again only when a particle has moved, or the "
      "step may move it, half the skin from where they were built (Verlet lists: the same "
      "pairs within every radius); every_step: built at the start of every step"));
  k.push_back(number_key("numerics.position_jitter", "l0", 0.0, 0.0, 0.01,
                         "displaces every material particle at the start by a seeded random "
                         "amount, uniform within +-position_jitter l0 per component: one "
                         "realisation of a flow that amplifies round-off, for an ensemble "
                         "(sweep --vary numerics.jitter_seed=1,2,...); 0: the lattice as built"));
  k.push_back(integer_key("numerics.jitter_seed", 1, 0, 2147483647.0,
                          "the seed of numerics.position_jitter: the same seed, the same "
                          "displacements"));
  return k;
}

// The numerics keys that are plain numbers, and the settings they fill.
template <int D>
constexpr std::pair<const char*, double SolverSettings<D>::*> number_settings[] = {
    {"numerics.spacing", &SolverSettings<D>::spacing},
    {"numerics.re_density", &SolverSettings<D>::re_density},
    {"numerics.re_gradient", &SolverSettings<D>::re_gradient},
    {"numerics.re_laplacian", &SolverSettings<D>::re_laplacian},
    {"numerics.neighbor_skin", &SolverSettings<D>::neighbor_skin},
    {"numerics.courant", &SolverSettings<D>::courant},
    {"numerics.courant_limit", &SolverSettings<D>::courant_limit},
    {"numerics.force_number", &SolverSettings<D>::force_number},
    {"numerics.dt_max", &SolverSettings<D>::dt_max},
    {"numerics.dt_initial", &SolverSettings<D>::dt_initial},
    {"numerics.gamma_s", &SolverSettings<D>::gamma_s},
    {"numerics.compressibility", &SolverSettings<D>::compressibility},
    {"numerics.pnd_relaxation", &SolverSettings<D>::pnd_relaxation},
    {"numerics.surface_beta", &SolverSettings<D>::surface_beta},
    {"numerics.surface_count_ratio", &SolverSettings<D>::surface_count_ratio},
    {"numerics.collision_distance", &SolverSettings<D>::collision_distance},
    {"numerics.restitution", &SolverSettings<D>::restitution},
    {"numerics.shifting", &SolverSettings<D>::shifting},
    {"numerics.ppe_tolerance", &SolverSettings<D>::ppe_tolerance},
    {"numerics.viscosity_tolerance", &SolverSettings<D>::viscosity_tolerance}};

template <int D>
void read_numerics(const CaseParams& p, double max_viscosity, SolverSettings<D>& s) {
  for (const auto& [key, field] : number_settings<D>) s.*field = p.number(key);
  s.remove_escaped = p.choice<Escaped>("numerics.escaped_particles") == Escaped::remove;
  s.shift_zero_pressure =
      p.choice<ShiftedParticles>("numerics.shifted_particles") == ShiftedParticles::zero_pressure;
  s.all_wall_sites = p.choice<WallSitesChoice>("numerics.wall_sites") == WallSitesChoice::all;
  s.keep_neighbor_lists = p.choice<NeighborLists>("numerics.neighbor_lists") == NeighborLists::kept;
  s.viscosity_scheme = viscosity_scheme(p, max_viscosity, s);
  s.corrected_velocity_gradient = p.boolean("numerics.corrected_velocity_gradient");
  s.gradient_form = p.choice<GradientForm>("numerics.gradient");
  s.corrected_divergence =
      p.choice<DivergenceForm>("numerics.divergence") == DivergenceForm::corrected;
  s.source = p.choice<PpeSource>("numerics.ppe_source");
  s.clamp_negative_pressure = p.boolean("numerics.clamp_negative_pressure");
  s.collision = p.boolean("numerics.collision");
  s.ppe_max_iterations = static_cast<int>(p.integer("numerics.ppe_max_iterations"));
  s.viscosity_max_iterations = static_cast<int>(p.integer("numerics.viscosity_max_iterations"));
  s.preconditioner = p.choice<Preconditioner>("numerics.preconditioner");
  s.viscosity_preconditioner = p.choice<Preconditioner>("numerics.viscosity_preconditioner");
  s.matrix_precision = p.choice<MatrixPrecision>("numerics.matrix_precision");
  for (const auto& [key, cell] :
       {std::pair{"numerics.ppe_deflation_cell", &s.ppe_deflation_cell},
        std::pair{"numerics.viscosity_deflation_cell", &s.viscosity_deflation_cell}}) {
    *cell = p.number(key);
    if (*cell > 0.0 && *cell < 1.0) p.fail(key, "must be 0 (off) or at least 1 Laplacian radius");
  }
}

template <int D>
void read_density_relaxation(const CaseParams& p, double material_top, SolverSettings<D>& s) {
  s.density_relaxation_time = 0.0;
  if (!p.boolean("numerics.density_relaxation")) return;
  const double given = p.number("numerics.reference_speed");
  const double speed = given > 0.0 ? given : std::sqrt(2.0 * norm(s.gravity) * material_top);
  if (speed > 0.0) s.density_relaxation_time = s.courant * s.spacing / speed;
}

template <int D>
int boundary_layers(const SolverSettings<D>& s, int wall_layers) {
  const double re_max = s.largest_re();
  return std::max(wall_layers, static_cast<int>(std::ceil(re_max - 1e-9)));
}

template void read_numerics(const CaseParams&, double, SolverSettings<2>&);
template void read_numerics(const CaseParams&, double, SolverSettings<3>&);
template void read_density_relaxation(const CaseParams&, double, SolverSettings<2>&);
template void read_density_relaxation(const CaseParams&, double, SolverSettings<3>&);
template int boundary_layers(const SolverSettings<2>&, int);
template int boundary_layers(const SolverSettings<3>&, int);

}  // namespace granmps
