#include "estimator/joint_angles.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "common/rotation.h"
#include "common/stats.h"

namespace elbowcal {

SegmentAlignment SegmentAlignment::FromAxes(const Eigen::Vector3d& j1_S1,
                                            const Eigen::Vector3d& j2_S2) {
  // eqs. (11), (12)
  return {ShortestRotation(Eigen::Vector3d::UnitZ(), j1_S1.normalized()),
          ShortestRotation(Eigen::Vector3d::UnitY(), j2_S2.normalized())};
}

Eigen::Quaterniond SegmentAlignment::Relative(const Eigen::Quaterniond& q_E1S1,
                                              const Eigen::Quaterniond& q_E2S2,
                                              double delta_rad) const {
  // eq. (13), with q_E1S2 = Rz(delta) q_E2S2
  return (q_E1S1 * q_S1B1).conjugate() * (Rz(delta_rad) * q_E2S2) * q_S2B2;
}

JointAngles ComputeJointAngles(const Recording& rec,
                               const Eigen::Vector3d& j1,
                               const Eigen::Vector3d& j2,
                               const std::vector<double>& delta,
                               bool use_reference,
                               size_t zero_index) {
  const size_t n = rec.size();
  JointAngles out;
  SegmentAlignment align = SegmentAlignment::FromAxes(j1, j2);
  auto relative = [&](size_t k) { return align.Relative(rec.q_E1S1[k], rec.q_E2S2[k], delta[k]); };
  if (use_reference && zero_index < n && rec.HasReferenceAt(zero_index)) {
    // eqs. (14), (15)
    const EulerZXY e0 = EulerZXYFromQuaternion(relative(zero_index));
    const double alpha_r = rec.ref_fe_deg[zero_index] * kDegToRad;
    const double gamma_r = rec.ref_ps_deg[zero_index] * kDegToRad;
    align.q_S1B1 = align.q_S1B1 * AxisAngle(e0.alpha_rad - alpha_r, Eigen::Vector3d::UnitZ());
    align.q_S2B2 = align.q_S2B2 * AxisAngle(gamma_r - e0.gamma_rad, Eigen::Vector3d::UnitY());
    out.zeroed_from_reference = true;
  }
  out.q_S1B1 = align.q_S1B1;
  out.q_S2B2 = align.q_S2B2;
  out.fe_deg.resize(n);
  out.carrying_deg.resize(n);
  out.ps_deg.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const EulerZXY e = EulerZXYFromQuaternion(relative(k));
    out.fe_deg[k] = e.alpha_rad * kRadToDeg;
    out.carrying_deg[k] = e.beta_rad * kRadToDeg;
    out.ps_deg[k] = e.gamma_rad * kRadToDeg;
  }
  return out;
}

AxisSigns ResolveAxisSigns(const Recording& rec,
                           const Eigen::Vector3d& j1,
                           const Eigen::Vector3d& j2,
                           const std::vector<double>& delta,
                           size_t zero_index) {
  AxisSigns best;
  const size_t n = rec.size();
  constexpr size_t kMaxSignSamples = 2000;
  const bool reference = zero_index < n && rec.HasReferenceAt(zero_index);
  if (reference && n > kMaxSignSamples) {
    // the signs' agreement with the reference does not need every sample: the zero sample and
    // an even spread of the others, as a recording of their own
    std::vector<size_t> indices = {zero_index};
    const size_t stride = (n + kMaxSignSamples - 1) / kMaxSignSamples;
    for (size_t k = 0; k < n; k += stride)
      if (k != zero_index) indices.push_back(k);
    std::vector<double> sub_delta;
    for (size_t k : indices) sub_delta.push_back(delta[k]);
    return ResolveAxisSigns(rec.Select(indices), j1, j2, sub_delta, 0);
  }
  if (reference) {
    // the signs whose zeroed angles agree best with the reference (where it has any)
    double best_err = std::numeric_limits<double>::infinity();
    for (double s1 : {1.0, -1.0}) {
      for (double s2 : {1.0, -1.0}) {
        const JointAngles a = ComputeJointAngles(rec, s1 * j1, s2 * j2, delta, true, zero_index);
        double err = 0, angles = 0;
        size_t count = 0;
        for (size_t k = 0; k < n; ++k) {
          if (!rec.HasReferenceAt(k)) continue;
          const double fe = std::pow(Wrap180(a.fe_deg[k] - rec.ref_fe_deg[k]), 2),
                       ps = std::pow(Wrap180(a.ps_deg[k] - rec.ref_ps_deg[k]), 2);
          err += fe + ps + std::pow(a.carrying_deg[k] - rec.ref_carrying_deg[k], 2);
          angles += fe + ps;
          ++count;
        }
        if (err < best_err) {
          best_err = err;
          best.s1 = s1;
          best.s2 = s2;
          best.reference_rms_deg = std::sqrt(angles / (2.0 * std::max<size_t>(count, 1)));
        }
      }
    }
    best.how = "reference angles";
    return best;
  }

  // anatomy: carrying angle positive fixes the relative sign
  double c = 0;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d u = rec.q_E1S1[k] * j1;
    const Eigen::Vector3d v = Rz(delta[k]) * (rec.q_E2S2[k] * j2);
    c += u.dot(v);
  }
  best.s2 = c >= 0 ? 1.0 : -1.0;
  // the common sign: the hanging-arm rule
  HangingArmVote vote;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Matrix3d R1 = rec.q_E1S1[k].toRotationMatrix();
    vote.Add(R1, R1.transpose() * (Rz(delta[k]) * (rec.q_E2S2[k] * (best.s2 * j2))));
  }
  const int common = vote.CommonSign(j1);
  if (common == 0) {
    best.how = "anatomy: carrying angle positive; common sign undetermined (upper arm not hanging)";
    return best;
  }
  best.s1 *= common;
  best.s2 *= common;
  best.how =
      "anatomy: carrying angle positive; common sign assumes a hanging upper arm (unreliable when "
      "the shoulder is flexed; give reference angles)";
  return best;
}

int HangingArmVote::CommonSign(const Eigen::Vector3d& j1_S1) const {
  const Eigen::Vector3d jj1 = j1_S1.normalized();
  const Eigen::Vector3d y = up_S1 - up_S1.dot(jj1) * jj1;
  if (y.norm() < 0.2 * std::max<double>(1.0, count)) return 0;
  return forearm_S1.dot(y) < 0 ? -1 : 1;
}

double HangingArmVote::Margin(const Eigen::Vector3d& j1_S1) const {
  const Eigen::Vector3d jj1 = j1_S1.normalized();
  const Eigen::Vector3d y = up_S1 - up_S1.dot(jj1) * jj1;
  if (count == 0 || y.norm() == 0) return 0;
  return forearm_S1.dot(y.normalized()) / count;
}

double ExchangedSensorsRms(const Recording& rec,
                           const AxisSigns& signs,
                           const Eigen::Vector3d& j1,
                           const Eigen::Vector3d& j2,
                           const std::vector<double>& delta,
                           size_t zero_index) {
  constexpr double kDisagreeDeg = 5.0;  // below, no check (real data: 3 to 5 deg RMS)
  constexpr double kBetterBy = 3.0;     // the exchanged sensors' RMS this many times smaller
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double rms = signs.reference_rms_deg;
  if (!rec.has_reference || !(rms > kDisagreeDeg)) return nan;
  Recording exchanged = rec;
  std::swap(exchanged.w_S1, exchanged.w_S2);
  std::swap(exchanged.q_E1S1, exchanged.q_E2S2);
  std::swap(exchanged.acc_S1, exchanged.acc_S2);
  std::swap(exchanged.mag_S1, exchanged.mag_S2);
  std::vector<double> minus_delta(delta.size());
  for (size_t k = 0; k < delta.size(); ++k) minus_delta[k] = -delta[k];
  const double other =
      ResolveAxisSigns(exchanged, j2, j1, minus_delta, zero_index).reference_rms_deg;
  return other * kBetterBy < rms ? other : nan;
}

double ReferenceInRadiansRatio(const Recording& rec,
                               const JointAngles& angles,
                               double* angles_std_deg,
                               double* reference_std_deg) {
  constexpr double kMinMotionDeg = 10.0;                  // below, too little motion to tell
  constexpr double kLowRatio = 30.0, kHighRatio = 110.0;  // about kRadToDeg = 57.3
  constexpr size_t kMaxSamples = 2000;                    // spreads need no more
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const size_t n = rec.size();
  if (!rec.has_reference || angles.fe_deg.size() != n || angles.ps_deg.size() != n) return nan;
  // the series over an even spread of the samples with reference angles
  std::vector<double> fe, ps, ref_fe, ref_carrying, ref_ps;
  const size_t stride = (n + kMaxSamples - 1) / kMaxSamples;
  for (size_t k = 0; k < n; k += stride) {
    if (!rec.HasReferenceAt(k)) continue;
    fe.push_back(angles.fe_deg[k]);
    ps.push_back(angles.ps_deg[k]);
    ref_fe.push_back(rec.ref_fe_deg[k]);
    ref_carrying.push_back(rec.ref_carrying_deg[k]);
    ref_ps.push_back(rec.ref_ps_deg[k]);
  }
  if (fe.size() < 2) return nan;
  const Summary sfe = Summarize(fe), sps = Summarize(ps);
  const Summary rfe = Summarize(ref_fe), rps = Summarize(ref_ps);
  const double a = std::hypot(sfe.std, sps.std), r = std::hypot(rfe.std, rps.std);
  if (angles_std_deg) *angles_std_deg = a;
  if (reference_std_deg) *reference_std_deg = r;
  if (!(a > kMinMotionDeg) || !(r > 0)) return nan;
  // and radians stay within +-pi
  for (double max_abs : {rfe.max_abs, rps.max_abs, Summarize(ref_carrying).max_abs})
    if (max_abs > kPi + 1e-6) return nan;
  const double ratio = a / r;
  return ratio >= kLowRatio && ratio <= kHighRatio ? ratio : nan;
}

namespace {

// The spread (RMS about the mean, FE and PS pooled) of the angles' difference from the reference
// `lag` samples later (between samples: the reference interpolated across the wrap), over every
// stride-th sample of [margin, n - margin); infinity on fewer than 10 samples with reference.
double DifferenceSpread(
    const Recording& rec, const JointAngles& angles, double lag, size_t margin, size_t stride) {
  const long whole = static_cast<long>(std::floor(lag));
  const double frac = lag - whole;
  const size_t n = rec.size();
  double sum[2] = {0, 0}, sum2[2] = {0, 0};
  size_t count = 0;
  for (size_t k = margin; k + margin < n; k += stride) {
    const long j = static_cast<long>(k) + whole;
    if (j < 0 || j >= static_cast<long>(n) || !rec.HasReferenceAt(j)) continue;
    double ref[2] = {rec.ref_fe_deg[j], rec.ref_ps_deg[j]};
    if (frac > 0) {
      if (j + 1 >= static_cast<long>(n) || !rec.HasReferenceAt(j + 1)) continue;
      ref[0] += frac * Wrap180(rec.ref_fe_deg[j + 1] - ref[0]);
      ref[1] += frac * Wrap180(rec.ref_ps_deg[j + 1] - ref[1]);
    }
    const double d[2] = {Wrap180(angles.fe_deg[k] - ref[0]), Wrap180(angles.ps_deg[k] - ref[1])};
    for (int a = 0; a < 2; ++a) sum[a] += d[a], sum2[a] += d[a] * d[a];
    ++count;
  }
  if (count < 10) return std::numeric_limits<double>::infinity();
  double var = 0;
  for (int a = 0; a < 2; ++a) var += sum2[a] / count - std::pow(sum[a] / count, 2);
  return std::sqrt(std::max(0.0, var / 2));
}

// The reference angles offset in time against the IMUs' (an optical system's clock): the spread
// of the angles' difference from the reference k samples later (DifferenceSpread), over lags up
// to kMaxLagS on at most kSamples samples of a constant sample period dt, where lag 0's spread
// is above min_spread_deg. lag_s is the best lag where its spread is below a third of lag 0's,
// else 0.
struct ReferenceLag {
  double lag_s = 0;
  double spread_at_zero_deg = 0, spread_at_lag_deg = 0;
};

ReferenceLag FindReferenceLag(const Recording& rec,
                              const JointAngles& angles,
                              double dt,
                              double min_spread_deg) {
  constexpr double kMaxLagS = 2.0;
  constexpr size_t kSamples = 2000, kLags = 200;
  ReferenceLag out;
  const size_t n = rec.size();
  if (dt <= 0 || n < 10 || angles.fe_deg.size() != n || angles.ps_deg.size() != n) return out;
  const long max_lag = std::min<long>(std::lround(kMaxLagS / dt), static_cast<long>(n / 4));
  const long step = std::max(1L, max_lag / static_cast<long>(kLags));
  const size_t stride = std::max<size_t>(1, (n - 2 * max_lag) / kSamples);
  auto spread_at = [&](long lag) { return DifferenceSpread(rec, angles, lag, max_lag, stride); };
  out.spread_at_zero_deg = spread_at(0);
  if (!(out.spread_at_zero_deg > min_spread_deg)) return out;
  long best = 0;
  double best_spread = out.spread_at_zero_deg;
  for (long lag = -max_lag; lag <= max_lag; lag += step) {
    const double v = spread_at(lag);
    if (v < best_spread) best_spread = v, best = lag;
  }
  if (best != 0 && best_spread < out.spread_at_zero_deg / 3) {
    out.lag_s = best * dt;
    out.spread_at_lag_deg = best_spread;
  }
  return out;
}

}  // namespace

ReferenceClock EstimateReferenceClock(const Recording& rec,
                                      const JointAngles& angles,
                                      double dt,
                                      double max_lag_s) {
  constexpr size_t kSamples = 20000;
  ReferenceClock out;
  const size_t n = rec.size();
  if (!rec.has_reference || !(dt > 0) || angles.fe_deg.size() != n || angles.ps_deg.size() != n)
    return out;
  const long max_lag = std::min<long>(std::lround(max_lag_s / dt), static_cast<long>(n / 4));
  if (max_lag < 1) return out;
  const size_t margin = max_lag + 1;
  const size_t stride = std::max<size_t>(1, (n - 2 * margin) / kSamples);
  auto variance_at = [&](double lag) {
    const double s = DifferenceSpread(rec, angles, lag, margin, stride);
    return s * s;
  };
  long best = 0;
  double best_var = variance_at(0);
  if (!std::isfinite(best_var)) return out;
  for (long lag = -max_lag; lag <= max_lag; ++lag) {
    const double v = variance_at(lag);
    if (v < best_var) best_var = v, best = lag;
  }
  // between samples: the vertex of the parabola through the best lag and its neighbours
  double lag = best;
  if (std::abs(best) < max_lag) {
    const double lo = variance_at(best - 1), hi = variance_at(best + 1);
    const double curvature = lo - 2 * best_var + hi;
    if (curvature > 0) lag += std::clamp(0.5 * (lo - hi) / curvature, -0.5, 0.5);
  }
  out.lag_s = lag * dt;
  out.spread_at_zero_deg = std::sqrt(variance_at(0));
  out.spread_at_lag_deg = std::sqrt(variance_at(lag));
  return out;
}

Verdict ExchangedSensorsVerdict(const Recording& rec,
                                const AxisSigns& signs,
                                const Eigen::Vector3d& j1_S1,
                                const Eigen::Vector3d& j2_S2,
                                const std::vector<double>& delta_rad,
                                size_t zero_index) {
  const double exchanged_rms = ExchangedSensorsRms(rec, signs, j1_S1, j2_S2, delta_rad, zero_index);
  if (std::isnan(exchanged_rms)) return {};
  return {Refusal::kExchangedSensors,
          {"exchanged_reference_rms_deg",
           exchanged_rms,
           std::numeric_limits<double>::quiet_NaN(),
           std::numeric_limits<double>::quiet_NaN(),
           Finding::kNone,
           {{"reference_rms_deg", signs.reference_rms_deg}}}};
}

Verdict ReferenceMistakeVerdict(const Recording& rec,
                                const JointAngles& angles,
                                double reference_rms_deg,
                                double dt) {
  constexpr double kFarDeg = 20.0, kLagSpreadDeg = 10.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double angles_std = 0, reference_std = 0;
  const double ratio = ReferenceInRadiansRatio(rec, angles, &angles_std, &reference_std);
  if (!std::isnan(ratio)) {
    return {Refusal::kReferenceMistake,
            {"angles_to_reference_spread",
             ratio,
             nan,
             nan,
             Finding::kReferenceInRadians,
             {{"angles_std_deg", angles_std}, {"reference_std_deg", reference_std}}}};
  }
  if (!rec.has_reference) return {};
  // the lag is looked for where the angles are far from the reference, or where the spread of
  // their difference is beyond kLagSpreadDeg (an online window of 8 s, say, whose disagreement
  // the motion within it keeps below kFarDeg)
  const bool far = reference_rms_deg > kFarDeg;
  const ReferenceLag lag = FindReferenceLag(rec, angles, dt, far ? 0.0 : kLagSpreadDeg);
  if (!far && lag.lag_s == 0) return {};
  double fe = 0, ps = 0;
  size_t count = 0;
  for (size_t k = 0; k < rec.size() && k < angles.fe_deg.size(); ++k) {
    if (!rec.HasReferenceAt(k)) continue;
    fe += std::pow(Wrap180(angles.fe_deg[k] - rec.ref_fe_deg[k]), 2);
    ps += std::pow(Wrap180(angles.ps_deg[k] - rec.ref_ps_deg[k]), 2);
    ++count;
  }
  count = std::max<size_t>(count, 1);
  Verdict v{Refusal::kReferenceMistake,
            {"reference_rms_deg",
             reference_rms_deg,
             kFarDeg,
             nan,
             Finding::kReferenceOtherConvention,
             {{"fe_rms_deg", std::sqrt(fe / count)}, {"ps_rms_deg", std::sqrt(ps / count)}}}};
  if (lag.lag_s != 0) {
    v.detail.finding = Finding::kReferenceOffsetInTime;
    v.detail.numbers.insert(v.detail.numbers.end(),
                            {{"reference_lag_s", lag.lag_s},
                             {"spread_at_zero_deg", lag.spread_at_zero_deg},
                             {"spread_at_lag_deg", lag.spread_at_lag_deg}});
  }
  return v;
}

}  // namespace elbowcal
