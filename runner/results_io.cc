#include "runner/results_io.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/internal/text_fields.h"
#include "common/json_values.h"
#include "common/rotation.h"
#include "frontend/refusal_messages.h"

namespace elbowcal {
namespace {

using nlohmann::ordered_json;

ordered_json RefusalToJson(Refusal refusal, const RefusalDetail& d) {
  ordered_json j = {{"kind", RefusalName(refusal)}};
  if (d.finding != Finding::kNone) j["finding"] = FindingName(d.finding);
  if (!d.quantity.empty()) {
    j["quantity"] = d.quantity;
    j["value"] = JsonNumber(d.value);
    if (!std::isnan(d.limit)) j["limit"] = JsonNumber(d.limit);
    if (!std::isnan(d.limit_high)) j["limit_high"] = JsonNumber(d.limit_high);
  }
  for (const auto& [name, value] : d.numbers) j[name] = JsonNumber(value);
  return j;
}

}  // namespace

ordered_json AxisSpreadToJson(const AxisSpread& s) {
  return {
      {"time", JsonNumber(s.time_deg)}, {"fe", JsonNumber(s.fe_deg)}, {"ps", JsonNumber(s.ps_deg)}};
}

std::string PipelineResultToJson(const PipelineResult& r,
                                 const PipelineParams& params,
                                 const Recording& rec,
                                 Frontend frontend) {
  const CalibrationResult& c = r.calibration;
  ordered_json j;
  const bool hinge = r.joint_model == JointModel::kHinge;
  j["joint_model"] = hinge ? "hinge" : "elbow";
  j["j1"] = JsonVector(c.j1_S1);
  if (hinge) {
    // the hinge axis in S1 (j1) and in S2; nothing about j2, PS or the carrying angle
    j["j1_in_s2"] = JsonVector(c.j2_S2);
    j["hinge"] = {{"rms_misfit_deg", JsonNumber(r.hinge.rms_misfit_deg)},
                  {"rms_rate_deg_s", JsonNumber(r.hinge.rms_rate_deg_s)},
                  {"angle_spread_deg", JsonNumber(r.hinge.angle_spread_deg)},
                  {"axis_tilt_deg", JsonNumber(r.hinge.axis_tilt_deg)},
                  {"relative_singular_value", JsonNumber(r.hinge.relative_singular_value)},
                  {"mirror_misfit_deg", JsonNumber(r.hinge.mirror_misfit_deg)}};
  } else {
    j["j2"] = JsonVector(c.j2_S2);
  }
  j["heading"] = {{"a_rad_per_s", JsonNumber(c.a_rad_s)},
                  {"b_rad", JsonNumber(c.b_rad)},
                  {"t_ref_s", JsonNumber(c.t_ref_s)}};
  if (!hinge) j["carrying_angle_deg"] = JsonNumber(c.carrying_angle_deg);
  j["converged"] = c.converged;
  j["identifiable"] = c.identifiable;
  j["reason"] = RefusalMessage(c, r.joint_model, frontend);
  // the same, as data: the refusal's kind, its case and its numbers (RefusalDetail)
  j["refusal"] = RefusalToJson(c.refusal, c.refusal_detail);
  if (c.as_hinge.refused())
    j["refusal_as_hinge"] = RefusalToJson(c.as_hinge.refusal, c.as_hinge.detail);
  j["iterations"] = c.iterations;
  j["starts"] = c.starts;
  j["rms_residual"] = JsonNumber(c.rms_residual);
  j["singular_values"] = JsonArray(c.singular_values.data(), 6);
  j["rms_fe_rate_deg_s"] = JsonNumber(c.rms_fe_rate_deg_s);
  j["rms_ps_rate_deg_s"] = JsonNumber(c.rms_ps_rate_deg_s);
  j["solver"] = c.solver;
  j["orientation_source"] = fusion::SourceName(r.orientation_source);
  // fused: the accelerometer time constant chosen (PipelineParams::fusion_tau_acc_choices_s)
  if (r.orientation_source != fusion::Source::kFile)
    j["fusion_tau_acc_s"] = JsonNumber(r.fusion_tau_acc_s);
  j["solve_ms"] = JsonNumber(c.solve_ms);
  j["signs_from"] = r.signs.how;
  j["zero_point"] = r.angles.zeroed_from_reference
                        ? "reference angles at t = " + std::to_string(rec.t_s[r.zero_index]) + " s"
                        : "neutral pose of the axes (eqs. 11, 12); FE and PS offsets are arbitrary";
  j["reference_missing"] = rec.ReferenceMissing();  // samples without reference angles
  if (std::isfinite(r.reference_clock.lag_s))       // (PipelineResult::reference_clock)
    j["reference_clock"] = {
        {"lag_s", JsonNumber(r.reference_clock.lag_s)},
        {"spread_at_zero_deg", JsonNumber(r.reference_clock.spread_at_zero_deg)},
        {"spread_at_lag_deg", JsonNumber(r.reference_clock.spread_at_lag_deg)}};
  j["noise_floor_rad_s"] = JsonNumber(c.noise_floor_rad_s);
  j["relative_residual"] = JsonNumber(c.relative_residual);
  j["axis_spread_deg"] = AxisSpreadToJson(c.axis_spread);
  // the angles' jackknife standard error (PipelineResult::angle_se)
  // and the angles' stated uncertainty (PipelineResult::angle_uncertainty)
  if (hinge) {
    j["angle_se_deg"] = {{"hinge", JsonNumber(r.angle_se.fe_deg)}};
    j["angle_uncertainty_deg"] = {{"hinge", JsonNumber(r.angle_uncertainty.fe_deg)}};
  } else {
    j["angle_se_deg"] = {{"fe", JsonNumber(r.angle_se.fe_deg)},
                         {"ps", JsonNumber(r.angle_se.ps_deg)}};
    j["angle_uncertainty_deg"] = {{"fe", JsonNumber(r.angle_uncertainty.fe_deg)},
                                  {"ps", JsonNumber(r.angle_uncertainty.ps_deg)}};
  }
  // the part of it a gyro's clipped runs leave (where the screening found them)
  if (!r.screening.saturation.empty())
    j["angle_uncertainty_deg"]["saturation"] = JsonNumber(r.angle_uncertainty.saturation_deg);
  j["rate_mismatch"] = JsonArray(r.screening.rate_mismatch, 2);
  // each sensor's quaternions behind their gyro, aligned before the calibration [s]
  auto lag_s = [&](int i) {
    return std::round(1e6 * r.screening.quat_lag_samples[i] / rec.rate_hz()) / 1e6;
  };
  j["quat_lag_s"] = {lag_s(0), lag_s(1)};
  j["despiked_samples"] = r.screening.spike_samples;
  j["held_samples"] = r.screening.held_samples;
  ordered_json gaps = ordered_json::array();
  for (const TimeGap& g : r.screening.gaps)
    gaps.push_back({{"t_s", JsonNumber(rec.t_s[g.sample])},
                    {"duration_s", JsonNumber(g.duration_s)},
                    {"missing", g.missing}});
  j["time_gaps"] = gaps;
  ordered_json saturation = ordered_json::array();
  for (const GyroSaturation& g : r.screening.saturation) {
    ordered_json runs = ordered_json::array();
    for (const auto& [first, last] : g.runs)
      runs.push_back({JsonNumber(rec.t_s[first]), JsonNumber(rec.t_s[last])});
    saturation.push_back({{"sensor", g.sensor},
                          {"axis", std::string(1, "xyz"[g.axis])},
                          {"range_rad_s", JsonNumber(g.range_rad_s)},
                          {"samples", g.samples()},
                          {"runs_t_s", runs}});
  }
  j["gyro_saturation"] = saturation;
  j["dropped_rows"] = rec.dropped_rows;  // the reader's: rows with a missing IMU value
  j["glitch_rows"] = rec.glitch_rows;    // rows dropped as glitches (--drop-glitches)
  j["heading_model"] = r.heading_model;
  // the heading the orientations turned by without their gyros, taken out before the model
  j["gyro_heading"] = !r.gyro_heading_rad.empty();
  if (!r.gyro_heading_rad.empty())
    j["gyro_heading_range_deg"] = JsonNumber(GyroHeadingRangeRad(r) * kRadToDeg);
  // the constraint's gyros low-passed (soft mounts), and the cut-offs the choice tried
  j["gyro_lowpass_hz"] = JsonNumber(r.gyro_lowpass_hz);
  if (params.calibration.loss != LossKind::kNone)
    j["loss_scale_rad_s"] = JsonNumber(r.loss_scale_rad_s);  // as used (floored at the noise)
  if (!r.gyro_lowpass_tried.empty()) {
    ordered_json tried = ordered_json::array();
    for (const LowpassTrial& t : r.gyro_lowpass_tried)
      tried.push_back({{"cutoff_hz", JsonNumber(t.cutoff_hz)},
                       {"axis_spread_deg",
                        std::isinf(t.axis_spread_deg) ? ordered_json(nullptr)
                                                      : JsonNumber(t.axis_spread_deg)}});
    j["gyro_lowpass_tried"] = tried;
  }
  if (!r.smoother.delta_rad.empty()) {
    const HeadingSmootherResult& h = r.smoother;
    ordered_json jumps = ordered_json::array(), tried = ordered_json::array();
    for (double t : h.jump_t_rel_s) jumps.push_back(JsonNumber(t + c.t_ref_s));
    for (const auto& m : h.tried)
      tried.push_back({{"q_rad2_per_s3", JsonNumber(m.q_rad2_s3)},
                       {"jumps", m.jumps},
                       {"cv_cost", JsonNumber(m.cv_cost)}});
    j["heading_smoother"] = {{"q_rad2_per_s3", JsonNumber(h.q_rad2_s3)},
                             {"sigma_rad_per_s", JsonNumber(h.sigma_rad_s)},
                             {"effective_parameters", JsonNumber(h.effective_parameters)},
                             {"jumps_t_s", jumps},
                             {"cv_cost", JsonNumber(h.cv_cost)},
                             {"tried", tried}};
  }
  j["knot_spacing_s"] = JsonNumber(r.knot_spacing_s);
  ordered_json bic = ordered_json::object();
  for (const auto& [name, value] : r.model_bic) bic[name] = JsonNumber(value);
  j["heading_model_bic"] = bic;
  j["tracking"] = {{"window_s", params.tracking.window_s},
                   {"step_s", params.tracking.step_s},
                   {"windows", r.heading.windows.size()}};
  j["samples"] = rec.size();
  j["duration_s"] = JsonNumber(rec.duration_s());
  return j.dump(2) + "\n";
}

// numbers as the shortest text that reads back to the same double
class CsvWriter {
 public:
  explicit CsvWriter(std::string header) : out_(std::move(header)) {}
  // NaN as an empty field (a hinge's PS and carrying columns)
  void Put(double x, char end) {
    if (std::isnan(x)) {
      out_ += end;
      return;
    }
    char buf[32];
    const auto [p, ec] = std::to_chars(buf, buf + sizeof(buf), x);
    out_.append(buf, p);
    out_ += end;
  }
  void Text(const char* text) { out_ += text; }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

std::string AnglesToCsv(const PipelineResult& r, const Recording& rec) {
  CsvWriter csv("t,fe_deg,carrying_deg,ps_deg,delta_deg\n");
  for (size_t k = 0; k < rec.size() && k < r.angles.fe_deg.size(); ++k) {
    csv.Put(rec.t_s[k], ',');
    csv.Put(r.angles.fe_deg[k], ',');
    csv.Put(r.angles.carrying_deg[k], ',');
    csv.Put(r.angles.ps_deg[k], ',');
    csv.Put(Wrap180(r.heading.delta_rad[k] * kRadToDeg), '\n');
  }
  return csv.Take();
}

void ReadAnglesCsv(const std::string& path, PipelineResult* r) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open angles file");
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1) {
      if (line.rfind("t,fe_deg,carrying_deg,ps_deg,delta_deg", 0) != 0)
        throw InputError(path, 1, "", "expected the header t,fe_deg,carrying_deg,ps_deg,delta_deg");
      continue;
    }
    // five numbers; the angles and delta may be empty (an online run's rows before it is ready)
    static const std::string kColumns[5] = {"t", "fe_deg", "carrying_deg", "ps_deg", "delta_deg"};
    const std::vector<std::string> fields = SplitFields(line, ',');
    if (fields.size() < 5)
      throw InputError(
          path, line_no, "", "expected 5 fields: t, fe_deg, carrying_deg, ps_deg, delta_deg");
    double v[5];
    v[0] = ParseNumber(fields[0], path, line_no, kColumns[0]);
    for (int i = 1; i < 5; ++i) v[i] = ParseOptionalNumber(fields[i], path, line_no, kColumns[i]);
    r->angles.fe_deg.push_back(v[1]);
    r->angles.carrying_deg.push_back(v[2]);
    r->angles.ps_deg.push_back(v[3]);
    r->heading.delta_rad.push_back(v[4] * kDegToRad);
  }
  if (line_no == 0)
    throw InputError(
        path, 0, "", "empty: expected the header t,fe_deg,carrying_deg,ps_deg,delta_deg");
}

std::string OnlineRunToJson(const OnlineRun& run, const OnlineParams& params) {
  const OnlineEstimate& last = run.estimates.back();
  ordered_json j;
  j["mode"] = "online";
  j["orientation_source"] = fusion::SourceName(params.orientation_source);
  const bool hinge = params.joint == JointModel::kHinge;
  j["joint_model"] = JointModelName(params.joint);
  j["j1"] = {last.j1_S1.x(), last.j1_S1.y(), last.j1_S1.z()};
  // (a hinge's axis in S2, as offline's j1_in_s2)
  j[hinge ? "j1_in_s2" : "j2"] = {last.j2_S2.x(), last.j2_S2.y(), last.j2_S2.z()};
  j["identifiable"] = last.identifiable;
  j["sensors_exchanged"] = last.sensors_exchanged;
  j["axis_spread_deg"] = AxisSpreadToJson(last.axis_spread);
  // the axes combined over windows (OnlineParams::axes_memory_s): how many, their standard error
  j["axes_windows"] = last.axes_windows;
  j["axes_se_deg"] = JsonNumber(last.axes_se_deg);
  // the last window on its own: its refusal ("none") and whether the answer holds the combined
  // axes because that window alone cannot tell them
  j["window_refusal"] = RefusalName(last.window_refusal);
  j["axes_held"] = last.axes_held;
  j["gyro_clipped"] = last.gyro_clipped;  // a gyro at its range within clipped_settle_s
  if (hinge)
    j["angle_uncertainty_deg"] = {{"hinge", JsonNumber(last.angle_uncertainty.fe_deg)}};
  else
    j["angle_uncertainty_deg"] = {{"fe", JsonNumber(last.angle_uncertainty.fe_deg)},
                                  {"ps", JsonNumber(last.angle_uncertainty.ps_deg)}};
  j["window_s"] = params.window_s;
  j["update_s"] = params.update_s;
  j["updates"] = run.updates;
  j["convergence_s"] = JsonNumber(run.convergence_s);
  j["mean_push_us"] = run.mean_push_us;
  j["max_push_us"] = run.max_push_us;
  return j.dump(2) + "\n";
}

std::string OnlineEstimatesToCsv(const OnlineRun& run, const Recording& rec) {
  CsvWriter csv(
      "t,fe_deg,carrying_deg,ps_deg,delta_deg,j1_x,j1_y,j1_z,j2_x,j2_y,j2_z,ready,"
      "fe_uncertainty_deg,ps_uncertainty_deg,axes_held\n");
  for (size_t k = 0; k < rec.size() && k < run.estimates.size(); ++k) {
    const OnlineEstimate& e = run.estimates[k];
    csv.Put(rec.t_s[k], ',');
    if (!e.ready) {  // no estimate yet: empty fields, as a recording's missing values
      csv.Text(",,,,,,,,,,0,,,0\n");
      continue;
    }
    csv.Put(e.fe_deg, ',');
    csv.Put(e.carrying_deg, ',');
    csv.Put(e.ps_deg, ',');
    csv.Put(Wrap180(e.delta_rad * kRadToDeg), ',');
    for (const Eigen::Vector3d& axis : {e.j1_S1, e.j2_S2})
      for (int i = 0; i < 3; ++i) csv.Put(axis[i], ',');
    csv.Put(e.ready ? 1 : 0, ',');
    csv.Put(e.angle_uncertainty.fe_deg, ',');
    csv.Put(e.angle_uncertainty.ps_deg, ',');
    csv.Put(e.axes_held ? 1 : 0, '\n');
  }
  return csv.Take();
}

}  // namespace elbowcal
