#include "analysis/measures.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <vector>

namespace granmps {

namespace {

// The highest of the sorted heights [first, last) reached from the floor (y = 0) in steps of at
// most 2 l0, or 0: what stands on the floor, without a particle or drop above a gap.
template <typename It>
double standing_height(It first, It last, double l0) {
  double standing = 0.0;
  for (auto it = first; it != last && *it - standing <= 2.0 * l0; ++it) standing = *it;
  return standing;
}

// The mean of the profiles [first, last) (all over the same bins): counts added, reach the
// furthest, tops averaged.
SurfaceProfile mean_profile(const SurfaceProfile* first, const SurfaceProfile* last) {
  SurfaceProfile mean = *first;
  for (const SurfaceProfile* s = first + 1; s != last; ++s)
    for (std::size_t b = 0; b < mean.top.size(); ++b) {
      mean.count[b] += s->count[b];
      mean.reach[b] = std::max(mean.reach[b], s->reach[b]);
      mean.top[b] += s->top[b];
    }
  for (double& top : mean.top) top /= static_cast<double>(last - first);
  return mean;
}

}  // namespace

template <int D>
SurfaceProfile surface_profile(const ParticleSet<D>& ps, double x_lo, double x_hi, double l0,
                               double z_lo, double z_hi) {
  SurfaceProfile s;
  s.x_lo = x_lo;
  s.width = l0;
  const auto bins = static_cast<std::size_t>(std::max(1.0, std::ceil((x_hi - x_lo) / l0 - 1e-9)));
  s.count.assign(bins, 0);
  s.reach.assign(bins, x_lo);
  s.top.assign(bins, 0.0);
  const auto& x = ps.position();
  const auto& kind = ps.kind();
  const std::size_t n = ps.size();
  // The bin of each material particle inside [x_lo, x_hi), or bins (none).
  const auto bin_of = [&](std::size_t i) {
    if (!is_fluid(kind[i])) return bins;
    if constexpr (D == 3)
      if (x[i][2] < z_lo || x[i][2] >= z_hi) return bins;
    const double b = std::floor((x[i][0] - x_lo) / l0);
    return b < 0.0 ? bins : std::min(bins - 1, static_cast<std::size_t>(b));
  };
  for (std::size_t i = 0; i < n; ++i)
    if (const std::size_t b = bin_of(i); b < bins) {
      ++s.count[b];
      s.reach[b] = std::max(s.reach[b], x[i][0] + 0.5 * l0);
    }
  // The heights sorted by bin (a counting sort), then within each bin.
  std::vector<std::size_t> start(bins + 1, 0);
  for (std::size_t b = 0; b < bins; ++b) start[b + 1] = start[b] + s.count[b];
  std::vector<double> y(start[bins]);
  std::vector<std::size_t> next(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (const std::size_t b = bin_of(i); b < bins) y[next[b]++] = x[i][1];
  const auto segment = [&](std::size_t b) {
    return std::pair{y.begin() + static_cast<std::ptrdiff_t>(start[b]),
                     y.begin() + static_cast<std::ptrdiff_t>(start[b + 1])};
  };
  for (std::size_t b = 0; b < bins; ++b) std::sort(segment(b).first, segment(b).second);
  // What stands is found in the window of the bin and its two neighbours (three spacings wide),
  // so that the disorder of a deposit, which leaves vertical gaps in a bin one spacing wide, does
  // not cut it; the bin's top is its highest particle below that.
  std::vector<double> pair, window;  // the sorted heights of two bins, then of three
  for (std::size_t b = 0; b < bins; ++b) {
    if (s.count[b] == 0) continue;
    const auto [lo_first, lo_last] = segment(b > 0 ? b - 1 : b);
    const auto [hi_first, hi_last] = segment(b + 1 < bins ? b + 1 : b);
    pair.clear();
    window.clear();
    std::merge(lo_first, b > 0 ? lo_last : lo_first, hi_first, b + 1 < bins ? hi_last : hi_first,
               std::back_inserter(pair));
    std::merge(pair.begin(), pair.end(), segment(b).first, segment(b).second,
               std::back_inserter(window));
    const double standing = standing_height(window.begin(), window.end(), l0);
    const auto [first, last] = segment(b);
    const auto below = std::upper_bound(first, last, standing);
    if (below != first) s.top[b] = *(below - 1) + 0.5 * l0;
  }
  return s;
}

double front_position(const SurfaceProfile& s, double h_f, double* tip) {
  // The bins reached from the first across gaps of at most one empty bin (the disorder of a thin
  // layer leaves such gaps; a wider one detaches what lies beyond).
  std::size_t n = 0;
  for (std::size_t b = 0; b < s.count.size(); ++b) {
    if (s.count[b] > 0) {
      n = b + 1;
    } else if (b + 1 > n + 1) {
      break;
    }
  }
  if (n == 0) {
    *tip = s.x_lo;
    return s.x_lo;
  }
  *tip = s.reach[n - 1];
  double front = s.x_lo;
  for (std::size_t b = 0; b < n; ++b) {
    const double xa = s.centre(b), ha = s.top[b];
    const double xb = b + 1 < n ? s.centre(b + 1) : *tip, hb = b + 1 < n ? s.top[b + 1] : 0.0;
    if (ha < h_f) continue;
    front = hb >= h_f ? xb : xa + (ha - h_f) / (ha - hb) * (xb - xa);
  }
  return front;
}

template <int D>
FlowMeasures measure_flow(const ParticleSet<D>& ps, const CaseInfo& info, double density) {
  FlowMeasures m;
  const double l0 = info.spacing;
  const auto& x = ps.position();
  const auto& u = ps.velocity();
  const auto& kind = ps.kind();
  const std::size_t n = ps.size();
  const double x_ref = info.symmetric ? 0.0 : info.domain_x_lo;
  // One pass under OpenMP, every thread into its own lists, merged in thread order: the maxima
  // and sorted heights do not depend on the thread count, the kinetic energy's sum on it only in
  // its last digits (a diagnostic, measured every step).
  struct alignas(64) Part {  // a cache line apart: every particle writes ke2 and max_speed
    bool used = false;
    std::vector<double> column_y, band_y;  // heights in the column one spacing wide at the wall
                                           // (or axis), and in the band two spacings wide
    double ke2 = 0.0, max_speed = 0.0;
  };
  std::vector<Part> parts(static_cast<std::size_t>(omp_get_max_threads()));
#pragma omp parallel
  {
    Part& mine = parts[static_cast<std::size_t>(omp_get_thread_num())];
    mine.used = true;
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
    }
  }
  std::vector<double> column_y, band_y;
  double ke2 = 0.0;
  for (const Part& p : parts) {
    if (!p.used) continue;  // a thread of a smaller team
    ke2 += p.ke2;
    m.max_speed = std::max(m.max_speed, p.max_speed);
    column_y.insert(column_y.end(), p.column_y.begin(), p.column_y.end());
    band_y.insert(band_y.end(), p.band_y.begin(), p.band_y.end());
  }
  double mass = density;
  for (int k = 0; k < D; ++k) mass *= l0;
  m.kinetic_energy = 0.5 * mass * ke2;
  // The height: the top of the column, counting only the material that stands on the floor: up
  // to the first gap of more than 2 l0 in the band (two particles a row, so that the column's
  // own disorder leaves no such gap), so that a droplet left on the wall above it does not count
  // (as saltating particles do not count for the surface; see measures.hpp).
  std::sort(band_y.begin(), band_y.end());
  const double standing = standing_height(band_y.begin(), band_y.end(), l0);
  m.height = 0.0;
  for (const double y : column_y)
    if (y <= standing) m.height = std::max(m.height, y + 0.5 * l0);
  if (D == 3 && info.width > 0.0) {
    const WidthSurfaces w = width_surfaces(ps, info, x_ref);
    double tip = 0.0;
    m.front = front_position(w.mean, info.front_thickness, &m.tip);
    m.front_mid = front_position(w.mid, info.front_thickness, &tip);
    m.front_wall = front_position(w.wall, info.front_thickness, &tip);
    const auto first_top = [](const SurfaceProfile& s) { return s.top.empty() ? 0.0 : s.top[0]; };
    m.height = first_top(w.mean);
    m.height_mid = first_top(w.mid);
    m.height_wall = first_top(w.wall);
  } else {
    m.front = front_position(surface_profile(ps, x_ref, info.domain_x_hi, l0), info.front_thickness,
                             &m.tip);
  }
  return m;
}

template SurfaceProfile surface_profile(const ParticleSet<2>&, double, double, double, double,
                                        double);
template SurfaceProfile surface_profile(const ParticleSet<3>&, double, double, double, double,
                                        double);
template <int D>
WidthSurfaces width_surfaces(const ParticleSet<D>& ps, const CaseInfo& info, double x_lo) {
  const double l0 = info.spacing;
  const auto n = static_cast<std::size_t>(std::max(1L, std::lround(info.width / l0)));
  std::vector<SurfaceProfile> strip;
  for (std::size_t k = 0; k < n; ++k)  // the outer strips take what lies beyond the walls' faces
    strip.push_back(surface_profile(ps, x_lo, info.domain_x_hi, l0,
                                    k == 0 ? -1e300 : double(k) * l0,
                                    k + 1 == n ? 1e300 : double(k + 1) * l0));
  const SurfaceProfile* s = strip.data();
  const SurfaceProfile walls[2] = {strip.front(), strip.back()};
  return {mean_profile(s, s + n), mean_profile(s + (n - 1) / 2, s + n / 2 + 1),
          mean_profile(walls, walls + (n > 1 ? 2 : 1))};
}

template WidthSurfaces width_surfaces(const ParticleSet<2>&, const CaseInfo&, double);
template WidthSurfaces width_surfaces(const ParticleSet<3>&, const CaseInfo&, double);
template FlowMeasures measure_flow(const ParticleSet<2>&, const CaseInfo&, double);
template FlowMeasures measure_flow(const ParticleSet<3>&, const CaseInfo&, double);

}  // namespace granmps
