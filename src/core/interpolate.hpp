// Linear interpolation in a table, for the analysis of time series and profiles.
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

namespace granmps {

// Linear interpolation of y(x) for increasing x; NaN outside [x.front(), x.back()].
inline double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (x.empty() || at < x.front() || at > x.back()) return std::nan("");
  const auto hi = std::lower_bound(x.begin(), x.end(), at);
  const std::size_t j = static_cast<std::size_t>(hi - x.begin());
  if (j == 0) return y[0];
  const double w = (at - x[j - 1]) / (x[j] - x[j - 1]);
  return y[j - 1] + w * (y[j] - y[j - 1]);
}

}  // namespace granmps
