// The elbow's heading model, chosen from the data: the seed's line, its tracker and the flexible
// pwl / spline models by BIC (ChooseAmongLines), the heading smoother and its refinements against
// the line (ChooseSmoother).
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

namespace elbowcal::internal {
namespace {

struct AxesStart {
  Eigen::Vector3d j1, j2;
  double a, b, t_ref;
  bool converged = true;  // the calibration the axes come from
};

AxesStart StartOf(const CalibrationResult& c) {
  return {c.j1_S1, c.j2_S2, c.a_rad_s, c.b_rad, c.t_ref_s, c.converged};
}

// adds s to starts unless both its axes are within 2 deg of a start already there
void AddIfNew(const AxesStart& s, std::vector<AxesStart>* starts) {
  for (const AxesStart& k : *starts)
    if (AngleBetweenAxes(s.j1, k.j1, true) < 2 * kDegToRad &&
        AngleBetweenAxes(s.j2, k.j2, true) < 2 * kDegToRad)
      return;
  starts->push_back(s);
}

// the seed's calibration on the samples with t in [t0, t1], added to starts when usable and new
void AddWindowStart(const ConstraintData& d,
                    double t0,
                    double t1,
                    const CalibrationParams& options,
                    std::vector<AxesStart>* starts) {
  const auto [lo, hi] = d.Within(t0, t1);
  const CalibrationResult wc = Calibrate(d.Slice(lo, hi), options);
  if (wc.usable()) AddIfNew(StartOf(wc), starts);
}

// the whole recording's linear calibration, and linear calibrations of windows of
// params.flexible_window_s every half window
std::vector<AxesStart> FlexibleStarts(const Recording& rec,
                                      const ConstraintData& d,
                                      const CalibrationResult& c,
                                      const PipelineParams& params) {
  std::vector<AxesStart> starts = {StartOf(c)};
  const double w = params.flexible_window_s;
  if (rec.duration_s() < 1.5 * w) return starts;
  for (double t0 = rec.t_s.front(); t0 + w <= rec.t_s.back() + 0.5 * w; t0 += 0.5 * w) {
    const double t1 = std::min(t0 + w, rec.t_s.back());
    AddWindowStart(d, std::max(rec.t_s.front(), t1 - w), t1, params.calibration, &starts);
    if (t1 >= rec.t_s.back()) break;
  }
  return starts;
}

// the state-space smoother of delta(t) (heading_smoother.h), alternating with the axes, from the
// line's axes and from lines fitted on a few windows (a wandering delta is nearly straight there)
struct SmootherFit {
  Eigen::Vector3d j1, j2;
  HeadingSmootherResult heading;
  bool axes_converged = false;
  // the cross-validation score of the last round's choice (NaN: no choice made there)
  double cv_last = std::numeric_limits<double>::quiet_NaN();
};

// whether the line stands against a fit: the fit's score is not cv_tolerance below the line's
// (false where either is NaN)
bool LineStands(double fit_cv, double line_cv, const HeadingSmootherParams& p) {
  return fit_cv * (1 + p.cv_tolerance) >= line_cv;
}

// the score of the line (q = 0, no jumps) among a fit's models (NaN: not tried)
double LineScore(const HeadingSmootherResult& h) {
  for (const HeadingSmootherResult::Tried& t : h.tried)
    if (t.q_rad2_s3 == 0 && !t.jumps) return t.cv_cost;
  return std::numeric_limits<double>::quiet_NaN();
}

// the refinement of a first fit: in each round the axes and delta(t) by joint Gauss-Newton at the
// fit's model, then delta(t) at those axes with the first fit's rate-change intensity (the last
// round choosing it again among its grid neighbours)
// line_cv: the line's score where the line stands unless the fit scores 2% below it (NaN: none);
// a fit that does not is not refined further
void RefineSmootherFit(const ConstraintData& d,
                       const PipelineParams& params,
                       double line_cv,
                       SmootherFit* fit) {
  const std::vector<HeadingSmootherResult::Tried> tried = fit->heading.tried;
  HeadingSmootherParams fixed = params.smoother;
  fixed.fixed_q = fit->heading.q_rad2_s3;
  fixed.search_path = false;
  // the first fit's candidate jumps are offered again in every round (with better axes a jump
  // the first fit did not model may pay for itself); where it had none, none are tried
  const std::vector<double> candidates = fit->heading.candidate_jump_t_rel_s;
  fixed.allow_jumps = params.smoother.allow_jumps && !candidates.empty();
  // the last round chooses q again among the first choice and its grid neighbours: the first
  // fit's axes (a window's line) were worse, and axis errors make a smoother delta(t) look better
  // in the cross-validation (a q ten times too small on an independent generator)
  HeadingSmootherParams last = fixed;
  const std::vector<double>& grid = params.smoother.q_grid;
  const auto at = std::find(grid.begin(), grid.end(), fixed.fixed_q);
  if (params.smoother.fixed_q < 0 && params.smoother.allow_wander && at != grid.end()) {
    const size_t i = at - grid.begin();
    last.fixed_q = -1;
    last.q_grid.assign(grid.begin() + (i > 0 ? i - 1 : 0),
                       grid.begin() + std::min(grid.size(), i + 2));
  }
  // the first round keeps the first fit's choice of jumps, which must still pay for themselves
  // one by one (not scored against the model without them again: the last round chooses anew)
  HeadingSmootherParams first = fixed;
  first.allow_jumps = fixed.allow_jumps && !fit->heading.jump_t_rel_s.empty();
  first.jumps_only = true;
  std::vector<HeadingSmootherResult::Tried> tried_last;
  // the axes and delta(t) by joint Gauss-Newton at the current model (q and jumps), then delta(t)
  // alone at those axes, where the model may be chosen again
  auto refine = [&](const HeadingSmootherParams& smoother) {
    const HeadingSmootherResult& h = fit->heading;
    fit->axes_converged = false;
    internal::RefineJointly(d,
                            params.smoother,
                            h.q_rad2_s3,
                            h.jump_t_rel_s,
                            h.sigma_rad_s,
                            5,
                            &fit->j1,
                            &fit->j2,
                            &fit->heading.delta_rad,
                            &fit->axes_converged);
    fit->heading = SmoothHeading(
        d, PrepareFixedAxes(d, fit->j1, fit->j2), smoother, fit->heading.delta_rad, candidates);
  };
  for (int round = 0; round < params.smoother_axes_rounds; ++round) {
    const bool is_last = round + 1 == params.smoother_axes_rounds;
    const double q = fit->heading.q_rad2_s3;
    const size_t jumps = fit->heading.jump_t_rel_s.size();
    refine(is_last ? last : round == 0 ? first : fixed);
    if (is_last && last.fixed_q < 0) {
      tried_last = fit->heading.tried;
      fit->cv_last = fit->heading.cv_cost;
    }
    // the last round chose another model than the axes were refined at: once more at it
    if (is_last && !LineStands(fit->cv_last, line_cv, params.smoother) &&
        (fit->heading.q_rad2_s3 != q || fit->heading.jump_t_rel_s.size() != jumps)) {
      HeadingSmootherParams chosen = fixed;
      chosen.fixed_q = fit->heading.q_rad2_s3;
      refine(chosen);
    }
  }
  // what the choices of q were made from: the first fit's, then the last round's
  fit->heading.tried = tried;
  fit->heading.tried.insert(fit->heading.tried.end(), tried_last.begin(), tried_last.end());
}

// params.smoother_start_windows windows of params.smoother_window_s spread over recordings of
// two windows or more
void AddSmootherWindowStarts(const Recording& rec,
                             const ConstraintData& d,
                             const PipelineParams& params,
                             std::vector<AxesStart>* starts) {
  const double w = params.smoother_window_s;
  const int count = params.smoother_start_windows;
  if (count <= 0 || rec.duration_s() < 2 * w) return;
  // (a window's line is a start, refined with delta(t) after: a coarser scan than the recording's)
  CalibrationParams window = params.calibration;
  window.heading_grid = params.smoother_window_heading_grid;
  for (int i = 0; i < count; ++i) {
    const double t0 = rec.t_s.front() + (rec.duration_s() - w) * (i + 0.5) / count;
    AddWindowStart(d, t0, t0 + w, window, starts);
  }
}

}  // namespace

Line FitLine(const std::vector<double>& t,
             const std::vector<double>& y,
             size_t begin,
             size_t end,
             double t0) {
  const size_t n = end - begin;
  double st = 0, sy = 0, stt = 0, sty = 0;
  for (size_t k = begin; k < end; ++k) {
    const double tk = t[k] - t0;
    st += tk;
    sy += y[k];
    stt += tk * tk;
    sty += tk * y[k];
  }
  const double den = n * stt - st * st;
  Line line;
  line.a = den > 0 ? (n * sty - st * sy) / den : 0.0;
  line.b = n ? (sy - line.a * st) / n : 0.0;
  return line;
}

void SetSummaryLine(const ConstraintData& d,
                    const std::vector<double>& delta,
                    CalibrationResult* c) {
  const Line line = FitLine(d.t_rel_s, delta, 0, d.size(), 0.0);
  c->a_rad_s = line.a;
  c->b_rad = d.size() ? WrapPi(line.b) : 0.0;
  c->t_ref_s = d.t_ref_s;
}

void ChooseAmongLines(const Recording& rec,
                      const ConstraintData& d,
                      const PipelineParams& params,
                      PipelineResult* result) {
  PipelineResult& r = *result;
  const CalibrationResult c = r.calibration;
  const size_t n = rec.size();
  const HeadingModel model = params.heading_model;

  // the candidate delta(t) models, each with its axes
  struct Candidate {
    std::string name;
    Eigen::Vector3d j1, j2;
    std::vector<double> delta;
    double p = 0;  // number of parameters
    double knots_s = 0;
    int iterations = 0;
    bool converged = true;
  };
  std::vector<Candidate> candidates;
  // the seed's line is a candidate for every model: a flexible delta(t) must earn its
  // parameters, or where the constraint hardly sees the heading it follows what it cannot see
  // (a real chain whose windows pin delta to tens of degrees: FE 36 to 50 deg off with pwl and
  // spline alone)
  Candidate line{"linear", c.j1_S1, c.j2_S2, std::vector<double>(n), 6.0};
  for (size_t k = 0; k < n; ++k) line.delta[k] = c.Delta(rec.t_s[k]);
  candidates.push_back(line);
  if (model == HeadingModel::kLinear) {
    r.heading = TrackHeading(rec, c.j1_S1, c.j2_S2, c.a_rad_s, c.b_rad, c.t_ref_s, params.tracking);
    candidates.push_back({"linear+tracking",
                          c.j1_S1,
                          c.j2_S2,
                          r.heading.delta_rad,
                          4.0 + 2.0 * std::max(1.0, rec.duration_s() / params.tracking.window_s)});
  }
  // starts of the flexible models, shared by pwl and spline: the axes of the whole recording's
  // line and of lines fitted on short windows, where a bending delta(t) is nearly straight, each
  // with delta(t) from tracking with those axes (computed once, when a flexible model is asked for)
  struct FlexibleStart {
    AxesStart axes;
    std::vector<double> delta;
  };
  std::vector<FlexibleStart> flexible_starts;
  if (model == HeadingModel::kPwl || model == HeadingModel::kSpline) {
    for (const AxesStart& s : FlexibleStarts(rec, d, c, params)) {
      const bool is_line = s.j1 == c.j1_S1 && s.j2 == c.j2_S2 && !r.heading.delta_rad.empty();
      flexible_starts.push_back(
          {s,
           is_line ? r.heading.delta_rad
                   : TrackHeading(rec, s.j1, s.j2, s.a, s.b, s.t_ref, params.tracking).delta_rad});
    }
  }
  FlexibleOptions flexible_options = params.flexible;
  flexible_options.loss =
      RobustLoss::Make(params.calibration.loss, params.calibration.loss_scale_rad_s);
  for (auto [name, which, kind, spacing] :
       {std::tuple{
            "pwl", HeadingModel::kPwl, HeadingBasis::kPiecewiseLinear, params.pwl_knot_spacing_s},
        std::tuple{"spline",
                   HeadingModel::kSpline,
                   HeadingBasis::kCubicSpline,
                   params.spline_knot_spacing_s}}) {
    if (model != which) continue;
    if (rec.duration_s() < 2 * spacing) continue;  // no more freedom than the line
    HeadingBasis basis;
    FlexibleSolution f;
    f.cost = std::numeric_limits<double>::infinity();
    for (const FlexibleStart& s : flexible_starts) {
      HeadingBasis b;
      const FlexibleSolution g = CalibrateFlexible(d,
                                                   s.axes.j1,
                                                   s.axes.j2,
                                                   s.delta,
                                                   kind,
                                                   spacing,
                                                   params.calibration.solver,
                                                   flexible_options,
                                                   &b);
      if (g.cost < f.cost) {
        f = g;
        basis = b;
      }
    }
    if (!f.converged) continue;  // a flexible fit that did not converge is no candidate
    Candidate cand{name,
                   f.params.j1.Vector(),
                   f.params.j2.Vector(),
                   std::vector<double>(n),
                   4.0 + basis.size,
                   spacing,
                   f.iterations,
                   f.converged};
    for (size_t k = 0; k < n; ++k) cand.delta[k] = basis.Delta(f.params.coeffs, d.t_rel_s[k]);
    // a flexible delta(t) can turn sensor 2's axis after sensor 1's, making j1 and j2 nearly
    // parallel in the world: j_n and so every residual vanish, a perfect but meaningless fit.
    // A real elbow keeps them near perpendicular (|j_n| = cos(carrying angle)): refuse such fits
    double jn2 = 0;
    const Eigen::Vector3d u1 = cand.j1.normalized(), u2 = cand.j2.normalized();
    for (size_t k = 0; k < n; ++k) jn2 += 1 - std::pow(AxesDot(d, k, u1, u2, cand.delta[k]), 2);
    if (jn2 / n < params.min_mean_jn2) continue;
    candidates.push_back(std::move(cand));
  }

  // residuals and costs; the effective number of independent residuals (residuals of smooth
  // motion are correlated from sample to sample: N_eff = N (1 - rho) / (1 + rho), rho their lag-1
  // correlation)
  // (with a robust loss, cost is sum rho(e^2) and the correlation uses the IRLS-weighted residuals)
  const RobustLoss loss =
      RobustLoss::Make(params.calibration.loss, params.calibration.loss_scale_rad_s);
  std::vector<std::vector<double>> e(candidates.size(), std::vector<double>(n));
  std::vector<double> cost(candidates.size(), 0.0);
  for (size_t i = 0; i < candidates.size(); ++i) {
    for (size_t k = 0; k < n; ++k) {
      EvaluateSample(
          d, k, candidates[i].j1, candidates[i].j2, candidates[i].delta[k], &e[i][k], nullptr);
      double rho = e[i][k] * e[i][k], drho = 1.0;
      if (loss.kind != LossKind::kNone) loss.Evaluate(rho, &rho, &drho);
      cost[i] += rho;
      e[i][k] *= std::sqrt(drho);
    }
  }
  // rho from the line's residuals where there is one: a line that misfits correlates its
  // residuals and so asks more evidence of the flexible models, which keeps the seed's model
  // wherever the data do not clearly need more
  // (under pwl or spline the best fit's: the line's misfit would ask more evidence than any
  // flexible model can give on a bending delta(t))
  size_t reference = std::min_element(cost.begin(), cost.end()) - cost.begin();
  if (model == HeadingModel::kLinear) reference = 0;
  std::vector<BicCandidate> fits;
  for (size_t i = 0; i < candidates.size(); ++i) fits.push_back({&e[i], cost[i], candidates[i].p});
  const BicChoice choice = SelectByBic(fits, reference, params.strong_evidence_bic);
  r.model_bic.clear();
  for (size_t i = 0; i < candidates.size(); ++i)
    r.model_bic.emplace_back(candidates[i].name, choice.bic[i]);
  const size_t chosen = choice.chosen;
  const Candidate& pick = candidates[chosen];
  r.heading_model = pick.name;
  r.knot_spacing_s = pick.knots_s;
  r.heading.delta_rad = pick.delta;
  r.calibration.j1_S1 = pick.j1;
  r.calibration.j2_S2 = pick.j2;
  if (pick.knots_s > 0) {
    // the flexible model's axes and delta(t): its own diagnostics and verdict (the line's may not
    // hold for it)
    r.calibration.iterations += pick.iterations;
    r.calibration.converged = r.calibration.converged && pick.converged;
    SetSummaryLine(d, pick.delta, &r.calibration);
    DiagnoseTrack(d, params.calibration, pick.delta, &r.calibration);
  }
}

void ChooseSmoother(const Recording& rec,
                    const ConstraintData& d,
                    const PipelineParams& params,
                    PipelineResult* result) {
  PipelineResult& r = *result;
  const CalibrationResult& line = r.calibration;
  const size_t n = rec.size();
  auto fit_from = [&](const AxesStart& s, const HeadingSmootherParams& smoother) {
    // the smoother from a start's axes, with its line as a first delta(t)
    std::vector<double> line_delta(n);
    for (size_t k = 0; k < n; ++k) line_delta[k] = s.a * (rec.t_s[k] - s.t_ref) + s.b;
    return SmootherFit{s.j1,
                       s.j2,
                       SmoothHeading(d, PrepareFixedAxes(d, s.j1, s.j2), smoother, line_delta),
                       s.converged};
  };
  // the seed's line is the answer: its delta(t) per sample
  auto answer_with_line = [&] {
    r.heading_model = "linear";
    r.heading.delta_rad.resize(n);
    for (size_t k = 0; k < n; ++k) r.heading.delta_rad[k] = line.Delta(rec.t_s[k]);
  };
  auto straight = [](const SmootherFit& f) {
    return f.heading.q_rad2_s3 == 0 && f.heading.jump_t_rel_s.empty();
  };
  // from the line's axes first, when the line is an answer: where the evidence asks for no more
  // than the line, the seed's line it is (the same model, estimated jointly with the axes;
  // refining would keep q = 0 and no jumps), and no other start is needed
  SmootherFit best;  // from the line's axes when the line is usable
  std::vector<AxesStart> starts;
  if (line.converged) starts.push_back(StartOf(line));
  double line_cv = std::numeric_limits<double>::quiet_NaN();  // the line's score at its axes
  if (line.usable()) {
    best = fit_from(starts.front(), params.smoother);
    line_cv = LineScore(best.heading);
    if (params.heading_model == HeadingModel::kAuto && straight(best)) {
      r.smoother = best.heading;
      answer_with_line();
      return;
    }
  }
  // else lines on windows, where a wandering delta is nearly straight, may give better axes: the
  // start whose axes fit best with delta free per block (the smoother runs once, from it)
  AddSmootherWindowStarts(rec, d, params, &starts);
  if (starts.empty()) return;  // the line's verdict stands
  size_t best_start = 0;
  double best_profile = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < starts.size() && starts.size() > 1; ++i) {
    const double c =
        ProfileCost(d, PrepareFixedAxes(d, starts[i].j1, starts[i].j2), params.smoother);
    if (c < best_profile) {
      best_profile = c;
      best_start = i;
    }
  }
  const bool line_start = line.converged && best_start == 0;
  if (!line.usable() || !line_start) best = fit_from(starts[best_start], params.smoother);
  RefineSmootherFit(d,
                    params,
                    params.heading_model == HeadingModel::kAuto
                        ? line_cv
                        : std::numeric_limits<double>::quiet_NaN(),
                    &best);
  // the smoother's models contain the line (q = 0, no jumps): a fit that did not converge or
  // fits worse than a usable line failed (blocks of a single sample at 10 Hz, say); the line
  // stands
  // nor where the refined fit's axes predict the held-out data no better than the line's axes
  // with the line (a flexible delta(t) and the axes fitted together can follow the inclination
  // errors of a short recording, which the cross-validation then shows)
  if (params.heading_model == HeadingModel::kAuto && line.usable() &&
      (!best.axes_converged || best.heading.cost > line.cost ||
       LineStands(best.cv_last, line_cv, params.smoother))) {
    answer_with_line();
    return;
  }
  r.smoother = best.heading;
  r.heading_model = "smoother";
  r.heading.delta_rad = best.heading.delta_rad;
  CalibrationResult& c = r.calibration;
  c.j1_S1 = best.j1;
  c.j2_S2 = best.j2;
  SetSummaryLine(d, best.heading.delta_rad, &c);
  c.converged = best.axes_converged;
  DiagnoseTrack(d, params.calibration, best.heading.delta_rad, &c);
}

}  // namespace elbowcal::internal
