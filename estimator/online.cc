#include "estimator/online.h"

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "common/internal/text_fields.h"
#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/gyro_lowpass.h"
#include "estimator/heading_tracker.h"
#include "estimator/hinge.h"
#include "estimator/internal/pipeline_steps.h"
#include "estimator/joint_angles.h"
#include "estimator/screening.h"

namespace elbowcal {

void OnlineParams::Validate() const {
  if (!(window_s > 0)) throw std::invalid_argument("online.window_s must be positive");
  if (!(update_s > 0)) throw std::invalid_argument("online.update_s must be positive");
  if (!(max_rate_hz > 0)) throw std::invalid_argument("online.max_rate_hz must be positive");
  if (warm_iterations < 1) throw std::invalid_argument("online.warm_iterations must be >= 1");
  if (restart_every < 1) throw std::invalid_argument("online.restart_every must be >= 1");
  if (orientation_source != fusion::Source::kFile && !(sample_time_s > 0))
    throw std::invalid_argument("online.sample_time_s must be positive when fusing");
  for (double hz : lowpass_grid_hz)
    if (!(hz > 0) || !std::isfinite(hz))
      throw std::invalid_argument("online.lowpass_grid_hz: cut-offs must be positive and finite");
  if (!(lowpass_try_above_spread_deg >= 0))
    throw std::invalid_argument("online.lowpass_try_above_spread_deg must be >= 0");
  if (!(max_angle_uncertainty_deg > 0))
    throw std::invalid_argument("online.max_angle_uncertainty_deg must be positive");
  if (!(axes_memory_s >= 0)) throw std::invalid_argument("online.axes_memory_s must be >= 0 [s]");
  if (!(heading_memory_s >= 0))
    throw std::invalid_argument("online.heading_memory_s must be >= 0 [s]");
  if (!(memory_misfit_factor >= 1))
    throw std::invalid_argument("online.memory_misfit_factor must be at least 1");
  if (!(clipped_settle_s >= 0))
    throw std::invalid_argument("online.clipped_settle_s must be >= 0 [s]");
  if (joint == JointModel::kAuto)
    throw std::invalid_argument("online.joint must be elbow or hinge (online there is no auto)");
  calibration.Validate();  // (else only at the first refit, mid-stream)
  fusion.Validate();
  hinge.Validate();
}

OnlineParams OnlineParamsFrom(const PipelineParams& offline) {
  OnlineParams p;
  p.calibration = offline.calibration;
  p.gyro_heading = offline.gyro_heading != GyroHeading::kOff;
  p.fusion = offline.fusion;
  p.max_angle_uncertainty_deg = offline.max_angle_uncertainty_deg;
  p.gyro_lowpass = offline.gyro_lowpass != GyroLowpass::kOff;
  if (offline.gyro_lowpass == GyroLowpass::kFixed) p.lowpass_grid_hz = {offline.gyro_lowpass_hz};
  p.joint = offline.joint == JointModel::kHinge ? JointModel::kHinge : JointModel::kElbow;
  p.hinge = offline.hinge;
  p.strong_evidence_bic = offline.strong_evidence_bic;
  return p;
}

OnlineCalibrator::OnlineCalibrator(const OnlineParams& params) : params_(params) {
  params.Validate();
  if (params.orientation_source != fusion::Source::kFile) {
    filter1_.emplace(params.sample_time_s, params.fusion);
    filter2_.emplace(params.sample_time_s, params.fusion);
  }
  const size_t capacity = static_cast<size_t>(std::ceil(params.window_s * params.max_rate_hz)) + 1;
  samples_.resize(capacity);
  R1_.resize(capacity);
  R2_.resize(capacity);
  w1_.resize(capacity);
  w2_.resize(capacity);
  window_.t_rel_s.reserve(capacity);
  window_.R_E1S1.reserve(capacity);
  window_.R_E2S2.reserve(capacity);
  window_.w_S1_E1.reserve(capacity);
  window_.w_S2_E2.reserve(capacity);
}

void OnlineCalibrator::Reset() {
  state_ = State{};
  if (filter1_) filter1_->Reset(), filter2_->Reset();
}

void OnlineCalibrator::CheckSample(const OnlineSample& s) const {
  const std::string where = "online sample " + std::to_string(state_.pushed) + ": ";
  auto fail = [&](const std::string& what) { throw std::invalid_argument(where + what); };
  if (!std::isfinite(s.t_s)) fail("t is not finite");
  if (state_.pushed > 0 && !(s.t_s > state_.last_t_s))
    fail("t must increase (" + std::to_string(s.t_s) + " s after " +
         std::to_string(state_.last_t_s) + " s)");
  auto vector = [&](const Eigen::Vector3d& v, double max, const char* name) {
    if (!v.allFinite()) fail(std::string(name) + " is not finite");
    if (v.cwiseAbs().maxCoeff() > max)
      fail(std::string(name) + " is out of range (beyond " + std::to_string(max) + ")");
  };
  vector(s.w_S1, kMaxGyroRadS, "gyr1 [rad/s]");
  vector(s.w_S2, kMaxGyroRadS, "gyr2 [rad/s]");
  if (filter1_) {
    vector(s.acc_S1, kMaxAccMS2, "acc1 [m/s^2]");
    vector(s.acc_S2, kMaxAccMS2, "acc2 [m/s^2]");
    if (params_.orientation_source == fusion::Source::k9D) {
      vector(s.mag_S1, kMagRange.limit, "mag1");
      vector(s.mag_S2, kMagRange.limit, "mag2");
    }
  } else {
    for (const auto& [q, name] : {std::pair{&s.q_E1S1, "quat1"}, std::pair{&s.q_E2S2, "quat2"}}) {
      if (!q->coeffs().allFinite()) fail(std::string(name) + " is not finite");
      if (std::abs(q->norm() - 1.0) > kQuatNormTolerance)
        fail(std::string(name) + " is not a unit quaternion (norm " + std::to_string(q->norm()) +
             ")");
    }
  }
  // (NaN reference angles are a sample without them, occluded markers; infinity is an error)
  if (s.has_reference &&
      (std::isinf(s.ref_fe_deg) || std::isinf(s.ref_carrying_deg) || std::isinf(s.ref_ps_deg)))
    fail("reference angles are infinite (NaN, or has_reference false, for a sample without)");
}

void OnlineCalibrator::SearchClippedRuns(const OnlineSample& s) {
  // FindGyroSaturation's runs, against the largest |value| so far: the third such run at that
  // range and those after it taken as the range's (one flat top is a natural peak's as well: a
  // simulated swing's 90 deg/s peaks had five samples within 1.4 %)
  constexpr double kBand = kSaturationBand, kFlat = kSaturationFlat;
  constexpr int kMinRuns = kSaturationMinRuns, kMinLength = kSaturationMinLength;
  State& st = state_;
  for (int sensor = 0; sensor < 2; ++sensor) {
    const Eigen::Vector3d& w = sensor == 0 ? s.w_S1 : s.w_S2;
    for (int axis = 0; axis < 3; ++axis) {
      State::ClipSearch& c = st.clip[sensor][axis];
      const double v = w[axis], step = std::abs(v - c.previous);
      if (st.pushed == 1) {  // (no step into the first sample)
        c.range = std::abs(v);
        c.previous = v;
        continue;
      }
      // a new largest value starts a run afresh (the range is the largest so far: while the
      // rate still rises to it, no run is flat)
      const bool new_largest = std::abs(v) > c.range;
      if (std::abs(v) > c.range / kBand) c.runs = 0;  // a range beyond the runs': not theirs
      c.range = std::max(c.range, std::abs(v));
      if (c.range > 0 && std::abs(v) >= kBand * c.range) {
        if (c.length == 0 || new_largest) {
          c.length = 0;
          c.flagged = false;
          c.entry = step;
          c.inner = 0;
        } else {
          c.inner += step;
        }
        ++c.length;
        // flat inside, entered by a step: the range, not a natural peak
        if (!c.flagged && c.length >= kMinLength && c.entry > kFlat * c.inner / (c.length - 1)) {
          c.flagged = true;
          ++c.runs;
        }
        if (c.flagged && c.runs >= kMinRuns) st.clipped_until_s = s.t_s + params_.clipped_settle_s;
      } else {
        // or left by one (its entry gentle: a run that began as the rate neared the range)
        if (!c.flagged && c.length >= kMinLength && step > kFlat * c.inner / (c.length - 1) &&
            ++c.runs >= kMinRuns)
          st.clipped_until_s = s.t_s + params_.clipped_settle_s;
        c.length = 0;
        c.flagged = false;
      }
      c.previous = v;
    }
  }
}

OnlineEstimate OnlineCalibrator::Push(const OnlineSample& raw) {
  CheckSample(raw);
  State& st = state_;
  ++st.pushed;
  st.last_t_s = raw.t_s;
  if (params_.clipped_settle_s > 0) SearchClippedRuns(raw);
  // the orientations: the sample's (renormalized, as the readers do), or the filters' on its raw
  // signals
  OnlineSample s = raw;
  if (!filter1_) {
    for (Eigen::Quaterniond* q : {&s.q_E1S1, &s.q_E2S2})
      if (std::abs(q->norm() - 1.0) > 1e-12) q->normalize();
  }
  if (filter1_) {
    if (params_.orientation_source == fusion::Source::k9D) {
      filter1_->Update(raw.w_S1, raw.acc_S1, raw.mag_S1);
      filter2_->Update(raw.w_S2, raw.acc_S2, raw.mag_S2);
      s.q_E1S1 = filter1_->quat9d();
      s.q_E2S2 = filter2_->quat9d();
    } else {
      filter1_->Update(raw.w_S1, raw.acc_S1);
      filter2_->Update(raw.w_S2, raw.acc_S2);
      s.q_E1S1 = filter1_->quat6d();
      s.q_E2S2 = filter2_->quat6d();
    }
  }
  if (params_.gyro_heading) {
    // the turn since the previous sample that the gyros do not make, sensor 2's orientation
    // turned by the sum so far (none across a gap: the rate there is not known)
    if (st.have_previous) {
      const OnlineSample& p = st.previous;
      const double dt = s.t_s - p.t_s;
      if (dt > 0 && (st.last_dt_s == 0 || dt <= kTimeGapFactor * st.last_dt_s)) {
        st.eps1 += UnexplainedTurn(dt, p.w_S1, s.w_S1, p.q_E1S1, s.q_E1S1);
        st.eps2 += UnexplainedTurn(dt, p.w_S2, s.w_S2, p.q_E2S2, s.q_E2S2);
        st.last_dt_s = dt;
      }
    }
    st.previous = s;
    st.have_previous = true;
    s.q_E2S2 = Rz(st.eps1 - st.eps2) * s.q_E2S2;
  }
  const size_t cap = samples_.size();
  // drop samples older than the window, then append
  while (st.count > 0 && (s.t_s - samples_[st.head].t_s > params_.window_s || st.count == cap)) {
    st.head = (st.head + 1) % cap;
    --st.count;
  }
  const size_t i = (st.head + st.count) % cap;
  samples_[i] = s;
  R1_[i] = s.q_E1S1.toRotationMatrix();
  R2_[i] = s.q_E2S2.toRotationMatrix();
  w1_[i] = R1_[i] * s.w_S1;
  w2_[i] = R2_[i] * s.w_S2;
  ++st.count;

  OnlineEstimate est;
  if (st.count == 1) st.next_update_s = s.t_s + params_.calibration.min_duration_s;
  if (s.t_s >= st.next_update_s) {
    Refit();
    st.next_update_s = s.t_s + params_.update_s;
    est.updated = true;
  }
  est.gyro_clipped = s.t_s <= st.clipped_until_s;
  est.ready = st.have_fit && st.identifiable && !est.gyro_clipped;
  est.identifiable = st.identifiable;
  est.sensors_exchanged = st.sensors_exchanged;
  est.reference_mistake = st.reference_verdict.refused();
  est.axis_spread = st.axis_spread;
  est.angle_uncertainty = st.angle_uncertainty;
  est.lowpass_hz = st.lowpass_hz;
  est.joint_model = params_.joint;
  est.window_refusal = st.window_verdict.refusal;
  est.axes_held = st.axes_held;
  if (!st.have_fit) return est;
  est.j1_S1 = st.j1;
  est.j2_S2 = st.j2;
  const double line = st.fit.a_rad_s * (s.t_s - st.fit_t_ref_s) + st.fit.b_rad;
  est.gyro_heading_rad = st.eps1 - st.eps2;
  est.delta_rad = line + est.gyro_heading_rad;
  est.zeroed_from_reference = st.zeroed_from_reference;
  est.axes_windows = st.axes_se_deg > 0 ? st.memory_windows : 0;
  est.axes_se_deg = st.axes_se_deg;
  if (params_.joint == JointModel::kHinge) {
    est.fe_deg = HingeAngleOf(s, line);
    est.carrying_deg = est.ps_deg = std::numeric_limits<double>::quiet_NaN();
    return est;
  }
  // angles, eq. (13), of the stored orientations (sensor 2's turned by the gyro heading)
  const EulerZXY e = st.align.Angles(s.q_E1S1, s.q_E2S2, line);
  est.fe_deg = e.alpha_rad * kRadToDeg;
  est.carrying_deg = e.beta_rad * kRadToDeg;
  est.ps_deg = e.gamma_rad * kRadToDeg;
  return est;
}

bool OnlineCalibrator::ZeroFromReference(const Eigen::Vector3d& j1, const Eigen::Vector3d& j2) {
  // the window's samples with reference angles (at most kMaxSamples of them, evenly spread, the
  // first always), as a small recording for the offline sign rule and zero point
  constexpr size_t kMaxSamples = 200;
  State& st = state_;
  const size_t cap = samples_.size();
  std::vector<size_t> with_reference;
  for (size_t n = 0; n < st.count; ++n) {
    const OnlineSample& s = samples_[(st.head + n) % cap];
    if (s.has_reference && std::isfinite(s.ref_fe_deg) && std::isfinite(s.ref_carrying_deg) &&
        std::isfinite(s.ref_ps_deg))
      with_reference.push_back((st.head + n) % cap);
  }
  if (with_reference.empty()) return false;
  const size_t stride = (with_reference.size() + kMaxSamples - 1) / kMaxSamples;
  Recording rec;
  rec.has_reference = true;
  std::vector<double> delta;
  for (size_t m = 0; m < with_reference.size(); m += stride) {
    const OnlineSample& s = samples_[with_reference[m]];
    rec.t_s.push_back(s.t_s);
    rec.w_S1.push_back(s.w_S1);
    rec.w_S2.push_back(s.w_S2);
    rec.q_E1S1.push_back(s.q_E1S1);
    rec.q_E2S2.push_back(s.q_E2S2);
    rec.ref_fe_deg.push_back(s.ref_fe_deg);
    rec.ref_carrying_deg.push_back(s.ref_carrying_deg);
    rec.ref_ps_deg.push_back(s.ref_ps_deg);
    delta.push_back(st.fit.a_rad_s * (s.t_s - st.fit_t_ref_s) + st.fit.b_rad);
  }
  const AxisSigns signs = ResolveAxisSigns(rec, j1, j2, delta, 0);
  st.reference_verdict = ExchangedSensorsVerdict(rec, signs, j1, j2, delta, 0);
  st.sensors_exchanged = st.reference_verdict.refused();
  st.j1 = signs.s1 * j1;
  st.j2 = signs.s2 * j2;
  const JointAngles angles = ComputeJointAngles(rec, st.j1, st.j2, delta, true, 0);
  st.align = {angles.q_S1B1, angles.q_S2B2};
  // the offline checks after the angles, on the window's samples (their spacing: the stride's)
  if (!st.sensors_exchanged)
    st.reference_verdict =
        ReferenceMistakeVerdict(rec, angles, signs.reference_rms_deg, UniformSpacing(rec.t_s));
  return true;
}

void OnlineCalibrator::LoadWindow() {
  State& st = state_;
  // the window as ConstraintData, reusing its storage
  const size_t cap = samples_.size();
  const double t_first = samples_[st.head].t_s;
  const double t_last = samples_[(st.head + st.count - 1) % cap].t_s;
  window_.t_ref_s = 0.5 * (t_first + t_last);
  window_.half_window_s = 0.5 * (t_last - t_first);
  window_.t_rel_s.clear();
  window_.R_E1S1.clear();
  window_.R_E2S2.clear();
  window_.w_S1_E1.clear();
  window_.w_S2_E2.clear();
  for (size_t n = 0; n < st.count; ++n) {
    const size_t i = (st.head + n) % cap;
    window_.t_rel_s.push_back(samples_[i].t_s - window_.t_ref_s);
    window_.R_E1S1.push_back(R1_[i]);
    window_.R_E2S2.push_back(R2_[i]);
    window_.w_S1_E1.push_back(w1_[i]);
    window_.w_S2_E2.push_back(w2_[i]);
  }
  window_.uniform_dt_s = 0;  // arrival times need not be uniform
}

LocalSolution OnlineCalibrator::Solve(const ConstraintData& data,
                                      const LinearHeadingParams& start,
                                      const CalibrationParams& options,
                                      double abandon) const {
  return params_.calibration.solver == Solver::kCeres
             ? SolveCeres(data, start, options, abandon)
             : SolveGaussNewton(data, start, options, abandon);
}

LocalSolution OnlineCalibrator::SolveFromGlobalStarts(const ConstraintData& data,
                                                      LocalSolution best) const {
  const CalibrationParams& o = params_.calibration;
  for (const LinearHeadingParams& s : GlobalStarts(data, o)) {
    const LocalSolution sol = Solve(data, s, o, o.race_factor * best.cost);
    if (sol.cost < best.cost) best = sol;
  }
  return best;
}

// The offline verdict on a window's fit, its axis spread and its angles' stated uncertainty
// included: clusters by time, FE and PS angle (the neutral-pose angles of eqs. (11), (12): a zero
// point only shifts the clusters' bounds, and the folds' angles are compared with their mean
// offsets taken out); the spread and the uncertainty are computed for the fits that pass the
// other checks.
CalibrationResult OnlineCalibrator::WindowVerdict(const ConstraintData& data,
                                                  const LocalSolution& sol,
                                                  AxisSpread* spread,
                                                  AngleUncertainty* uncertainty) const {
  const State& st = state_;
  const CalibrationParams& o = params_.calibration;
  const size_t cap = samples_.size();
  CalibrationResult c;
  c.j1_S1 = sol.params.j1.Vector();
  c.j2_S2 = sol.params.j2.Vector();
  c.a_rad_s = sol.params.a_rad_s;
  c.b_rad = sol.params.b_rad;
  c.converged = true;
  Diagnose(data, o, &c);
  *spread = AxisSpread{};
  *uncertainty = AngleUncertainty{};
  if (!c.identifiable) return c;
  const size_t n = st.count;
  std::vector<double> delta(n), fe(n), ps(n), carrying(n);
  const SegmentAlignment align = SegmentAlignment::FromAxes(c.j1_S1, c.j2_S2);
  for (size_t k = 0; k < n; ++k) {
    const size_t i = (st.head + k) % cap;
    delta[k] = c.a_rad_s * data.t_rel_s[k] + c.b_rad;
    const EulerZXY e = align.Angles(samples_[i].q_E1S1, samples_[i].q_E2S2, delta[k]);
    fe[k] = e.alpha_rad * kRadToDeg;
    carrying[k] = e.beta_rad * kRadToDeg;
    ps[k] = e.gamma_rad * kRadToDeg;
  }
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> folds;
  *spread = AxisSpreadOf(data, c.j1_S1, c.j2_S2, delta, fe, ps, 10, &folds);
  std::vector<std::vector<double>> fe_folds(folds.size(), std::vector<double>(n)),
      ps_folds(folds.size(), std::vector<double>(n));
  for (size_t f = 0; f < folds.size(); ++f) {
    const SegmentAlignment fold = SegmentAlignment::FromAxes(folds[f].first, folds[f].second);
    for (size_t k = 0; k < n; ++k) {
      const size_t i = (st.head + k) % cap;
      const EulerZXY e = fold.Angles(samples_[i].q_E1S1, samples_[i].q_E2S2, delta[k]);
      fe_folds[f][k] = e.alpha_rad * kRadToDeg;
      ps_folds[f][k] = e.gamma_rad * kRadToDeg;
    }
  }
  *uncertainty = AngleUncertaintyOf(fe, ps, carrying, fe_folds, ps_folds);
  if (spread->max_deg() > o.max_axis_spread_deg) {
    c.identifiable = false;
    c.refusal = Refusal::kAxisSpread;
  } else if (uncertainty->max_deg() > params_.max_angle_uncertainty_deg) {
    c.identifiable = false;
    c.refusal = Refusal::kAnglesUncertain;
  }
  return c;
}

// Soft mounts, as offline (PipelineParams::gyro_lowpass auto): the window's gyros low-passed
// (zero phase: the window is past) at each candidate cut-off and fitted afresh; the identifiable
// fit with the smallest spread, where it beats the given one (*best, *r), replaces it.
void OnlineCalibrator::FitLowPassed(LocalSolution* best, CalibrationResult* r) {
  State& st = state_;
  const size_t cap = samples_.size();
  Recording rates;  // the window's sensor-frame rates, as LowPassGyros filters them
  for (size_t k = 0; k < st.count; ++k) {
    const OnlineSample& s = samples_[(st.head + k) % cap];
    rates.t_s.push_back(s.t_s);
    rates.w_S1.push_back(s.w_S1);
    rates.w_S2.push_back(s.w_S2);
  }
  double best_spread =
      r->identifiable ? st.axis_spread.max_deg() : std::numeric_limits<double>::infinity();
  ConstraintData lp = window_;  // its rates replaced by each cut-off's
  for (double hz : LowpassCandidatesHz(params_.lowpass_grid_hz, rates.rate_hz())) {
    Recording filtered = rates;
    LowPassGyros(hz, &filtered);
    for (size_t k = 0; k < st.count; ++k) {
      lp.w_S1_E1[k] = lp.R_E1S1[k] * filtered.w_S1[k];
      lp.w_S2_E2[k] = lp.R_E2S2[k] * filtered.w_S2[k];
    }
    LocalSolution none;
    none.cost = std::numeric_limits<double>::infinity();
    const LocalSolution sol = SolveFromGlobalStarts(lp, none);
    if (!std::isfinite(sol.cost)) continue;
    AxisSpread spread;
    AngleUncertainty uncertainty;
    const CalibrationResult c = WindowVerdict(lp, sol, &spread, &uncertainty);
    if (c.identifiable && spread.max_deg() < best_spread) {
      best_spread = spread.max_deg();
      *best = sol;
      *r = c;
      lowpassed_ = lp;
      st.axis_spread = spread;
      st.angle_uncertainty = uncertainty;
      st.lowpass_hz = hz;
    }
  }
}

// The RMS of the residual with the axes fixed (f) on the line delta = a t_rel + b.
static double RmsOnLine(const ConstraintData& d, const FixedAxesResidual& f, double a, double b) {
  double sum = 0;
  for (size_t k = 0; k < d.size(); ++k) {
    const double delta = a * d.t_rel_s[k] + b;
    const double e = f.alpha[k] + f.beta[k] * std::cos(delta) + f.gamma[k] * std::sin(delta);
    sum += e * e;
  }
  return d.size() ? std::sqrt(sum / d.size()) : 0.0;
}

// The combination's axes: the principal directions of m1, m2, signed as near1, near2.
static std::pair<Eigen::Vector3d, Eigen::Vector3d> PrincipalAxes(const Eigen::Matrix3d& m1,
                                                                 const Eigen::Matrix3d& m2,
                                                                 const Eigen::Vector3d& near1,
                                                                 const Eigen::Vector3d& near2) {
  auto principal = [](const Eigen::Matrix3d& m, const Eigen::Vector3d& near) {
    const Eigen::Vector3d v =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m).eigenvectors().col(2);
    return Eigen::Vector3d(v.dot(near) < 0 ? -v : v);
  };
  return {principal(m1, near1), principal(m2, near2)};
}

OnlineCalibrator::CombinedLine OnlineCalibrator::FitCombinedLine(const FixedAxesResidual& fixed,
                                                                 double a_rad_s,
                                                                 double b_rad) {
  const State& st = state_;
  const ConstraintData& data = st.lowpass_hz > 0 ? lowpassed_ : window_;
  const size_t n = st.count;
  const double t = window_.t_ref_s;
  window_t_s_.resize(n);
  for (size_t k = 0; k < n; ++k) window_t_s_[k] = data.t_rel_s[k] + data.t_ref_s;
  HeadingTrackerParams line_params;
  line_params.window_s = std::max(2 * data.half_window_s, 1e-3);
  line_params.loss = params_.calibration.loss;
  line_params.loss_scale_rad_s = params_.calibration.loss_scale_rad_s;
  // the prior: the earlier ready windows' lines as one (their information moved to this
  // window's centre and forgotten with heading_memory_s), on the branch of (a, b)
  HeadingLinePrior prior;
  prior.x << a_rad_s, b_rad;
  double share = 1.0;
  if (st.heading_windows > 0 && params_.heading_memory_s > 0) {
    const double dt = t - st.heading_t_s;
    share = std::min(1.0, dt / params_.window_s);
    const double b = st.heading_x[1] + st.heading_x[0] * dt;
    prior.x << st.heading_x[0], b_rad + std::remainder(b - b_rad, 2 * kPi);
    Eigen::Matrix2d back;  // [a, b] here to [a, b] at the previous centre
    back << 1, 0, -dt, 1;
    prior.information =
        back.transpose() * st.heading_information * back * std::exp(-dt / params_.heading_memory_s);
  }
  CombinedLine c;
  const HeadingWindow line = FitHeadingWindow(data,
                                              window_t_s_,
                                              fixed,
                                              0,
                                              n,
                                              data.t_ref_s,
                                              Eigen::Vector2d(a_rad_s, b_rad),
                                              prior,
                                              share,
                                              line_params,
                                              &c.information);
  c.a_rad_s = line.a_rad_s;
  c.b_rad = line.b_rad;
  c.rms_rad_s = RmsOnLine(data, fixed, line.a_rad_s, line.b_rad);
  return c;
}

void OnlineCalibrator::KeepLine(const CombinedLine& line) {
  State& st = state_;
  st.heading_information = line.information;
  st.heading_x << line.a_rad_s, line.b_rad;
  st.heading_t_s = window_.t_ref_s;
  ++st.heading_windows;
}

Summary OnlineCalibrator::CarryingWith(const Eigen::Vector3d& j1,
                                       const Eigen::Vector3d& j2,
                                       const CombinedLine& line) const {
  const State& st = state_;
  const size_t n = st.count, cap = samples_.size();
  const SegmentAlignment align = SegmentAlignment::FromAxes(j1, j2);
  std::vector<double> carrying(n);
  for (size_t k = 0; k < n; ++k) {
    const OnlineSample& s = samples_[(st.head + k) % cap];
    const double delta = line.a_rad_s * window_.t_rel_s[k] + line.b_rad;
    carrying[k] = align.Angles(s.q_E1S1, s.q_E2S2, delta).beta_rad * kRadToDeg;
  }
  return Summarize(carrying);
}

// The window's axes j1, j2 (its own fit's, with the line a, b) added to the axes' running
// combination, forgetting older windows (e^(-dt / axes_memory_s)) and counting a window by the
// share of it that is new over its axis spread squared; the combined axes and the window's line
// refitted with them fixed (prepare: the fixed-axes residual of the joint model), unless this is
// the combination's first window or the combined axes fit the window much worse than its own (the
// sensor moved on its segment): then the window keeps its own answer, and the earlier windows'
// weight and the line's information are halved (a forgetting that quickens while the windows
// disagree: after a window's length of misfits the earlier windows hold 2^-(window_s /
// update_s) of their weight).
template <typename Prepare>
std::optional<OnlineCalibrator::Combined> OnlineCalibrator::Combine(const Eigen::Vector3d& own1,
                                                                    const Eigen::Vector3d& own2,
                                                                    double a_rad_s,
                                                                    double b_rad,
                                                                    const Prepare& prepare) {
  constexpr double kMinSpreadDeg = 0.1;  // no window's weight unbounded
  constexpr double kMisfitKeep = 0.5;
  State& st = state_;
  const ConstraintData& data = st.lowpass_hz > 0 ? lowpassed_ : window_;
  const double t = window_.t_ref_s;
  const double sigma = std::max(st.axis_spread.max_deg(), kMinSpreadDeg);
  const bool first = st.memory_windows == 0;
  const double since = t - st.memory_t_s;
  double keep = first ? 0.0 : std::exp(-since / params_.axes_memory_s);
  const double w = (first ? 1.0 : std::min(1.0, since / params_.window_s)) / (sigma * sigma);
  Combined c;
  c.window_spread_deg = sigma;
  bool misfit = false;
  if (!first) {
    const Eigen::Matrix3d m1 = keep * st.memory_j1 + w * own1 * own1.transpose();
    const Eigen::Matrix3d m2 = keep * st.memory_j2 + w * own2 * own2.transpose();
    std::tie(c.j1, c.j2) = PrincipalAxes(m1, m2, own1, own2);
    c.line = FitCombinedLine(prepare(data, c.j1, c.j2), a_rad_s, b_rad);
    const double own_rms = RmsOnLine(data, prepare(data, own1, own2), a_rad_s, b_rad);
    misfit = c.line.rms_rad_s > params_.memory_misfit_factor * own_rms;
  }
  if (misfit) {
    keep *= kMisfitKeep;
    st.heading_information *= kMisfitKeep;
  }
  st.memory_j1 = keep * st.memory_j1 + w * own1 * own1.transpose();
  st.memory_j2 = keep * st.memory_j2 + w * own2 * own2.transpose();
  st.memory_weight = keep * st.memory_weight + w;
  st.memory_t_s = t;
  ++st.memory_windows;
  // (the first window's line with its own axes, for the heading memory)
  if (first) c.line = FitCombinedLine(prepare(data, own1, own2), a_rad_s, b_rad);
  const double rms =
      misfit ? RmsOnLine(data, prepare(data, own1, own2), a_rad_s, b_rad) : c.line.rms_rad_s;
  st.memory_sq_sum = keep * st.memory_sq_sum + w * rms * rms;
  if (misfit) return std::nullopt;
  KeepLine(c.line);
  st.axes_se_deg = 1 / std::sqrt(st.memory_weight);
  if (first) return std::nullopt;  // the window's own axes and line
  return c;
}

// The elbow's window in the combination (Combine); r takes the combined axes, the refitted line,
// the carrying angle and the angles' uncertainty they give (the axes' part scaled by the
// combination's standard error over the window's own spread, the carrying angle's std with the
// combined axes).
void OnlineCalibrator::CombineAxes(CalibrationResult* r) {
  State& st = state_;
  const std::optional<Combined> c =
      Combine(r->j1_S1, r->j2_S2, r->a_rad_s, r->b_rad, PrepareFixedAxes);
  if (!c) return;
  r->j1_S1 = c->j1;
  r->j2_S2 = c->j2;
  r->a_rad_s = c->line.a_rad_s;
  r->b_rad = c->line.b_rad;
  const Summary carrying = CarryingWith(c->j1, c->j2, c->line);
  r->carrying_angle_deg = carrying.mean;
  AngleUncertainty& u = st.angle_uncertainty;
  const double scale = std::min(1.0, st.axes_se_deg / c->window_spread_deg);
  u.fe_se_deg *= scale;
  u.ps_se_deg *= scale;
  u.carrying_std_deg = carrying.std;
  u.fe_deg = std::hypot(u.fe_se_deg, u.carrying_std_deg);
  u.ps_deg = std::hypot(u.ps_se_deg, u.carrying_std_deg);
}

// The hinge's window in the combination (Combine, the hinge's fixed-axes residual); *h takes the
// combined axes and line and their misfit, *angle_se_deg the axes' part scaled as the elbow's.
bool OnlineCalibrator::CombineHingeAxes(HingeResult* h, double* angle_se_deg) {
  const State& st = state_;
  const std::optional<Combined> c =
      Combine(h->j1_S1, h->j1_S2, h->line.a_rad_s, h->line.b_rad, PrepareHingeFixedAxes);
  if (!c) return false;
  h->j1_S1 = c->j1;
  h->j1_S2 = c->j2;
  h->line.a_rad_s = c->line.a_rad_s;
  h->line.b_rad = c->line.b_rad;
  std::vector<double> delta(window_.size());
  for (size_t k = 0; k < delta.size(); ++k) delta[k] = h->line.Delta(window_.t_rel_s[k]);
  DiagnoseHinge(window_, delta, h);
  *angle_se_deg *= std::min(1.0, st.axes_se_deg / c->window_spread_deg);
  return true;
}

// The refusals of a window that holds too little to tell the axes (LacksInformation): a
// window of a steady swing about a horizontal axis leaves the heading offset and the axes nearly
// interchangeable, its mirror as good, or its hinge hardly turning; the data do not contradict
// the axes that earlier windows told. Not those where they do (not a hinge, a convention or
// reference mistake).
static bool LacksInformation(Refusal refusal) {
  switch (refusal) {
    case Refusal::kIllConditioned:
    case Refusal::kNotMoving:
    case Refusal::kHingeNotTurning:
    case Refusal::kHeadingUnobservable:
    case Refusal::kAxisSpread:
    case Refusal::kAnglesUncertain:
      return true;
    default:
      return false;
  }
}

// A hinge window refused for too little information, answered with the combination's axes
// (not changed by it: the window adds nothing) and the window's line refitted with them fixed,
// the heading memory its prior; only within axes_memory_s of the combination's last window and
// where the combined axes fit the window within memory_misfit_factor of its own fit, as
// Combine's test. The axes' part of the angle's uncertainty is the combination's standard error
// over the window's own spread, the combination's weight forgotten since its last window.
bool OnlineCalibrator::HoldHingeAxes(HingeResult* h, double* angle_se_deg) {
  constexpr double kMinSpreadDeg = 0.1;
  State& st = state_;
  if (params_.axes_memory_s <= 0 || st.memory_windows == 0) return false;
  const double t = window_.t_ref_s;
  const double since = t - st.memory_t_s;
  if (since > params_.axes_memory_s) return false;
  const auto [j1, j2] = PrincipalAxes(st.memory_j1, st.memory_j2, h->j1_S1, h->j1_S2);
  // from the heading memory's line at this window's centre, else the window's own
  double a = h->line.a_rad_s, b = h->line.b_rad;
  if (st.heading_windows > 0) {
    a = st.heading_x[0];
    const double memory_b = st.heading_x[1] + a * (t - st.heading_t_s);
    b += std::remainder(memory_b - b, 2 * kPi);
  }
  const CombinedLine line = FitCombinedLine(PrepareHingeFixedAxes(window_, j1, j2), a, b);
  const double own_rms = RmsOnLine(
      window_, PrepareHingeFixedAxes(window_, h->j1_S1, h->j1_S2), h->line.a_rad_s, h->line.b_rad);
  const double memory_rms = std::sqrt(st.memory_sq_sum / st.memory_weight);
  if (!(line.rms_rad_s <= params_.memory_misfit_factor * std::max(own_rms, memory_rms)))
    return false;
  h->j1_S1 = j1;
  h->j1_S2 = j2;
  h->line.a_rad_s = line.a_rad_s;
  h->line.b_rad = line.b_rad;
  std::vector<double> delta(window_.size());
  for (size_t k = 0; k < delta.size(); ++k) delta[k] = h->line.Delta(window_.t_rel_s[k]);
  DiagnoseHinge(window_, delta, h);
  KeepLine(line);
  const double weight = std::exp(-since / params_.axes_memory_s) * st.memory_weight;
  st.axes_se_deg = 1 / std::sqrt(weight);
  *angle_se_deg *=
      std::min(1.0, st.axes_se_deg / std::max(st.axis_spread.max_deg(), kMinSpreadDeg));
  return true;
}

// Signs continuous with the previous fit, the first with a positive carrying angle; the
// neutral-pose zero point of eqs. (11), (12). The common sign by the offline rule (a hanging
// upper arm) on every sample so far: the window's samples not counted yet are added at these
// axes' signs; both axes flip where the votes say so decisively (a short first window may decide
// wrongly: the angles then jump once).
void OnlineCalibrator::ChooseSigns(const CalibrationResult& r, bool first) {
  State& st = state_;
  Eigen::Vector3d j1 = r.j1_S1, j2 = r.j2_S2;
  if (!first) {
    if (j1.dot(st.j1) < 0) j1 = -j1;
    if (j2.dot(st.j2) < 0) j2 = -j2;
  } else if (r.carrying_angle_deg < 0) {
    j2 = -j2;
  }
  for (size_t k = 0; k < st.count; ++k) {
    if (window_.t_rel_s[k] + window_.t_ref_s <= st.voted_until_s) continue;
    const double delta = r.a_rad_s * window_.t_rel_s[k] + r.b_rad;
    st.vote.Add(window_.R_E1S1[k],
                window_.R_E1S1[k].transpose() * (Rz(delta) * (window_.R_E2S2[k] * j2)));
  }
  st.voted_until_s = samples_[(st.head + st.count - 1) % samples_.size()].t_s;  // the last
  // after the first decision, only a vote decisively against the signs held flips them: near
  // zero (the forearm on average perpendicular to the upper arm's up) it would toggle them
  constexpr double kFlipMargin = 0.02;
  if (st.vote.CommonSign(j1) < 0 && (first || st.vote.Margin(j1) < -kFlipMargin)) {
    j1 = -j1;
    j2 = -j2;
    st.vote.forearm_S1 = -st.vote.forearm_S1;
  }
  st.j1 = j1;
  st.j2 = j2;
  st.align = SegmentAlignment::FromAxes(j1, j2);
}

void OnlineCalibrator::Refit() {
  State& st = state_;
  LoadWindow();
  ++st.updates;
  if (params_.joint == JointModel::kHinge) return RefitHinge();
  const CalibrationParams& o = params_.calibration;
  LocalSolution best;
  best.cost = std::numeric_limits<double>::infinity();
  bool warm = false;
  if (st.have_fit && st.lowpass_hz == 0) {
    // warm start: the previous fit, its heading line moved to the new window centre
    LinearHeadingParams start = st.own_fit;
    start.b_rad += st.own_fit.a_rad_s * (window_.t_ref_s - st.fit_t_ref_s);
    CalibrationParams wo = o;
    wo.max_iterations = params_.warm_iterations;
    best = Solve(window_, start, wo, std::numeric_limits<double>::infinity());
    warm = true;
  }
  const double warm_rms = warm ? std::sqrt(best.cost / st.count) : 0.0;
  const bool restart =
      !warm || st.updates % params_.restart_every == 0 || warm_rms > 3 * st.fit_rms;
  if (restart) best = SolveFromGlobalStarts(window_, best);
  st.axes_held = false;
  st.window_verdict = {Refusal::kNotConverged, {}};
  if (!std::isfinite(best.cost)) return;
  CalibrationResult r = WindowVerdict(window_, best, &st.axis_spread, &st.angle_uncertainty);
  st.lowpass_hz = 0;
  // where the window's answer is refused for a reason a sensor moving on its segment causes (or
  // its spread is above lowpass_try_above_spread_deg): the low-passed fits
  const bool try_lowpass =
      params_.gyro_lowpass &&
      (r.identifiable ? st.axis_spread.max_deg() > params_.lowpass_try_above_spread_deg
                      : LowpassMayHelp(r.refusal));
  if (try_lowpass) FitLowPassed(&best, &r);
  const double own_rms = std::sqrt(best.cost / st.count);
  st.window_verdict = {r.refusal, r.refusal_detail};
  st.axes_se_deg = 0;
  if (r.identifiable && params_.axes_memory_s > 0) CombineAxes(&r);
  st.identifiable = r.identifiable;
  st.own_fit = best.params;
  st.fit_t_ref_s = window_.t_ref_s;
  st.fit_rms = own_rms;
  st.fit = best.params;
  st.fit.j1 = SphericalAxis::FromVector(r.j1_S1);
  st.fit.j2 = SphericalAxis::FromVector(r.j2_S2);
  st.fit.a_rad_s = r.a_rad_s;
  st.fit.b_rad = r.b_rad;
  const bool first = !st.have_fit;
  st.have_fit = true;
  st.sensors_exchanged = false;
  st.reference_verdict = {};
  st.zeroed_from_reference = ZeroFromReference(r.j1_S1, r.j2_S2);
  // the offline verdict's last checks: the reference angles name a mistake (exchanged sensors,
  // radians, a clock offset, another convention)
  if (st.reference_verdict.refused()) st.identifiable = false;
  if (!st.zeroed_from_reference) ChooseSigns(r, first);
}

// The hinge on the window, as offline's line (FitHingeWindow: the fit, its mirror, the verdict),
// with the offline axis spread and angle uncertainty on the window and their limits. The axes'
// signs continue the previous fit's, and the angle's frame is carried over to the new axes so
// that the angle continues; with reference angles, the sign whose angle follows them and the
// zero point at the window's first reference sample.
void OnlineCalibrator::RefitHinge() {
  State& st = state_;
  st.lowpass_hz = 0;
  st.axis_spread = AxisSpread{};
  st.angle_uncertainty = AngleUncertainty{};
  const internal::HingeWindowFit fit = internal::FitHingeWindow(
      window_, params_.calibration, params_.hinge, params_.strong_evidence_bic);
  st.identifiable = false;
  st.window_verdict = fit.hinge.converged ? fit.verdict : Verdict{Refusal::kNotConverged, {}};
  st.axes_held = false;
  if (!fit.hinge.converged) return;
  HingeResult h = fit.hinge;
  std::vector<double> delta = fit.delta_rad;
  if (st.have_fit) {
    if (h.j1_S1.dot(st.j1) < 0) h.j1_S1 = -h.j1_S1, h.j1_S2 = -h.j1_S2;
    // the mirror branch (-j2, delta + pi) of the previous answer's: where the window cannot
    // tell the two apart, the previous answer's branch; where it can, the heading memory's line
    // moves onto the window's (the combination's axes are signless, its line is not)
    if (h.j1_S2.dot(st.j2) < 0) {
      if (fit.mirror_ambiguous) {
        internal::HingeMirror m = internal::MirrorOf(h, delta);
        DiagnoseHinge(window_, m.delta_rad, &m.hinge);
        h = std::move(m.hinge);
        delta = std::move(m.delta_rad);
      } else {
        st.heading_x[1] += kPi;
      }
    }
  }
  // the spread and the uncertainty on the window's angle (zero at its first sample)
  std::vector<double> angle = elbowcal::HingeAngleDeg(window_, h.j1_S1, h.j1_S2, delta, 0);
  const internal::HingeSpread spread =
      internal::HingeSpreadOf(window_, delta, angle, h, 0, 0.0, 0.0);
  st.axis_spread = spread.axes;
  st.angle_uncertainty.fe_se_deg = spread.angle_se_deg;
  st.angle_uncertainty.fe_deg = spread.uncertainty_deg;
  const bool spread_ok = st.axis_spread.max_deg() <= params_.calibration.max_axis_spread_deg;
  const bool uncertainty_ok = st.angle_uncertainty.fe_deg <= params_.max_angle_uncertainty_deg;
  if (!fit.verdict.refused() && !spread_ok) st.window_verdict = {Refusal::kAxisSpread, {}};
  if (!fit.verdict.refused() && spread_ok && !uncertainty_ok)
    st.window_verdict = {Refusal::kAnglesUncertain, {}};
  st.identifiable = !st.window_verdict.refused();
  // the axes combined over the ready windows, as the elbow's; a window that alone cannot tell
  // the axes holds the combination's (HoldHingeAxes)
  st.axes_se_deg = 0;
  const bool combined = st.identifiable && params_.axes_memory_s > 0 &&
                        CombineHingeAxes(&h, &st.angle_uncertainty.fe_se_deg);
  st.axes_held = !st.identifiable && LacksInformation(st.window_verdict.refusal) &&
                 HoldHingeAxes(&h, &st.angle_uncertainty.fe_se_deg);
  if (combined || st.axes_held) {
    for (size_t k = 0; k < delta.size(); ++k) delta[k] = h.line.Delta(window_.t_rel_s[k]);
    angle = elbowcal::HingeAngleDeg(window_, h.j1_S1, h.j1_S2, delta, 0);
    st.angle_uncertainty.fe_deg =
        internal::HingeAngleUncertainty(st.angle_uncertainty.fe_se_deg, h.rms_misfit_deg, 0.0);
  }
  if (st.axes_held)
    st.identifiable = st.angle_uncertainty.fe_deg <= params_.max_angle_uncertainty_deg;
  // the window's reference angles: the sign whose angle follows them, the zero point at the first
  const size_t cap = samples_.size();
  std::vector<double> reference(st.count, std::numeric_limits<double>::quiet_NaN());
  size_t first_reference = st.count;
  for (size_t k = 0; k < st.count; ++k) {
    const OnlineSample& s = samples_[(st.head + k) % cap];
    if (!s.has_reference || !std::isfinite(s.ref_fe_deg)) continue;
    reference[k] = s.ref_fe_deg;
    first_reference = std::min(first_reference, k);
  }
  const bool with_reference = first_reference < st.count;
  if (with_reference && internal::AgainstReference(angle, reference))
    h.j1_S1 = -h.j1_S1, h.j1_S2 = -h.j1_S2;
  // the angle's frame: perpendicular to the new axes, carried over where there is one
  const Eigen::Vector3d& j1 = h.j1_S1;
  const Eigen::Vector3d& j2 = h.j1_S2;
  auto flat = [](const Eigen::Vector3d& v, const Eigen::Vector3d& axis) {
    return Eigen::Vector3d(v - v.dot(axis) * axis);
  };
  if (!st.have_hinge_frame || with_reference) {
    st.hinge_x2 = PerpendicularTo(j2);
    // zero at the window's first reference sample (its reference angle), else at its last
    const size_t zero = with_reference ? first_reference : st.count - 1;
    const size_t i = (st.head + zero) % cap;
    const Eigen::Matrix3d R_S1S2 = R1_[i].transpose() * Rz(delta[zero]).toRotationMatrix() * R2_[i];
    st.hinge_x1 = flat(R_S1S2 * st.hinge_x2, j1).normalized();
    st.hinge_offset_deg = with_reference ? samples_[i].ref_fe_deg : 0.0;
    st.hinge_last_rad = 0;
    st.have_hinge_frame = true;
  } else {
    st.hinge_x2 = flat(st.hinge_x2, j2).normalized();
    st.hinge_x1 = flat(st.hinge_x1, j1).normalized();
  }
  st.hinge_y1 = j1.cross(st.hinge_x1);
  st.zeroed_from_reference = with_reference;
  st.j1 = j1;
  st.j2 = j2;
  st.fit = h.line;
  st.fit_t_ref_s = window_.t_ref_s;
  st.fit_rms = h.rms_misfit_deg;
  st.have_fit = true;
}

double OnlineCalibrator::HingeAngleOf(const OnlineSample& s, double delta_rad) {
  State& st = state_;
  const Eigen::Vector3d w = s.q_E1S1.conjugate() * (Rz(delta_rad) * (s.q_E2S2 * st.hinge_x2));
  const double angle = std::atan2(w.dot(st.hinge_y1), w.dot(st.hinge_x1));
  st.hinge_last_rad += std::remainder(angle - st.hinge_last_rad, 2 * kPi);  // continuous
  return st.hinge_last_rad * kRadToDeg + st.hinge_offset_deg;
}

OnlineRun RunOnline(const Recording& rec,
                    const OnlineParams& params,
                    const Eigen::Vector3d& ref_j1,
                    const Eigen::Vector3d& ref_j2,
                    double tol_deg) {
  OnlineRun run;
  fusion::RequireColumns(rec, params.orientation_source, "<recording>");
  OnlineCalibrator cal(params);
  run.estimates.reserve(rec.size());
  double total_us = 0;
  bool inside = false;
  for (size_t k = 0; k < rec.size(); ++k) {
    OnlineSample s;
    s.t_s = rec.t_s[k];
    s.w_S1 = rec.w_S1[k];
    s.w_S2 = rec.w_S2[k];
    if (rec.has_quat()) s.q_E1S1 = rec.q_E1S1[k], s.q_E2S2 = rec.q_E2S2[k];
    if (rec.has_acc()) s.acc_S1 = rec.acc_S1[k], s.acc_S2 = rec.acc_S2[k];
    if (rec.has_mag()) s.mag_S1 = rec.mag_S1[k], s.mag_S2 = rec.mag_S2[k];
    if (rec.HasReferenceAt(k)) {
      s.has_reference = true;
      s.ref_fe_deg = rec.ref_fe_deg[k];
      s.ref_carrying_deg = rec.ref_carrying_deg[k];
      s.ref_ps_deg = rec.ref_ps_deg[k];
    }
    const auto t0 = std::chrono::steady_clock::now();
    const OnlineEstimate e = cal.Push(s);
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    total_us += us;
    run.max_push_us = std::max(run.max_push_us, us);
    run.estimates.push_back(e);
    if (!e.updated) continue;
    const bool close = e.ready && AngleBetweenAxes(e.j1_S1, ref_j1, true) < tol_deg * kDegToRad &&
                       AngleBetweenAxes(e.j2_S2, ref_j2, true) < tol_deg * kDegToRad;
    if (close && !inside) run.convergence_s = rec.t_s[k] - rec.t_s.front();
    if (!close) run.convergence_s = NAN;
    inside = close;
  }
  run.mean_push_us = rec.size() ? total_us / rec.size() : 0;
  run.updates = cal.updates();
  run.reference_verdict = cal.reference_verdict();
  run.window_verdict = cal.window_verdict();
  return run;
}

}  // namespace elbowcal
