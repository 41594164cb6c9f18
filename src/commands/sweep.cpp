#include "commands/sweep.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "cases/params.hpp"
#include "commands/launch_runs.hpp"
#include "commands/run.hpp"
#include "core/exit_codes.hpp"
#include "io/atomic_file.hpp"
#include "io/process.hpp"
#include "io/scripts.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

constexpr int exit_not_started = 127;  // as a shell reports a command it cannot run

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, sep)) out.push_back(item);
  return out;
}

// A value as a directory name: letters, digits and . - + only.
std::string file_safe(const std::string& v) {
  std::string s;
  for (char c : v)
    s +=
        (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+') ? c : '_';
  return s;
}

}  // namespace

std::vector<int> run_variants(const std::string& case_file, const std::vector<std::string>& sets,
                              const std::vector<Variant>& variants, int jobs, int threads_each,
                              int processes) {
  std::vector<int> status(variants.size(), -1);
  // Under an MPI launch each run takes every process of it, one after another; a run stopped by
  // a signal stops the rest.
  if (launch_serves_runs()) {
    for (std::size_t i = 0; i < variants.size(); ++i) {
      if (i > 0 && status[i - 1] == exit_interrupted) {
        status[i] = exit_not_started;
        continue;
      }
      std::vector<std::string> all = sets;
      all.insert(all.end(), variants[i].sets.begin(), variants[i].sets.end());
      fmt::print(stderr, "  started {}\n", variants[i].label);
      status[i] = run_on_launch({case_file, all, variants[i].dir.string(), threads_each, false});
      fmt::print(stderr, "  finished {} (exit {})\n", variants[i].label, status[i]);
    }
    return status;
  }
  // By variant: the oldest running is the first, so that results come back in order.
  std::map<std::size_t, pid_t> running;
  std::size_t next = 0;
  const auto start = [&](std::size_t i) {
    std::vector<std::string> args = mpi_launcher(processes);
    args.insert(args.end(), {self_executable(), "run", case_file, "--out", variants[i].dir.string(),
                             "--quiet", "--threads", std::to_string(threads_each)});
    for (const auto* list : {&sets, &variants[i].sets})
      for (const auto& s : *list) args.insert(args.end(), {"--set", s});
    try {
      running[i] = spawn_process(args);
      fmt::print(stderr, "  started {}\n", variants[i].label);
    } catch (const std::runtime_error& e) {
      // The others still run, and the table says which did not.
      status[i] = exit_not_started;
      fmt::print(stderr, "  could not start {}: {}\n", variants[i].label, e.what());
    }
  };
  while (next < variants.size() || !running.empty()) {
    while (next < variants.size() && static_cast<int>(running.size()) < jobs) start(next++);
    if (running.empty()) continue;
    const auto [i, pid] = *running.begin();
    status[i] = wait_process(pid, "granmps run").status;
    running.erase(running.begin());
    fmt::print(stderr, "  finished {} (exit {})\n", variants[i].label, status[i]);
  }
  return status;
}

std::string workers(int processes, int threads) {
  const std::string t = fmt::format("{} thread{}", threads, threads == 1 ? "" : "s");
  return processes > 1 ? fmt::format("{} MPI processes of {} each", processes, t)
                       : fmt::format("{} each", t);
}

void prepare_runs_directory(const fs::path& dir, bool force, const char* what) {
  if (fs::exists(dir) && !fs::is_empty(dir)) {
    if (!force)
      throw std::runtime_error(fmt::format(
          "{}: the {} directory exists; pass --force to overwrite it", dir.string(), what));
    fs::remove_all(dir);
  }
  fs::create_directories(dir);
}

namespace {

// The mean, the standard deviation over the realisations and the standard error of the mean of
// each figure of an ensemble's completed runs, on stdout and in dir/ensemble.csv (NaN where
// fewer than two runs give the figure).
void write_ensemble(const fs::path& dir, const std::vector<std::string>& figures,
                    const std::vector<std::vector<double>>& samples) {
  std::string csv = "figure,realisations,mean,std,standard_error\n";
  fmt::print("{:>20} {:>12} {:>12} {:>12} {:>12}\n", "ensemble", "realisations", "mean", "std",
             "s.e.");
  for (std::size_t k = 0; k < figures.size(); ++k) {
    const auto& v = samples[k];
    const double n = static_cast<double>(v.size());
    double mean = std::numeric_limits<double>::quiet_NaN(), std = mean;
    if (v.size() >= 2) {
      mean = std::accumulate(v.begin(), v.end(), 0.0) / n;
      double ss = 0.0;
      for (const double x : v) ss += (x - mean) * (x - mean);
      std = std::sqrt(ss / (n - 1.0));
    }
    const double se = std / std::sqrt(n);
    csv += fmt::format("{},{},{},{},{}\n", figures[k], v.size(), mean, std, se);
    fmt::print("{:>20} {:>12} {:>12.5g} {:>12.3g} {:>12.3g}\n", figures[k], v.size(), mean, std,
               se);
  }
  write_text_atomically(dir / "ensemble.csv", csv);
  fmt::print("ensemble: {} (std over the realisations; s.e. = std / sqrt(n), of the mean)\n",
             (dir / "ensemble.csv").string());
}

// The table: the varied value, then the key results of every run, on stdout and in
// dir/sweep.csv, with a plot against aspect ratio when every run is a column. Returns whether
// every run completed.
bool write_table(const fs::path& dir, const std::string& key,
                 const std::vector<std::string>& values, const std::vector<fs::path>& run_dirs,
                 const std::vector<int>& status) {
  const std::vector<std::string> figures = {"aspect_ratio",      "runout",  "final_height_over_L0",
                                            "final_height_m",    "front_m", "stop_time_star",
                                            "simulated_seconds", "steps",   "wall_seconds"};
  std::string table = fmt::format("{},status", key);
  for (const auto& f : figures) table += fmt::format(",{}", f);
  table += "\n";
  fmt::print("{:>14} {:>10}", key, "status");
  for (const auto& f : figures) fmt::print(" {:>20}", f);
  fmt::print("\n");
  bool all_ok = true;
  bool column = true;
  // A sweep over the seed is an ensemble of realisations: the figures' statistics follow.
  const bool ensemble = key == "numerics.jitter_seed";
  std::vector<std::vector<double>> samples(figures.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    nlohmann::json s;
    try {
      s = nlohmann::json::parse(read_file(run_dirs[i] / "summary.json"));
    } catch (const std::exception&) {
      s["status"] = "no summary";
    }
    const std::string st = s.value("status", "?");
    all_ok = all_ok && status[i] == 0 && st == "completed";
    column = column && s.value("type", "") == "column";
    table += fmt::format("{},{}", values[i], st);
    fmt::print("{:>14} {:>10}", values[i], st);
    for (std::size_t k = 0; k < figures.size(); ++k) {
      const std::string& f = figures[k];
      const bool num = s.contains(f) && s[f].is_number();
      table += num ? fmt::format(",{}", s[f].get<double>()) : std::string(",");
      fmt::print(" {:>20}", num ? fmt::format("{:.4g}", s[f].get<double>()) : "-");
      if (num && st == "completed") samples[k].push_back(s[f].get<double>());
    }
    table += "\n";
    fmt::print("\n");
  }
  write_text_atomically(dir / "sweep.csv", table);
  fmt::print("table: {}\n", (dir / "sweep.csv").string());
  fmt::print(
      "runout = (L_inf - L0)/L0; final_height_over_L0 = H_inf/L0; stop_time_star in sqrt(H0/g); "
      "lengths in m, times in s.\n");
  if (ensemble) write_ensemble(dir, figures, samples);
  std::fflush(stdout);
  if (column && !ensemble) {
    if (plot_sweep(dir / "sweep.csv", dir / "sweep.png") == 0)
      fmt::print("plot: {}\n", (dir / "sweep.png").string());
  }
  return all_ok;
}

}  // namespace

int run_sweep(const SweepOptions& opt) {
  const std::size_t eq = opt.vary.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= opt.vary.size())
    throw CaseError(fmt::format("--vary {}: expected key=v1,v2,...", opt.vary));
  const std::string key = opt.vary.substr(0, eq);
  const std::vector<std::string> values = split(opt.vary.substr(eq + 1), ',');
  if (values.empty()) throw CaseError(fmt::format("--vary {}: no values", opt.vary));

  // Every variant must be a valid case before any run starts.
  std::vector<CaseParams> variants;
  for (const auto& v : values) {
    std::vector<std::string> sets = opt.sets;
    sets.push_back(fmt::format("{}={}", key, v));
    variants.push_back(parse_case(opt.case_file, sets));
  }
  const fs::path dir = opt.out_dir.empty()
                           ? fs::path(default_run_dir(variants[0]).string() + "_sweep")
                           : fs::path(opt.out_dir);
  prepare_runs_directory(dir, opt.force, "sweep");

  const int budget = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  const int jobs = launch_serves_runs()
                       ? 1
                       : std::max(1, std::min<int>(opt.jobs, static_cast<int>(values.size())));
  const int threads_each = std::max(1, budget / (jobs * opt.processes));
  fmt::print(stderr, "granmps sweep: {} runs of {} over {} = {}, {} at a time with {} -> {}\n",
             values.size(), opt.case_file, key, opt.vary.substr(eq + 1), jobs,
             workers(opt.processes, threads_each), dir.string());

  std::vector<fs::path> run_dirs;
  for (const auto& v : values) run_dirs.push_back(dir / file_safe(fmt::format("{}={}", key, v)));
  std::vector<Variant> runs;
  for (std::size_t i = 0; i < values.size(); ++i)
    runs.push_back({fmt::format("{} = {}", key, values[i]),
                    {fmt::format("{}={}", key, values[i])},
                    run_dirs[i]});
  const std::vector<int> status =
      run_variants(opt.case_file, opt.sets, runs, jobs, threads_each, opt.processes);
  return write_table(dir, key, values, run_dirs, status) ? exit_ok : exit_numerical;
}

}  // namespace granmps
