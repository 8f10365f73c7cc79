#include "estimator/online.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "common/rotation.h"

namespace elbowcal {

OnlineCalibrator::OnlineCalibrator(const OnlineParams& params) : params_(params) {
  const size_t capacity = static_cast<size_t>(std::ceil(params.window_s * params.max_rate_hz)) + 1;
  t_.resize(capacity);
  R1_.resize(capacity);
  R2_.resize(capacity);
  w1_.resize(capacity);
  w2_.resize(capacity);
  q1_.resize(capacity);
  q2_.resize(capacity);
  for (auto* v : {&window_.t_rel_s}) v->reserve(capacity);
  window_.R_E1S1.reserve(capacity);
  window_.R_E2S2.reserve(capacity);
  window_.w_S1_E1.reserve(capacity);
  window_.w_S2_E2.reserve(capacity);
}

void OnlineCalibrator::Reset() {
  head_ = count_ = 0;
  updates_ = 0;
  have_fit_ = false;
  next_update_s_ = 0;
}

OnlineEstimate OnlineCalibrator::Push(const OnlineSample& s) {
  const size_t cap = t_.size();
  // drop samples older than the window, then append
  while (count_ > 0 && (s.t_s - t_[head_] > params_.window_s || count_ == cap)) {
    head_ = (head_ + 1) % cap;
    --count_;
  }
  const size_t i = (head_ + count_) % cap;
  t_[i] = s.t_s;
  R1_[i] = s.q_E1S1.toRotationMatrix();
  R2_[i] = s.q_E2S2.toRotationMatrix();
  w1_[i] = R1_[i] * s.w_S1;
  w2_[i] = R2_[i] * s.w_S2;
  q1_[i] = s.q_E1S1;
  q2_[i] = s.q_E2S2;
  ++count_;

  OnlineEstimate est;
  if (count_ == 1) next_update_s_ = s.t_s + params_.calibration.min_duration_s;
  if (s.t_s >= next_update_s_) {
    Refit();
    next_update_s_ = s.t_s + params_.update_s;
    est.updated = true;
  }
  est.ready = have_fit_ && identifiable_;
  est.identifiable = identifiable_;
  if (!have_fit_) return est;
  est.j1_S1 = j1_;
  est.j2_S2 = j2_;
  est.delta_rad = fit_.a_rad_s * (s.t_s - fit_t_ref_s_) + fit_.b_rad;
  // angles with the neutral-pose zero point, eqs. (11) to (13)
  const Eigen::Quaterniond q_S1B1 = ShortestRotation(Eigen::Vector3d::UnitZ(), j1_);
  const Eigen::Quaterniond q_S2B2 = ShortestRotation(Eigen::Vector3d::UnitY(), j2_);
  const EulerZXY e = EulerZXYFromQuaternion((s.q_E1S1 * q_S1B1).conjugate() * Rz(est.delta_rad) *
                                            s.q_E2S2 * q_S2B2);
  est.fe_deg = e.alpha_rad * kRadToDeg;
  est.carrying_deg = e.beta_rad * kRadToDeg;
  est.ps_deg = e.gamma_rad * kRadToDeg;
  return est;
}

void OnlineCalibrator::Refit() {
  // the window as ConstraintData, reusing its storage
  const size_t cap = t_.size();
  const double t_first = t_[head_], t_last = t_[(head_ + count_ - 1) % cap];
  window_.t_ref_s = 0.5 * (t_first + t_last);
  window_.half_window_s = 0.5 * (t_last - t_first);
  window_.t_rel_s.clear();
  window_.R_E1S1.clear();
  window_.R_E2S2.clear();
  window_.w_S1_E1.clear();
  window_.w_S2_E2.clear();
  for (size_t n = 0; n < count_; ++n) {
    const size_t i = (head_ + n) % cap;
    window_.t_rel_s.push_back(t_[i] - window_.t_ref_s);
    window_.R_E1S1.push_back(R1_[i]);
    window_.R_E2S2.push_back(R2_[i]);
    window_.w_S1_E1.push_back(w1_[i]);
    window_.w_S2_E2.push_back(w2_[i]);
  }
  window_.uniform_dt_s = 0;  // arrival times need not be uniform
  ++updates_;

  const CalibrationParams& o = params_.calibration;
  LocalSolution best;
  best.cost = std::numeric_limits<double>::infinity();
  bool warm = false;
  if (have_fit_) {
    // warm start: the previous fit, its heading line moved to the new window centre
    LinearHeadingParams start = fit_;
    start.b_rad += fit_.a_rad_s * (window_.t_ref_s - fit_t_ref_s_);
    CalibrationParams wo = o;
    wo.max_iterations = params_.warm_iterations;
    best = SolveGaussNewton(window_, start, wo);
    warm = true;
  }
  const double warm_rms = warm ? std::sqrt(best.cost / count_) : 0.0;
  const bool restart = !warm || updates_ % params_.restart_every == 0 || warm_rms > 3 * fit_rms_;
  if (restart) {
    for (const LinearHeadingParams& s : GlobalStarts(window_, o)) {
      const LocalSolution sol = SolveGaussNewton(window_, s, o, o.race_factor * best.cost);
      if (sol.cost < best.cost) best = sol;
    }
  }
  if (!std::isfinite(best.cost)) return;
  CalibrationResult r;
  r.j1_S1 = best.params.j1.Vector();
  r.j2_S2 = best.params.j2.Vector();
  r.a_rad_s = best.params.a_rad_s;
  r.b_rad = best.params.b_rad;
  r.converged = true;
  Diagnose(window_, o, &r);
  identifiable_ = r.identifiable;
  // signs: continuous with the previous fit, the first with a positive carrying angle
  Eigen::Vector3d j1 = r.j1_S1, j2 = r.j2_S2;
  if (have_fit_) {
    if (j1.dot(j1_) < 0) j1 = -j1;
    if (j2.dot(j2_) < 0) j2 = -j2;
  } else if (r.carrying_angle_deg < 0) {
    j2 = -j2;
  }
  j1_ = j1;
  j2_ = j2;
  fit_ = best.params;
  fit_t_ref_s_ = window_.t_ref_s;
  fit_rms_ = std::sqrt(best.cost / count_);
  have_fit_ = true;
}

OnlineRun RunOnline(const Recording& rec,
                    const OnlineParams& params,
                    const Eigen::Vector3d& ref_j1,
                    const Eigen::Vector3d& ref_j2,
                    double tol_deg) {
  OnlineRun run;
  OnlineCalibrator cal(params);
  run.estimates.reserve(rec.size());
  double total_us = 0;
  bool inside = false;
  for (size_t k = 0; k < rec.size(); ++k) {
    const OnlineSample s{rec.t_s[k], rec.w_S1[k], rec.w_S2[k], rec.q_E1S1[k], rec.q_E2S2[k]};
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
  return run;
}

}  // namespace elbowcal
