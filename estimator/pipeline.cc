#include "estimator/pipeline.h"

#include <chrono>
#include <algorithm>
#include <cstdio>
#include <cmath>
#include <sstream>

#include "common/rotation.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void JsonVec(std::ostringstream& o, const double* v, int n) {
  o << "[";
  for (int i = 0; i < n; ++i) o << (i ? ", " : "") << v[i];
  o << "]";
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

PipelineResult RunPipeline(const Recording& rec, const PipelineParams& params) {
  PipelineResult r;
  r.calibration = Calibrate(rec, params.calibration);
  if (!r.calibration.usable()) return r;

  auto t0 = std::chrono::steady_clock::now();
  const CalibrationResult& c = r.calibration;
  r.heading = TrackHeading(rec, c.j1_S1, c.j2_S2, c.a_rad_s, c.b_rad, c.t_ref_s, params.tracking);
  // the whole-recording line, and the choice between it and the tracker
  {
    const ConstraintData d = PrepareConstraintData(rec);
    const size_t n = rec.size();
    std::vector<double> linear(n), e_lin(n);
    double cl = 0, ct = 0, e = 0;
    for (size_t k = 0; k < n; ++k) {
      linear[k] = c.Delta(rec.t_s[k]);
      EvaluateSample(d, k, c.j1_S1, c.j2_S2, linear[k], &e_lin[k], nullptr);
      cl += e_lin[k] * e_lin[k];
      EvaluateSample(d, k, c.j1_S1, c.j2_S2, r.heading.delta_rad[k], &e, nullptr);
      ct += e * e;
    }
    // residuals of smooth motion are strongly correlated from sample to sample: count the
    // effective number of independent ones, N (1 - rho) / (1 + rho), rho the lag-1 correlation
    double num = 0;
    for (size_t k = 1; k < n; ++k) num += e_lin[k] * e_lin[k - 1];
    const double rho = std::clamp(cl > 0 ? num / cl : 0.0, 0.0, 0.99);
    const double n_eff = std::max(2.0, n * (1 - rho) / (1 + rho));
    const double p_tracked = 2.0 * std::max(1.0, rec.duration_s() / params.tracking.window_s);
    auto bic = [n_eff](double cost, double p) {
      return n_eff * std::log(std::max(cost, 1e-300)) + p * std::log(n_eff);
    };
    r.cost_linear = cl;
    r.cost_tracked = ct;
    r.bic_linear = bic(cl, 2.0);
    r.bic_tracked = bic(ct, p_tracked);
    r.delta_model = params.delta_model == "auto" ? (r.bic_linear <= r.bic_tracked ? "linear" : "tracked")
                                                 : params.delta_model;
    if (r.delta_model == "linear") r.heading.delta_rad = linear;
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
  r.signs = ResolveAxisSigns(*src, c.j1_S1, c.j2_S2, r.heading.delta_rad, params.zero_index);
  r.calibration.j1_S1 *= r.signs.s1;
  r.calibration.j2_S2 *= r.signs.s2;
  r.calibration.carrying_angle_deg *= r.signs.s1 * r.signs.s2;
  r.angles = ComputeJointAngles(*src, r.calibration.j1_S1, r.calibration.j2_S2, r.heading.delta_rad,
                                true, params.zero_index);
  r.angles_ms = MsSince(t0);
  return r;
}

std::string PipelineResultToJson(const PipelineResult& r, const PipelineParams& params,
                                 const Recording& rec) {
  const CalibrationResult& c = r.calibration;
  std::ostringstream o;
  o.precision(17);
  o << "{\n";
  o << "  \"j1\": ";
  JsonVec(o, c.j1_S1.data(), 3);
  o << ",\n  \"j2\": ";
  JsonVec(o, c.j2_S2.data(), 3);
  o << ",\n  \"heading\": {\"a_rad_per_s\": " << c.a_rad_s << ", \"b_rad\": " << c.b_rad
    << ", \"t_ref_s\": " << c.t_ref_s << "},\n";
  o << "  \"carrying_angle_deg\": " << c.carrying_angle_deg << ",\n";
  o << "  \"converged\": " << (c.converged ? "true" : "false") << ",\n";
  o << "  \"identifiable\": " << (c.identifiable ? "true" : "false") << ",\n";
  o << "  \"reason\": " << JsonString(c.reason) << ",\n";
  o << "  \"iterations\": " << c.iterations << ",\n";
  o << "  \"starts\": " << c.starts << ",\n";
  o << "  \"rms_residual\": " << c.rms_residual << ",\n";
  o << "  \"singular_values\": ";
  JsonVec(o, c.singular_values.data(), 6);
  o << ",\n  \"rms_fe_rate_deg_s\": " << c.rms_fe_rate_deg_s << ",\n";
  o << "  \"rms_ps_rate_deg_s\": " << c.rms_ps_rate_deg_s << ",\n";
  o << "  \"solver\": " << JsonString(c.solver) << ",\n";
  o << "  \"solve_ms\": " << c.solve_ms << ",\n";
  o << "  \"signs_from\": " << JsonString(r.signs.how) << ",\n";
  o << "  \"zero_point\": "
    << JsonString(r.angles.zeroed_from_reference
                      ? "reference angles at t = " + std::to_string(rec.t_s[params.zero_index]) + " s"
                      : "neutral pose of the axes (eqs. 11, 12); FE and PS offsets are arbitrary")
    << ",\n";
  o << "  \"delta_model\": " << JsonString(r.delta_model) << ",\n";
  o << "  \"delta_model_bic\": {\"linear\": " << r.bic_linear << ", \"tracked\": " << r.bic_tracked << "},\n";
  o << "  \"tracking\": {\"window_s\": " << params.tracking.window_s
    << ", \"step_s\": " << params.tracking.step_s << ", \"windows\": " << r.heading.windows.size()
    << "},\n";
  o << "  \"samples\": " << rec.size() << ",\n";
  o << "  \"duration_s\": " << rec.duration_s() << "\n";
  o << "}\n";
  return o.str();
}

std::string AnglesToCsv(const PipelineResult& r, const Recording& rec) {
  std::string out = "t,fe_deg,carrying_deg,ps_deg,delta_deg\n";
  char line[200];
  for (size_t k = 0; k < rec.size() && k < r.angles.fe_deg.size(); ++k) {
    std::snprintf(line, sizeof(line), "%.17g,%.6f,%.6f,%.6f,%.6f\n", rec.t_s[k], r.angles.fe_deg[k],
                  r.angles.carrying_deg[k], r.angles.ps_deg[k], Wrap180(r.heading.delta_rad[k] * kRadToDeg));
    out += line;
  }
  return out;
}

}  // namespace elbowcal
