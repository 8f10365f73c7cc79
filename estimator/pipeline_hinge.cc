// The hinge model's run on the screened recording (estimator/hinge.h): its heading, verdict,
// signed angle and uncertainty.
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
#include "estimator/hinge.h"
#include "estimator/internal/axis_refinement.h"
#include "estimator/internal/pipeline_steps.h"
#include "estimator/internal/validate.h"
#include "estimator/joint_constraint.h"

namespace elbowcal::internal {

Verdict HingeVerdict(const HingeResult& h,
                     const ConstraintData& d,
                     const CalibrationParams& c,
                     const HingeParams& p) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double duration = d.size() ? 2 * d.half_window_s : 0.0;
  if (d.size() < c.min_samples || duration < c.min_duration_s)
    return {Refusal::kTooShort,
            {"duration_s",
             duration,
             c.min_duration_s,
             nan,
             Finding::kNone,
             {{"samples", static_cast<double>(d.size())},
              {"min_samples", static_cast<double>(c.min_samples)}}}};
  if (h.relative_singular_value < p.min_relative_singular_value)
    return {Refusal::kIllConditioned,
            {"relative_singular_value",
             h.relative_singular_value,
             p.min_relative_singular_value,
             nan,
             Finding::kWeakestHeading}};
  if (!h.converged)
    return {Refusal::kNotConverged,
            {"", nan, nan, nan, Finding::kNone, {{"iterations", double(h.iterations)}}}};
  if (h.rms_rate_deg_s < p.min_hinge_rate_deg_s)
    return {Refusal::kNotMoving,
            {"rms_hinge_rate_deg_s", h.rms_rate_deg_s, p.min_hinge_rate_deg_s}};
  if (h.angle_spread_deg < p.min_angle_spread_deg)
    return {Refusal::kHingeNotTurning,
            {"hinge_angle_spread_deg", h.angle_spread_deg, p.min_angle_spread_deg}};
  if (h.rms_misfit_deg > p.max_misfit_deg)
    return {Refusal::kNotAHinge, {"hinge_misfit_deg", h.rms_misfit_deg, p.max_misfit_deg}};
  if (h.axis_tilt_deg < p.min_axis_tilt_deg)
    return {Refusal::kHeadingUnobservable,
            {"hinge_axis_tilt_deg",
             h.axis_tilt_deg,
             p.min_axis_tilt_deg,
             nan,
             Finding::kHingeAxisNearVertical}};
  return {};
}

HingeMirror MirrorOf(const HingeResult& h, const std::vector<double>& delta_rad) {
  HingeMirror m{h, delta_rad};
  m.hinge.j1_S2 = -h.j1_S2;
  m.hinge.line.b_rad = std::remainder(h.line.b_rad + kPi, 2 * kPi);
  for (double& x : m.delta_rad) x += kPi;
  return m;
}

namespace {

// the recording's reference FE angles per sample (NaN where it has none)
std::vector<double> ReferenceFeDeg(const Recording& rec) {
  std::vector<double> reference(rec.size(), std::numeric_limits<double>::quiet_NaN());
  for (size_t k = 0; k < rec.size(); ++k)
    if (rec.HasReferenceAt(k)) reference[k] = rec.ref_fe_deg[k];
  return reference;
}

// the per-sample chord |R1 j1 - Rz R2 j2| of a hinge fit, as residuals for the BIC
std::vector<double> HingeChords(const ConstraintData& d,
                                const HingeResult& h,
                                const std::vector<double>& delta) {
  std::vector<double> e(d.size());
  for (size_t k = 0; k < d.size(); ++k)
    e[k] = (d.R_E1S1[k] * h.j1_S1 - Rz(delta[k]) * (d.R_E2S2[k] * h.j1_S2)).norm();
  return e;
}

std::vector<double> HingeLineDelta(const ConstraintData& d, const HingeResult& h) {
  std::vector<double> delta(d.size());
  for (size_t k = 0; k < d.size(); ++k) delta[k] = h.line.Delta(d.t_rel_s[k]);
  return delta;
}

// The gyro heading taken out of the hinge's orientations as for the elbow: under kOn, or under
// kAuto unless the orientations as given fit the line better on strong evidence (or the turned
// fit does not converge). *rec, *d, *h become the turned ones; r->gyro_heading_rad is set.
void TakeOutHingeGyroHeading(const PipelineParams& params,
                             const std::vector<double>& eps,
                             Recording* rec,
                             ConstraintData* d,
                             HingeResult* h,
                             PipelineResult* r) {
  if (params.gyro_heading == GyroHeading::kOff || eps.empty()) return;
  Recording turned = *rec;
  for (size_t k = 0; k < eps.size(); ++k) turned.q_E2S2[k] = Rz(eps[k]) * turned.q_E2S2[k];
  ConstraintData dt = PrepareConstraintData(turned);
  HingeResult ht = FitHingeLine(dt, params.calibration, params.hinge);
  bool take = params.gyro_heading == GyroHeading::kOn;
  if (!take && ht.converged) {
    take = !h->converged;
    if (!take) {
      const std::vector<double> e0 = HingeChords(*d, *h, HingeLineDelta(*d, *h));
      const std::vector<double> et = HingeChords(dt, ht, HingeLineDelta(dt, ht));
      const std::vector<BicCandidate> turned_first = {{&et, ht.cost, 6.0}, {&e0, h->cost, 6.0}};
      take = SelectByBic(turned_first, 0, params.strong_evidence_bic).chosen == 0;
    }
  }
  if (!take) return;
  *rec = std::move(turned);
  *d = std::move(dt);
  *h = ht;
  r->gyro_heading_rad = eps;
}

// delta(t) of the hinge under heading models smoother and auto: the elbow's smoother on the
// hinge's heading residual, alternating with the axes' closed form (a line that misses by far
// more than the misfit limit is no hinge: the smoother is not tried). Sets r->heading_model.
void FollowHingeHeading(const ConstraintData& d,
                        const PipelineParams& params,
                        HingeResult* h,
                        std::vector<double>* delta,
                        PipelineResult* r) {
  r->heading_model = "linear";
  if (!h->converged || params.heading_model == HeadingModel::kLinear ||
      h->rms_misfit_deg > 2 * params.hinge.max_misfit_deg)
    return;
  HeadingSmootherParams smoother = params.smoother;
  smoother.carrying_std_deg = std::max(smoother.carrying_std_deg, 1.0);  // tells the branches
  for (int round = 0; round < params.smoother_axes_rounds; ++round) {
    const FixedAxesResidual f = PrepareHingeFixedAxes(d, h->j1_S1, h->j1_S2);
    r->smoother = SmoothHeading(d, f, smoother, *delta);
    *delta = r->smoother.delta_rad;
    HingeAxesFor(HingeMoment(d, *delta), &h->j1_S1, &h->j1_S2);
  }
  const bool line = r->smoother.q_rad2_s3 == 0 && r->smoother.jump_t_rel_s.empty();
  r->heading_model = line ? "linear" : "smoother";
}

// The mirror answer (hinge.h) taken where it fits better. Returns whether neither fits better on
// strong evidence, or the axis is within min_tilt_deg of the horizontal: the data cannot tell the
// two hinge angles apart.
bool TakeBetterMirror(const ConstraintData& d,
                      double strong_evidence_bic,
                      double min_tilt_deg,
                      HingeResult* h,
                      std::vector<double>* delta) {
  if (!h->converged) return false;
  auto [m, mirror_delta] = MirrorOf(*h, *delta);
  DiagnoseHinge(d, mirror_delta, &m);
  if (m.cost < h->cost) {
    std::swap(*h, m);
    std::swap(*delta, mirror_delta);
  }
  const std::vector<double> e = HingeChords(d, *h, *delta), em = HingeChords(d, m, mirror_delta);
  const std::vector<BicCandidate> mirror_first = {{&em, m.cost, 6.0}, {&e, h->cost, 6.0}};
  // the two differ by the sign of the axis's vertical part, which the orientations' own
  // inclination error moves: below min_tilt_deg from the horizontal it is not the axis's
  return SelectByBic(mirror_first, 0, strong_evidence_bic).chosen != 1 ||
         90.0 - h->axis_tilt_deg < min_tilt_deg;
}

// The std of the hinge angle's error against the reference angles (NaN: none), at the better
// sign; infinity without a sample of both.
double ErrorStdAgainst(const std::vector<double>& angle, const std::vector<double>& reference) {
  std::vector<double> plus, minus;
  for (size_t k = 0; k < angle.size() && k < reference.size(); ++k) {
    if (std::isnan(reference[k])) continue;
    plus.push_back(angle[k] - reference[k]);
    minus.push_back(angle[k] + reference[k]);
  }
  if (plus.size() < 2) return std::numeric_limits<double>::infinity();
  return std::min(Summarize(plus).std, Summarize(minus).std);
}

// Where the mirror answer fits the constraint as well, the recording's reference angles may
// tell the two apart: the branch whose hinge angle follows them (its error std at most
// kMirrorReferenceRatio of the other's) is taken. Returns whether they told them apart.
bool MirrorFromReference(const Recording& rec,
                         const ConstraintData& d,
                         const PipelineParams& params,
                         HingeResult* h,
                         std::vector<double>* delta) {
  constexpr double kMirrorReferenceRatio = 0.5;
  if (!params.use_reference || !rec.has_reference) return false;
  const std::vector<double> reference = ReferenceFeDeg(rec);
  auto [m, mirror_delta] = MirrorOf(*h, *delta);
  const double own = ErrorStdAgainst(HingeAngleDeg(d, h->j1_S1, h->j1_S2, *delta, 0), reference);
  const double mirror =
      ErrorStdAgainst(HingeAngleDeg(d, m.j1_S1, m.j1_S2, mirror_delta, 0), reference);
  if (own <= kMirrorReferenceRatio * mirror) return true;
  if (!(mirror <= kMirrorReferenceRatio * own)) return false;
  DiagnoseHinge(d, mirror_delta, &m);
  *h = m;
  *delta = std::move(mirror_delta);
  return true;
}

// Where the mirror answer fits as well and elbowcal fused the orientations with the
// magnetometer (--fusion 9d), their common heading tells the two apart: both sensors' earth
// frames point at magnetic north, so the heading offset as given (the model's with the gyro
// heading taken out added back) is the field's disturbance, tens of degrees, not 180. The branch
// whose offset averages within 60 deg of zero (mean cosine at least 0.5) is taken; where neither
// does (a field disturbed that much), none. Returns whether it told them apart.
bool MirrorFromCommonHeading(const Screened& screened,
                             const ConstraintData& d,
                             const PipelineResult& r,
                             HingeResult* h,
                             std::vector<double>* delta) {
  constexpr double kMinMeanCos = 0.5;
  if (screened.orientation_source != fusion::Source::k9D || delta->empty()) return false;
  double mean_cos = 0;
  for (size_t k = 0; k < delta->size(); ++k)
    mean_cos += std::cos((*delta)[k] + (r.gyro_heading_rad.empty() ? 0.0 : r.gyro_heading_rad[k]));
  mean_cos /= delta->size();
  if (mean_cos >= kMinMeanCos) return true;
  if (!(mean_cos <= -kMinMeanCos)) return false;
  HingeMirror m = MirrorOf(*h, *delta);
  DiagnoseHinge(d, m.delta_rad, &m.hinge);
  *h = std::move(m.hinge);
  *delta = std::move(m.delta_rad);
  return true;
}

// the verdict where the mirror answer fits as well: the heading not observable, unless the
// verdict refuses for a reason of its own already
Verdict MirrorVerdict(const HingeResult& h, const Verdict& verdict) {
  if (verdict.refused()) return verdict;
  return {Refusal::kHeadingUnobservable,
          {"hinge_mirror_misfit_deg",
           h.mirror_misfit_deg,
           h.rms_misfit_deg,
           std::numeric_limits<double>::quiet_NaN(),
           Finding::kHingeMirrorFitsAsWell,
           {{"hinge_axis_tilt_deg", h.axis_tilt_deg}}}};
}

// The hinge angle with its zero point (t_r) and sign: with reference angles the sign whose angle
// follows the reference's (both about their means, *h's axes flipped with it) and the reference's
// value at t_r; without, the axis's sign is arbitrary. Sets r->zero_index, r->signs.how and
// r->angles.zeroed_from_reference.
std::vector<double> SignedHingeAngle(const Recording& rec,
                                     const ConstraintData& d,
                                     const std::vector<double>& delta,
                                     const PipelineParams& params,
                                     HingeResult* h,
                                     PipelineResult* r) {
  const bool with_reference = params.use_reference && rec.has_reference;
  r->zero_index = with_reference ? NearestWithReference(rec, ZeroIndexOf(rec, params))
                                 : ZeroIndexOf(rec, params);
  std::vector<double> angle = HingeAngleDeg(d, h->j1_S1, h->j1_S2, delta, r->zero_index);
  r->signs.how = "the hinge axis's sign is arbitrary without reference angles";
  if (!with_reference) return angle;
  const std::vector<double> reference = ReferenceFeDeg(rec);
  if (AgainstReference(angle, reference)) {
    h->j1_S1 = -h->j1_S1;
    h->j1_S2 = -h->j1_S2;
    for (double& a : angle) a = -a;
  }
  r->signs.how = "reference angles";
  if (rec.HasReferenceAt(r->zero_index)) {
    const double offset = rec.ref_fe_deg[r->zero_index];
    for (double& a : angle) a += offset;
    r->angles.zeroed_from_reference = true;
  }
  return angle;
}

// The hinge axes' jackknife spread and the angle's: its standard error with each fold's axes,
// and the stated uncertainty with the misfit's share and the clipped runs' (SaturationDeg)
// (PipelineResult::angle_uncertainty).
void HingeUncertainty(const Recording& rec,
                      const ConstraintData& d,
                      const std::vector<double>& delta,
                      const std::vector<double>& angle,
                      const HingeResult& h,
                      double saturation_deg,
                      PipelineResult* r) {
  const double offset = r->angles.zeroed_from_reference ? rec.ref_fe_deg[r->zero_index] : 0.0;
  const HingeSpread s = HingeSpreadOf(d, delta, angle, h, r->zero_index, offset, saturation_deg);
  r->calibration.axis_spread = s.axes;
  r->angle_se.fe_deg = s.angle_se_deg;
  r->angle_uncertainty.saturation_deg = saturation_deg;
  r->angle_uncertainty.fe_deg = s.uncertainty_deg;
}

}  // namespace

HingeSpread HingeSpreadOf(const ConstraintData& d,
                          const std::vector<double>& delta,
                          const std::vector<double>& angle,
                          const HingeResult& h,
                          size_t zero_index,
                          double offset_deg,
                          double saturation_deg) {
  HingeSpread out;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> folds;
  out.axes = HingeAxisSpread(d, delta, angle, 10, &folds);
  std::vector<std::vector<double>> fold_angles;
  for (const auto& [a1, a2] : folds) {
    // (each fold's sign as the answer's, which the reference may have flipped)
    const double s = a1.dot(h.j1_S1) < 0 ? -1.0 : 1.0;
    fold_angles.push_back(HingeAngleDeg(d, s * a1, s * a2, delta, zero_index));
    if (offset_deg != 0)
      for (double& x : fold_angles.back()) x += offset_deg;
  }
  out.angle_se_deg = AngleSpreadOf(angle, fold_angles);
  out.uncertainty_deg = HingeAngleUncertainty(out.angle_se_deg, h.rms_misfit_deg, saturation_deg);
  return out;
}

double HingeAngleUncertainty(double angle_se_deg, double rms_misfit_deg, double saturation_deg) {
  return std::sqrt(std::pow(angle_se_deg, 2) + std::pow(rms_misfit_deg, 2) / 2 +
                   std::pow(saturation_deg, 2));
}

bool AgainstReference(const std::vector<double>& angle, const std::vector<double>& reference) {
  double ma = 0, mr = 0, dot = 0;
  size_t n = 0;
  for (size_t k = 0; k < angle.size() && k < reference.size(); ++k)
    if (!std::isnan(reference[k])) ma += angle[k], mr += reference[k], ++n;
  if (n) ma /= n, mr /= n;
  for (size_t k = 0; k < angle.size() && k < reference.size(); ++k)
    if (!std::isnan(reference[k])) dot += (angle[k] - ma) * (reference[k] - mr);
  return dot < 0;
}

HingeWindowFit FitHingeWindow(const ConstraintData& d,
                              const CalibrationParams& calibration,
                              const HingeParams& hinge,
                              double strong_evidence_bic) {
  HingeWindowFit out;
  out.hinge = FitHingeLine(d, calibration, hinge);
  out.delta_rad = HingeLineDelta(d, out.hinge);
  DiagnoseHinge(d, out.delta_rad, &out.hinge);
  out.mirror_ambiguous = TakeBetterMirror(
      d, strong_evidence_bic, hinge.min_mirror_tilt_deg, &out.hinge, &out.delta_rad);
  out.verdict = HingeVerdict(out.hinge, d, calibration, hinge);
  if (out.mirror_ambiguous) out.verdict = MirrorVerdict(out.hinge, out.verdict);
  return out;
}

PipelineResult RunHinge(const Screened& screened,
                        const PipelineParams& params,
                        const HingeResult* line) {
  PipelineResult r;
  r.joint_model = JointModel::kHinge;
  r.orientation_source = screened.orientation_source;
  r.screening = screened.screening;
  CalibrationResult& c = r.calibration;
  c.solver = "hinge";
  c.carrying_angle_deg = std::numeric_limits<double>::quiet_NaN();
  if (!r.screening.conventions_ok) {
    c.refusal = Refusal::kConvention;
    c.refusal_detail = r.screening.convention;
    return r;
  }
  const auto t0 = std::chrono::steady_clock::now();
  Recording rec = r.screening.recording;
  ConstraintData d = PrepareConstraintData(rec);
  HingeResult h = line ? *line : FitHingeLine(d, params.calibration, params.hinge);
  const std::vector<double>& eps = screened.gyro_heading_rad;
  TakeOutHingeGyroHeading(params, eps, &rec, &d, &h, &r);
  std::vector<double> delta = HingeLineDelta(d, h);
  FollowHingeHeading(d, params, &h, &delta, &r);
  DiagnoseHinge(d, delta, &h);
  bool mirror_ambiguous =
      TakeBetterMirror(d, params.strong_evidence_bic, params.hinge.min_mirror_tilt_deg, &h, &delta);
  mirror_ambiguous = mirror_ambiguous && !MirrorFromReference(rec, d, params, &h, &delta) &&
                     !MirrorFromCommonHeading(screened, d, r, &h, &delta);
  r.tracking_ms = c.solve_ms = MsSince(t0);
  c.converged = h.converged;
  c.iterations = h.iterations;
  c.starts = 1;
  c.cost = h.cost;
  c.rms_residual = h.rms_misfit_deg * kDegToRad;
  c.rms_fe_rate_deg_s = h.rms_rate_deg_s;
  c.j1_S1 = h.j1_S1;
  c.j2_S2 = h.j1_S2;
  const Verdict verdict =
      mirror_ambiguous ? MirrorVerdict(h, HingeVerdict(h, d, params.calibration, params.hinge))
                       : HingeVerdict(h, d, params.calibration, params.hinge);
  c.refusal = verdict.refusal;
  c.refusal_detail = verdict.detail;
  c.identifiable = c.refusal == Refusal::kNone || c.refusal == Refusal::kNotConverged;
  r.hinge = h;
  if (!c.usable()) {
    SetSummaryLine(d, delta, &c);
    return r;
  }

  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<double> angle = SignedHingeAngle(rec, d, delta, params, &h, &r);
  c.j1_S1 = h.j1_S1;
  c.j2_S2 = h.j1_S2;
  r.hinge = h;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.angles.fe_deg = angle;
  r.angles.carrying_deg.assign(angle.size(), nan);
  r.angles.ps_deg.assign(angle.size(), nan);
  r.heading.delta_rad = delta;
  HingeUncertainty(rec, d, delta, angle, h, SaturationDeg(screened, params), &r);
  if (c.axis_spread.max_deg() > params.calibration.max_axis_spread_deg) {
    RefuseAngles(Refusal::kAxisSpread,
                 AxisSpreadDetail(c.axis_spread, params.calibration.max_axis_spread_deg),
                 &r);
    return r;
  }
  if (r.gyro_heading_rad.empty() && !eps.empty()) {
    const double missed = HeadingMissedRad(d, delta, eps);
    if (missed > params.max_heading_missed_deg * kDegToRad) {
      c.heading_missed_deg = missed * kRadToDeg;
      RefuseAngles(Refusal::kHeadingNotFollowed,
                   {"heading_missed_deg", missed * kRadToDeg, params.max_heading_missed_deg},
                   &r);
      return r;
    }
  }
  if (!r.gyro_heading_rad.empty())
    for (size_t k = 0; k < d.size(); ++k) r.heading.delta_rad[k] += r.gyro_heading_rad[k];
  SetSummaryLine(d, r.heading.delta_rad, &c);
  r.angles_ms = MsSince(t1);
  return r;
}

}  // namespace elbowcal::internal
