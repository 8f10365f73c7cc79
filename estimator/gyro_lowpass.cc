#include "estimator/gyro_lowpass.h"

#include <cmath>
#include <stdexcept>

namespace elbowcal {
namespace {

constexpr double kMaxCutoffToRate = 0.45;  // closer to Nyquist the bilinear filter is all-pass

// y_k = b0 x_k + b1 x_{k-1} + b2 x_{k-2} - a1 y_{k-1} - a2 y_{k-2}
struct Biquad {
  double b0, b1, b2, a1, a2;
};

// second-order Butterworth low-pass by the bilinear transform with prewarping
Biquad ButterworthLowpass(double cutoff_hz, double rate_hz) {
  const double k = std::tan(M_PI * cutoff_hz / rate_hz);
  const double q = 1.0 / std::sqrt(2.0);
  const double n = 1.0 / (1.0 + k / q + k * k);
  return {k * k * n, 2 * k * k * n, k * k * n, 2 * (k * k - 1) * n, (1 - k / q + k * k) * n};
}

// one pass over x[begin, end) in the direction step (+1 or -1), started at rest at its first value
void Pass(const Biquad& f, std::vector<Eigen::Vector3d>* x, long begin, long end, int step) {
  const long first = step > 0 ? begin : end - 1, stop = step > 0 ? end : begin - 1;
  Eigen::Vector3d x1 = (*x)[first], x2 = x1, y1 = x1, y2 = x1;
  for (long k = first; k != stop; k += step) {
    const Eigen::Vector3d xk = (*x)[k];
    const Eigen::Vector3d yk = f.b0 * xk + f.b1 * x1 + f.b2 * x2 - f.a1 * y1 - f.a2 * y2;
    x2 = x1;
    x1 = xk;
    y2 = y1;
    y1 = yk;
    (*x)[k] = yk;
  }
}

}  // namespace

void LowPassGyros(double cutoff_hz, Recording* rec) {
  if (!(cutoff_hz > 0) || !std::isfinite(cutoff_hz))
    throw std::invalid_argument("gyro low-pass cut-off must be positive and finite [Hz]");
  const double rate_hz = rec->rate_hz();
  if (rec->size() < 3 || !(cutoff_hz < kMaxCutoffToRate * rate_hz)) return;
  const Biquad f = ButterworthLowpass(cutoff_hz, rate_hz);
  // the stretches between long gaps, each filtered on its own
  std::vector<long> bounds = {0};
  for (const TimeGap& g : rec->TimeGaps())
    if (g.is_long()) bounds.push_back(static_cast<long>(g.sample));
  bounds.push_back(static_cast<long>(rec->size()));
  for (size_t s = 0; s + 1 < bounds.size(); ++s) {
    for (std::vector<Eigen::Vector3d>* w : {&rec->w_S1, &rec->w_S2}) {
      Pass(f, w, bounds[s], bounds[s + 1], +1);
      Pass(f, w, bounds[s], bounds[s + 1], -1);
    }
  }
}

std::vector<double> LowpassCandidatesHz(const std::vector<double>& grid_hz, double rate_hz) {
  std::vector<double> out;
  for (double hz : grid_hz)
    if (hz < kMaxCutoffToRate * rate_hz) out.push_back(hz);
  return out;
}

}  // namespace elbowcal
