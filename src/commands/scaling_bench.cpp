#include "commands/scaling_bench.hpp"

#include <fmt/format.h>
#include <mpi.h>
#include <omp.h>

#include <array>
#include <nlohmann/json.hpp>

#include "cases/params.hpp"
#include "commands/distributed_case.hpp"
#include "core/exit_codes.hpp"
#include "io/atomic_file.hpp"
#include "solver/solver.hpp"

namespace granmps {

namespace {

// One process count: the steps on the processes of comm (all of them call it), the record on
// its process 0.
template <int D>
nlohmann::json bench_on(const CaseParams& p, const ScalingBenchOptions& o, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  ParticleSet<D> ps;
  const std::unique_ptr<Solver<D>> split = distributed_solver<D>(p, ps, o.wall_weight, comm);
  Solver<D>& solver = *split;
  for (int k = 0; k < o.warmup; ++k) solver.step();
  const double halo0 = solver.halo()->seconds();
  double bytes = 0.0, ghosts = 0.0, ppe = 0.0;
  std::array<double, phase_count> phases{};
  MPI_Barrier(comm);
  const double t0 = MPI_Wtime();
  for (int k = 0; k < o.steps; ++k) {
    solver.step();
    bytes += solver.halo()->bytes_built() + solver.halo()->bytes_refreshed();
    ghosts += static_cast<double>(solver.halo()->ghosts_built());
    ppe += solver.last_stats().ppe_iterations;
    for (int ph = 0; ph < phase_count; ++ph)
      phases[static_cast<std::size_t>(ph)] +=
          solver.last_stats().phase_seconds[static_cast<std::size_t>(ph)];
  }
  MPI_Barrier(comm);
  const double wall = MPI_Wtime() - t0;
  double material = 0.0;
  for (auto k : ps.kind()) material += is_fluid(k) ? 1.0 : 0.0;
  // own, ghosts a step, material, bytes a step, halo seconds: one row a process.
  const std::array<double, 5> row = {static_cast<double>(ps.size()), ghosts / o.steps, material,
                                     bytes / o.steps, solver.halo()->seconds() - halo0};
  std::vector<double> rows(static_cast<std::size_t>(5 * size));
  MPI_Gather(row.data(), 5, MPI_DOUBLE, rows.data(), 5, MPI_DOUBLE, 0, comm);
  nlohmann::json j;
  if (rank != 0) return j;
  double total_material = 0.0;
  for (int r = 0; r < size; ++r) total_material += rows[static_cast<std::size_t>(5 * r + 2)];
  j["processes"] = size;
  j["threads_per_process"] = omp_get_max_threads();
  j["material_particles"] = total_material;
  j["steps"] = o.steps;
  j["wall_seconds"] = wall;
  j["material_particle_steps_per_second"] = total_material * o.steps / wall;
  j["ppe_iterations_per_step"] = ppe / o.steps;
  for (int ph = 0; ph < phase_count; ++ph)
    j["process_0_phase_share"][phase_names[ph]] = phases[static_cast<std::size_t>(ph)] / wall;
  for (int r = 0; r < size; ++r) {
    const double* q = rows.data() + 5 * r;
    j["per_process"].push_back({{"own_particles", q[0]},
                                {"material_particles", q[2]},
                                {"ghosts", q[1]},
                                {"halo_bytes_per_step", q[3]},
                                {"halo_seconds", q[4]},
                                {"halo_time_share", q[4] / wall}});
  }
  return j;
}

void print_record(const nlohmann::json& j, double one) {
  const double speed = j["material_particle_steps_per_second"].get<double>();
  const int size = j["processes"].get<int>();
  const int threads = j["threads_per_process"].get<int>();
  fmt::print(
      "{} process{} x {} thread{}: {:.0f} material particles, {} steps in {:.3f} s: {:.4g} "
      "material particle-steps/s ({:.2f}x one process, efficiency {:.0f}%); {:.1f} PPE "
      "iterations a step\n",
      size, size == 1 ? "" : "es", threads, threads == 1 ? "" : "s",
      j["material_particles"].get<double>(), j["steps"].get<int>(), j["wall_seconds"].get<double>(),
      speed, speed / one, 100.0 * speed / one / size, j["ppe_iterations_per_step"].get<double>());
  fmt::print("  process 0's steps by phase:");
  for (const auto& [phase, share] : j["process_0_phase_share"].items())
    fmt::print(" {} {:.0f}%", phase, 100.0 * share.get<double>());
  fmt::print("\n");
  int r = 0;
  for (const auto& q : j["per_process"]) {
    const double own = q["own_particles"].get<double>();
    fmt::print(
        "  process {}: {:.0f} own particles ({:.0f} material), {:.0f} ghosts ({:.1f}% of its "
        "own), {:.0f} bytes sent a step for its halo, {:.3f} s in the halo's exchanges "
        "({:.1f}% of the steps)\n",
        r++, own, q["material_particles"].get<double>(), q["ghosts"].get<double>(),
        100.0 * q["ghosts"].get<double>() / own, q["halo_bytes_per_step"].get<double>(),
        q["halo_seconds"].get<double>(), 100.0 * q["halo_time_share"].get<double>());
  }
}

}  // namespace

int run_scaling_bench(const ScalingBenchOptions& o) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  std::vector<std::string> sets = {"numerics.wall_sites=\"all\""};
  sets.insert(sets.end(), o.sets.begin(), o.sets.end());
  const CaseParams p = parse_case(o.case_file, sets);
  std::vector<int> counts;
  for (int r = 1; r < size; r *= 2) counts.push_back(r);
  counts.push_back(size);
  nlohmann::json records = nlohmann::json::array();
  double one = 0.0;
  for (const int r : counts) {
    MPI_Comm comm = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank < r ? 0 : MPI_UNDEFINED, rank, &comm);
    nlohmann::json j;
    if (comm != MPI_COMM_NULL) {
      j = p.integer("case.dimension") == 3 ? bench_on<3>(p, o, comm) : bench_on<2>(p, o, comm);
      MPI_Comm_free(&comm);
    }
    MPI_Barrier(MPI_COMM_WORLD);  // the others wait for this count's steps
    if (rank != 0) continue;
    if (r == 1) one = j["material_particle_steps_per_second"].get<double>();
    j["speed_up"] = j["material_particle_steps_per_second"].get<double>() / one;
    print_record(j, one);
    std::fflush(stdout);
    records.push_back(j);
  }
  if (rank == 0 && !o.json_file.empty())
    write_text_atomically(
        o.json_file, nlohmann::json{{"case", o.case_file}, {"scaling", records}}.dump(2) + "\n");
  return exit_ok;
}

}  // namespace granmps
