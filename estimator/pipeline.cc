#include "estimator/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>

#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/flexible_heading.h"
#include "estimator/gyro_lowpass.h"
#include "estimator/heading_smoother.h"
#include "estimator/internal/axis_refinement.h"
#include "estimator/internal/kernels.h"
#include "estimator/internal/pipeline_steps.h"
#include "estimator/internal/validate.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {

// the steps shared with heading_choice.cc and pipeline_hinge.cc (internal/pipeline_steps.h)
using namespace internal;

namespace {

// the seed's line's residuals per sample
std::vector<double> LineResiduals(const ConstraintData& d, const CalibrationResult& c) {
  std::vector<double> e(d.size());
  for (size_t k = 0; k < d.size(); ++k)
    EvaluateSample(d, k, c.j1_S1, c.j2_S2, c.Delta(d.t_ref_s + d.t_rel_s[k]), &e[k], nullptr);
  return e;
}

// eps1 - eps2 per sample: the heading each sensor's orientations turn by without its gyro
// (UnexplainedHeading), sensor 1's less sensor 2's; empty for fewer than two samples
std::vector<double> RelativeGyroHeading(const Recording& rec) {
  // a step longer than 1.5 sampling intervals is a gap: no turn is known there
  const double gap_s = kTimeGapFactor / std::max(rec.rate_hz(), 1e-300);
  std::vector<double> e1 = UnexplainedHeading(rec.t_s, rec.w_S1, rec.q_E1S1, gap_s);
  const std::vector<double> e2 = UnexplainedHeading(rec.t_s, rec.w_S2, rec.q_E2S2, gap_s);
  for (size_t k = 0; k < e1.size(); ++k) e1[k] -= e2[k];
  return e1;
}

// PipelineParams::gyro_heading: sensor 2's orientations turned by eps1 - eps2, the heading the
// sensors' orientations turn by without their gyros (UnexplainedHeading); under auto unless
// that makes the fit worse: where the seed's line fits the orientations as given better on
// strong evidence (the BIC of ChooseAmongLines, the two lines having the same parameters), or
// turns a usable line into a refused one. Where it is taken out: *turned is
// the screened recording so turned, *d its constraint data, r->calibration its line, and
// r->gyro_heading_rad is set.
// eps: RelativeGyroHeading of the gyros as recorded; the constraint's view (low-passed gyros) is
// turned by it
void TakeOutGyroHeading(const PipelineParams& params,
                        const Recording& constrained,
                        std::vector<double> eps,
                        Recording* turned_out,
                        ConstraintData* d,
                        PipelineResult* r) {
  if (eps.empty()) return;
  Recording turned = constrained;
  for (size_t k = 0; k < eps.size(); ++k) turned.q_E2S2[k] = Rz(eps[k]) * turned.q_E2S2[k];
  ConstraintData dt = PrepareConstraintData(turned);
  CalibrationResult ct = Calibrate(dt, params.calibration);
  if (params.gyro_heading == GyroHeading::kAuto) {
    const CalibrationResult& c0 = r->calibration;
    if (!ct.converged || (c0.usable() && !ct.usable())) return;
    if (c0.converged) {
      // a usable turned line stands unless the orientations as given fit better on strong
      // evidence; a refused one (both refused) only where it fits better on strong evidence
      const std::vector<double> e0 = LineResiduals(*d, c0), et = LineResiduals(dt, ct);
      const std::vector<BicCandidate> given_first = {{&e0, c0.cost, 6.0}, {&et, ct.cost, 6.0}};
      const std::vector<BicCandidate> turned_first = {given_first[1], given_first[0]};
      const bool turned_stands =
          ct.usable() ? SelectByBic(turned_first, 0, params.strong_evidence_bic).chosen == 0
                      : SelectByBic(given_first, 0, params.strong_evidence_bic).chosen == 1;
      if (!turned_stands) return;
    }
  }
  *turned_out = std::move(turned);
  *d = std::move(dt);
  r->calibration = std::move(ct);
  r->gyro_heading_rad = std::move(eps);
}

}  // namespace

namespace internal {

double HeadingMissedRad(const ConstraintData& d,
                        const std::vector<double>& delta_rad,
                        const std::vector<double>& eps_rad) {
  const size_t n = delta_rad.size();
  if (n < 3 || eps_rad.size() != n) return 0;
  std::vector<double> gap(n);
  for (size_t k = 0; k < n; ++k) gap[k] = delta_rad[k] - eps_rad[k];
  double ss = 0;
  size_t counted = 0;
  for (size_t begin = 0; begin < n;) {
    size_t end = begin + 1;
    while (end < n && d.t_rel_s[end] - d.t_rel_s[begin] < kHeadingMissedWindowS &&
           d.t_rel_s[end] - d.t_rel_s[end - 1] <= kLongTimeGapS)
      ++end;
    if (end - begin >= 3) {
      const double t0 = d.t_rel_s[begin];
      const Line line = FitLine(d.t_rel_s, gap, begin, end, t0);
      for (size_t k = begin; k < end; ++k)
        ss += std::pow(gap[k] - line.a * (d.t_rel_s[k] - t0) - line.b, 2);
      counted += end - begin;
    }
    begin = end;
  }
  return counted ? std::sqrt(ss / counted) : 0.0;
}

size_t ZeroIndexOf(const Recording& rec, const PipelineParams& params) {
  if (std::isnan(params.zero_at_s)) return params.zero_index;
  const double t = params.zero_at_s;
  if (!(t >= rec.t_s.front() - 0.5 / rec.rate_hz() && t <= rec.t_s.back() + 0.5 / rec.rate_hz())) {
    char buf[160];
    std::snprintf(buf,
                  sizeof(buf),
                  "zero_at: %.3f s is outside the recording (%.3f to %.3f s)",
                  t,
                  rec.t_s.front(),
                  rec.t_s.back());
    throw std::invalid_argument(buf);
  }
  const auto it = std::lower_bound(rec.t_s.begin(), rec.t_s.end(), t);
  size_t k = std::min<size_t>(it - rec.t_s.begin(), rec.size() - 1);
  if (k > 0 && t - rec.t_s[k - 1] < rec.t_s[k] - t) --k;
  return k;
}

size_t NearestWithReference(const Recording& rec, size_t k) {
  if (!rec.has_reference || k >= rec.size() || rec.HasReferenceAt(k)) return k;
  size_t best = k;
  double best_dt = std::numeric_limits<double>::infinity();
  for (size_t j = k + 1; j < rec.size() && rec.t_s[j] - rec.t_s[k] < best_dt; ++j) {
    if (rec.HasReferenceAt(j)) {
      best = j, best_dt = rec.t_s[j] - rec.t_s[k];
      break;
    }
  }
  for (size_t j = k; j-- > 0 && rec.t_s[k] - rec.t_s[j] < best_dt;) {
    if (rec.HasReferenceAt(j)) {
      best = j;
      break;
    }
  }
  return best;
}

void RefuseAngles(Refusal refusal, const RefusalDetail& detail, PipelineResult* result) {
  result->calibration.identifiable = false;
  result->calibration.refusal = refusal;
  result->calibration.refusal_detail = detail;
  result->heading.delta_rad.clear();
  result->angles = JointAngles{};
}

RefusalDetail AxisSpreadDetail(const AxisSpread& spread, double limit_deg) {
  return {"axis_spread_deg",
          spread.max_deg(),
          limit_deg,
          std::numeric_limits<double>::quiet_NaN(),
          Finding::kNone,
          {{"time_deg", spread.time_deg}, {"fe_deg", spread.fe_deg}, {"ps_deg", spread.ps_deg}}};
}

double SaturationDeg(const Screened& screened, const PipelineParams& params) {
  constexpr double kSettleTimeConstants = 3.0;  // e^-3: 5 % of the error left
  const Recording& rec =
      screened.forward_fused ? *screened.forward_fused : screened.screening.recording;
  return kRadToDeg * SaturationErrorRms(screened.screening.saturation,
                                        rec,
                                        kSettleTimeConstants * params.fusion.tau_acc_s);
}

}  // namespace internal

namespace {

// Sensor 2's samples offset in time from sensor 1's (two clocks not synchronized, a logger's
// buffering): the constraint pairs each sample of sensor 1 with sensor 2's of the same row, and a
// lag of tens of milliseconds costs degrees. Lags up to kMaxLagS in steps of about 5 ms, on at
// most kSamples pairs. The RMS residual at the answer over the lags points to one (the answer was
// fitted at lag 0, which it therefore favours: its lowest lag, or the side its parabola through
// the neighbours of 0 leans to); from there the seed's line, refitted at each lag, moves to the
// neighbouring lag while that fits better. lag_s is where it ends when its RMS residual there is
// below two thirds of the line's refitted at lag 0, else 0.
struct TimeOffset {
  double lag_s = 0;
  double rms_at_lag = 0, rms_at_zero = 0;  // the line's [rad/s]
};

TimeOffset FindTimeOffset(const ConstraintData& d,
                          const CalibrationResult& c,
                          const std::vector<double>& delta,
                          const CalibrationParams& options) {
  constexpr double kMaxLagS = 0.1, kStepS = 0.005, kBetterBy = 2.0 / 3.0;
  constexpr size_t kSamples = 4000;
  TimeOffset out;
  const size_t n = d.size();
  const double dt = d.uniform_dt_s;
  if (dt <= 0 || delta.size() != n) return out;  // rows are not a constant time apart
  const long max_lag = std::lround(kMaxLagS / dt), step = std::max(1L, std::lround(kStepS / dt));
  if (max_lag < 1 || n < 4 * static_cast<size_t>(max_lag) + 10) return out;
  const size_t stride = std::max<size_t>(1, (n - 2 * max_lag) / kSamples);
  std::vector<size_t> rows;  // sensor 1's
  for (size_t k = max_lag; k + max_lag < n; k += stride) rows.push_back(k);
  // sensor 1's rows with sensor 2's lag rows later
  auto pairs_at = [&](long lag) {
    ConstraintData p;
    p.t_ref_s = d.t_ref_s;
    p.half_window_s = d.half_window_s;
    p.t_rel_s.reserve(rows.size());
    p.R_E1S1.reserve(rows.size());
    p.w_S1_E1.reserve(rows.size());
    p.R_E2S2.reserve(rows.size());
    p.w_S2_E2.reserve(rows.size());
    for (size_t k : rows) {
      p.t_rel_s.push_back(d.t_rel_s[k]);
      p.R_E1S1.push_back(d.R_E1S1[k]);
      p.w_S1_E1.push_back(d.w_S1_E1[k]);
      p.R_E2S2.push_back(d.R_E2S2[k + lag]);
      p.w_S2_E2.push_back(d.w_S2_E2[k + lag]);
    }
    return p;
  };
  // the lowest RMS residual over the lags at the answer (its axes and delta), or the side its
  // parabola through the neighbours of lag 0 leans to where that is lag 0
  auto rms_at = [&](long lag) {
    const ConstraintData p = pairs_at(lag);
    double ee = 0;
    for (size_t m = 0; m < rows.size(); ++m) {
      double e;
      const double dk = delta[rows[m]];
      EvaluateSampleCS(p, m, c.j1_S1, c.j2_S2, std::cos(dk), std::sin(dk), &e, nullptr);
      ee += e * e;
    }
    return std::sqrt(ee / rows.size());
  };
  std::map<long, double> r = {{0, rms_at(0)}};
  long lag = 0;
  for (long at = -max_lag / step * step; at <= max_lag; at += step) {
    if (at != 0) r[at] = rms_at(at);
    if (r[at] < r[lag]) lag = at;
  }
  if (lag == 0) {
    const double curvature = r[-step] - 2 * r[0] + r[step];
    const double vertex = curvature > 0 ? 0.5 * (r[-step] - r[step]) / curvature : 0.0;
    if (std::abs(vertex) > 0.25) lag = vertex > 0 ? step : -step;
  }
  if (lag == 0) return out;
  // the seed's line from the answer, refitted at a lag
  LinearHeadingParams line;
  line.j1 = SphericalAxis::FromVector(c.j1_S1);
  line.j2 = SphericalAxis::FromVector(c.j2_S2);
  line.a_rad_s = c.a_rad_s;
  line.b_rad = c.b_rad + c.a_rad_s * (d.t_ref_s - c.t_ref_s);
  // its RMS residual refitted at a lag, then the lag moved to a better neighbour while there is
  // one (the line refitted at a lag leans to it, so a scan at its axes alone would stay there)
  std::map<long, double> fitted;
  auto fitted_rms = [&](long at) {
    if (!fitted.count(at)) {
      const ConstraintData p = pairs_at(at);
      const LocalSolution sol =
          SolveGaussNewton(p, line, options, std::numeric_limits<double>::infinity());
      fitted[at] = std::sqrt(sol.cost / p.size());
    }
    return fitted[at];
  };
  for (;;) {
    long better = lag;
    for (long next : {lag - step, lag + step})
      if (std::abs(next) <= max_lag && fitted_rms(next) < fitted_rms(better)) better = next;
    if (better == lag) break;
    lag = better;
  }
  out.rms_at_lag = fitted_rms(lag);
  out.rms_at_zero = fitted_rms(0);
  if (out.rms_at_lag < kBetterBy * out.rms_at_zero) out.lag_s = lag * dt;
  return out;
}

}  // namespace

double GyroHeadingRangeRad(const PipelineResult& r) {
  if (r.gyro_heading_rad.empty()) return 0.0;
  const auto [lo, hi] = std::minmax_element(r.gyro_heading_rad.begin(), r.gyro_heading_rad.end());
  return *hi - *lo;
}

void PipelineParams::Validate() const {
  const internal::FieldCheck need("pipeline");
  need(smoother_axes_rounds >= 1, "smoother_axes_rounds", "must be at least 1");
  need(smoother_window_s > 0, "smoother_window_s", "must be positive [s]");
  need(smoother_start_windows >= 0, "smoother_start_windows", "must not be negative");
  need(smoother_window_heading_grid >= 1, "smoother_window_heading_grid", "must be at least 1");
  need(pwl_knot_spacing_s > 0, "pwl_knot_spacing_s", "must be positive [s]");
  need(spline_knot_spacing_s > 0, "spline_knot_spacing_s", "must be positive [s]");
  need(strong_evidence_bic >= 0 && std::isfinite(strong_evidence_bic),
       "strong_evidence_bic",
       "must be finite and not negative");
  need(min_mean_jn2 >= 0 && min_mean_jn2 <= 1, "min_mean_jn2", "must be in [0, 1]");
  for (double tau : fusion_tau_acc_choices_s)
    need(tau > 0 && std::isfinite(tau), "fusion_tau_acc_choices_s", "each must be positive [s]");
  // (0 s: FlexibleStarts' windows never advanced, and pwl or spline looped for ever)
  need(flexible_window_s > 0, "flexible_window_s", "must be positive [s]");
  need(gyro_lowpass != GyroLowpass::kFixed ||
           (gyro_lowpass_hz > 0 && std::isfinite(gyro_lowpass_hz)),
       "gyro_lowpass_hz",
       "must be positive and finite [Hz]");
  need(std::all_of(gyro_lowpass_grid_hz.begin(),
                   gyro_lowpass_grid_hz.end(),
                   [](double hz) { return hz > 0 && std::isfinite(hz); }),
       "gyro_lowpass_grid_hz",
       "must hold positive, finite cut-offs [Hz]");
  need(max_heading_missed_deg > 0, "max_heading_missed_deg", "must be positive [deg]");
  need(max_angle_uncertainty_deg > 0, "max_angle_uncertainty_deg", "must be positive [deg]");
  need(gyro_lowpass_try_above_spread_deg >= 0,
       "gyro_lowpass_try_above_spread_deg",
       "must not be negative [deg]");
  need(joint != JointModel::kHinge ||
           (heading_model != HeadingModel::kPwl && heading_model != HeadingModel::kSpline),
       "heading_model",
       "pwl and spline are the elbow's: the hinge takes linear, smoother or auto");
  screening.Validate();
  hinge.Validate();
  calibration.Validate();
  tracking.Validate();
  smoother.Validate();
  flexible.Validate();
  fusion.Validate();
}

namespace {

constexpr double kLossScaleToNoise = 3.0;

Screened Screen(const Recording& input, const PipelineParams& params) {
  Screened s;
  s.orientation_source = params.orientation_source.value_or(fusion::DefaultSource(input));
  if (s.orientation_source == fusion::Source::kFile) {
    if (!input.has_quat())
      throw std::invalid_argument(
          "the recording has no quaternion columns: give orientations or fuse them (6d, 9d)");
    s.screening = ScreenRecording(input, params.screening);
  } else {
    // despike, then fuse: a spike integrated by the filter would stay in its heading
    ScreeningParams screening = params.screening;
    screening.check_conventions = false;
    s.screening = ScreenRecording(input, screening);
    // the gyro's clipped runs: the fusion takes the time after each from a backward pass
    std::array<std::vector<fusion::ClippedRun>, 2> clipped;
    for (const GyroSaturation& g : s.screening.saturation)
      for (const auto& [first, last] : g.runs)
        clipped[g.sensor - 1].push_back({first, last, g.axis});
    if (!s.screening.saturation.empty()) s.forward_fused.emplace();
    fusion::FuseOrientations(s.screening.recording,
                             s.orientation_source,
                             "<recording>",
                             params.fusion,
                             clipped,
                             s.forward_fused ? &*s.forward_fused : nullptr);
  }
  if (s.screening.conventions_ok && !input.rates_from_orientations)
    s.gyro_heading_rad = RelativeGyroHeading(s.screening.recording);
  return s;
}

// The two sensors' samples offset in time (clocks not synchronized): refused with the lag that
// fits, where pairing them that much apart lowers the constraint's residual.
void CheckTimeOffset(const Recording& rec,
                     const ConstraintData& d,
                     const PipelineParams& params,
                     PipelineResult* r_out) {
  PipelineResult& r = *r_out;
  // (a refused answer's delta is the line's)
  std::vector<double> delta = r.heading.delta_rad;
  if (delta.size() != d.size()) {
    delta.resize(d.size());
    for (size_t k = 0; k < d.size(); ++k) delta[k] = r.calibration.Delta(rec.t_s[k]);
  }
  const TimeOffset offset = FindTimeOffset(d, r.calibration, delta, params.calibration);
  if (offset.lag_s != 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    r.calibration.identifiable = false;
    r.calibration.refusal = Refusal::kSensorsOffsetInTime;
    r.calibration.refusal_detail = {"sensor2_lag_s",
                                    offset.lag_s,
                                    nan,
                                    nan,
                                    Finding::kNone,
                                    {{"rms_residual_at_zero_rad_s", offset.rms_at_zero},
                                     {"rms_residual_at_lag_rad_s", offset.rms_at_lag}}};
  }
}

// The signs of the axes, then the angles from the zero point on src; false where they are
// refused (sensors exchanged, a reference that disagrees).
bool ComputeAngles(const Recording& src,
                   const Recording& rec,
                   const ConstraintData& d,
                   const PipelineParams& params,
                   PipelineResult* r_out) {
  PipelineResult& r = *r_out;
  // (t_r must have reference angles: where its markers were occluded, the nearest sample with)
  r.zero_index = NearestWithReference(src, ZeroIndexOf(rec, params));
  r.signs = ResolveAxisSigns(
      src, r.calibration.j1_S1, r.calibration.j2_S2, r.heading.delta_rad, r.zero_index);
  if (const Verdict v = ExchangedSensorsVerdict(src,
                                                r.signs,
                                                r.calibration.j1_S1,
                                                r.calibration.j2_S2,
                                                r.heading.delta_rad,
                                                r.zero_index);
      v.refused()) {
    RefuseAngles(v.refusal, v.detail, &r);
    return false;
  }
  r.calibration.j1_S1 *= r.signs.s1;
  r.calibration.j2_S2 *= r.signs.s2;
  r.calibration.carrying_angle_deg *= r.signs.s1 * r.signs.s2;
  r.angles = ComputeJointAngles(
      src, r.calibration.j1_S1, r.calibration.j2_S2, r.heading.delta_rad, true, r.zero_index);
  if (const Verdict v =
          ReferenceMistakeVerdict(src, r.angles, r.signs.reference_rms_deg, d.uniform_dt_s);
      v.refused()) {
    RefuseAngles(v.refusal, v.detail, &r);
    return false;
  }
  return true;
}

// The axes' jackknife over tenths of the recording, the angles' spread over its folds and
// their stated uncertainty (with the orientations' error the carrying angle's std shows, which
// is returned, and the gyros' clipped runs leave: SaturationDeg) [deg].
double StateUncertainty(const Recording& src,
                        const ConstraintData& d,
                        double saturation_deg,
                        PipelineResult* r_out) {
  PipelineResult& r = *r_out;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> folds;
  double carrying_std_deg = 0;  // the orientations' error the carrying angle shows [deg]
  r.calibration.axis_spread = AxisSpreadOf(d,
                                           r.calibration.j1_S1,
                                           r.calibration.j2_S2,
                                           r.heading.delta_rad,
                                           r.angles.fe_deg,
                                           r.angles.ps_deg,
                                           10,
                                           &folds);
  // the angles with each fold's axes (their zero point as the answer's)
  std::vector<std::vector<double>> fe(folds.size()), ps(folds.size());
  for (size_t c = 0; c < folds.size(); ++c) {
    const JointAngles a = ComputeJointAngles(
        src, folds[c].first, folds[c].second, r.heading.delta_rad, true, r.zero_index);
    fe[c] = a.fe_deg;
    ps[c] = a.ps_deg;
  }
  const AngleUncertainty u =
      AngleUncertaintyOf(r.angles.fe_deg, r.angles.ps_deg, r.angles.carrying_deg, fe, ps);
  r.angle_se.fe_deg = u.fe_se_deg;
  r.angle_se.ps_deg = u.ps_se_deg;
  r.angle_uncertainty.saturation_deg = saturation_deg;
  r.angle_uncertainty.fe_deg = std::hypot(u.fe_deg, saturation_deg);
  r.angle_uncertainty.ps_deg = std::hypot(u.ps_deg, saturation_deg);
  carrying_std_deg = u.carrying_std_deg;
  return carrying_std_deg;
}

// The verdicts on a fitted answer: the axes' spread, a heading the model did not follow, and
// angles whose stated uncertainty is beyond the limit.
void PostFitVerdicts(const Screened& screened,
                     const ConstraintData& d,
                     const PipelineParams& params,
                     double carrying_std_deg,
                     PipelineResult* r_out) {
  PipelineResult& r = *r_out;
  const AxisSpread& spread = r.calibration.axis_spread;
  if (spread.max_deg() > params.calibration.max_axis_spread_deg) {
    RefuseAngles(
        Refusal::kAxisSpread, AxisSpreadDetail(spread, params.calibration.max_axis_spread_deg), &r);
  } else if (r.gyro_heading_rad.empty() && !screened.gyro_heading_rad.empty()) {
    // the heading left in the orientations: did the model follow it?
    const double missed = HeadingMissedRad(d, r.heading.delta_rad, screened.gyro_heading_rad);
    if (missed > params.max_heading_missed_deg * kDegToRad) {
      r.calibration.heading_missed_deg = missed * kRadToDeg;
      RefuseAngles(Refusal::kHeadingNotFollowed,
                   {"heading_missed_deg", missed * kRadToDeg, params.max_heading_missed_deg},
                   &r);
    }
  }
  if (const double u = !r.calibration.usable()
                           ? 0.0
                           : std::max(r.angle_uncertainty.fe_deg, r.angle_uncertainty.ps_deg);
      u > params.max_angle_uncertainty_deg) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    RefuseAngles(Refusal::kAnglesUncertain,
                 {"angle_uncertainty_deg",
                  u,
                  params.max_angle_uncertainty_deg,
                  nan,
                  Finding::kNone,
                  {{"carrying_std_deg", carrying_std_deg}}},
                 &r);
  }
}

// The whole method on the screened recording with the constraint's gyros low-passed at
// cutoff_hz (0: as recorded).
PipelineResult RunPipelineAt(const Screened& screened,
                             const PipelineParams& given,
                             double cutoff_hz) {
  PipelineParams params = given;  // (the loss scale floored, the jumps, below)
  PipelineResult r;
  r.gyro_lowpass_hz = cutoff_hz;
  r.orientation_source = screened.orientation_source;
  r.screening = screened.screening;
  // the constraint's view of the screened recording: its gyros low-passed (soft mounts)
  Recording constrained = r.screening.recording;
  if (cutoff_hz > 0) LowPassGyros(cutoff_hz, &constrained);
  ConstraintData d = PrepareConstraintData(constrained);  // for every model below
  // a robust loss's scale below the residuals' own noise makes every sample an outlier (a
  // Cauchy scale of 1e-6 rad/s gave axes 4.5 to 12 deg off): floored at kLossScaleToNoise times
  // the gyro noise floor the data show
  if (params.calibration.loss != LossKind::kNone) {
    const double floor_rad_s = kLossScaleToNoise * NoiseFloor(d);
    params.calibration.loss_scale_rad_s =
        std::max(params.calibration.loss_scale_rad_s, floor_rad_s);
    params.tracking.loss_scale_rad_s = std::max(params.tracking.loss_scale_rad_s, floor_rad_s);
  }
  r.loss_scale_rad_s = params.calibration.loss_scale_rad_s;
  r.calibration = Calibrate(d, params.calibration);
  Recording turned;
  if (params.gyro_heading != GyroHeading::kOff)
    TakeOutGyroHeading(params, constrained, screened.gyro_heading_rad, &turned, &d, &r);
  // what the heading model and everything after it see: the constraint's view, with the gyro
  // heading taken out where it is
  const Recording& rec = r.gyro_heading_rad.empty() ? constrained : turned;
  if (!r.screening.conventions_ok) {
    r.calibration.identifiable = false;
    r.calibration.refusal = Refusal::kConvention;
    r.calibration.refusal_detail = r.screening.convention;
    return r;
  }
  auto t0 = std::chrono::steady_clock::now();
  const HeadingModel model = params.heading_model;
  if (model == HeadingModel::kSmoother || model == HeadingModel::kAuto) {
    // low-passed rates make the residuals correlated over the filter's time constant, where the
    // smoother's evidence for a jump (a step within a block or two) is not to be trusted, and the
    // filter smears a jump anyway: the low-passed constraint's delta(t) wanders but does not jump
    if (cutoff_hz > 0) params.smoother.allow_jumps = false;
    ChooseSmoother(rec, d, params, &r);
  } else if (model == HeadingModel::kLinear ? r.calibration.usable() : r.calibration.converged) {
    ChooseAmongLines(rec, d, params, &r);
  }
  if (r.calibration.converged) CheckTimeOffset(rec, d, params, &r);
  if (!r.calibration.usable()) {
    r.heading.delta_rad.clear();
    return r;
  }
  r.tracking_ms = MsSince(t0);

  t0 = std::chrono::steady_clock::now();
  Recording view_without_reference;
  const Recording* src = &rec;
  if (!params.use_reference && rec.has_reference) {
    view_without_reference = rec;
    view_without_reference.has_reference = false;
    src = &view_without_reference;
  }
  if (!ComputeAngles(*src, rec, d, params, &r)) return r;
  const double carrying_std_deg = StateUncertainty(*src, d, SaturationDeg(screened, params), &r);
  PostFitVerdicts(screened, d, params, carrying_std_deg, &r);
  r.angles_ms = MsSince(t0);
  if (!r.gyro_heading_rad.empty() && !r.heading.delta_rad.empty()) {
    // delta(t) of the screened recording: the model's and the turn taken out before it
    for (size_t k = 0; k < d.size(); ++k) r.heading.delta_rad[k] += r.gyro_heading_rad[k];
    SetSummaryLine(d, r.heading.delta_rad, &r.calibration);
  }
  return r;
}

// the axis spread of a usable answer; infinity for a refused one
double SpreadOrInfinity(const PipelineResult& r) {
  return r.calibration.usable() ? r.calibration.axis_spread.max_deg()
                                : std::numeric_limits<double>::infinity();
}

// The elbow model, with the low-pass as PipelineParams::gyro_lowpass says.
PipelineResult RunElbow(const Screened& screened, const PipelineParams& params, double rate_hz) {
  if (params.gyro_lowpass == GyroLowpass::kOff) return RunPipelineAt(screened, params, 0);
  if (params.gyro_lowpass == GyroLowpass::kFixed)
    return RunPipelineAt(screened, params, params.gyro_lowpass_hz);
  // auto: the gyros as recorded, and where that answer is refused or not pinned well, each
  // candidate cut-off; the answer with the smallest axis spread wins
  PipelineResult best = RunPipelineAt(screened, params, 0);
  const CalibrationResult& c = best.calibration;
  if (c.usable() ? c.axis_spread.max_deg() <= params.gyro_lowpass_try_above_spread_deg
                 : !LowpassMayHelp(c.refusal))
    return best;
  std::vector<LowpassTrial> tried = {{0.0, SpreadOrInfinity(best)}};
  for (double hz : LowpassCandidatesHz(params.gyro_lowpass_grid_hz, rate_hz)) {
    PipelineResult r = RunPipelineAt(screened, params, hz);
    tried.push_back({hz, SpreadOrInfinity(r)});
    if (SpreadOrInfinity(r) < SpreadOrInfinity(best)) best = std::move(r);
  }
  best.gyro_lowpass_tried = std::move(tried);
  return best;
}

// The rate of delta(t) per sample of a result: its delta(t)'s (central differences), or its
// line's slope where only the line is known; empty where neither is.
std::vector<double> HeadingRate(const PipelineResult& r, const Recording& rec) {
  const size_t n = rec.size();
  const std::vector<double>& delta = r.heading.delta_rad;
  if (delta.size() == n && n >= 2) {
    std::vector<double> rate(n);
    for (size_t k = 0; k < n; ++k) {
      const size_t a = k > 0 ? k - 1 : 0, b = std::min(k + 1, n - 1);
      const double dt = rec.t_s[b] - rec.t_s[a];
      // (across a long gap delta may step: no rate there)
      rate[k] = dt > 0 && dt < 2 * kLongTimeGapS ? (delta[b] - delta[a]) / dt : 0.0;
    }
    return rate;
  }
  if (r.calibration.converged) return std::vector<double>(n, r.calibration.a_rad_s);
  return {};
}

// the method once on a recording (RunPipeline less the rates-from-orientations iteration)
PipelineResult RunOnce(const Recording& input, const PipelineParams& params) {
  const Screened screened = Screen(input, params);
  if (params.joint == JointModel::kHinge) return RunHinge(screened, params);
  PipelineResult elbow = RunElbow(screened, params, input.rate_hz());
  if (params.joint == JointModel::kElbow || params.heading_model == HeadingModel::kPwl ||
      params.heading_model == HeadingModel::kSpline)
    return elbow;
  // auto: a refused elbow answer of the degenerate kind, or a usable one whose two axes are both
  // the hinge's (within kSameAxisDeg, the line's hinge fit): one hinge moves, and the elbow's
  // other axis is free (the moving hinge's axis as j2 fits with any j1)
  HingeResult line;
  const bool have_line = elbow.calibration.usable();
  if (have_line) {
    // (the elbow's screened recording is the hinge's: the low-pass feeds the constraint only)
    const ConstraintData d = PrepareConstraintData(screened.screening.recording);
    line = FitHingeLine(d, params.calibration, params.hinge);
    constexpr double kSameAxisDeg = 20.0;
    auto apart_deg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      return AngleBetweenAxes(a, b, true) * kRadToDeg;  // up to sign
    };
    if (!line.converged || line.rms_misfit_deg > params.hinge.max_misfit_deg ||
        apart_deg(line.j1_S1, elbow.calibration.j1_S1) > kSameAxisDeg ||
        apart_deg(line.j1_S2, elbow.calibration.j2_S2) > kSameAxisDeg)
      return elbow;
  } else if (!HingeMayAnswer(elbow.calibration.refusal)) {
    return elbow;
  }
  PipelineResult hinge = RunHinge(screened, params, have_line ? &line : nullptr);
  if (hinge.calibration.usable()) return hinge;
  if (!elbow.calibration.usable() && hinge.calibration.refusal != Refusal::kNotAHinge)
    elbow.calibration.as_hinge = {hinge.calibration.refusal, hinge.calibration.refusal_detail};
  return elbow;
}

}  // namespace

// Where the rates come from the orientations (a .sto, a generic CSV without gyros), each
// sensor's rate carries its orientations' heading drift about the vertical: in E1 the relative
// rate is the true one plus d delta / dt ez (the heading model's own derivative), which the
// constraint would take for joint motion. It is taken out by a fixed point: sensor 2's rates get
// d delta / dt R2^T ez from the previous answer's delta(t), until its line's slope settles
// (kRateHeadingRounds at most).
constexpr int kRateHeadingRounds = 4;
constexpr double kRateHeadingSettledRadS = 1e-4;

// The larger of an answer's stated FE and PS uncertainties (the hinge's angle alone); infinite
// where it is refused.
double StatedUncertainty(const PipelineResult& r) {
  if (!r.calibration.usable()) return std::numeric_limits<double>::infinity();
  const double fe = r.angle_uncertainty.fe_deg, ps = r.angle_uncertainty.ps_deg;
  return std::isnan(ps) ? fe : std::max(fe, ps);
}

// Whether the fusion restarts within the recording: a time gap longer than it bridges
// (fusion/recording_fusion.h), after which each part's orientations start afresh.
bool FusionRestarts(const Recording& rec) {
  const std::vector<TimeGap> gaps = rec.TimeGaps();
  return std::any_of(gaps.begin(), gaps.end(), [](const TimeGap& g) { return g.is_long(); });
}

// RunOnce with fused orientations at each accelerometer time constant offered
// (PipelineParams::fusion_tau_acc_choices_s), keeping the one whose answer states the smallest
// uncertainty where it beats the given time constant's by the margin. Not where the fusion
// restarts: each restart's settling shows in the carrying angle for about one time constant,
// so the shorter ones look more constant there whatever they do to the rest (on the gaps
// sweep's 2 s gaps the choice doubled some trials' FE error). Not for a hinge answer either:
// the hinge's stated uncertainty is its axis's misfit, blind to the orientations' error about
// the axis, which is the hinge angle's (on parts of the real pendulum a time constant whose
// misfit was 8 % lower doubled the angle's error std); a candidate's hinge answer is not taken.
PipelineResult RunOnceChoosingFusion(const Recording& input, const PipelineParams& params) {
  constexpr double kFusionTauMargin = 0.1;
  PipelineResult given = RunOnce(input, params);
  if (given.orientation_source == fusion::Source::kFile) return given;
  given.fusion_tau_acc_s = params.fusion.tau_acc_s;
  if (FusionRestarts(input) || given.joint_model == JointModel::kHinge) return given;
  const double given_u = StatedUncertainty(given);
  PipelineResult best;
  double best_u = std::numeric_limits<double>::infinity();
  for (double tau : params.fusion_tau_acc_choices_s) {
    if (tau == params.fusion.tau_acc_s) continue;
    PipelineParams p = params;
    p.fusion.tau_acc_s = tau;
    PipelineResult r = RunOnce(input, p);
    const double u = r.joint_model == JointModel::kHinge ? std::numeric_limits<double>::infinity()
                                                         : StatedUncertainty(r);
    if (u < best_u) {
      best = std::move(r);
      best.fusion_tau_acc_s = tau;
      best_u = u;
    }
  }
  if (std::isfinite(best_u) && best_u < (1 - kFusionTauMargin) * given_u) return best;
  return given;
}

// The answer's statement of the reference's clock (PipelineResult::reference_clock), once, on
// the answer kept (the candidates' answers do not need it).
PipelineResult WithReferenceClock(const Recording& input, PipelineResult r) {
  if (r.angles.zeroed_from_reference)
    r.reference_clock = EstimateReferenceClock(input, r.angles, UniformSpacing(input.t_s));
  return r;
}

PipelineResult RunPipeline(const Recording& input, const PipelineParams& params) {
  params.Validate();
  PipelineResult r = RunOnceChoosingFusion(input, params);
  if (!input.rates_from_orientations) return WithReferenceClock(input, std::move(r));
  Recording rec = input;
  for (int round = 0; round < kRateHeadingRounds; ++round) {
    const std::vector<double> rate = HeadingRate(r, rec);
    if (rate.empty()) break;
    for (size_t k = 0; k < rec.size(); ++k)
      rec.w_S2[k] =
          input.w_S2[k] + rate[k] * (rec.q_E2S2[k].conjugate() * Eigen::Vector3d::UnitZ());
    PipelineResult next = RunOnce(rec, params);
    const bool settled =
        next.calibration.converged && r.calibration.converged &&
        std::abs(next.calibration.a_rad_s - r.calibration.a_rad_s) < kRateHeadingSettledRadS;
    r = std::move(next);
    if (settled) break;
  }
  return WithReferenceClock(input, std::move(r));
}

BicChoice SelectByBic(const std::vector<BicCandidate>& c,
                      size_t reference,
                      double strong_evidence) {
  if (c.empty() || reference >= c.size())
    throw std::invalid_argument("SelectByBic: no candidates, or the reference is not one");
  BicChoice out;
  const std::vector<double>& e = *c[reference].residuals;
  const size_t n = e.size();
  double num = 0;
  for (size_t k = 1; k < n; ++k) num += e[k] * e[k - 1];
  const double cost = c[reference].cost;
  out.lag1_correlation = std::clamp(cost > 0 ? num / cost : 0.0, 0.0, 0.99);
  const double rho = out.lag1_correlation;
  out.n_eff = std::max(2.0, n * (1 - rho) / (1 + rho));
  for (const BicCandidate& x : c)
    out.bic.push_back(out.n_eff * std::log(std::max(x.cost, 1e-300)) +
                      x.parameters * std::log(out.n_eff));
  // from the simplest model up, a richer one replaces the current only on strong evidence
  // (a BIC lower by more than strong_evidence; 10 is "very strong" by Kass & Raftery)
  std::vector<size_t> order(c.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return c[a].parameters < c[b].parameters;
  });
  out.chosen = order.front();
  for (size_t i : order)
    if (out.bic[i] < out.bic[out.chosen] - strong_evidence) out.chosen = i;
  return out;
}

void SetLoss(PipelineParams& params, LossKind loss) {
  params.calibration.loss = params.tracking.loss = loss;
}

void SetLossScale(PipelineParams& params, double scale_rad_s) {
  params.calibration.loss_scale_rad_s = params.tracking.loss_scale_rad_s = scale_rad_s;
}

void SetKnotSpacing(PipelineParams& params, double spacing_s) {
  params.pwl_knot_spacing_s = params.spline_knot_spacing_s = spacing_s;
}

Recording WithSensor2Lag(const Recording& rec, double lag_s) {
  if (lag_s == 0) return rec;
  if (!rec.TimeGaps().empty())
    throw std::invalid_argument(
        "sensor2_lag: the recording's time column has gaps, so its rows are not a constant time "
        "apart");
  const double rate = rec.rate_hz();
  const long rows = std::lround(lag_s * rate);
  if (rows == 0 || std::abs(rows / rate - lag_s) > 0.01 / rate) {
    char buf[200];
    std::snprintf(buf,
                  sizeof(buf),
                  "sensor2_lag: %g s is not a whole number of samples at %g Hz (nearest: %g s)",
                  lag_s,
                  rate,
                  rows / rate);
    throw std::invalid_argument(buf);
  }
  return rec.PairSensor2Later(rows);
}

}  // namespace elbowcal
