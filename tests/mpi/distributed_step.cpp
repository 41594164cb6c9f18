// The solver's step distributed over processes (Solver::distribute, issue #26), run by ctest as
// `mpirun -np 2` (Mpi.DistributedStepMatchesOneProcess). The a = 1.25 column at 20 across L0,
// with every tank site a particle, steps on process 0 alone as the reference and, from the same
// start, split by RCB over all processes (weighted by the material) with a halo each; both
// solve with hypre's PCG and BoomerAMG, to the case's tolerances. After the steps every
// particle (by id) must be where the reference has it, at its velocity and pressure, to within
// what the solves' tolerances leave (bars below). Then a NaN planted on the last process must
// stop the next step on every process with that process's failure. Exit status 0 when all holds.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "commands/distributed_case.hpp"
#include "mpi_helpers.hpp"
#include "solver/solver.hpp"

using namespace granmps;

namespace {

constexpr int steps = 60;  // 0.05 s of the collapse at 20 across: the column's foot runs out

struct State {
  double x, y, u, v, p;
};

// (id, x, y, u, v, p) of the material's particles, by id, on process 0.
std::map<int, State> material_by_id(const ParticleSet<2>& ps, std::size_t own,
                                    const mpi_testing::World& w) {
  std::vector<double> mine;
  for (std::size_t i = 0; i < own; ++i)
    if (is_fluid(ps.kind()[i]))
      mine.insert(mine.end(),
                  {double(ps.integer("id")[i]), ps.position()[i][0], ps.position()[i][1],
                   ps.velocity()[i][0], ps.velocity()[i][1], ps.pressure()[i]});
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(w.size)), offsets(counts.size(), 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<double> all(w.rank == 0 ? static_cast<std::size_t>(offsets.back() + counts.back())
                                      : 0);
  MPI_Gatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), offsets.data(), MPI_DOUBLE, 0,
              MPI_COMM_WORLD);
  std::map<int, State> out;
  for (std::size_t k = 0; k + 5 < all.size(); k += 6)
    out[static_cast<int>(all[k])] = {all[k + 1], all[k + 2], all[k + 3], all[k + 4], all[k + 5]};
  return out;
}

// A non-finite velocity on the last process alone: every process must stop the step with the
// same StepFailure, naming the process that failed first (the last, or one whose particles read
// the NaN through their ghosts), instead of waiting in a collective call for it.
int check_failure_on_one_process(Solver<2>& solver, ParticleSet<2>& ps,
                                 const mpi_testing::World& w) {
  if (w.rank == w.size - 1)
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (is_fluid(ps.kind()[i])) {
        ps.velocity()[i][0] = std::nan("");
        break;
      }
  std::string message;
  try {
    solver.step();
  } catch (const StepFailure& e) {
    message = e.what();
  }
  std::printf("process %d: %s\n", w.rank,
              message.empty() ? "the step went on" : ("stopped: " + message).c_str());
  // Process 0's message, on every process.
  int length = static_cast<int>(message.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string first = w.rank == 0 ? message : std::string(static_cast<std::size_t>(length), ' ');
  MPI_Bcast(first.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD);
  if (message.empty() || message != first || message.rfind("process ", 0) != 0 ||
      message.find("non-finite") == std::string::npos) {
    std::printf("FAILED: process %d did not stop with the same failure as the others\n", w.rank);
    return 1;
  }
  return 0;
}

}  // namespace

int main() {
  const mpi_testing::World world = mpi_testing::start();
  const CaseParams p = mpi_testing::shipped_case(
      "column_a1.25.toml",
      {"numerics.spacing=2.5e-3", "numerics.wall_sites=\"all\"", "numerics.preconditioner=\"amg\"",
       "numerics.viscosity_preconditioner=\"amg\""});
  // Every process builds the case twice, each time with a solver that makes the tank's sites
  // particles (the same fields, registered in the same order): on process 0 the first set
  // steps alone, as the reference, and the second, the same start, is split among all.
  ParticleSet<2> whole, ps;
  BuiltCase<2> bc = build_case<2>(p, whole);
  const double spacing = bc.info.spacing;
  Solver<2> one(whole, bc.settings, std::move(bc.rheology));
  const double dt0 = one.dt();
  std::map<int, State> expected;
  if (world.rank == 0) {
    for (int k = 0; k < steps; ++k) one.step();
    for (std::size_t i = 0; i < whole.size(); ++i)
      if (is_fluid(whole.kind()[i]))
        expected[whole.integer("id")[i]] = {whole.position()[i][0], whole.position()[i][1],
                                            whole.velocity()[i][0], whole.velocity()[i][1],
                                            whole.pressure()[i]};
  }
  // Split by the material's cost (the walls all around the tank, weighing 0.01, would otherwise
  // take half of it and leave the column whole on one process): the cut runs through the column.
  const std::unique_ptr<Solver<2>> split = distributed_solver<2>(p, ps, 0.01, MPI_COMM_WORLD);
  Solver<2>& solver = *split;
  std::size_t material = 0;
  for (auto k : ps.kind()) material += is_fluid(k) ? 1 : 0;
  std::printf("process %d: %zu particles, %zu of the material\n", world.rank, ps.size(), material);
  solver.set_clock(0.0, dt0, dt0);
  int ppe_iterations = 0;
  for (int k = 0; k < steps; ++k) {
    solver.step();
    ppe_iterations += solver.last_stats().ppe_iterations;
  }
  std::printf("process %d: %zu particles after %d steps (%d PPE iterations), t = %.6f s\n",
              world.rank, ps.size(), steps, ppe_iterations, solver.time());
  const std::map<int, State> got = material_by_id(ps, ps.size(), world);

  int failures = 0;
  if (world.rank == 0) {
    double dx = 0.0, du = 0.0, dp = 0.0, umax = 0.0, pmax = 0.0;
    std::size_t missing = 0;
    for (const auto& [id, e] : expected) {
      const auto it = got.find(id);
      if (it == got.end()) {
        ++missing;
        continue;
      }
      const State& g = it->second;
      dx = std::max(dx, std::hypot(g.x - e.x, g.y - e.y));
      du = std::max(du, std::hypot(g.u - e.u, g.v - e.v));
      dp = std::max(dp, std::abs(g.p - e.p));
      umax = std::max(umax, std::hypot(e.u, e.v));
      pmax = std::max(pmax, std::abs(e.p));
    }
    std::printf(
        "%zu material particles (%zu expected, %zu missing): largest difference of position "
        "%.3g l0, of velocity %.3g of the fastest %.3g m/s, of pressure %.3g of the largest "
        "%.3g Pa\n",
        got.size(), expected.size(), missing, dx / spacing, du / umax, umax, dp / pmax, pmax);
    // The two runs solve the same systems to the same tolerances (1e-6: the viscous solves'
    // relative; the PPE's, of its source) with iterates that differ in their round-off and in
    // hypre's partition of the AMG levels: 60 steps left them 8e-7 of the fastest speed, of the
    // largest pressure and of a spacing apart (2 processes). The bars, 1e-5 of each, allow ten
    // tolerances; a ghost left with a stale pressure (no refresh after the PPE) moves the
    // particles beside the cut by far more and fails them.
    if (missing > 0 || got.size() != expected.size() || dx > 1e-5 * spacing || du > 1e-5 * umax ||
        dp > 1e-5 * pmax) {
      std::printf("FAILED: the distributed step departs from the one-process step\n");
      ++failures;
    }
  }
  failures += check_failure_on_one_process(solver, ps, world);
  return mpi_testing::exit_status(failures, world);
}
