#include "analysis/profiles.hpp"

#include <fmt/format.h>
#include <cmath>
#include <map>

#include "analysis/measures.hpp"
#include "io/csv.hpp"

namespace granmps {

namespace {

struct BinSum {
  double u = 0.0, v = 0.0, tau = 0.0, p = 0.0;
  int n = 0;
};

// Averages over fluid particles with |coordinate(across) - at| < l0, binned along `along`.
template <int D>
std::map<long, BinSum> bin_along(const ParticleSet<D>& ps, int across, double at, int along,
                                 double l0) {
  std::map<long, BinSum> bins;
  const auto& x = ps.position();
  const auto& u = ps.velocity();
  const auto& kind = ps.kind();
  const auto& p = ps.pressure();
  const auto& tau = ps.scalar("tau_xy");
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (!is_fluid(kind[i]) || std::abs(x[i][across] - at) >= l0) continue;
    BinSum& b = bins[static_cast<long>(std::floor(x[i][along] / l0))];
    b.u += u[i][0];
    b.v += u[i][1];
    b.tau += tau[i];
    b.p += p[i];
    ++b.n;
  }
  return bins;
}

template <int D>
void write_bins(const std::map<long, BinSum>& bins, const std::filesystem::path& file,
                const char* coordinate, double l0, double L0) {
  CsvWriter csv(file, {fmt::format("{}_m", coordinate), fmt::format("{}_over_L0", coordinate),
                       "u_m_s", "v_m_s", "tau_xy_Pa", "p_Pa", "particles"});
  for (const auto& [k, b] : bins) {
    const double c = (k + 0.5) * l0;
    csv.row({c, c / L0, b.u / b.n, b.v / b.n, b.tau / b.n, b.p / b.n, double(b.n)});
  }
}

}  // namespace

template <int D>
void write_profiles(const ParticleSet<D>& ps, const CaseInfo& info, double time,
                    const std::filesystem::path& run_dir) {
  const double t_star = time / std::sqrt(info.H0 / info.gravity);
  const auto dir = run_dir / "profiles";
  std::filesystem::create_directories(dir);
  for (double xs : info.sections_x)
    write_bins<D>(bin_along(ps, 0, xs, 1, info.spacing),
                  dir / fmt::format("section_x{:.3g}_t{:.3g}.csv", xs / info.L0, t_star), "y",
                  info.spacing, info.L0);
  for (double yl : info.lines_y)
    write_bins<D>(bin_along(ps, 1, yl, 0, info.spacing),
                  dir / fmt::format("line_y{:.3g}_t{:.3g}.csv", yl / info.L0, t_star), "x",
                  info.spacing, info.L0);
}

template <int D>
void write_surface(const ParticleSet<D>& ps, const CaseInfo& info, double,
                   const std::filesystem::path& file) {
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
