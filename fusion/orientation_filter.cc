#include "fusion/orientation_filter.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "common/rotation.h"

namespace elbowcal::fusion {
namespace {

constexpr double kDeg = kDegToRad;

// Exp of a rotation vector
Eigen::Quaterniond Exp(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12)
    return Eigen::Quaterniond(1, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  const Eigen::Vector3d u = v / angle;
  const double s = std::sin(0.5 * angle);
  return Eigen::Quaterniond(std::cos(0.5 * angle), s * u.x(), s * u.y(), s * u.z());
}

}  // namespace

void FilterParams::Validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("fusion.") + name + " must be positive, got " +
                                  std::to_string(v));
  };
  auto non_negative = [](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("fusion.") + name + " must not be negative, got " +
                                  std::to_string(v));
  };
  positive(tau_acc_s, "tau_acc_s");
  positive(tau_mag_s, "tau_mag_s");
  positive(bias_sigma_init_deg_s, "bias_sigma_init_deg_s");
  positive(bias_forgetting_time_s, "bias_forgetting_time_s");
  positive(bias_clip_deg_s, "bias_clip_deg_s");
  positive(bias_sigma_motion_deg_s, "bias_sigma_motion_deg_s");
  positive(bias_sigma_rest_deg_s, "bias_sigma_rest_deg_s");
  non_negative(rest_min_time_s, "rest_min_time_s");
  positive(rest_filter_tau_s, "rest_filter_tau_s");
  positive(rest_gyr_threshold_deg_s, "rest_gyr_threshold_deg_s");
  positive(rest_acc_threshold_m_s2, "rest_acc_threshold_m_s2");
  positive(mag_norm_threshold, "mag_norm_threshold");
  positive(mag_dip_threshold_deg, "mag_dip_threshold_deg");
  positive(mag_ref_tau_s, "mag_ref_tau_s");
  non_negative(mag_new_time_s, "mag_new_time_s");
  non_negative(mag_new_first_time_s, "mag_new_first_time_s");
  non_negative(mag_new_min_gyr_deg_s, "mag_new_min_gyr_deg_s");
  non_negative(mag_min_undisturbed_time_s, "mag_min_undisturbed_time_s");
  non_negative(mag_max_rejection_time_s, "mag_max_rejection_time_s");
  if (!(mag_rejection_factor >= 1))
    throw std::invalid_argument("fusion.mag_rejection_factor must be at least 1, got " +
                                std::to_string(mag_rejection_factor));
}

FilterCoefficients::FilterCoefficients(const FilterParams& p, double dt) : dt_s(dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("fusion: the sample time must be positive, got " +
                                std::to_string(dt));
  p.Validate();
  // second-order Butterworth low-pass by the bilinear transform (cut-off prewarped); the cut-off
  // sqrt(2) / (2 pi tau) gives a step response that settles in about tau
  const double fc = std::sqrt(2.0) / (2 * kPi * p.tau_acc_s);
  const double k = std::tan(kPi * std::min(fc * dt, 0.49));
  const double norm = 1.0 / (1.0 + std::sqrt(2.0) * k + k * k);
  acc_b = {k * k * norm, 2 * k * k * norm, k * k * norm};
  acc_a = {2 * (k * k - 1) * norm, (1 - std::sqrt(2.0) * k + k * k) * norm};
  acc_init_samples = std::max(1.0, std::round(p.tau_acc_s / dt));
  k_rest = 1 - std::exp(-dt / p.rest_filter_tau_s);
  k_mag = 1 - std::exp(-dt / p.tau_mag_s);
  k_mag_ref = 1 - std::exp(-dt / p.mag_ref_tau_s);
  const double s0 = p.bias_sigma_init_deg_s * kDeg;
  bias_p0 = s0 * s0;
  bias_q = bias_p0 * dt / p.bias_forgetting_time_s;
  // measurements that are correlated over a time constant: one independent measurement of the
  // given std per time constant, spread over its samples
  const double sm = p.bias_sigma_motion_deg_s * kDeg, sr = p.bias_sigma_rest_deg_s * kDeg;
  bias_r_motion = sm * sm * std::max(1.0, p.tau_acc_s / dt);
  bias_r_rest = sr * sr * std::max(1.0, p.rest_filter_tau_s / dt);
  bias_clip = p.bias_clip_deg_s * kDeg;
}

OrientationFilter::OrientationFilter(double sample_time_s, const FilterParams& params)
    : params_(params), coeffs_(params, sample_time_s) {}

Eigen::Quaterniond OrientationFilter::quat6d() const {
  return (state_.q_E6I * state_.q_IS).normalized();
}

Eigen::Quaterniond OrientationFilter::quat9d() const {
  const double h = 0.5 * state_.delta_mag_rad;
  return (Eigen::Quaterniond(std::cos(h), 0, 0, std::sin(h)) * quat6d()).normalized();
}

Eigen::Vector3d OrientationFilter::bias_sigma_rad_s() const {
  const Eigen::Matrix3d P = state_.bias_P.isZero()
                                ? Eigen::Matrix3d(coeffs_.bias_p0 * Eigen::Matrix3d::Identity())
                                : state_.bias_P;
  return P.diagonal().cwiseMax(0).cwiseSqrt();
}

void OrientationFilter::Update(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc) {
  UpdateGyr(gyr);
  UpdateAcc(gyr, acc);
}

void OrientationFilter::Update(const Eigen::Vector3d& gyr,
                               const Eigen::Vector3d& acc,
                               const Eigen::Vector3d& mag) {
  Update(gyr, acc);
  UpdateMag(gyr, mag);
}

void OrientationFilter::UpdateGyr(const Eigen::Vector3d& gyr) {
  FilterState& s = state_;
  if (s.bias_P.isZero()) s.bias_P = coeffs_.bias_p0 * Eigen::Matrix3d::Identity();
  // strapdown integration of the bias-corrected rate
  s.q_IS = (s.q_IS * Exp((gyr - s.bias_rad_s) * coeffs_.dt_s)).normalized();
}

void OrientationFilter::UpdateAcc(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc) {
  FilterState& s = state_;
  const FilterCoefficients& c = coeffs_;

  // rest detection on the raw signals, in sensor coordinates
  if (s.acc_samples == 0) {
    s.rest_gyr_lp = gyr;
    s.rest_acc_lp = acc;
  }
  s.rest_gyr_lp += c.k_rest * (gyr - s.rest_gyr_lp);
  s.rest_acc_lp += c.k_rest * (acc - s.rest_acc_lp);
  const bool still =
      (gyr - s.rest_gyr_lp).norm() < params_.rest_gyr_threshold_deg_s * kDeg &&
      (acc - s.rest_acc_lp).norm() < params_.rest_acc_threshold_m_s2 &&
      s.rest_gyr_lp.cwiseAbs().maxCoeff() < c.bias_clip + params_.rest_gyr_threshold_deg_s * kDeg;
  s.rest_time_s = still ? s.rest_time_s + c.dt_s : 0.0;
  s.rest = still && s.rest_time_s >= params_.rest_min_time_s;

  // accelerometer into I, low-passed there: the running mean until tau_acc_s has passed (a
  // filter started from one sample would carry that sample's acceleration for a long time)
  const Eigen::Vector3d a_I = s.q_IS * acc;
  s.acc_samples += 1;
  if (!s.acc_initialized) {
    s.acc_lp_I += (a_I - s.acc_lp_I) / s.acc_samples;
    if (s.acc_samples >= c.acc_init_samples) {
      // the filter's steady state for the mean (direct form II transposed)
      s.acc_filter[0] = (1 - c.acc_b[0]) * s.acc_lp_I;
      s.acc_filter[1] = (c.acc_b[2] - c.acc_a[1]) * s.acc_lp_I;
      s.acc_initialized = true;
    }
  } else {
    const Eigen::Vector3d y = c.acc_b[0] * a_I + s.acc_filter[0];
    s.acc_filter[0] = c.acc_b[1] * a_I - c.acc_a[0] * y + s.acc_filter[1];
    s.acc_filter[1] = c.acc_b[2] * a_I - c.acc_a[1] * y;
    s.acc_lp_I = y;
  }

  // inclination correction: turn the low-passed vertical onto earth z, about a horizontal axis
  const Eigen::Vector3d v = s.q_E6I * s.acc_lp_I;
  const double vn = v.norm();
  s.last_correction_rate_E.setZero();
  if (vn > 1e-9) {
    const Eigen::Vector3d u = v / vn;
    const Eigen::Vector3d axis(u.y(), -u.x(), 0.0);  // u x e_z
    const double sin_a = axis.norm();
    const double angle = std::atan2(sin_a, u.z());
    if (sin_a > 1e-15) {
      const Eigen::Vector3d rotvec = axis / sin_a * angle;
      s.q_E6I = (Exp(rotvec) * s.q_E6I).normalized();
      s.last_correction_rate_E = rotvec.head<2>() / c.dt_s;
    }
  }

  // gyro bias: Kalman filter on b
  s.bias_P += c.bias_q * Eigen::Matrix3d::Identity();
  if (s.rest && params_.rest_bias_estimation) {
    // z = w_lp, H = I
    const Eigen::Matrix3d S = s.bias_P + c.bias_r_rest * Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d K = s.bias_P * S.inverse();
    s.bias_rad_s += K * (s.rest_gyr_lp - s.bias_rad_s);
    s.bias_P = (Eigen::Matrix3d::Identity() - K) * s.bias_P;
  } else if (!s.rest && s.acc_initialized && params_.motion_bias_estimation) {
    // z = omega_c = H r, H = -[R_E6S]_xy, r the residual bias
    const Eigen::Matrix3d R_E6S = quat6d().toRotationMatrix();
    const Eigen::Matrix<double, 2, 3> H = -R_E6S.topRows<2>();
    const Eigen::Matrix2d S =
        H * s.bias_P * H.transpose() + c.bias_r_motion * Eigen::Matrix2d::Identity();
    const Eigen::Matrix<double, 3, 2> K = s.bias_P * H.transpose() * S.inverse();
    s.bias_rad_s += K * s.last_correction_rate_E;
    s.bias_P = (Eigen::Matrix3d::Identity() - K * H) * s.bias_P;
  }
  s.bias_P = 0.5 * (s.bias_P + s.bias_P.transpose());
  s.bias_rad_s = s.bias_rad_s.cwiseMax(-c.bias_clip).cwiseMin(c.bias_clip);
}

void OrientationFilter::UpdateMag(const Eigen::Vector3d& gyr, const Eigen::Vector3d& mag) {
  FilterState& s = state_;
  const FilterCoefficients& c = coeffs_;
  const FilterParams& p = params_;
  // the field's heading needs a settled inclination (the dip turns tilt errors into heading)
  if (!s.acc_initialized) return;

  // the field in the 6D earth frame: its norm, dip and heading
  const Eigen::Vector3d m = quat6d() * mag;
  const double norm = m.norm();
  if (!(norm > 0) || !std::isfinite(norm)) return;
  const double dip = std::asin(std::clamp(-m.z() / norm, -1.0, 1.0));
  if (!s.mag_ref_valid) {
    s.mag_ref_valid = true;
    s.mag_ref_norm = s.mag_cand_norm = norm;
    s.mag_ref_dip_rad = s.mag_cand_dip_rad = dip;
  }
  auto differs = [&](double ref_norm, double ref_dip) {
    return std::abs(norm - ref_norm) > p.mag_norm_threshold * ref_norm ||
           std::abs(dip - ref_dip) > p.mag_dip_threshold_deg * kDeg;
  };

  // disturbance detection against the reference, and a candidate for a new reference
  bool disturbed = p.mag_disturbance_rejection && differs(s.mag_ref_norm, s.mag_ref_dip_rad);
  if (!disturbed) {
    s.mag_undisturbed_time_s += c.dt_s;
    s.mag_rejection_time_s = 0;
    s.mag_ref_norm += c.k_mag_ref * (norm - s.mag_ref_norm);
    s.mag_ref_dip_rad += c.k_mag_ref * (dip - s.mag_ref_dip_rad);
    s.mag_cand_norm = norm, s.mag_cand_dip_rad = dip, s.mag_cand_time_s = 0;
  } else {
    s.mag_undisturbed_time_s = 0;
    s.mag_rejection_time_s += c.dt_s;
    if (!differs(s.mag_cand_norm, s.mag_cand_dip_rad)) {
      s.mag_cand_norm += c.k_mag_ref * (norm - s.mag_cand_norm);
      s.mag_cand_dip_rad += c.k_mag_ref * (dip - s.mag_cand_dip_rad);
      // a field that stays the same while the sensor turns is the room's, not a passing object
      if (gyr.norm() > p.mag_new_min_gyr_deg_s * kDeg) s.mag_cand_time_s += c.dt_s;
    } else {
      s.mag_cand_norm = norm, s.mag_cand_dip_rad = dip, s.mag_cand_time_s = 0;
    }
    if (s.mag_cand_time_s >= (s.mag_corrected ? p.mag_new_time_s : p.mag_new_first_time_s)) {
      s.mag_ref_norm = s.mag_cand_norm;
      s.mag_ref_dip_rad = s.mag_cand_dip_rad;
      s.mag_cand_time_s = 0;
      s.mag_rejection_time_s = 0;
      s.mag_undisturbed_time_s = p.mag_min_undisturbed_time_s;
      disturbed = false;
    }
  }
  s.mag_disturbed = disturbed;

  // heading correction: the horizontal field towards earth x
  double gain = c.k_mag;
  if (disturbed) {
    if (s.mag_rejection_time_s <= p.mag_max_rejection_time_s) return;
    gain = std::min(1.0, c.k_mag * p.mag_rejection_factor);
  } else if (s.mag_undisturbed_time_s < p.mag_min_undisturbed_time_s) {
    return;
  }
  if (m.head<2>().norm() < 0.05 * norm) return;  // near a magnetic pole: no heading
  const double heading = std::atan2(m.y(), m.x());
  if (!s.mag_corrected) {
    s.delta_mag_rad = WrapPi(-heading);
    s.mag_corrected = true;
    s.mag_corrections = 1;
    return;
  }
  // the first corrections average the headings seen (a running mean until tau_mag_s)
  s.mag_corrections += 1;
  gain = std::max(gain, 1.0 / s.mag_corrections);
  s.delta_mag_rad = WrapPi(s.delta_mag_rad + gain * WrapPi(-heading - s.delta_mag_rad));
}

void OrientationFilter::StartFrom(const OrientationFilter& backward) {
  const FilterState& b = backward.state_;
  // the backward filter's state carries over (rest and magnetometer state, bias covariance,
  // counts); what the time reversal and the new frame change is set below
  FilterState s = b;
  // the backward filter's orientation at this filter's first sample; with I = E6 at the start
  s.q_IS = b.mag_corrected ? backward.quat9d() : backward.quat6d();
  s.q_E6I = Eigen::Quaterniond::Identity();
  s.delta_mag_rad = 0;
  // time reversed: the gyro was negated, so was its bias and its low-pass
  s.bias_rad_s = -b.bias_rad_s;
  s.rest_gyr_lp = -b.rest_gyr_lp;
  // the low-pass settled on the vertical (direct form II transposed steady state)
  const Eigen::Vector3d v(0, 0, b.acc_lp_I.norm());
  s.acc_lp_I = v;
  s.acc_filter[0] = (1 - coeffs_.acc_b[0]) * v;
  s.acc_filter[1] = (coeffs_.acc_b[2] - coeffs_.acc_a[1]) * v;
  s.acc_samples = std::max(1.0, b.acc_samples);
  s.last_correction_rate_E.setZero();
  state_ = s;
}

namespace {

using SampleSpan = std::pair<size_t, size_t>;  // first and last sample, both in it

// The forward pass (FuseOffline's first paragraph); `forward` ends in its last state.
std::vector<Eigen::Quaterniond> ForwardPass(const std::vector<Eigen::Vector3d>& gyr,
                                            const std::vector<Eigen::Vector3d>& acc,
                                            const std::vector<Eigen::Vector3d>* mag,
                                            double warm_start_s,
                                            OrientationFilter* forward) {
  const size_t n = gyr.size();
  const double dt = forward->coefficients().dt_s;
  // backward over the first warm_start_s, ending on the first sample
  const size_t m =
      std::min(n - 1, static_cast<size_t>(std::lround(std::max(0.0, warm_start_s / dt))));
  if (m > 0) {
    OrientationFilter backward(dt, forward->params());
    for (size_t i = m + 1; i-- > 0;) {
      if (mag)
        backward.Update(-gyr[i], acc[i], (*mag)[i]);
      else
        backward.Update(-gyr[i], acc[i]);
    }
    forward->StartFrom(backward);
  }
  std::vector<Eigen::Quaterniond> q(n);
  // the warm-started state is the first sample's: the forward pass integrates from there on
  size_t first = 0;
  if (m > 0) q[first++] = mag ? forward->quat9d() : forward->quat6d();
  for (size_t k = first; k < n; ++k) {
    if (mag) {
      forward->Update(gyr[k], acc[k], (*mag)[k]);
      q[k] = forward->quat9d();
    } else {
      forward->Update(gyr[k], acc[k]);
      q[k] = forward->quat6d();
    }
  }
  return q;
}

// The orientations after each clipped run from a backward pass (FuseOffline's comment): q holds
// the forward pass's and is changed in place. spans: in order, not overlapping.
void SpliceBackwardAfterRuns(const std::vector<Eigen::Vector3d>& gyr,
                             const std::vector<Eigen::Vector3d>& acc,
                             const std::vector<Eigen::Vector3d>* mag,
                             const std::vector<SampleSpan>& spans,
                             const OrientationFilter& forward,
                             std::vector<Eigen::Quaterniond>* q_out) {
  std::vector<Eigen::Quaterniond>& q = *q_out;
  const size_t n = q.size();
  // from the forward pass's last state back to the first run's first sample: the step from k to
  // k - 1 takes back the gyro's rotation over it (sample k's) and corrects with sample k - 1
  OrientationFilter backward(forward.coefficients().dt_s, forward.params());
  backward.StartFrom(forward);
  const size_t first = spans.front().first;
  std::vector<Eigen::Quaterniond> qb(n - first);
  qb[n - 1 - first] = mag ? backward.quat9d() : backward.quat6d();
  for (size_t k = n - 1; k > first; --k) {
    if (mag)
      backward.Update(-gyr[k], acc[k - 1], (*mag)[k - 1]);
    else
      backward.Update(-gyr[k], acc[k - 1]);
    qb[k - 1 - first] = mag ? backward.quat9d() : backward.quat6d();
  }
  for (size_t r = 0; r < spans.size(); ++r) {
    const size_t begin = spans[r].first, end = spans[r].second;
    const size_t next = r + 1 < spans.size() ? spans[r + 1].first : n;
    // the two passes' errors are even in the middle of the time between the runs; after the
    // last run the backward pass started from the forward one's state, so it is taken to the end
    const size_t middle = next < n ? end + 1 + (next - end - 1) / 2 : n - 1;
    const Eigen::Quaterniond d = (q[middle] * qb[middle - first].conjugate()).normalized();
    const Eigen::Quaterniond turn(Eigen::AngleAxisd(HeadingOf(d), Eigen::Vector3d::UnitZ()));
    for (size_t k = begin; k < middle; ++k) {
      const Eigen::Quaterniond b = (turn * qb[k - first]).normalized();
      if (k > end) {
        q[k] = b;
      } else {
        const double s = static_cast<double>(k - begin + 1) / static_cast<double>(end - begin + 2);
        q[k] = q[k].slerp(s, b).normalized();
      }
    }
  }
}

// The spans in order, overlapping or adjacent ones merged.
std::vector<SampleSpan> MergedSpans(std::vector<SampleSpan> spans) {
  std::sort(spans.begin(), spans.end());
  std::vector<SampleSpan> merged;
  for (const SampleSpan& s : spans) {
    if (!merged.empty() && s.first <= merged.back().second + 1)
      merged.back().second = std::max(merged.back().second, s.second);
    else
      merged.push_back(s);
  }
  return merged;
}

// The runs by axis, each axis's merged (MergedSpans); runs outside the n samples or malformed
// are left out.
std::vector<ClippedRun> NormalizedRuns(const std::vector<ClippedRun>& runs, size_t n) {
  std::vector<ClippedRun> out;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<SampleSpan> spans;
    for (const ClippedRun& run : runs)
      if (run.axis == axis && run.first <= run.last && run.last < n)
        spans.emplace_back(run.first, run.last);
    for (const auto& [first, last] : MergedSpans(std::move(spans)))
      out.push_back({first, last, axis});
  }
  return out;
}

// The rotation [rad] about the run's axis, beyond what its clipped rates say, that turns the
// orientation before the run (q[first - 1]) onto the inclination after it (q[last + 1]): a half
// sine over the run's samples; 0 where it does not halve the inclination's mismatch.
double LostRotation(const std::vector<Eigen::Vector3d>& w,
                    const std::vector<Eigen::Quaterniond>& q,
                    double dt,
                    const ClippedRun& run,
                    std::vector<double>* shape) {
  const size_t len = run.last - run.first + 1;
  shape->assign(len, 0.0);
  double sum = 0;
  for (size_t i = 0; i < len; ++i)
    sum += (*shape)[i] = std::sin(kPi * (static_cast<double>(i) + 0.5) / static_cast<double>(len));
  for (double& h : *shape) h /= sum * dt;  // rate per radian of the rotation added
  // the rates' sign in the run: the rotation beyond the range is the same way
  double mean = 0;
  for (size_t k = run.first; k <= run.last; ++k) mean += w[k][run.axis];
  const double sign = mean >= 0 ? 1.0 : -1.0;
  const Eigen::Vector3d up_after = q[run.last + 1].conjugate() * Eigen::Vector3d::UnitZ();
  auto mismatch = [&](double phi) {
    Eigen::Quaterniond p = q[run.first - 1];
    for (size_t k = run.first; k <= run.last + 1; ++k) {
      Eigen::Vector3d v = w[k];
      if (k <= run.last) v[run.axis] += sign * phi * (*shape)[k - run.first];
      p = (p * Exp(v * dt)).normalized();
    }
    const Eigen::Vector3d up = p.conjugate() * Eigen::Vector3d::UnitZ();
    return std::atan2(up.cross(up_after).norm(), up.dot(up_after));
  };
  // a half degree grid up to half a turn, then a parabola through the best and its neighbours
  constexpr int kSteps = 360;
  const double step = kPi / kSteps;
  std::vector<double> cost(kSteps + 1);
  int best = 0;
  for (int i = 0; i <= kSteps; ++i) {
    cost[i] = mismatch(i * step);
    if (cost[i] < cost[best]) best = i;
  }
  double phi = best * step;
  if (best > 0 && best < kSteps) {
    const double a = cost[best - 1], b = cost[best], c = cost[best + 1];
    const double curvature = a - 2 * b + c;
    if (curvature > 0) phi += 0.5 * step * (a - c) / curvature;
  }
  constexpr double kMinMismatchRad = 0.5 * kDegToRad;  // below it there is nothing to take back
  if (cost[0] < kMinMismatchRad || !(mismatch(phi) < 0.5 * cost[0])) return 0;
  return sign * phi;
}

}  // namespace

std::vector<Eigen::Quaterniond> FuseOffline(const std::vector<Eigen::Vector3d>& gyr,
                                            const std::vector<Eigen::Vector3d>& acc,
                                            const std::vector<Eigen::Vector3d>* mag,
                                            double dt,
                                            const FilterParams& params,
                                            double warm_start_s,
                                            const std::vector<ClippedRun>& clipped_runs,
                                            std::vector<Eigen::Quaterniond>* forward_only) {
  const size_t n = gyr.size();
  if (acc.size() != n || (mag && mag->size() != n))
    throw std::invalid_argument(
        "FuseOffline: gyro, accelerometer and magnetometer differ in length");
  if (n == 0) return {};
  OrientationFilter forward(dt, params);
  std::vector<Eigen::Quaterniond> q = ForwardPass(gyr, acc, mag, warm_start_s, &forward);
  if (forward_only) *forward_only = q;
  const std::vector<ClippedRun> runs = NormalizedRuns(clipped_runs, n);
  std::vector<SampleSpan> samples;  // of every axis's runs
  for (const ClippedRun& run : runs) samples.emplace_back(run.first, run.last);
  const std::vector<SampleSpan> spans = MergedSpans(std::move(samples));
  if (spans.empty() || n < 2) return q;
  // the backward pass after each run; then the rates completed from those orientations, and
  // both passes again on them
  constexpr int kRatePasses = 2;
  std::vector<Eigen::Vector3d> w = gyr;
  std::vector<double> shape;
  for (int pass = 0;; ++pass) {
    SpliceBackwardAfterRuns(w, acc, mag, spans, forward, &q);
    if (pass == kRatePasses) break;
    for (const ClippedRun& run : runs) {
      if (run.first == 0 || run.last + 1 >= n) continue;
      const double phi = LostRotation(w, q, dt, run, &shape);
      for (size_t k = run.first; k <= run.last; ++k) w[k][run.axis] += phi * shape[k - run.first];
    }
    forward = OrientationFilter(dt, params);
    q = ForwardPass(w, acc, mag, warm_start_s, &forward);
  }
  return q;
}

}  // namespace elbowcal::fusion
