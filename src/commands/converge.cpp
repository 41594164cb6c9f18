#include "commands/converge.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "commands/launch_runs.hpp"
#include "commands/run.hpp"
#include "commands/sweep.hpp"
#include "core/exit_codes.hpp"
#include "core/interpolate.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/scripts.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// What one level's run left, in the units of the table: lengths in L0, times in sqrt(H0/g).
struct Level {
  double spacing = 0.0;  // m
  double across = 0.0;   // L0 / l0
  std::size_t material = 0;
  std::string status = "no summary";
  double runout = nan, tip_runout = nan, height = nan, stop = nan, wall = nan;
  // Over the realisations of a level: how many, and the standard errors of the means.
  int samples = 1;
  double runout_se = nan, height_se = nan, stop_se = nan;
  CsvTable series;   // t_s, front_m, ...
  CsvTable surface;  // the final h(x): x_m, h_m (columns only)
  double L0 = nan, H0 = nan;
};

// The mean of a figure over the realisations and its standard error (NaN where fewer than two
// give it).
std::pair<double, double> mean_and_error(const std::vector<Level>& runs, double Level::*figure) {
  std::vector<double> v;
  for (const Level& r : runs)
    if (!std::isnan(r.*figure)) v.push_back(r.*figure);
  if (v.size() < 2) return {v.size() == 1 ? v[0] : nan, nan};
  const double n = static_cast<double>(v.size());
  double mean = 0.0, ss = 0.0;
  for (const double x : v) mean += x / n;
  for (const double x : v) ss += (x - mean) * (x - mean);
  return {mean, std::sqrt(ss / (n - 1.0) / n)};
}

// h(x) of a final surface, linear between its bins and zero outside them.
double surface_at(const CsvTable& s, double x) {
  const auto &xs = s["x_m"], &hs = s["h_m"];
  if (xs.empty() || x < xs.front() || x > xs.back()) return 0.0;
  return interpolate(xs, hs, x);
}

// A level of several realisations: the means of its figures with their standard errors, the
// mean front history (on the first realisation's rows) and the mean final surface (on a grid of
// a quarter spacing). Completed where every realisation completed.
Level mean_level(const std::vector<Level>& runs) {
  Level lv = runs.front();
  lv.samples = static_cast<int>(runs.size());
  for (const Level& r : runs)
    if (r.status != "completed") lv.status = r.status;
  std::tie(lv.runout, lv.runout_se) = mean_and_error(runs, &Level::runout);
  std::tie(lv.height, lv.height_se) = mean_and_error(runs, &Level::height);
  std::tie(lv.stop, lv.stop_se) = mean_and_error(runs, &Level::stop);
  lv.tip_runout = mean_and_error(runs, &Level::tip_runout).first;
  lv.wall = mean_and_error(runs, &Level::wall).first;
  const bool histories =
      std::all_of(runs.begin(), runs.end(), [](const Level& r) { return r.series.rows() >= 2; });
  if (histories) {
    const std::vector<double>& t = runs.front().series["t_s"];
    std::vector<double> front(t.size(), 0.0);
    for (const Level& r : runs) {
      const std::vector<double>& ts = r.series["t_s"];
      for (std::size_t i = 0; i < t.size(); ++i)  // a run a step short ends at its last row
        front[i] += interpolate(ts, r.series["front_m"], std::clamp(t[i], ts.front(), ts.back())) /
                    static_cast<double>(runs.size());
    }
    lv.series = CsvTable{{"t_s", "front_m"}, {t, front}};
  }
  const bool surfaces =
      std::all_of(runs.begin(), runs.end(), [](const Level& r) { return r.surface.rows() >= 2; });
  if (surfaces) {
    double lo = runs.front().surface["x_m"].front(), hi = runs.front().surface["x_m"].back();
    for (const Level& r : runs) {
      lo = std::min(lo, r.surface["x_m"].front());
      hi = std::max(hi, r.surface["x_m"].back());
    }
    std::vector<double> xs, hs;
    for (double x = lo; x <= hi + 1e-12; x += 0.25 * lv.spacing) {
      double h = 0.0;
      for (const Level& r : runs) h += surface_at(r.surface, x) / static_cast<double>(runs.size());
      xs.push_back(x);
      hs.push_back(h);
    }
    lv.surface = CsvTable{{"x_m", "h_m"}, {xs, hs}};
  }
  return lv;
}

// The mean front history and final surface of a level of realisations, beside them (for the
// plot: mean_front.csv, mean_surface.csv).
void write_means(const fs::path& level_dir, const Level& lv) {
  const auto interleaved = [](const CsvTable& t) {
    std::vector<double> v;
    for (std::size_t i = 0; i < t.rows(); ++i)
      for (const auto& c : t.columns) v.push_back(c[i]);
    return v;
  };
  if (lv.series.rows() > 0)
    write_csv(level_dir / "mean_front.csv", lv.series.names, interleaved(lv.series));
  if (lv.surface.rows() > 0)
    write_csv(level_dir / "mean_surface.csv", lv.surface.names, interleaved(lv.surface));
}

Level read_level(const fs::path& dir, double spacing, std::size_t material) {
  Level lv;
  lv.spacing = spacing;
  lv.material = material;
  nlohmann::json s;
  try {
    s = nlohmann::json::parse(read_file(dir / "summary.json"));
    lv.series = read_csv(dir / "timeseries.csv");
  } catch (const std::exception&) {
    return lv;
  }
  const auto number = [&](const char* key) {
    return s.contains(key) && s[key].is_number() ? s[key].get<double>() : nan;
  };
  lv.status = s.value("status", "?");
  lv.L0 = s.contains("L0_m") ? number("L0_m") : number("column_width_m");
  lv.H0 = s.contains("H0_m") ? number("H0_m") : number("column_height_m");
  lv.across = lv.L0 / spacing;
  lv.runout = (number("front_m") - lv.L0) / lv.L0;
  lv.tip_runout = (number("tip_m") - lv.L0) / lv.L0;
  lv.height = number("height_m") / lv.L0;
  lv.stop = number("stop_time_star");
  lv.wall = number("wall_seconds");
  if (fs::is_directory(dir / "surface")) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir / "surface")) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (!files.empty()) lv.surface = read_csv(files.back());
  }
  return lv;
}

// The mean over time of |x_f,fine(t) - x_f,coarse(t)| / L0, on the finer level's rows up to
// the shorter run's end (trapezoidal).
double front_distance(const Level& coarse, const Level& fine) {
  if (coarse.series.rows() < 2 || fine.series.rows() < 2) return nan;
  const auto &tc = coarse.series["t_s"], &fc = coarse.series["front_m"];
  const auto &tf = fine.series["t_s"], &ff = fine.series["front_m"];
  const double end = std::min(tc.back(), tf.back());
  double sum = 0.0, prev_t = 0.0, prev_d = 0.0;
  bool first = true;
  for (std::size_t i = 0; i < tf.size() && tf[i] <= end; ++i) {
    const double d = std::abs(ff[i] - interpolate(tc, fc, tf[i])) / fine.L0;
    if (!first) sum += 0.5 * (d + prev_d) * (tf[i] - prev_t);
    first = false;
    prev_t = tf[i];
    prev_d = d;
  }
  return end > 0.0 ? sum / end : nan;
}

// The integral of |h_fine - h_coarse| dx over the final surfaces, over the deposit's area
// L0 H0: the fraction of the deposit that lies elsewhere.
double surface_distance(const Level& coarse, const Level& fine) {
  if (coarse.surface.rows() < 2 || fine.surface.rows() < 2) return nan;
  const double lo = std::min(coarse.surface["x_m"].front(), fine.surface["x_m"].front());
  const double hi = std::max(coarse.surface["x_m"].back(), fine.surface["x_m"].back());
  const double dx = 0.25 * fine.spacing;
  double sum = 0.0;
  for (double x = lo; x <= hi; x += dx)
    sum += std::abs(surface_at(fine.surface, x) - surface_at(coarse.surface, x)) * dx;
  return sum / (fine.L0 * fine.H0);
}

// The order at which a sequence of distances between successive levels falls.
double distance_order(double d1, double d2, double r) {
  return d1 > 0.0 && d2 > 0.0 && d2 < d1 ? std::log(d1 / d2) / std::log(r) : nan;
}

double change(double now, double before) {
  return (now - before) / before;
}

std::string cell(double v) {
  return std::isnan(v) ? "" : fmt::format("{}", v);
}
std::string shown(double v, const char* f = "{:.4g}") {
  return std::isnan(v) ? "-" : fmt::format(fmt::runtime(f), v);
}

const std::vector<std::string> columns = {"level",
                                          "spacing_m",
                                          "across_L0",
                                          "material_particles",
                                          "runout",
                                          "tip_runout",
                                          "final_height_over_L0",
                                          "stop_time_star",
                                          "runout_change",
                                          "height_change",
                                          "front_l1",
                                          "surface_l1",
                                          "wall_seconds",
                                          "samples",
                                          "runout_stderr",
                                          "height_stderr",
                                          "stop_stderr",
                                          "runout_change_stderr",
                                          "height_change_stderr"};

// The standard error of now/before - 1 from those of now and before (independent realisations).
double change_error(double now, double now_se, double before, double before_se) {
  return now / before * std::hypot(now_se / now, before_se / before);
}

// Prints and writes the table; returns whether every level completed.
bool write_table(const fs::path& dir, const std::vector<Level>& lv, double ratio) {
  const std::size_t n = lv.size();
  std::vector<std::vector<std::string>> rows;
  bool all_ok = true;
  // The distances between each level and the one before it, for the rows and their order.
  std::vector<double> front_d(n, nan), surface_d(n, nan);
  for (std::size_t k = 1; k < n; ++k) {
    front_d[k] = front_distance(lv[k - 1], lv[k]);
    surface_d[k] = surface_distance(lv[k - 1], lv[k]);
  }
  for (std::size_t k = 0; k < n; ++k) {
    const Level& L = lv[k];
    all_ok = all_ok && L.status == "completed";
    const Level* prev = k > 0 ? &lv[k - 1] : nullptr;
    rows.push_back(
        {std::to_string(k), cell(L.spacing), cell(L.across), std::to_string(L.material),
         cell(L.runout), cell(L.tip_runout), cell(L.height), cell(L.stop),
         prev ? cell(change(L.runout, prev->runout)) : "",
         prev ? cell(change(L.height, prev->height)) : "", cell(front_d[k]), cell(surface_d[k]),
         cell(L.wall), std::to_string(L.samples), cell(L.runout_se), cell(L.height_se),
         cell(L.stop_se),
         prev ? cell(change_error(L.runout, L.runout_se, prev->runout, prev->runout_se)) : "",
         prev ? cell(change_error(L.height, L.height_se, prev->height, prev->height_se)) : ""});
  }
  const bool ensembles =
      std::any_of(lv.begin(), lv.end(), [](const Level& L) { return L.samples > 1; });
  const auto col = [](const char* name) {
    return static_cast<std::size_t>(std::find(columns.begin(), columns.end(), name) -
                                    columns.begin());
  };
  std::vector<std::string> order(columns.size()), estimate(columns.size());
  order[0] = "observed_order";
  estimate[0] = "richardson";
  if (n >= 3) {
    const auto fill = [&](const char* name, auto get) {
      const Extrapolation x = richardson(get(lv[n - 3]), get(lv[n - 2]), get(lv[n - 1]), ratio);
      order[col(name)] = cell(x.order);
      estimate[col(name)] = cell(x.estimate);
    };
    fill("runout", [](const Level& L) { return L.runout; });
    fill("tip_runout", [](const Level& L) { return L.tip_runout; });
    fill("final_height_over_L0", [](const Level& L) { return L.height; });
    fill("stop_time_star", [](const Level& L) { return L.stop; });
    order[col("front_l1")] = cell(distance_order(front_d[n - 2], front_d[n - 1], ratio));
    order[col("surface_l1")] = cell(distance_order(surface_d[n - 2], surface_d[n - 1], ratio));
  }
  rows.push_back(order);
  rows.push_back(estimate);

  std::string csv;
  for (std::size_t c = 0; c < columns.size(); ++c) csv += (c ? "," : "") + columns[c];
  csv += "\n";
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < r.size(); ++c) csv += (c ? "," : "") + r[c];
    csv += "\n";
  }
  write_text_atomically(dir / "converge.csv", csv);

  fmt::print("{:>14} {:>10} {:>9} {:>8} {:>10} {:>8} {:>8} {:>9} {:>8} {:>9} {:>10} {:>9}\n",
             "level", "l0 (m)", "across", "runout", "tip", "H_inf", "stop", "d runout", "d H_inf",
             "L1 front", "L1 surface", "wall (s)");
  for (const auto& r : rows) {
    const auto num = [&](std::size_t c, const char* f = "{:.4g}") {
      return r[c].empty() ? std::string("-") : shown(std::stod(r[c]), f);
    };
    const auto pct = [&](std::size_t c) {
      return r[c].empty() ? std::string("-") : fmt::format("{:+.2f}%", 100.0 * std::stod(r[c]));
    };
    const bool level = std::isdigit(static_cast<unsigned char>(r[0][0]));
    fmt::print("{:>14} {:>10} {:>9} {:>8} {:>10} {:>8} {:>8} {:>9} {:>8} {:>9} {:>10} {:>9}\n",
               r[0], num(1), num(2, "{:.1f}"), num(4), num(5), num(6), num(7), level ? pct(8) : "-",
               level ? pct(9) : "-", num(10), num(11), num(12, "{:.1f}"));
  }
  fmt::print(
      "runout = (x_f - L0)/L0 at the end, x_f where the surface is front_thickness high; tip = "
      "the same for the furthest particle; H_inf in L0; stop in sqrt(H0/g); d: change from the "
      "previous level; L1 front: time mean of |x_f - x_f,previous| / L0; L1 surface: integral of "
      "|h - h_previous| dx / (L0 H0), final surfaces; observed order and Richardson estimate from "
      "the last three levels where they are monotone (- where not){}.\n",
      ensembles ? "; wall: of one run; figures of a level: the means over its realisations" : "");
  if (ensembles) {
    fmt::print("{:>14} {:>8} {:>12} {:>12} {:>12} {:>12} {:>12}\n", "standard error", "samples",
               "runout", "H_inf", "stop", "d runout", "d H_inf");
    for (std::size_t k = 0; k < n; ++k) {
      const auto& r = rows[k];
      const auto num = [&](std::size_t c) {
        return r[c].empty() ? std::string("-") : shown(std::stod(r[c]), "{:.2g}");
      };
      const auto pct = [&](std::size_t c) {
        return r[c].empty() ? std::string("-") : fmt::format("{:.2f}%", 100.0 * std::stod(r[c]));
      };
      fmt::print("{:>14} {:>8} {:>12} {:>12} {:>12} {:>12} {:>12}\n", r[0], r[13], num(14), num(15),
                 num(16), pct(17), pct(18));
    }
    fmt::print(
        "standard error of a level's mean over its realisations (numerics.jitter_seed = "
        "1..samples), "
        "std / sqrt(samples); of a change, from the two levels' (independent).\n");
  }
  fmt::print("table: {}\n", (dir / "converge.csv").string());
  std::fflush(stdout);
  if (plot_convergence(dir / "converge.csv", dir / "converge.png") == 0)
    fmt::print("plot: {}\n", (dir / "converge.png").string());
  return all_ok;
}

}  // namespace

Extrapolation richardson(double q0, double q1, double q2, double r) {
  const double e1 = q1 - q0, e2 = q2 - q1;
  Extrapolation x;
  if (!(e1 * e2 > 0.0) || !(std::abs(e2) < std::abs(e1))) return x;
  x.order = std::log(e1 / e2) / std::log(r);
  x.estimate = q2 + e2 / (std::pow(r, x.order) - 1.0);
  return x;
}

int run_converge(const ConvergeOptions& opt) {
  if (opt.levels < 2)
    throw CaseError(fmt::format("--levels {}: a convergence study needs at least 2", opt.levels));
  if (!(opt.ratio > 1.0))
    throw CaseError(fmt::format("--ratio {}: the refinement ratio must exceed 1", opt.ratio));
  if (opt.samples < 1)
    throw CaseError(fmt::format("--samples {}: a level needs at least one run", opt.samples));
  // Realisations: every run of a level gets the jitter and its seed (checked with the levels).
  std::vector<std::string> sets = opt.sets;
  if (opt.samples > 1) sets.push_back(fmt::format("numerics.position_jitter={}", opt.jitter));
  const CaseParams base = parse_case(opt.case_file, sets);
  const std::string type = base.string("case.type");
  if (type != "column" && type != "tank")
    throw CaseError(fmt::format(
        "{}: case.type = \"{}\": converge compares fronts and heights, of a column or tank case",
        opt.case_file, type));
  const double l0 = base.number("numerics.spacing");

  // Every level must be a valid case, geometry included, before any run starts.
  std::vector<std::string> spacings;
  std::vector<BuildCount> counts;
  for (int k = 0; k < opt.levels; ++k) {
    spacings.push_back(fmt::format("{}", l0 / std::pow(opt.ratio, k)));  // shortest exact
    std::vector<std::string> level_sets = sets;
    level_sets.push_back("numerics.spacing=" + spacings.back());
    try {
      counts.push_back(check_build(parse_case(opt.case_file, level_sets)));
    } catch (const CaseError& e) {
      throw CaseError(
          fmt::format("level {} (numerics.spacing = {} m): {}", k, spacings.back(), e.what()));
    }
  }
  const fs::path dir = opt.out_dir.empty() ? fs::path(default_run_dir(base).string() + "_converge")
                                           : fs::path(opt.out_dir);
  prepare_runs_directory(dir, opt.force, "convergence");
  // The thread budget is shared by the runs side by side (--jobs, of one level's realisations).
  const int jobs = launch_serves_runs() ? 1 : std::max(1, std::min(opt.jobs, opt.samples));
  const int budget = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  const int threads = std::max(1, budget / (jobs * opt.processes));
  fmt::print(stderr, "granmps converge: {} levels of {}, spacing ratio {}{}, {} -> {}\n",
             opt.levels, opt.case_file, opt.ratio,
             opt.samples > 1 ? fmt::format(", {} realisations a level (position jitter {} l0)",
                                           opt.samples, opt.jitter)
                             : "",
             fmt::format("{} at a time with {}", jobs, workers(opt.processes, threads)),
             dir.string());
  // Level k's runs: level_k, or level_k/sample_s for s = 1..samples (seed s).
  std::vector<Variant> runs;
  for (int k = 0; k < opt.levels; ++k) {
    const auto& spacing = spacings[static_cast<std::size_t>(k)];
    fmt::print(stderr, "  level {}: l0 = {} m, {} material particles ({} in all)\n", k, spacing,
               counts[static_cast<std::size_t>(k)].material,
               counts[static_cast<std::size_t>(k)].total);
    const fs::path level_dir = dir / fmt::format("level_{}", k);
    for (int s = 1; s <= opt.samples; ++s) {
      if (opt.samples == 1) {
        runs.push_back(
            {"numerics.spacing = " + spacing, {"numerics.spacing=" + spacing}, level_dir});
        continue;
      }
      runs.push_back({fmt::format("numerics.spacing = {}, numerics.jitter_seed = {}", spacing, s),
                      {"numerics.spacing=" + spacing, fmt::format("numerics.jitter_seed={}", s)},
                      level_dir / fmt::format("sample_{}", s)});
    }
  }
  const std::vector<int> status =
      run_variants(opt.case_file, sets, runs, jobs, threads, opt.processes);
  std::vector<Level> levels;
  bool all_ran = std::all_of(status.begin(), status.end(), [](int st) { return st == 0; });
  for (std::size_t k = 0; k < spacings.size(); ++k) {
    std::vector<Level> samples;
    for (std::size_t s = 0; s < static_cast<std::size_t>(opt.samples); ++s)
      samples.push_back(read_level(runs[k * static_cast<std::size_t>(opt.samples) + s].dir,
                                   std::stod(spacings[k]), counts[k].material));
    levels.push_back(opt.samples == 1 ? samples.front() : mean_level(samples));
    if (opt.samples > 1) write_means(dir / fmt::format("level_{}", k), levels.back());
  }
  return write_table(dir, levels, opt.ratio) && all_ran ? exit_ok : exit_numerical;
}

}  // namespace granmps
