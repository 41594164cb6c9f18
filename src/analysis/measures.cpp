#include "analysis/measures.hpp"

#include <algorithm>
#include <cmath>

namespace granmps {

template <int D>
FlowMeasures measure_flow(const ParticleSet<D>& ps, const CaseInfo& info, double density) {
  FlowMeasures m;
  const double l0 = info.spacing;
  const auto& x = ps.position();
  const auto& u = ps.velocity();
  const auto& kind = ps.kind();
  // Column sites per bin that make a layer one spacing thick (the width in spacings in 3D).
  double sites_per_layer = 1.0;
  if constexpr (D == 3) {
    double zmax = 0.0;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (is_fluid(kind[i])) zmax = std::max(zmax, x[i][2]);
    sites_per_layer = std::max(1.0, std::round(zmax / l0 + 0.5));
  }
  const double x_ref = info.symmetric ? 0.0 : info.domain_x_lo;
  const double x_far = info.domain_x_hi;
  const int nbins = std::max(1, static_cast<int>(std::ceil((x_far - x_ref) / l0)) + 1);
  std::vector<int> count(static_cast<std::size_t>(nbins), 0);
  std::vector<double> reach(static_cast<std::size_t>(nbins), x_ref);
  double ke2 = 0.0;
  // Heights of the particles in the column one spacing wide at the wall (or axis), and in the
  // band two spacings wide around it.
  std::vector<double> column_y, band_y;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (!is_fluid(kind[i])) continue;
    const double s2 = norm2(u[i]);
    ke2 += s2;
    m.max_speed = std::max(m.max_speed, std::sqrt(s2));
    const double xi = x[i][0] - x_ref;
    const double from_axis = info.symmetric ? std::abs(xi) : xi;
    if (from_axis >= 0.0 && from_axis < 2.0 * l0) {
      band_y.push_back(x[i][1]);
      if (from_axis < l0) column_y.push_back(x[i][1]);
    }
    if (xi < 0.0) continue;
    const int b = std::min(nbins - 1, static_cast<int>(xi / l0));
    ++count[static_cast<std::size_t>(b)];
    reach[static_cast<std::size_t>(b)] =
        std::max(reach[static_cast<std::size_t>(b)], x[i][0] + 0.5 * l0);
  }
  double mass = density;
  for (int k = 0; k < D; ++k) mass *= l0;
  m.kinetic_energy = 0.5 * mass * ke2;
  // The height: the top of the column, counting only the material that stands on the floor: up
  // to the first gap of more than 2 l0 in the band (two particles a row, so that the column's
  // own disorder leaves no such gap), so that a droplet left on the wall above it does not count
  // (as single saltating particles do not count for the front, METHOD.md section 5).
  std::sort(band_y.begin(), band_y.end());
  double standing = 0.0;  // from the floor, y = 0
  for (const double y : band_y) {
    if (y - standing > 2.0 * l0) break;
    standing = y;
  }
  m.height = 0.0;
  for (const double y : column_y)
    if (y <= standing) m.height = std::max(m.height, y + 0.5 * l0);
  m.front = x_ref;
  for (int b = 0; b < nbins; ++b) {
    const auto c = static_cast<double>(count[static_cast<std::size_t>(b)]);
    if (c == 0.0) break;  // a gap: what lies beyond is detached
    if (c / sites_per_layer >= 2.0 - 1e-9) m.front = reach[static_cast<std::size_t>(b)];
  }
  return m;
}

template FlowMeasures measure_flow(const ParticleSet<2>&, const CaseInfo&, double);
template FlowMeasures measure_flow(const ParticleSet<3>&, const CaseInfo&, double);

}  // namespace granmps
