// libFuzzer target: the online calibrator's Push. The input is a stream of 32-byte samples: the
// time step, a byte of flags (a value NaN, infinite or huge, a quaternion not unit, reference
// angles), the reference angles, both gyros and both orientations (rotation vectors) as 16-bit
// integers scaled to their ranges; fuzz/corpus/online/ holds a simulated arm that gets ready.
// Every Push either takes the sample or throws std::invalid_argument naming it; a ready estimate
// has finite angles and unit axes, whatever came before.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "common/rotation.h"
#include "estimator/online.h"

namespace {

double Special(uint8_t code, double value) {
  switch (code % 8) {
    case 1:
      return std::numeric_limits<double>::quiet_NaN();
    case 2:
      return std::numeric_limits<double>::infinity();
    case 3:
      return 1e308;
    default:
      return value;
  }
}

// the unit quaternion of a rotation vector
Eigen::Quaterniond Orientation(const Eigen::Vector3d& v) {
  return elbowcal::AxisAngle(v.norm(), v);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace elbowcal;
  constexpr size_t kSample = 32;
  OnlineParams params;
  params.window_s = 2.0;  // refits within a short input
  params.update_s = 0.2;
  params.max_rate_hz = 200;
  params.calibration.min_duration_s = 1.0;
  // one low-pass cut-off (the path taken, at a sixth of the grid's cost) and at most 250 samples:
  // sparse samples refit at nearly every push, which under the sanitizers took 17 s for 400
  params.lowpass_grid_hz = {4.0};
  constexpr size_t kMaxSamples = 250;
  OnlineCalibrator cal(params);
  double t = 0;
  for (size_t at = 0; at + kSample <= std::min(size, kMaxSamples * kSample); at += kSample) {
    const uint8_t* b = data + at;
    // little-endian 16-bit integers from byte 4 on: gyros [1e-3 rad/s], rotation vectors
    auto scaled = [&](int k, double scale) {
      return static_cast<int16_t>(b[4 + 2 * k] | b[5 + 2 * k] << 8) * scale;
    };
    const uint8_t flags = b[1];
    OnlineSample s;
    t += b[0] * 1e-3;  // 0 repeats the previous time: refused
    s.t_s = flags & 0x80 ? Special(b[2], t) : t;
    s.w_S1 = {scaled(0, 1e-3), scaled(1, 1e-3), scaled(2, 1e-3)};
    s.w_S2 = {scaled(3, 1e-3), scaled(4, 1e-3), Special(flags, scaled(5, 1e-3))};
    constexpr double kAngle = M_PI / 32767;
    s.q_E1S1 = Orientation({scaled(6, kAngle), scaled(7, kAngle), scaled(8, kAngle)});
    s.q_E2S2 = Orientation({scaled(9, kAngle), scaled(10, kAngle), scaled(11, kAngle)});
    if (flags & 0x40) s.q_E2S2.coeffs() *= 1.5;
    if (flags & 0x20) {
      s.has_reference = true;
      s.ref_fe_deg = Special(b[3] >> 5, static_cast<int8_t>(b[2]));
      s.ref_carrying_deg = 10;
      s.ref_ps_deg = static_cast<int8_t>(b[3]);
    }
    OnlineEstimate e;
    try {
      e = cal.Push(s);
    } catch (const std::invalid_argument&) {
      continue;
    }
    if (!e.ready) continue;
    if (!std::isfinite(e.fe_deg) || !std::isfinite(e.carrying_deg) || !std::isfinite(e.ps_deg) ||
        !std::isfinite(e.delta_rad))
      __builtin_trap();
    if (std::abs(e.j1_S1.norm() - 1) > 1e-6 || std::abs(e.j2_S2.norm() - 1) > 1e-6)
      __builtin_trap();
  }
  return 0;
}
