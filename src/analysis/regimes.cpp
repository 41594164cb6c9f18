#include "analysis/regimes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "analysis/measures.hpp"

namespace granmps {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// The key of a particle's column of the floor: its bin along x (and z in 3D), one spacing wide.
template <int D>
std::int64_t column_key(const Vec<D>& x, double spacing) {
  const auto bx = static_cast<std::int64_t>(std::floor(x[0] / spacing));
  if constexpr (D == 3) {
    const auto bz = static_cast<std::int64_t>(std::floor(x[2] / spacing));
    return bx * (std::int64_t{1} << 31) + bz;
  }
  return bx;
}

// Running sums of a quantity over a region, for its mean and standard deviation.
struct Moments {
  double n = 0.0, sum = 0.0, sum2 = 0.0;
  void add(double v) {
    n += 1.0;
    sum += v;
    sum2 += v * v;
  }
  double mean() const { return n > 0.0 ? sum / n : nan; }
  double std() const {
    if (n <= 0.0) return nan;
    const double m = sum / n;
    return std::sqrt(std::max(0.0, sum2 / n - m * m));
  }
};

}  // namespace

std::string regime_name(int r) {
  switch (static_cast<Regime>(r)) {
    case Regime::quasi_static:
      return "quasi_static";
    case Regime::flowing:
      return "flowing";
    case Regime::free_fall:
      return "free_fall";
    case Regime::none:
      break;
  }
  throw std::logic_error("regime_name: no regime " + std::to_string(r));
}

template <int D>
void register_regime_averages(ParticleSet<D>& ps) {
  for (const char* name : {averaged_pressure_field, averaged_inertial_number_field})
    if (!ps.has(name)) ps.add_scalar(name, Output::no, Lifetime::state);
  if (!ps.has(averaged_acceleration_field))
    ps.add_vector(averaged_acceleration_field, Output::no, Lifetime::state);
}

template <int D>
void advance_regime_averages(ParticleSet<D>& ps, double dt, double tau) {
  const double w = tau > dt ? dt / tau : 1.0;
  auto& pa = ps.scalar(averaged_pressure_field);
  auto& Ia = ps.scalar(averaged_inertial_number_field);
  auto& aa = ps.vector(averaged_acceleration_field);
  const auto& p = ps.pressure();
  const auto& I = ps.scalar("I");
  const auto& a = ps.vector(acceleration_field);
  const std::size_t n = ps.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    pa[i] += w * (p[i] - pa[i]);
    Ia[i] += w * (I[i] - Ia[i]);
    aa[i] += w * (a[i] - aa[i]);
  }
}

template <int D>
void classify_regimes(ParticleSet<D>& ps, const Vec<D>& gravity, double density, double spacing,
                      const RegimeThresholds& th) {
  if (!ps.has(regime_field)) ps.add_int(regime_field, Output::yes, Lifetime::step);
  auto& regime = ps.integer(regime_field);
  const auto& x = ps.position();
  const auto& kind = ps.kind();
  const auto& p = ps.scalar(averaged_pressure_field);
  const auto& I = ps.scalar(averaged_inertial_number_field);
  const auto& a = ps.vector(averaged_acceleration_field);
  const std::size_t n = ps.size();
  // The top of the material in each column of the floor (to the particles' upper edge).
  std::unordered_map<std::int64_t, double> top;
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    auto [it, fresh] = top.try_emplace(column_key(x[i], spacing), x[i][1]);
    if (!fresh) it->second = std::max(it->second, x[i][1]);
  }
  const double g = norm(gravity), weight = density * std::abs(gravity[1]);
  std::vector<double> top_of(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    if (is_fluid(kind[i])) top_of[i] = top.at(column_key(x[i], spacing)) + 0.5 * spacing;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) {
      regime[i] = static_cast<std::int32_t>(Regime::none);
      continue;
    }
    const double overburden = weight * (top_of[i] - x[i][1]);
    const bool falling = p[i] < th.free_fall_pressure_fraction * overburden &&
                         norm(a[i] - gravity) < th.free_fall_acceleration_tolerance * g;
    const Regime r = falling                                  ? Regime::free_fall
                     : I[i] < th.quasi_static_inertial_number ? Regime::quasi_static
                                                              : Regime::flowing;
    regime[i] = static_cast<std::int32_t>(r);
  }
}

template <int D>
std::vector<RegionStats> region_stats(const ParticleSet<D>& ps, double spacing) {
  const auto& regime = ps.integer(regime_field);
  const auto& u = ps.velocity();
  const auto& p = ps.pressure();
  const auto& tau = ps.scalar("tau_xy");
  std::vector<Moments> t(regime_count), at(regime_count), f(regime_count), s(regime_count);
  // In particle order, one thread: the same sums in the same order on every run.
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int r = regime[i] - 1;
    if (r < 0 || r >= regime_count) continue;
    t[r].add(tau[i]);
    at[r].add(std::abs(tau[i]));
    if (p[i] > 0.0) f[r].add(std::abs(tau[i]) / p[i]);
    s[r].add(norm(u[i]));
  }
  std::vector<RegionStats> stats(regime_count);
  const double volume = std::pow(spacing, D);
  for (int r = 0; r < regime_count; ++r) {
    RegionStats& st = stats[r];
    st.particles = static_cast<std::size_t>(t[r].n);
    st.size = t[r].n * volume;
    st.tau_mean = t[r].mean();
    st.tau_std = t[r].std();
    st.abs_tau_mean = at[r].mean();
    st.abs_tau_std = at[r].std();
    st.friction_mean = f[r].mean();
    st.friction_std = f[r].std();
    st.speed_mean = s[r].mean();
    st.speed_std = s[r].std();
  }
  return stats;
}

std::vector<std::string> regime_columns(int dimension) {
  std::vector<std::string> c = {"t_s", "t_star"};
  for (int r = 1; r <= regime_count; ++r) {
    const std::string n = regime_name(r);
    c.insert(c.end(), {n + "_particles", n + (dimension == 3 ? "_volume_m3" : "_area_m2"),
                       n + "_tau_xy_mean_Pa", n + "_tau_xy_std_Pa", n + "_abs_tau_xy_mean_Pa",
                       n + "_abs_tau_xy_std_Pa", n + "_friction_mean", n + "_friction_std",
                       n + "_speed_mean_m_s", n + "_speed_std_m_s"});
  }
  return c;
}

std::vector<double> regime_row(double time, double t_star, const std::vector<RegionStats>& stats) {
  std::vector<double> row = {time, t_star};
  for (const RegionStats& s : stats)
    row.insert(row.end(),
               {static_cast<double>(s.particles), s.size, s.tau_mean, s.tau_std, s.abs_tau_mean,
                s.abs_tau_std, s.friction_mean, s.friction_std, s.speed_mean, s.speed_std});
  return row;
}

template <int D>
InterfaceProfile static_interface(const ParticleSet<D>& ps, double x_lo, double x_hi,
                                  double spacing) {
  const SurfaceProfile surface = surface_profile(ps, x_lo, x_hi, spacing);
  const std::size_t bins = surface.top.size();
  // Per bin along x and cell up from the floor: quasi-static particles less the others.
  const auto cells = static_cast<std::size_t>(std::ceil(
                         *std::max_element(surface.top.begin(), surface.top.end()) / spacing)) +
                     1;
  std::vector<int> balance(bins * cells, 0);
  const auto& x = ps.position();
  const auto& regime = ps.integer(regime_field);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (regime[i] == static_cast<std::int32_t>(Regime::none)) continue;
    const double b = std::floor((x[i][0] - x_lo) / spacing), c = std::floor(x[i][1] / spacing);
    if (!(b >= 0.0) || b >= static_cast<double>(bins) || !(c >= 0.0) ||
        c >= static_cast<double>(cells))
      continue;
    const std::size_t k = static_cast<std::size_t>(b) * cells + static_cast<std::size_t>(c);
    balance[k] += regime[i] == static_cast<std::int32_t>(Regime::quasi_static) ? 1 : -1;
  }
  InterfaceProfile out;
  for (std::size_t b = 0; b < bins; ++b) {
    if (surface.count[b] == 0) continue;
    std::size_t c = 0;
    while (c < cells && balance[b * cells + c] > 0) ++c;
    out.x.push_back(surface.centre(b));
    out.h.push_back(surface.top[b]);
    out.y_interface.push_back(std::min(surface.top[b], static_cast<double>(c) * spacing));
  }
  return out;
}

template <int D>
FlowingFit fit_flowing_layer(const ParticleSet<D>& ps, const InterfaceProfile& itf, double x_s,
                             double spacing) {
  FlowingFit fit;
  fit.slope = fit.intercept = fit.r_squared = nan;
  if (itf.x.empty()) return fit;
  // The interface and surface at the section: the bin nearest it.
  std::size_t k = 0;
  for (std::size_t j = 1; j < itf.x.size(); ++j)
    if (std::abs(itf.x[j] - x_s) < std::abs(itf.x[k] - x_s)) k = j;
  if (std::abs(itf.x[k] - x_s) > spacing) return fit;
  fit.y_interface = itf.y_interface[k];
  fit.h = itf.h[k];
  const auto cells = static_cast<std::size_t>(std::ceil(fit.h / spacing)) + 1;
  std::vector<double> sum(cells, 0.0), count(cells, 0.0);
  const auto& x = ps.position();
  const auto& u = ps.velocity();
  const auto& regime = ps.integer(regime_field);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (regime[i] != static_cast<std::int32_t>(Regime::flowing)) continue;
    if (std::abs(x[i][0] - x_s) > spacing || x[i][1] < fit.y_interface || x[i][1] > fit.h) continue;
    const auto c = static_cast<std::size_t>(std::floor(x[i][1] / spacing));
    if (c >= cells) continue;
    sum[c] += u[i][0];
    count[c] += 1.0;
  }
  double n = 0, sy = 0, su = 0, syy = 0, syu = 0, suu = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    if (count[c] == 0.0) continue;
    const double y = (static_cast<double>(c) + 0.5) * spacing, v = sum[c] / count[c];
    n += 1;
    sy += y;
    su += v;
    syy += y * y;
    syu += y * v;
    suu += v * v;
  }
  fit.bins = static_cast<int>(n);
  if (fit.bins < 3) return fit;
  const double vy = syy - sy * sy / n, vu = suu - su * su / n, cyu = syu - sy * su / n;
  if (vy <= 0.0) return fit;
  fit.slope = cyu / vy;
  fit.intercept = (su - fit.slope * sy) / n;
  // R^2 of a least-squares line: the squared correlation; a uniform profile is fitted exactly.
  fit.r_squared = vu > 0.0 ? cyu * cyu / (vy * vu) : 1.0;
  return fit;
}

#define GRANMPS_REGIMES(D)                                                                         \
  template void register_regime_averages<D>(ParticleSet<D>&);                                      \
  template void advance_regime_averages<D>(ParticleSet<D>&, double, double);                       \
  template void classify_regimes<D>(ParticleSet<D>&, const Vec<D>&, double, double,                \
                                    const RegimeThresholds&);                                      \
  template std::vector<RegionStats> region_stats<D>(const ParticleSet<D>&, double);                \
  template InterfaceProfile static_interface<D>(const ParticleSet<D>&, double, double, double);    \
  template FlowingFit fit_flowing_layer<D>(const ParticleSet<D>&, const InterfaceProfile&, double, \
                                           double);
GRANMPS_REGIMES(2)
GRANMPS_REGIMES(3)
#undef GRANMPS_REGIMES

}  // namespace granmps
