#include "analysis/profiles.hpp"

#include <fmt/format.h>
#include <array>
#include <cmath>
#include <map>

#include "analysis/measures.hpp"
#include "analysis/regimes.hpp"
#include "io/csv.hpp"

namespace granmps {

namespace {

struct BinSum {
  double u = 0.0, v = 0.0, tau = 0.0, p = 0.0, tau_wall = 0.0;
  int n = 0;
  std::array<int, regime_count> regimes{};  // particles of each regime (quasi-static first)
};

// Averages over fluid particles with |coordinate(across) - at| < l0 that `in_z` takes (3D: the
// mid-width, or beside the side walls), binned along `along`.
template <int D, typename InZ>
std::map<long, BinSum> bin_along(const ParticleSet<D>& ps, int across, double at, int along,
                                 double l0, InZ&& in_z) {
  std::map<long, BinSum> bins;
  const auto& x = ps.position();
  const auto& u = ps.velocity();
  const auto& kind = ps.kind();
  const auto& p = ps.pressure();
  const auto& tau = ps.scalar("tau_xy");
  const std::vector<double>* wall =
      ps.has("wall_shear_stress") ? &ps.scalar("wall_shear_stress") : nullptr;
  const std::vector<std::int32_t>* regime =
      ps.has(regime_field) ? &ps.integer(regime_field) : nullptr;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (!is_fluid(kind[i]) || std::abs(x[i][across] - at) >= l0 || !in_z(x[i])) continue;
    BinSum& b = bins[static_cast<long>(std::floor(x[i][along] / l0))];
    b.u += u[i][0];
    b.v += u[i][1];
    b.tau += tau[i];
    b.p += p[i];
    if (wall) b.tau_wall += (*wall)[i];
    if (regime && (*regime)[i] > 0) ++b.regimes[static_cast<std::size_t>((*regime)[i] - 1)];
    ++b.n;
  }
  return bins;
}

// The bins as CSV; with_wall adds the side walls' shear stress (wall_shear_stress), with_regimes
// each regime's share of the bin's particles.
void write_bins(const std::map<long, BinSum>& bins, const std::filesystem::path& file,
                const char* coordinate, double l0, double L0, bool with_regimes,
                bool with_wall = false) {
  std::vector<std::string> columns = {fmt::format("{}_m", coordinate),
                                      fmt::format("{}_over_L0", coordinate),
                                      "u_m_s",
                                      "v_m_s",
                                      "tau_xy_Pa",
                                      "p_Pa",
                                      "particles"};
  if (with_wall) columns.insert(columns.end() - 1, "tau_wall_Pa");
  if (with_regimes)
    for (int r = 1; r <= regime_count; ++r) columns.push_back(regime_name(r) + "_fraction");
  CsvWriter csv(file, columns);
  for (const auto& [k, b] : bins) {
    const double c = (k + 0.5) * l0;
    std::vector<double> row = {c, c / L0, b.u / b.n, b.v / b.n, b.tau / b.n, b.p / b.n};
    if (with_wall) row.push_back(b.tau_wall / b.n);
    row.push_back(double(b.n));
    if (with_regimes)
      for (int r : b.regimes) row.push_back(double(r) / b.n);
    csv.row(row);
  }
}

}  // namespace

template <int D>
void write_profiles(const ParticleSet<D>& ps, const CaseInfo& info, double time,
                    const std::filesystem::path& run_dir) {
  const double t_star = time / std::sqrt(info.H0 / info.gravity);
  const auto dir = run_dir / "profiles";
  std::filesystem::create_directories(dir);
  const double l0 = info.spacing, W = info.width;
  const bool regimes = ps.has(regime_field);
  // 3D: the profiles at mid-width (within a spacing of it), and the sections beside the side
  // walls (the particles within a spacing of either) with their shear stress.
  const auto mid_width = [&](const Vec<D>& x) {  // a cylinder's: through its axis
    if constexpr (D == 3)
      if (W > 0.0) return std::abs(x[2] - (info.cylinder ? info.axis_z : 0.5 * W)) < l0;
    return true;
  };
  const auto beside_walls = [&](const Vec<D>& x) {
    if constexpr (D == 3) return x[2] < l0 || x[2] > W - l0;
    return false;
  };
  for (double xs : info.sections_x) {
    const double at = xs / info.L0;
    write_bins(bin_along(ps, 0, xs, 1, l0, mid_width),
               dir / fmt::format("section_x{:.3g}_t{:.3g}.csv", at, t_star), "y", l0, info.L0,
               regimes);
    if (D == 3 && W > 0.0 && !info.cylinder)
      write_bins(bin_along(ps, 0, xs, 1, l0, beside_walls),
                 dir / fmt::format("wall_section_x{:.3g}_t{:.3g}.csv", at, t_star), "y", l0,
                 info.L0, regimes, ps.has("wall_shear_stress"));
  }
  for (double yl : info.lines_y)
    write_bins(bin_along(ps, 1, yl, 0, l0, mid_width),
               dir / fmt::format("line_y{:.3g}_t{:.3g}.csv", yl / info.L0, t_star), "x", l0,
               info.L0, regimes);
}

template <int D>
void write_surface(const ParticleSet<D>& ps, const CaseInfo& info, double,
                   const std::filesystem::path& file) {
  if (info.cylinder) {  // h(r): the mean over the azimuthal sectors
    const RadialSurfaces r = radial_surfaces(ps, info);
    CsvWriter csv(file, {"r_m", "h_m"});
    for (std::size_t b = 0; b < r.mean.top.size(); ++b)
      if (r.mean.top[b] > 0.0) csv.row({r.mean.centre(b), r.mean.top[b]});
    return;
  }
  if (D == 3 && info.width > 0.0) {  // the mean across the width, at mid-width, at the walls
    const WidthSurfaces w = width_surfaces(ps, info, info.domain_x_lo);
    CsvWriter csv(file, {"x_m", "h_m", "h_mid_m", "h_wall_m"});
    for (std::size_t b = 0; b < w.mean.top.size(); ++b)
      if (w.mean.top[b] > 0.0)
        csv.row({w.mean.centre(b), w.mean.top[b], w.mid.top[b], w.wall.top[b]});
    return;
  }
  const SurfaceProfile s = surface_profile(ps, info.domain_x_lo, info.domain_x_hi, info.spacing);
  CsvWriter csv(file, {"x_m", "h_m"});
  for (std::size_t b = 0; b < s.top.size(); ++b)
    if (s.top[b] > 0.0) csv.row({s.centre(b), s.top[b]});
}

template void write_profiles(const ParticleSet<2>&, const CaseInfo&, double,
                             const std::filesystem::path&);
template void write_profiles(const ParticleSet<3>&, const CaseInfo&, double,
                             const std::filesystem::path&);
template void write_surface(const ParticleSet<2>&, const CaseInfo&, double,
                            const std::filesystem::path&);
template void write_surface(const ParticleSet<3>&, const CaseInfo&, double,
                            const std::filesystem::path&);

}  // namespace granmps
