// Summary statistics, written once: medians of robust checks, trial metrics and sweep tables.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace elbowcal {

// The median of the non-NaN values (the mean of the middle two for an even count); NaN when
// there are none.
inline double Median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  const double upper = v[h];
  if (v.size() % 2) return upper;
  return 0.5 * (*std::max_element(v.begin(), v.begin() + h) + upper);
}

// the median of five values (Hampel filters' +-2 windows)
inline double Median5(double a, double b, double c, double d, double e) {
  double v[5] = {a, b, c, d, e};
  std::nth_element(v, v + 2, v + 5);
  return v[2];
}

// Mean, standard deviation (the sample one, n - 1), RMS, extremes and median of the non-NaN
// values; NaN throughout (n = 0) when there are none.
struct Summary {
  size_t n = 0;
  double mean = 0, std = 0, rms = 0, min = 0, max = 0, max_abs = 0, median = 0;
};

inline Summary Summarize(const std::vector<double>& values) {
  Summary s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double sum = 0, sum_sq = 0;
  s.min = std::numeric_limits<double>::infinity();
  s.max = -s.min;
  for (double x : values) {
    if (std::isnan(x)) continue;
    ++s.n;
    sum += x;
    sum_sq += x * x;
    s.min = std::min(s.min, x);
    s.max = std::max(s.max, x);
  }
  if (s.n == 0) {
    s.mean = s.std = s.rms = s.min = s.max = s.max_abs = s.median = nan;
    return s;
  }
  s.mean = sum / s.n;
  s.rms = std::sqrt(sum_sq / s.n);
  double ss = 0;  // about the mean, not sum_sq - n mean^2 (cancellation)
  for (double x : values)
    if (!std::isnan(x)) ss += (x - s.mean) * (x - s.mean);
  s.std = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  s.max_abs = std::max(std::abs(s.min), std::abs(s.max));
  s.median = Median(values);
  return s;
}

}  // namespace elbowcal
