#include "runner/results_io.h"

#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

#include "common/rotation.h"

namespace elbowcal {
namespace {

using nlohmann::ordered_json;

// non-finite numbers have no JSON spelling: null
ordered_json Number(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

ordered_json Vec(const double* v, int n) {
  ordered_json a = ordered_json::array();
  for (int i = 0; i < n; ++i) a.push_back(Number(v[i]));
  return a;
}

}  // namespace

std::string PipelineResultToJson(const PipelineResult& r,
                                 const PipelineParams& params,
                                 const Recording& rec) {
  const CalibrationResult& c = r.calibration;
  ordered_json j;
  j["j1"] = Vec(c.j1_S1.data(), 3);
  j["j2"] = Vec(c.j2_S2.data(), 3);
  j["heading"] = {{"a_rad_per_s", Number(c.a_rad_s)},
                  {"b_rad", Number(c.b_rad)},
                  {"t_ref_s", Number(c.t_ref_s)}};
  j["carrying_angle_deg"] = Number(c.carrying_angle_deg);
  j["converged"] = c.converged;
  j["identifiable"] = c.identifiable;
  j["reason"] = c.reason;
  j["iterations"] = c.iterations;
  j["starts"] = c.starts;
  j["rms_residual"] = Number(c.rms_residual);
  j["singular_values"] = Vec(c.singular_values.data(), 6);
  j["rms_fe_rate_deg_s"] = Number(c.rms_fe_rate_deg_s);
  j["rms_ps_rate_deg_s"] = Number(c.rms_ps_rate_deg_s);
  j["solver"] = c.solver;
  j["orientation_source"] = fusion::SourceName(r.orientation_source);
  j["solve_ms"] = Number(c.solve_ms);
  j["signs_from"] = r.signs.how;
  j["zero_point"] =
      r.angles.zeroed_from_reference
          ? "reference angles at t = " + std::to_string(rec.t_s[params.zero_index]) + " s"
          : "neutral pose of the axes (eqs. 11, 12); FE and PS offsets are arbitrary";
  j["noise_floor_rad_s"] = Number(c.noise_floor_rad_s);
  j["relative_residual"] = Number(c.relative_residual);
  j["rate_mismatch"] = Vec(r.screening.rate_mismatch, 2);
  j["despiked_samples"] = r.screening.spike_samples;
  j["heading_model"] = r.heading_model;
  if (!r.smoother.delta_rad.empty()) {
    const HeadingSmootherResult& h = r.smoother;
    ordered_json jumps = ordered_json::array(), tried = ordered_json::array();
    for (double t : h.jump_t_rel_s) jumps.push_back(Number(t + c.t_ref_s));
    for (const auto& m : h.tried)
      tried.push_back({{"q_rad2_per_s3", Number(m.q_rad2_s3)},
                       {"jumps", m.jumps},
                       {"cv_cost", Number(m.cv_cost)}});
    j["heading_smoother"] = {{"q_rad2_per_s3", Number(h.q_rad2_s3)},
                             {"sigma_rad_per_s", Number(h.sigma_rad_s)},
                             {"effective_parameters", Number(h.effective_parameters)},
                             {"jumps_t_s", jumps},
                             {"cv_cost", Number(h.cv_cost)},
                             {"tried", tried}};
  }
  j["knot_spacing_s"] = Number(r.knot_spacing_s);
  ordered_json bic = ordered_json::object();
  for (const auto& [name, value] : r.model_bic) bic[name] = Number(value);
  j["heading_model_bic"] = bic;
  j["tracking"] = {{"window_s", params.tracking.window_s},
                   {"step_s", params.tracking.step_s},
                   {"windows", r.heading.windows.size()}};
  j["samples"] = rec.size();
  j["duration_s"] = Number(rec.duration_s());
  return j.dump(2) + "\n";
}

std::string AnglesToCsv(const PipelineResult& r, const Recording& rec) {
  std::string out = "t,fe_deg,carrying_deg,ps_deg,delta_deg\n";
  char buf[32];
  auto put = [&](double x, char end) {
    const auto [p, ec] = std::to_chars(buf, buf + sizeof(buf), x);  // shortest round trip
    out.append(buf, p);
    out += end;
  };
  for (size_t k = 0; k < rec.size() && k < r.angles.fe_deg.size(); ++k) {
    put(rec.t_s[k], ',');
    put(r.angles.fe_deg[k], ',');
    put(r.angles.carrying_deg[k], ',');
    put(r.angles.ps_deg[k], ',');
    put(Wrap180(r.heading.delta_rad[k] * kRadToDeg), '\n');
  }
  return out;
}

}  // namespace elbowcal
