#include "analysis/measures.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace granmps {

template <int D>
FlowMeasures measure_flow(const ParticleSet<D>& ps, const CaseInfo& info, double density) {
  FlowMeasures m;
  const double l0 = info.spacing;
  const auto& x = ps.position();
  const auto& u = ps.velocity();
  const auto& kind = ps.kind();
  const std::size_t n = ps.size();
  // Column sites per bin that make a layer one spacing thick (the width in spacings in 3D).
  double sites_per_layer = 1.0;
  if constexpr (D == 3) {
    double zmax = 0.0;
#pragma omp parallel for schedule(static) reduction(max : zmax)
    for (std::size_t i = 0; i < n; ++i)
      if (is_fluid(kind[i])) zmax = std::max(zmax, x[i][2]);
    sites_per_layer = std::max(1.0, std::round(zmax / l0 + 0.5));
  }
  const double x_ref = info.symmetric ? 0.0 : info.domain_x_lo;
  const double x_far = info.domain_x_hi;
  const int nbins = std::max(1, static_cast<int>(std::ceil((x_far - x_ref) / l0)) + 1);
  const auto bins = static_cast<std::size_t>(nbins);
  // One pass under OpenMP, every thread into its own bins and lists, merged in thread order: the
  // counts, reaches, maxima and sorted heights do not depend on the thread count, the kinetic
  // energy's sum on it only in its last digits (a diagnostic, measured every step).
  struct alignas(64) Part {  // a cache line apart: every particle writes ke2 and max_speed
    std::vector<int> count;
    std::vector<double> reach;
    std::vector<double> column_y, band_y;  // heights in the column one spacing wide at the wall
                                           // (or axis), and in the band two spacings wide
    double ke2 = 0.0, max_speed = 0.0;
  };
  std::vector<Part> parts(static_cast<std::size_t>(omp_get_max_threads()));
#pragma omp parallel
  {
    Part& mine = parts[static_cast<std::size_t>(omp_get_thread_num())];
    mine.count.assign(bins, 0);
    mine.reach.assign(bins, x_ref);
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (!is_fluid(kind[i])) continue;
      const double s2 = norm2(u[i]);
      mine.ke2 += s2;
      mine.max_speed = std::max(mine.max_speed, std::sqrt(s2));
      const double xi = x[i][0] - x_ref;
      const double from_axis = info.symmetric ? std::abs(xi) : xi;
      if (from_axis >= 0.0 && from_axis < 2.0 * l0) {
        mine.band_y.push_back(x[i][1]);
        if (from_axis < l0) mine.column_y.push_back(x[i][1]);
      }
      if (xi < 0.0) continue;
      const auto b = static_cast<std::size_t>(std::min(nbins - 1, static_cast<int>(xi / l0)));
      ++mine.count[b];
      mine.reach[b] = std::max(mine.reach[b], x[i][0] + 0.5 * l0);
    }
  }
  std::vector<int> count(bins, 0);
  std::vector<double> reach(bins, x_ref);
  std::vector<double> column_y, band_y;
  double ke2 = 0.0;
  for (const Part& p : parts) {
    if (p.count.empty()) continue;  // a thread of a smaller team
    ke2 += p.ke2;
    m.max_speed = std::max(m.max_speed, p.max_speed);
    for (std::size_t b = 0; b < bins; ++b) {
      count[b] += p.count[b];
      reach[b] = std::max(reach[b], p.reach[b]);
    }
    column_y.insert(column_y.end(), p.column_y.begin(), p.column_y.end());
    band_y.insert(band_y.end(), p.band_y.begin(), p.band_y.end());
  }
  double mass = density;
  for (int k = 0; k < D; ++k) mass *= l0;
  m.kinetic_energy = 0.5 * mass * ke2;
  // The height: the top of the column, counting only the material that stands on the floor: up
  // to the first gap of more than 2 l0 in the band (two particles a row, so that the column's
  // own disorder leaves no such gap), so that a droplet left on the wall above it does not count
  // (as single saltating particles do not count for the front; see measures.hpp).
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
