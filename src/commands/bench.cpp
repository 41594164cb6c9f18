#include "commands/bench.hpp"

#include <fmt/format.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "commands/launch_runs.hpp"
#include "io/atomic_file.hpp"
#include "io/process.hpp"
#include "solver/solver.hpp"

namespace granmps {

namespace {

namespace fs = std::filesystem;

struct BenchRun {
  std::string label;  // what the record is: bench case, or sweep size
  fs::path case_file;
  std::vector<std::string> sets;
  int threads = 0;
  std::string solver = "default";  // the PPE solver: the case's, or a variant of the sweep
  int repeat = 1;                  // runs; the record is the median
};

// The PPE solvers that the size sweep compares: Jacobi CG deflated by the coarse cells (the
// default), plain Jacobi CG, and CG with hypre's BoomerAMG.
struct SolverVariant {
  std::string name;
  std::vector<std::string> sets;
};
const std::vector<SolverVariant>& solver_variants() {
  static const std::vector<SolverVariant> variants = {
      {"deflated", {"numerics.preconditioner=\"jacobi\""}},
      {"jacobi", {"numerics.preconditioner=\"jacobi\"", "numerics.ppe_deflation_cell=0"}},
      {"amg", {"numerics.preconditioner=\"amg\""}}};
  return variants;
}

// Runs one case in a child `granmps run`: its summary and the child's peak resident memory. Under
// an MPI launch the case runs on every process of it instead (commands/launch_runs.hpp), and the
// memory is the sum of the processes' peaks.
std::pair<nlohmann::json, double> run_child(const BenchRun& b, const fs::path& out) {
  int status = 0;
  double memory = 0.0;
  if (launch_serves_runs()) {
    status = run_on_launch({b.case_file.string(), b.sets, out.string(), b.threads, true}, &memory);
  } else {
    std::vector<std::string> args = {self_executable(), "run",        b.case_file.string(),
                                     "--out",           out.string(), "--force",
                                     "--quiet"};
    if (b.threads > 0) {
      args.push_back("--threads");
      args.push_back(std::to_string(b.threads));
    }
    for (const auto& s : b.sets) {
      args.push_back("--set");
      args.push_back(s);
    }
    const ProcessResult run = wait_process(spawn_process(args), b.label);
    status = run.status;
    memory = run.peak_memory_bytes;
  }
  if (status != 0)
    throw std::runtime_error(fmt::format("bench: the run {} failed (exit status {}); see {}",
                                         b.label, status, out.string()));
  nlohmann::json s = nlohmann::json::parse(read_file(out / "summary.json"));
  fs::remove_all(out);
  return {std::move(s), memory};
}

using ChildRuns = std::vector<std::pair<nlohmann::json, double>>;

// The record of one case from its runs: the speed figures and phase shares of the run of median
// loop time, every run's loop time, the best, and the peak memory.
nlohmann::json record_of(const BenchRun& b, const ChildRuns& runs) {
  std::vector<double> loops;
  for (const auto& run : runs) loops.push_back(run.first["loop_wall_seconds"].get<double>());
  const nlohmann::json& s = runs[median_run(loops)].first;
  nlohmann::json r;
  r["case"] = b.label;
  r["case_file"] = b.case_file.string();
  r["solver"] = b.solver;
  r["processes"] = s.value("processes", 1);  // MPI processes, each of `threads` threads
  for (const char* k :
       {"particles", "fluid_particles", "threads", "steps", "simulated_seconds", "wall_seconds",
        "startup_seconds", "loop_wall_seconds", "particle_steps_per_second",
        "material_particle_steps_per_second", "wall_seconds_per_simulated_second",
        "ppe_iterations_per_step", "viscosity_iterations_per_step"})
    r[k] = s[k];
  const double loop = s["loop_wall_seconds"].get<double>();
  const double best = *std::min_element(loops.begin(), loops.end());
  r["runs"] = b.repeat;
  r["loop_wall_seconds_runs"] = loops;
  r["loop_wall_seconds_best"] = best;
  r["particle_steps_per_second_best"] =
      best > 0.0 ? s["particle_steps_per_second"].get<double>() * loop / best : 0.0;
  nlohmann::json shares;
  for (const auto& [phase, seconds] : s["phase_wall_seconds"].items())
    shares[phase] = loop > 0.0 ? seconds.get<double>() / loop : 0.0;
  r["phase_share_of_wall"] = shares;
  const double steps = std::max(1.0, s["steps"].get<double>());
  r["ppe_solve_seconds_per_step"] = s["phase_wall_seconds"]["ppe_solve"].get<double>() / steps;
  double memory = 0.0;
  for (const auto& run : runs) memory = std::max(memory, run.second);
  r["peak_memory_bytes"] = memory;
  r["peak_memory_bytes_per_particle"] = memory / s["particles"].get<double>();
  r["peak_memory_bytes_per_material_particle"] = memory / s["fluid_particles"].get<double>();
  if (s.contains("walls_share")) {
    r["walls_share"] = s["walls_share"];
    r["walls_time_share_estimate"] = s["walls_time_share_estimate"];
    // The walls' memory: their particle fields and the solver's vectors over the particles (as
    // many bytes again: u*, the divergence's velocity, scratch, the search's arrays), their own
    // neighbour lists (4 bytes an entry) and their PPE rows (8: a single-precision entry and its
    // column), over the peak resident memory.
    const double per_particle = 2.0 * s["particle_field_bytes"].get<double>();
    const double walls = s["wall_particles_mean"].get<double>() * per_particle +
                         4.0 * s["wall_neighbour_list_entries_mean"].get<double>() +
                         8.0 * s["wall_ppe_matrix_entries_mean"].get<double>();
    r["walls_memory_share_estimate"] = memory > 0.0 ? walls / memory : 0.0;
  }
  return r;
}

// Runs one case `b.repeat` times and returns its record.
nlohmann::json run_one(const BenchRun& b, const fs::path& dir) {
  ChildRuns runs;
  for (int k = 0; k < b.repeat; ++k) runs.push_back(run_child(b, dir / b.label));
  return record_of(b, runs);
}

// Least-squares slope of log y against log x.
double log_log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  if (n < 2) return std::nan("");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

void print_row(const nlohmann::json& r) {
  const auto& sh = r["phase_share_of_wall"];
  const auto pct = [&](const char* k) { return 100.0 * sh.value(k, 0.0); };
  fmt::print(
      "{:<22} {:>8} {:>9} {:>3} {:>6} {:>9.3g} {:>9.3g} {:>9.3g} {:>9.3g} {:>7.1f} {:>6.1f} "
      "{:>7.3g} {:>6.0f}  {:>4.0f} {:>4.0f} {:>4.0f} {:>4.0f} {:>4.0f} {:>4.0f} {:>4.0f}\n",
      r["case"].get<std::string>(), r["solver"].get<std::string>(), r["particles"].get<long>(),
      r["threads"].get<int>(), r["steps"].get<double>(),
      r["material_particle_steps_per_second"].get<double>(),
      r["particle_steps_per_second"].get<double>(),
      r["particle_steps_per_second_best"].get<double>(),
      r["wall_seconds_per_simulated_second"].get<double>(),
      r["ppe_iterations_per_step"].get<double>(), r["viscosity_iterations_per_step"].get<double>(),
      r["wall_seconds"].get<double>(), r["peak_memory_bytes_per_particle"].get<double>(),
      pct("neighbors"), pct("rheology"), pct("viscosity"), pct("ppe_assembly"), pct("ppe_solve"),
      pct("correction"), pct("output"));
  std::fflush(stdout);
}

// How much the threads slow each other on this machine: the time of a compute loop that stays in
// the core's own cache, with `threads` copies run at once, over its time alone (the slowest
// copy's; 1 when the cores are the machine's own). The two-thread figures fall as it rises.
double concurrent_slowdown(int threads) {
  const auto loop_seconds = [] {
    const auto start = std::chrono::steady_clock::now();
    std::array<double, 4096> a{};
    double sum = 0.0;
    for (int rep = 0; rep < 40000; ++rep)
      for (double& v : a) {
        v = v * 0.999 + 1.0;
        sum += v;
      }
    volatile double sink = sum;  // the loop's result is used
    (void)sink;
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const double alone = loop_seconds();
  double slowest = 0.0;
#pragma omp parallel num_threads(threads) reduction(max : slowest)
  slowest = std::max(slowest, loop_seconds());
  return alone > 0.0 ? slowest / alone : 0.0;
}

// The memory bandwidth that `threads` threads get (GB/s): a triad a = b + s c over three arrays of
// 64 MB, far beyond the caches, timed over five passes after one that touches the pages. The
// other tenants of a shared machine take it too: the in-cache loop above does not see that.
double memory_bandwidth(int threads) {
  const std::size_t n = std::size_t{1} << 23;  // doubles an array
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  const auto pass = [&] {
#pragma omp parallel for schedule(static) num_threads(threads)
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + 0.5 * c[i];
  };
  pass();
  const auto start = std::chrono::steady_clock::now();
  constexpr int passes = 5;
  for (int k = 0; k < passes; ++k) pass();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return seconds > 0.0 ? passes * 3.0 * static_cast<double>(n * sizeof(double)) / seconds / 1e9
                       : 0.0;
}

// A short dam break of about n water particles: l0 = 1/k m with k = round(sqrt(n/2)), so that
// N = 2 k^2 and the tank and the column are whole numbers of spacings; `steps` steps from rest
// (dt is then the force-number limit 0.025 sqrt(l0/g)), without frames or checkpoints.
std::vector<std::string> short_dambreak(double n, int steps) {
  const double l0 = 1.0 / std::round(std::sqrt(n / 2.0));
  const double end = steps * 0.025 * std::sqrt(l0 / 9.81);
  return std::vector<std::string>{fmt::format("numerics.spacing={:.17g}", l0),
                                  fmt::format("case.end_time={:.6g}", end),
                                  fmt::format("output.interval={:.6g}", end), "output.vtu=false",
                                  "output.checkpoint_wall_interval=0"};
}

// The overrides sets followed by those of the solver variant v.
std::vector<std::string> with(std::vector<std::string> sets, const SolverVariant& v) {
  sets.insert(sets.end(), v.sets.begin(), v.sets.end());
  return sets;
}

// What the bench runs: the records one after another, then the 1- and 2-thread pairs.
struct BenchPlan {
  std::vector<BenchRun> runs;
  std::vector<std::array<BenchRun, 2>> speedup_pairs;
  double n_speedup = 0.0;  // particles of the speed-up runs
};

BenchPlan bench_plan(const BenchOptions& opt, int threads) {
  const fs::path cases = fs::path(GRANMPS_SOURCE_DIR) / "cases" / "bench";
  const fs::path dambreak = cases / "dambreak_21k.toml";
  const fs::path column = cases / "column_5k.toml";
  BenchPlan plan;
  // The peers' problems at their own simulated times (the quick bench: a tenth of it).
  plan.runs.push_back(
      {"dambreak_21k", dambreak,
       opt.quick ? std::vector<std::string>{"case.end_time=0.2"} : std::vector<std::string>{},
       threads});
  plan.runs.push_back(
      {"column_5k", column,
       opt.quick ? std::vector<std::string>{"case.end_time=0.08"} : std::vector<std::string>{},
       threads});
  // The 3D channel collapse of about 1e5 and 1e6 grains (1e4 for the quick bench), the column of
  // cases/channel3d_a1.25.toml at L0/l0 = 34 and 74 (16): a few steps from rest.
  const fs::path channel = fs::path(GRANMPS_SOURCE_DIR) / "cases" / "channel3d_a1.25.toml";
  for (const auto& [label, across, steps] :
       opt.quick ? std::vector<std::tuple<std::string, int, int>>{{"channel3d_N1e4", 16, 10}}
                 : std::vector<std::tuple<std::string, int, int>>{{"channel3d_N1e5", 34, 20},
                                                                  {"channel3d_N1e6", 74, 5}}) {
    const double l0 = 0.05 / across;
    const double end = steps * 0.025 * std::sqrt(l0 / 9.81);  // dt: the force-number limit
    plan.runs.push_back(
        {label,
         channel,
         {fmt::format("numerics.spacing={:.17g}", l0), fmt::format("case.end_time={:.6g}", end),
          fmt::format("output.interval={:.6g}", end), "output.vtu=false",
          "output.checkpoint_wall_interval=0"},
         threads,
         "default",
         steps <= 5 ? 1 : opt.repeat});
  }
  // The size sweep with each PPE solver, to choose by measurement; 5e3 and 5e4 are the sizes
  // issue #2 asks the bench for.
  const std::vector<double> sizes = opt.quick ? std::vector<double>{1e3, 5e3, 1e4}
                                              : std::vector<double>{1e3, 5e3, 1e4, 5e4, 1e5, 1e6};
  for (const auto& v : solver_variants())
    for (double n : sizes)
      plan.runs.push_back({fmt::format("dambreak_N{:.0e}", n), dambreak,
                           with(short_dambreak(n, n >= 1e6 ? 5 : 20), v), threads, v.name,
                           n >= 1e6 ? 1 : opt.repeat});
  // The thread speed-up at about 1e5 particles, with each solver (hypre's AMG runs on one
  // thread: Debian builds it without OpenMP).
  plan.n_speedup = opt.quick ? 1e4 : 1e5;
  for (const auto& v : solver_variants()) {
    std::array<BenchRun, 2> pair;
    for (int t : {1, 2})
      pair[static_cast<std::size_t>(t - 1)] = {
          fmt::format("speedup_N{:.0e}_t{}", plan.n_speedup, t),
          dambreak,
          with(short_dambreak(plan.n_speedup, 20), v),
          t,
          v.name,
          opt.repeat};
    plan.speedup_pairs.push_back(pair);
  }
  return plan;
}

// The 1- and 2-thread runs alternate, pair by pair, so that a change of the machine's state
// between them (on a shared machine the second core's share moves from minute to minute) falls
// on both. Appends the records of each pair to records; returns, per solver, the ratio of each
// pair's loop times (1 thread over 2).
std::vector<std::vector<double>> run_speedup_pairs(
    const std::vector<std::array<BenchRun, 2>>& pairs, int repeat, const fs::path& dir,
    nlohmann::json& records) {
  std::vector<std::vector<double>> pair_ratios;
  for (const auto& pair : pairs) {
    std::array<ChildRuns, 2> runs_of;
    std::vector<double> ratios;
    for (int k = 0; k < repeat; ++k) {
      for (std::size_t t = 0; t < 2; ++t)
        runs_of[t].push_back(run_child(pair[t], dir / pair[t].label));
      const double t1 = runs_of[0].back().first["loop_wall_seconds"].get<double>();
      const double t2 = runs_of[1].back().first["loop_wall_seconds"].get<double>();
      ratios.push_back(t2 > 0.0 ? t1 / t2 : 0.0);
    }
    for (std::size_t t = 0; t < 2; ++t) {
      records.push_back(record_of(pair[t], runs_of[t]));
      print_row(records.back());
    }
    pair_ratios.push_back(ratios);
  }
  return pair_ratios;
}

// The derived figures of one solver variant: its speed-up from 1 to 2 threads (the median of the
// pairs' ratios, the ratio of the median runs, of the best runs) and the exponent of its PPE solve
// time per step against N; into derived, and as text appended to speedups and exponents.
void derive_solver_figures(const SolverVariant& v, const nlohmann::json& records,
                           const std::vector<double>& ratios, nlohmann::json& derived,
                           std::string& speedups, std::string& exponents) {
  double t1 = 0, t2 = 0, best1 = 0, best2 = 0;
  std::vector<double> n, t;
  for (const auto& r : records) {
    if (r["solver"] != v.name) continue;
    const auto label = r["case"].get<std::string>();
    if (label.rfind("speedup_", 0) == 0) {
      const bool one = r["threads"].get<int>() == 1;
      (one ? t1 : t2) = r["loop_wall_seconds"].get<double>();
      (one ? best1 : best2) = r["loop_wall_seconds_best"].get<double>();
    }
    if (label.rfind("dambreak_N", 0) == 0) {
      n.push_back(r["particles"].get<double>());
      t.push_back(r["ppe_solve_seconds_per_step"].get<double>());
    }
  }
  const double speedup = ratios[median_run(ratios)];
  const double of_medians = t2 > 0 ? t1 / t2 : 0.0, exponent = log_log_slope(n, t);
  const double speedup_best = best2 > 0 ? best1 / best2 : 0.0;
  derived["speedup_1_to_2_threads_" + v.name] = speedup;
  derived["speedup_1_to_2_threads_pairs_" + v.name] = ratios;
  derived["speedup_1_to_2_threads_of_medians_" + v.name] = of_medians;
  derived["speedup_1_to_2_threads_best_" + v.name] = speedup_best;
  derived["ppe_solve_time_exponent_" + v.name] = exponent;
  speedups += fmt::format("{}{:.2f}x (medians' ratio {:.2f}x, best runs' {:.2f}x; {})",
                          speedups.empty() ? "" : "; ", speedup, of_medians, speedup_best, v.name);
  exponents += fmt::format("{}{:.2f} ({})", exponents.empty() ? "" : ", ", exponent, v.name);
}

void print_header() {
  fmt::print(
      "{:<22} {:>8} {:>9} {:>3} {:>6} {:>9} {:>9} {:>9} {:>9} {:>7} {:>6} {:>7} {:>6}  {:>4} "
      "{:>4} {:>4} {:>4} {:>4} {:>4} {:>4}\n",
      "case", "solver", "particles", "thr", "steps", "mat-p/s", "p-steps/s", "best", "wall/sim",
      "PPE it", "visc it", "wall s", "B/part", "nb%", "rh%", "vis%", "asm%", "ppe%", "cor%",
      "out%");
}

void print_legend() {
  fmt::print(
      "Columns: mat-p/s = material particle-steps per second (walls and dummies are cost, not "
      "work); p-steps/s = particle-steps per second of the time loop, all particles (the run of "
      "median loop time of those repeated, --repeat; the set-up and the state at t = 0 are not "
      "steps); best "
      "= the fastest run's; wall/sim = the loop's wall s per simulated s; PPE it and visc it per "
      "step; wall s = the run's wall time, set-up included; B/part = peak resident memory per "
      "particle (bytes); the last seven: "
      "share of the loop's wall time in neighbours, rheology, viscosity solve, PPE assembly, PPE "
      "solve, correction and output (%).\n");
}

// The machine's state around the runs: the in-cache slowdown and the memory bandwidth.
struct MachineState {
  double slowdown = 0.0;
  double bandwidth = 0.0;  // GB/s
};

MachineState machine_state(int threads) {
  MachineState m;
  m.slowdown = concurrent_slowdown(threads);
  m.bandwidth = memory_bandwidth(threads);
  return m;
}

}  // namespace

std::size_t median_run(const std::vector<double>& seconds) {
  if (seconds.empty()) throw std::invalid_argument("median_run: no runs");
  std::vector<std::size_t> by_time(seconds.size());
  for (std::size_t k = 0; k < by_time.size(); ++k) by_time[k] = k;
  std::stable_sort(by_time.begin(), by_time.end(),
                   [&](std::size_t a, std::size_t b) { return seconds[a] < seconds[b]; });
  return by_time[(by_time.size() - 1) / 2];
}

int run_bench(const BenchOptions& opt) {
  const int threads = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  BenchPlan plan = bench_plan(opt, threads);
  const auto chosen = [&](const BenchRun& b) { return b.label.rfind(opt.only, 0) == 0; };
  if (!opt.only.empty()) {
    std::erase_if(plan.runs, [&](const BenchRun& b) { return !chosen(b); });
    plan.speedup_pairs.clear();
    if (plan.runs.empty())
      throw std::runtime_error(fmt::format("bench: no record is named {}...", opt.only));
  }
  const fs::path dir = fs::temp_directory_path() / fmt::format("granmps_bench_{}", ::getpid());
  fs::create_directories(dir);
  if (launch_serves_runs())
    fmt::print(
        "every run on the {} MPI processes of this launch, {} thread{} each; B/part: the "
        "processes' peaks summed\n",
        launch_processes(), threads, threads == 1 ? "" : "s");
  print_header();
  const MachineState before = machine_state(threads);
  nlohmann::json records = nlohmann::json::array();
  for (const auto& b : plan.runs) {
    records.push_back(run_one(b, dir));
    print_row(records.back());
  }
  const std::vector<std::vector<double>> pair_ratios =
      run_speedup_pairs(plan.speedup_pairs, opt.repeat, dir, records);
  fs::remove_all(dir);
  const MachineState after = machine_state(threads);

  for (const auto& r : records)
    if (r.contains("walls_share"))
      fmt::print(
          "{}: walls and dummies {:.0f}% of the particles, about {:.0f}% of the steps' time and "
          "{:.0f}% of the peak memory; {:.0f} bytes of peak memory a material particle; {:.1f} PPE "
          "iterations a step\n",
          r["case"].get<std::string>(), 100.0 * r["walls_share"]["particles"].get<double>(),
          100.0 * r["walls_time_share_estimate"].get<double>(),
          100.0 * r["walls_memory_share_estimate"].get<double>(),
          r["peak_memory_bytes_per_material_particle"].get<double>(),
          r["ppe_iterations_per_step"].get<double>());
  nlohmann::json derived;
  derived["speedup_particles"] = plan.n_speedup;
  derived["concurrent_slowdown_before"] = before.slowdown;
  derived["concurrent_slowdown_after"] = after.slowdown;
  derived["memory_bandwidth_gb_s_before"] = before.bandwidth;
  derived["memory_bandwidth_gb_s_after"] = after.bandwidth;
  if (opt.only.empty()) {
    std::string speedups, exponents;
    for (std::size_t vi = 0; vi < solver_variants().size(); ++vi)
      derive_solver_figures(solver_variants()[vi], records, pair_ratios[vi], derived, speedups,
                            exponents);
    fmt::print(
        "\nspeed-up from 1 to 2 threads at N = {:.0e} (the median of {} pairs' ratios, each "
        "pair's runs back to back): {}\n",
        plan.n_speedup, opt.repeat, speedups);
    fmt::print("PPE solve time per step ~ N^p over the sweep: p = {}\n", exponents);
  }
  fmt::print(
      "machine: {} copies of a compute loop run at once took {:.2f}x its time alone before the "
      "runs and {:.2f}x after (1.00: the cores do not slow each other); memory bandwidth on {} "
      "threads {:.1f} GB/s before and {:.1f} GB/s after\n",
      threads, before.slowdown, after.slowdown, threads, before.bandwidth, after.bandwidth);
  print_legend();
  if (!opt.json_file.empty()) {
    nlohmann::json j;
    j["records"] = records;
    j["derived"] = derived;
    write_text_atomically(opt.json_file, j.dump(2) + "\n");
  }
  return 0;
}

}  // namespace granmps
