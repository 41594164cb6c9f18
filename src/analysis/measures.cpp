#include "analysis/measures.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>
#include <stdexcept>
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

// The surfaces h along a coordinate, from x_lo to x_hi, of `groups` sets of the material
// particles in one pass over them: place(i) gives particle i's set and coordinate, with set -1
// where it does not count (a strip of surface_profile, a strip across a channel's width, a
// cylinder's sector).
template <int D, typename Place>
std::vector<SurfaceProfile> profiles_along(const ParticleSet<D>& ps, double x_lo, double x_hi,
                                           double l0, std::size_t groups, const Place& place) {
  const auto bins = static_cast<std::size_t>(std::max(1.0, std::ceil((x_hi - x_lo) / l0 - 1e-9)));
  std::vector<SurfaceProfile> profiles(groups);
  for (SurfaceProfile& s : profiles) {
    s.x_lo = x_lo;
    s.width = l0;
    s.count.assign(bins, 0);
    s.reach.assign(bins, x_lo);
    s.top.assign(bins, 0.0);
  }
  const auto& x = ps.position();
  const auto& kind = ps.kind();
  const std::size_t n = ps.size(), none = groups * bins;
  // Each material particle's (set, bin) as set * bins + bin, for those inside [x_lo, x_hi) of a
  // set, or none; and its coordinate.
  std::vector<std::size_t> slot(n, none);
  std::vector<double> along(n, 0.0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_fluid(kind[i])) continue;
    const auto [g, a] = place(i);
    const double b = std::floor((a - x_lo) / l0);  // NaN: not counted
    if (g < 0 || !(b >= 0.0)) continue;
    slot[i] = static_cast<std::size_t>(g) * bins + std::min(bins - 1, static_cast<std::size_t>(b));
    along[i] = a;
  }
  std::vector<std::size_t> count(none, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (const std::size_t k = slot[i]; k < none) {
      ++count[k];
      SurfaceProfile& s = profiles[k / bins];
      s.reach[k % bins] = std::max(s.reach[k % bins], along[i] + 0.5 * l0);
    }
  // The heights sorted by slot (a counting sort), then within each slot.
  std::vector<std::size_t> start(none + 1, 0);
  for (std::size_t k = 0; k < none; ++k) start[k + 1] = start[k] + count[k];
  std::vector<double> y(start[none]);
  std::vector<std::size_t> next(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (const std::size_t k = slot[i]; k < none) y[next[k]++] = x[i][1];
  const auto segment = [&](std::size_t k) {
    return std::pair{y.begin() + static_cast<std::ptrdiff_t>(start[k]),
                     y.begin() + static_cast<std::ptrdiff_t>(start[k + 1])};
  };
  for (std::size_t k = 0; k < none; ++k) std::sort(segment(k).first, segment(k).second);
  // What stands is found in the window of the bin and its two neighbours (three spacings wide),
  // so that the disorder of a deposit, which leaves vertical gaps in a bin one spacing wide, does
  // not cut it; the bin's top is its highest particle below that.
  std::vector<double> pair, window;  // the sorted heights of two bins, then of three
  for (std::size_t g = 0; g < groups; ++g) {
    SurfaceProfile& s = profiles[g];
    const std::size_t base = g * bins;
    for (std::size_t b = 0; b < bins; ++b) s.count[b] = static_cast<int>(count[base + b]);
    for (std::size_t b = 0; b < bins; ++b) {
      if (s.count[b] == 0) continue;
      const auto [lo_first, lo_last] = segment(base + (b > 0 ? b - 1 : b));
      const auto [hi_first, hi_last] = segment(base + (b + 1 < bins ? b + 1 : b));
      pair.clear();
      window.clear();
      std::merge(lo_first, b > 0 ? lo_last : lo_first, hi_first, b + 1 < bins ? hi_last : hi_first,
                 std::back_inserter(pair));
      std::merge(pair.begin(), pair.end(), segment(base + b).first, segment(base + b).second,
                 std::back_inserter(window));
      const double standing = standing_height(window.begin(), window.end(), l0);
      const auto [first, last] = segment(base + b);
      const auto below = std::upper_bound(first, last, standing);
      if (below != first) s.top[b] = *(below - 1) + 0.5 * l0;
    }
  }
  return profiles;
}

}  // namespace

template <int D>
SurfaceProfile surface_profile(const ParticleSet<D>& ps, double x_lo, double x_hi, double l0,
                               double z_lo, double z_hi) {
  const auto& x = ps.position();
  return profiles_along(ps, x_lo, x_hi, l0, 1, [&](std::size_t i) {
    if constexpr (D == 3)
      if (x[i][2] < z_lo || x[i][2] >= z_hi) return std::pair{-1, 0.0};
    return std::pair{0, x[i][0]};
  })[0];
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
      double from_axis = info.symmetric ? std::abs(xi) : xi;
      // A cylinder's axis: within twice the radii, so that the quarter's corner holds a few
      // columns of particles rather than one.
      double reach = l0;
      if constexpr (D == 3)
        if (info.cylinder) {
          from_axis = std::hypot(x[i][0] - info.axis_x, x[i][2] - info.axis_z);
          reach = 2.0 * l0;
        }
      if (from_axis >= 0.0 && from_axis < 2.0 * reach) {
        mine.band_y.push_back(x[i][1]);
        if (from_axis < reach) mine.column_y.push_back(x[i][1]);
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
  if (info.cylinder) {
    const RadialSurfaces r = radial_surfaces(ps, info);
    double tip = 0.0, sum = 0.0, sum2 = 0.0;
    for (const SurfaceProfile& sector : r.sectors) {
      const double f = front_position(sector, info.front_thickness, &tip);
      sum += f;
      sum2 += f * f;
      m.tip = std::max(m.tip, tip);
    }
    const auto k = static_cast<double>(r.sectors.size());
    m.front = sum / k;
    m.front_spread = std::sqrt(std::max(sum2 / k - m.front * m.front, 0.0));
  } else if (D == 3 && info.width > 0.0) {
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
  const auto& x = ps.position();
  // Strips one spacing wide from z = 0; the outer ones take what lies beyond the walls' faces.
  const std::vector<SurfaceProfile> strip =
      profiles_along(ps, x_lo, info.domain_x_hi, l0, n, [&](std::size_t i) {
        const double k = D == 3 ? std::floor(x[i][D - 1] / l0) : 0.0;
        const auto last = static_cast<double>(n - 1);
        return std::pair{static_cast<int>(k >= 0.0 ? (k <= last ? k : last) : 0.0), x[i][0]};
      });
  const SurfaceProfile* s = strip.data();
  const SurfaceProfile walls[2] = {strip.front(), strip.back()};
  return {mean_profile(s, s + n), mean_profile(s + (n - 1) / 2, s + n / 2 + 1),
          mean_profile(walls, walls + (n > 1 ? 2 : 1))};
}

template <int D>
RadialSurfaces radial_surfaces(const ParticleSet<D>& ps, const CaseInfo& info) {
  RadialSurfaces r;
  if constexpr (D == 3) {
    const auto& x = ps.position();
    // Sectors at least two spacings wide at r = R0, 2 to 16 over a quarter; each profile from
    // r = R0/2 out, where a sector is at least a spacing wide, so that the empty bins of a sector
    // narrower than a spacing near the axis do not cut its front off.
    const double l0 = info.spacing, R0 = info.L0;
    const int per_quarter =
        std::clamp(static_cast<int>(0.5 * std::numbers::pi * R0 / (2.0 * l0)), 2, 16);
    const int n = info.quarter ? per_quarter : 4 * per_quarter;
    const double span = (info.quarter ? 0.5 : 2.0) * std::numbers::pi / n;  // rad a sector
    const double r_max = std::max(info.domain_x_hi - info.axis_x, info.axis_x - info.domain_x_lo);
    // Each particle's radius and sector, once for all the sectors' profiles.
    const std::size_t count = ps.size();
    std::vector<double> radius(count);
    std::vector<int> sector_of(count);
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < count; ++i) {
      const double dx = x[i][0] - info.axis_x, dz = x[i][2] - info.axis_z;
      double angle = std::atan2(dz, dx);
      if (angle < 0.0) angle += 2.0 * std::numbers::pi;
      // a quarter's particles pushed a little past its planes count in its first or last
      if (info.quarter && angle > std::numbers::pi) angle = 0.0;
      radius[i] = std::hypot(dx, dz);
      sector_of[i] = std::min(n - 1, static_cast<int>(angle / span));
    }
    r.sectors =
        profiles_along(ps, 0.5 * R0, r_max, l0, static_cast<std::size_t>(n), [&](std::size_t i) {
          return std::pair{sector_of[i], radius[i]};
        });
    r.mean = mean_profile(r.sectors.data(), r.sectors.data() + n);
  } else {
    throw std::logic_error("a cylinder is 3D");
  }
  return r;
}

template RadialSurfaces radial_surfaces(const ParticleSet<2>&, const CaseInfo&);
template RadialSurfaces radial_surfaces(const ParticleSet<3>&, const CaseInfo&);
template WidthSurfaces width_surfaces(const ParticleSet<2>&, const CaseInfo&, double);
template WidthSurfaces width_surfaces(const ParticleSet<3>&, const CaseInfo&, double);
template FlowMeasures measure_flow(const ParticleSet<2>&, const CaseInfo&, double);
template FlowMeasures measure_flow(const ParticleSet<3>&, const CaseInfo&, double);

}  // namespace granmps
