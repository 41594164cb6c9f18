#include "commands/regime_outputs.hpp"

#include <fmt/format.h>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace granmps {

namespace {

RegimeThresholds thresholds_of(const CaseInfo& info) {
  RegimeThresholds t;
  t.quasi_static_inertial_number = info.quasi_static_inertial_number;
  t.free_fall_pressure_fraction = info.free_fall_pressure_fraction;
  t.free_fall_acceleration_tolerance = info.free_fall_acceleration_tolerance;
  // By default 0.02 sqrt(H/g): a few of the pressure's swings (a few steps each), a small part
  // of the collapse (docs/method.md, Flow regimes).
  const double H = info.H0 > 0.0 ? info.H0 : info.incline_depth;
  t.averaging_time = info.regime_averaging_time >= 0.0 ? info.regime_averaging_time
                                                       : 0.02 * std::sqrt(H / info.gravity);
  return t;
}

CsvWriter open_series(const std::filesystem::path& file, int dimension,
                      std::optional<std::size_t> keep_rows) {
  if (keep_rows) return CsvWriter::resume(file, regime_columns(dimension), *keep_rows);
  return CsvWriter(file, regime_columns(dimension));
}

}  // namespace

template <int D>
RegimeOutputs<D>::RegimeOutputs(const CaseInfo& info, const Vec<D>& gravity, double density,
                                const std::filesystem::path& run_dir,
                                std::optional<std::size_t> keep_rows, bool writes)
    : info_(info),
      gravity_(gravity),
      density_(density),
      t_ref_(info.H0 > 0.0 ? std::sqrt(info.H0 / info.gravity) : 1.0),
      thresholds_(thresholds_of(info)),
      dir_(run_dir),
      fresh_(!keep_rows) {
  if (!writes) return;
  csv_.emplace(open_series(run_dir / "regimes.csv", D, keep_rows));
  std::filesystem::create_directories(dir_ / "interface");
}

template <int D>
void RegimeOutputs<D>::advance(ParticleSet<D>& ps, double dt) {
  // A fresh run's averages start from its first step's values.
  advance_regime_averages(ps, dt, fresh_ ? 0.0 : thresholds_.averaging_time);
  fresh_ = false;
}

template <int D>
void RegimeOutputs<D>::classify(ParticleSet<D>& ps) const {
  classify_regimes(ps, gravity_, density_, info_.spacing, thresholds_);
}

template <int D>
void RegimeOutputs<D>::row(const ParticleSet<D>& ps, double time) {
  csv_->row(regime_row(time, t_star(time), region_stats(ps, info_.spacing)));
}

template <int D>
std::vector<std::string> RegimeOutputs<D>::interface_columns() {
  return {"t_s", "t_star", "x_m", "x_over_L0", "h_m", "y_interface_m", "flowing_thickness_m"};
}

template <int D>
void RegimeOutputs<D>::interface(const ParticleSet<D>& ps, double time, long frame) const {
  const InterfaceProfile itf =
      static_interface(ps, info_.domain_x_lo, info_.domain_x_hi, info_.spacing);
  CsvWriter csv(dir_ / "interface" / fmt::format("interface_{:05d}.csv", frame),
                interface_columns());
  const double L0 = info_.L0 > 0.0 ? info_.L0 : 1.0;
  for (std::size_t b = 0; b < itf.x.size(); ++b)
    csv.row({time, t_star(time), itf.x[b], itf.x[b] / L0, itf.h[b], itf.y_interface[b],
             itf.h[b] - itf.y_interface[b]});
}

template <int D>
std::vector<std::string> RegimeOutputs<D>::fit_columns() {
  return {"x_m",  "x_over_L0", "y_interface_m", "h_m",
          "bins", "slope_1_s", "intercept_m_s", "r_squared"};
}

template <int D>
void RegimeOutputs<D>::fits(const ParticleSet<D>& ps, double time) const {
  if (info_.sections_x.empty()) return;
  const InterfaceProfile itf =
      static_interface(ps, info_.domain_x_lo, info_.domain_x_hi, info_.spacing);
  CsvWriter csv(dir_ / "profiles" / fmt::format("flowing_fit_t{:.3g}.csv", t_star(time)),
                fit_columns());
  for (double xs : info_.sections_x) {
    const FlowingFit f = fit_flowing_layer(ps, itf, xs, info_.spacing);
    csv.row(
        {xs, xs / info_.L0, f.y_interface, f.h, double(f.bins), f.slope, f.intercept, f.r_squared});
  }
}

template class RegimeOutputs<2>;
template class RegimeOutputs<3>;

}  // namespace granmps

namespace granmps {

int print_regime_table(const RegimeTableOptions& o) {
  const auto file = o.run_dir / "regimes.csv";
  if (!std::filesystem::exists(file))
    throw std::runtime_error(fmt::format(
        "{}: no such file (regimes are written for a mu(I) material with output.regimes = true)",
        file.string()));
  const CsvTable t = read_csv(file);
  const auto& ts = t["t_star"];
  const std::vector<std::pair<std::string, std::string>> figures = {
      {"particles", "particles"},
      {"abs_tau_xy_mean_Pa", "|tau_xy| Pa"},
      {"tau_xy_mean_Pa", "tau_xy Pa"},
      {"friction_mean", "|tau|/p"},
      {"speed_mean_m_s", "|u| m/s"}};
  nlohmann::json out = nlohmann::json::array();
  if (!o.json)
    fmt::print("{}: the regions' means over the rows within t* +- {:.3g} (t* = t / sqrt(H0/g))\n",
               file.string(), 0.5 * o.window);
  for (double at : o.t_stars) {
    std::vector<std::size_t> rows;
    for (std::size_t r = 0; r < t.rows(); ++r)
      if (std::abs(ts[r] - at) <= 0.5 * o.window + 1e-12) rows.push_back(r);
    if (rows.empty())
      throw std::runtime_error(
          fmt::format("{}: no row within t* = {} +- {}", file.string(), at, 0.5 * o.window));
    nlohmann::json entry{{"t_star", at}, {"rows", rows.size()}};
    if (!o.json)
      fmt::print("t* = {:.3g} ({} rows)\n  {:<13}{:>10}{:>14}{:>12}{:>10}{:>10}\n", at, rows.size(),
                 "region", "particles", "|tau_xy| Pa", "tau_xy Pa", "|tau|/p", "|u| m/s");
    // A figure's time mean over the rows where the region holds particles (NaN where it never
    // does).
    const auto mean_of = [&](const std::string& column) {
      double sum = 0.0, n = 0.0;
      for (std::size_t r : rows)
        if (const double v = t[column][r]; std::isfinite(v)) {
          sum += v;
          n += 1.0;
        }
      return n > 0.0 ? sum / n : std::nan("");
    };
    for (int g = 1; g <= regime_count; ++g) {
      const std::string name = regime_name(g);
      std::vector<double> v;
      for (const auto& [column, label] : figures) v.push_back(mean_of(name + "_" + column));
      nlohmann::json region;
      for (std::size_t k = 0; k < figures.size(); ++k)
        region[figures[k].first] = std::isfinite(v[k]) ? nlohmann::json(v[k]) : nullptr;
      entry[name] = region;
      if (!o.json)
        fmt::print("  {:<13}{:>10.0f}{:>14.4g}{:>12.4g}{:>10.3f}{:>10.3f}\n", name, v[0], v[1],
                   v[2], v[3], v[4]);
    }
    const double core = mean_of("quasi_static_abs_tau_xy_mean_Pa"),
                 flowing = mean_of("flowing_abs_tau_xy_mean_Pa"),
                 top = mean_of("free_fall_abs_tau_xy_mean_Pa");
    entry["free_fall_over_core_abs_tau"] = top / core;
    entry["core_over_flowing_abs_tau"] = core / flowing;
    // A handful of falling grains (a saltating front, a splash) is not the seed's free-falling
    // top, which is a region of the material: below 1% of the grains it is not one.
    const double falling = mean_of("free_fall_particles"),
                 grains =
                     falling + mean_of("quasi_static_particles") + mean_of("flowing_particles");
    entry["free_fall_share_of_grains"] = falling / grains;
    if (!o.json) {
      fmt::print(
          "  free-falling top |tau_xy| / core's = {:.3f} (the seed: very small); core's / "
          "flowing layer's = {:.2f} (the seed: larger than 1)\n",
          top / core, core / flowing);
      if (falling < 0.01 * grains)
        fmt::print("  (free fall: {:.0f} grains, {:.2f}% of the material: no free-falling top)\n",
                   falling, 100.0 * falling / grains);
    }
    out.push_back(entry);
  }
  if (o.json) fmt::print("{}\n", out.dump(2));
  return 0;
}

}  // namespace granmps
