#include "apps/commands.h"

#include <fmt/core.h>
#include <spawn.h>
#include <sys/wait.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>

#include "common/formats.h"
#include "common/internal/text_fields.h"
#include "common/json_values.h"
#include "common/option_text.h"
#include "common/paths.h"
#include "common/recording.h"
#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/online.h"
#include "estimator/pipeline.h"
#include "frontend/refusal_messages.h"
#include "runner/gates.h"
#include "runner/metrics.h"
#include "runner/results_io.h"
#include "runner/sweep.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

extern char** environ;

namespace elbowcal {
namespace {

// the report line of a hinge answer, offline and online
constexpr const char* kHingeJointLine =
    "joint         hinge (1-DoF): the FE column is the hinge angle; no PS, no carrying\n";

struct SimulateOptions {
  std::string scenario;
  std::string seed;  // empty: the scenario's
  std::string out;
  std::string truth;
} g_simulate;

struct CalibrateOptions {
  std::vector<std::string> recordings;  // one file, or two for Xsens (one per sensor)
  std::string recording;                // for messages: the file, or "A + B"
  std::string format;  // elbowcal, sto, xsens, repoimu, generic; empty: by extension
  bool drop_glitches = false;
  std::vector<std::string> sensors;  // .sto: the two IMU columns
  std::string columns;               // generic: a YAML map file or NAME=COLUMN,...
  std::string quat_order = "wxyz", quat_kind = "active", frame = "enu";
  double time_scale = 1.0;
  std::string gyro_unit = "rad/s", acc_unit = "m/s2";  // generic
  std::string mot;                                     // OpenSim .mot of the angles
  std::string out;
  std::string angles;
  PipelineParams params;  // the estimator's options, each flag setting its field(s)
  bool online = false;
  double sensor2_lag_s = 0;  // [s]
} g_calibrate;

// a whole number in [0, 2^64): digits only, no sign, no overflow (flag names the option)
uint64_t ParseUnsigned(const std::string& text, const std::string& flag) {
  uint64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size())
    throw std::invalid_argument(flag + ": expected a whole number from 0 to " +
                                std::to_string(std::numeric_limits<uint64_t>::max()) + ", got '" +
                                text + "'");
  return v;
}

Scenario ScenarioFromFlags(const std::string& file, const std::string& seed) {
  const std::optional<uint64_t> s =
      seed.empty() ? std::nullopt : std::optional<uint64_t>(ParseUnsigned(seed, "--seed"));
  Scenario sc = file.empty() ? DefaultScenario() : LoadScenario(file);
  if (s) sc.seed = *s;
  return sc;
}

int RunSimulate() {
  const SimulateOptions& o = g_simulate;
  CheckOutputPaths({o.scenario}, {{"--out", o.out}, {"--truth", o.truth}});
  const Scenario sc = ScenarioFromFlags(o.scenario, o.seed);
  const Simulation sim = Simulate(sc);
  WriteFilesAtomically(
      {{o.out, RecordingToCsv(sim.recording)}, {o.truth, TruthToJson(sim.truth, sc)}});

  const Truth& t = sim.truth;
  const Summary fe = Summarize(t.fe_deg), ps = Summarize(t.ps_deg), delta = Summarize(t.delta_deg);
  fmt::print("scenario      {} (seed {})\n", sc.name, sc.seed);
  fmt::print("motion        {} {}, {:.1f} s at {:.0f} Hz, {} samples\n",
             MotionKindName(sc.motion.kind),
             MotionSpeedName(sc.motion.speed),
             sim.recording.duration_s(),
             sim.recording.rate_hz(),
             sim.recording.size());
  fmt::print("truth j1_S1   [{:+.4f} {:+.4f} {:+.4f}]\n", t.j1_S1.x(), t.j1_S1.y(), t.j1_S1.z());
  fmt::print("truth j2_S2   [{:+.4f} {:+.4f} {:+.4f}]\n", t.j2_S2.x(), t.j2_S2.y(), t.j2_S2.z());
  fmt::print("carrying      {:.1f} deg\n", t.carrying_angle_deg);
  fmt::print("FE range      {:.1f} .. {:.1f} deg\n", fe.min, fe.max);
  fmt::print("PS range      {:.1f} .. {:.1f} deg\n", ps.min, ps.max);
  fmt::print("delta         {:.1f} .. {:.1f} deg (delta1 - delta2), std {:.1f} deg\n",
             delta.min,
             delta.max,
             delta.std);
  std::vector<double> w1, w2;
  for (size_t k = 0; k < t.w_S1.size(); ++k) {
    w1.push_back(t.w_S1[k].norm());
    w2.push_back(t.w_S2[k].norm());
  }
  fmt::print("|w| RMS       S1 {:.1f} deg/s, S2 {:.1f} deg/s\n",
             Summarize(w1).rms * kRadToDeg,
             Summarize(w2).rms * kRadToDeg);
  fmt::print("wrote         {} and {}\n", o.out, o.truth);
  return 0;
}

// --online: the samples one at a time through the OnlineCalibrator; per-sample estimates to the
// angles CSV, and the time until they stay within 2 deg of the offline solution
int RunCalibrateOnline(const Recording& file, const PipelineParams& params) {
  const CalibrateOptions& o = g_calibrate;
  // --no-reference: the recording without its reference angles, as offline
  Recording without_reference;
  if (!params.use_reference && file.has_reference) {
    without_reference = file;
    without_reference.has_reference = false;
  }
  const Recording& rec = without_reference.size() ? without_reference : file;
  // the offline solution to measure convergence against, on the same orientations
  const fusion::Source source = *params.orientation_source;
  // (the whole pipeline's axes where it answers: the seed's line alone is lost under a wandering
  // heading that the online calibrator's gyro heading takes out; else that line on the same
  // orientations)
  CalibrationResult offline = RunPipeline(rec, params).calibration;
  if (!offline.usable() && params.joint != JointModel::kHinge) {
    Recording fused = rec;
    fusion::FuseOrientations(fused, source, o.recording, params.fusion);
    offline = Calibrate(fused, params.calibration);
  }
  OnlineParams op = OnlineParamsFrom(params);
  op.orientation_source = source;
  op.sample_time_s = 1.0 / rec.rate_hz();
  const OnlineRun run = RunOnline(rec, op, offline.j1_S1, offline.j2_S2);
  const OnlineEstimate& last = run.estimates.back();
  if (!last.ready) {
    std::cerr << fmt::format(
        "elbowcal: {}: online calibration not usable at the end of the recording "
        "(identifiable: {}{}{}){}\n",
        o.recording,
        last.identifiable,
        last.reference_mistake
            ? "; on the last window " + RefusalMessage(run.reference_verdict.refusal,
                                                       run.reference_verdict.detail,
                                                       op.joint)
            : "",
        last.axis_spread.max_deg() > op.calibration.max_axis_spread_deg
            ? fmt::format("; the axes' spread on the last window is {:.1f} deg, limit {:.1f} "
                          "deg, option --max-axis-spread",
                          last.axis_spread.max_deg(),
                          op.calibration.max_axis_spread_deg)
        : last.angle_uncertainty.max_deg() > op.max_angle_uncertainty_deg
            ? fmt::format("; the angles' stated uncertainty on the last window is {:.1f} deg, "
                          "limit {:.1f} deg",
                          last.angle_uncertainty.max_deg(),
                          op.max_angle_uncertainty_deg)
        : last.gyro_clipped
            ? fmt::format("; a gyro was at its range less than {:.0f} s before the end (its lost "
                          "rotation is still in the orientations)",
                          op.clipped_settle_s)
        : run.window_verdict.refused() && !last.reference_mistake
            ? "; the last window: " +
                  RefusalMessage(run.window_verdict.refusal, run.window_verdict.detail, op.joint)
            : "",
        // online, auto is the elbow: where its refusal is one a hinge may answer, say so
        params.joint == JointModel::kAuto && HingeMayAnswer(run.window_verdict.refusal)
            ? "; where only one hinge moves, the hinge model answers online with --joint hinge"
            : "");
    return 3;
  }
  std::vector<std::pair<std::string, std::string>> files = {{o.out, OnlineRunToJson(run, op)}};
  if (!o.angles.empty()) files.push_back({o.angles, OnlineEstimatesToCsv(run, rec)});
  WriteFilesAtomically(files);
  fmt::print("online        {} samples, {} refits over {:.0f} s windows every {:.1f} s\n",
             rec.size(),
             run.updates,
             op.window_s,
             op.update_s);
  fmt::print(
      "j1 (S1)       [{:+.4f} {:+.4f} {:+.4f}]\n", last.j1_S1.x(), last.j1_S1.y(), last.j1_S1.z());
  const bool hinge = op.joint == JointModel::kHinge;
  fmt::print("{}[{:+.4f} {:+.4f} {:+.4f}]\n",
             hinge ? "j1 (S2)       " : "j2 (S2)       ",
             last.j2_S2.x(),
             last.j2_S2.y(),
             last.j2_S2.z());
  if (last.axes_windows > 1)
    fmt::print("axes          combined over {} windows, standard error {:.2f} deg\n",
               last.axes_windows,
               last.axes_se_deg);
  if (hinge) {
    fmt::print(kHingeJointLine);
    fmt::print("axis spread   {:.2f} deg on the last window (time {:.2f}, angle {:.2f})\n",
               last.axis_spread.max_deg(),
               last.axis_spread.time_deg,
               last.axis_spread.fe_deg);
    fmt::print(
        "angle         uncertainty {:.2f} deg on the last window (its axis's part {:.2f} deg, "
        "with the orientations' error the misfit shows)\n",
        last.angle_uncertainty.fe_deg,
        last.angle_uncertainty.fe_se_deg);
  } else {
    fmt::print("axis spread   {:.2f} deg on the last window (time {:.2f}, FE {:.2f}, PS {:.2f})\n",
               last.axis_spread.max_deg(),
               last.axis_spread.time_deg,
               last.axis_spread.fe_deg,
               last.axis_spread.ps_deg);
    fmt::print(
        "angles        uncertainty FE {:.2f} deg, PS {:.2f} deg on the last window (its axes' "
        "part {:.2f} / {:.2f} deg, with the orientations' error the carrying angle shows)\n",
        last.angle_uncertainty.fe_deg,
        last.angle_uncertainty.ps_deg,
        last.angle_uncertainty.fe_se_deg,
        last.angle_uncertainty.ps_se_deg);
  }
  fmt::print("converged     {} (axes within 2 deg of the offline solution from then on)\n",
             std::isnan(run.convergence_s) ? std::string("never")
                                           : fmt::format("after {:.2f} s", run.convergence_s));
  fmt::print("cost          {:.1f} us per sample on average, {:.0f} us at worst (a refit)\n",
             run.mean_push_us,
             run.max_push_us);
  fmt::print("wrote         {}{}\n", o.out, o.angles.empty() ? "" : " and " + o.angles);
  return 0;
}

// --columns: a YAML file mapping elbowcal's names to the file's, or NAME=COLUMN,... inline
std::map<std::string, std::string> ColumnMap(const std::string& text) {
  std::map<std::string, std::string> map;
  if (text.empty()) return map;
  std::error_code ec;
  if (std::filesystem::is_regular_file(text, ec)) {
    const YAML::Node n = LoadYamlFile(text, "column map");
    if (!n.IsMap()) throw ConfigError(text, "", "expected a map: elbowcal column: file column");
    for (const auto& kv : n) {
      if (!kv.second.IsScalar())
        throw ConfigError(text, kv.first.as<std::string>(), "expected a column name");
      map[kv.first.as<std::string>()] = kv.second.as<std::string>();
    }
    return map;
  }
  std::stringstream ss(text);
  for (std::string pair; std::getline(ss, pair, ',');) {
    const size_t eq = pair.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == pair.size())
      throw std::invalid_argument("--columns: expected NAME=COLUMN pairs (or a YAML file), got '" +
                                  pair + "'");
    map[pair.substr(0, eq)] = pair.substr(eq + 1);
  }
  return map;
}

// A column map's keys that are not columns but how to read them: the flag of the same name
// (its value in the map applies where the flag is left at its default)
constexpr const char* kMapOptions[] = {
    "gyro_unit", "acc_unit", "time_scale", "quat_order", "quat_kind", "frame"};

// the recording in whatever format the user has
Recording ReadUserRecording(const CalibrateOptions& given) {
  CalibrateOptions o = given;
  ImportOptions io;
  io.columns = ColumnMap(o.columns);
  const CalibrateOptions defaults;
  for (const char* key : kMapOptions) {
    const auto it = io.columns.find(key);
    if (it == io.columns.end()) continue;
    const std::string value = it->second;
    io.columns.erase(it);
    const std::string k = key;
    if (k == "gyro_unit" && o.gyro_unit == defaults.gyro_unit) o.gyro_unit = value;
    if (k == "acc_unit" && o.acc_unit == defaults.acc_unit) o.acc_unit = value;
    if (k == "quat_order" && o.quat_order == defaults.quat_order) o.quat_order = value;
    if (k == "quat_kind" && o.quat_kind == defaults.quat_kind) o.quat_kind = value;
    if (k == "frame" && o.frame == defaults.frame) o.frame = value;
    if (k == "time_scale" && o.time_scale == defaults.time_scale) {
      char* end = nullptr;
      o.time_scale = std::strtod(value.c_str(), &end);
      if (value.empty() || *end != '\0' || !(o.time_scale > 0) || !std::isfinite(o.time_scale))
        throw ConfigError(
            o.columns, "time_scale", "expected a positive number of seconds per unit");
    }
  }
  auto named = [&](const char* key, auto parse, const std::string& value) {
    try {
      return parse(value);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(key) + ": " + e.what());
    }
  };
  io.quat_order = named("quat_order", QuatOrderFromName, o.quat_order);
  io.quat_kind = named("quat_kind", QuatKindFromName, o.quat_kind);
  io.frame = named("frame", EarthFrameFromName, o.frame);
  io.gyro_unit = named("gyro_unit", GyroUnitFromName, o.gyro_unit);
  io.acc_unit = named("acc_unit", AccUnitFromName, o.acc_unit);
  io.sensors = o.sensors;
  io.time_scale = o.time_scale;
  io.drop_glitches = o.drop_glitches;
  const FileFormat format = o.format.empty()
                                ? FormatOfPath(o.recordings.front(), !io.columns.empty())
                                : FileFormatFromName(o.format);
  CheckImportOptions(format, io);
  return ReadRecordingAs(format, o.recordings, io);
}

// --sensor2-lag: sensor 2's samples paired that much later, in whole samples
Recording WithSensor2Lag(Recording rec, const CalibrateOptions& o) {
  if (o.sensor2_lag_s == 0) return rec;
  Recording paired;
  try {
    paired = WithSensor2Lag(rec, o.sensor2_lag_s);
  } catch (const std::invalid_argument& e) {
    // (named as the flag: the library names its setting, sensor2_lag)
    const std::string what = e.what(), key = "sensor2_lag";
    throw std::invalid_argument("--sensor2-lag" +
                                what.substr(what.rfind(key, 0) == 0 ? key.size() : 0));
  }
  const long rows = std::lround(o.sensor2_lag_s * rec.rate_hz());
  fmt::print("sensor 2 lag  {:.1f} ms ({} samples): sensor 2's samples paired that much later\n",
             1e3 * rows / rec.rate_hz(),
             rows);
  return paired;
}

// the stated uncertainty's part from a gyro's clipped runs, as the angles line quotes it
std::string SaturationPart(const PipelineResult& r) {
  const double deg = r.angle_uncertainty.saturation_deg;
  // (fused here, the time after each run comes from the backward pass: less than that)
  const char* bound = r.orientation_source == fusion::Source::kFile ? "" : " at most";
  return deg > 0 ? fmt::format(", and {:.2f} deg that a gyro's clipped runs leave{}", deg, bound)
                 : std::string();
}

// a cut-off as the low-pass line prints it
std::string LowpassLabel(double cutoff_hz) {
  return cutoff_hz > 0 ? fmt::format("{:.2f} Hz", cutoff_hz) : std::string("none");
}

// the pipeline's parameters from the command line's, the orientation source resolved
PipelineParams PipelineParamsFromCli(const CalibrateOptions& o, const Recording& rec) {
  PipelineParams params = o.params;
  if (params.tracking.step_s > params.tracking.window_s)
    throw std::invalid_argument("--step: must be at most --window");
  params.orientation_source = params.orientation_source.value_or(fusion::DefaultSource(rec));
  fusion::RequireColumns(rec, *params.orientation_source, o.recording);
  return params;
}

// result.json, --angles and --mot, each formed before any is written
void WriteCalibrateOutputs(const PipelineResult& r,
                           const PipelineParams& params,
                           const Recording& rec,
                           const CalibrateOptions& o) {
  const std::string json = PipelineResultToJson(r, params, rec);
  const std::string angles = o.angles.empty() ? "" : AnglesToCsv(r, rec);
  std::vector<std::pair<std::string, std::string>> files = {{o.out, json}};
  if (!o.angles.empty()) files.push_back({o.angles, angles});
  if (!o.mot.empty()) {
    std::vector<double> delta(r.heading.delta_rad.size());
    for (size_t k = 0; k < delta.size(); ++k)
      delta[k] = Wrap180(r.heading.delta_rad[k] * kRadToDeg);
    files.push_back({o.mot,
                     AnglesToMot(rec.t_s,
                                 r.angles.fe_deg,
                                 r.angles.carrying_deg,
                                 r.angles.ps_deg,
                                 delta,
                                 "elbowcal angles of " + o.recording)});
  }
  WriteFilesAtomically(files);
}

// the report's lines on the recording, the orientations and the gyros' preparation
void PrintRecordingReport(const PipelineResult& r,
                          const PipelineParams& params,
                          const Recording& rec,
                          const CalibrateOptions& o) {
  const size_t without_reference = rec.ReferenceMissing();
  fmt::print("recording     {} ({} samples, {:.1f} s, {:.0f} Hz{})\n",
             o.recording,
             rec.size(),
             rec.duration_s(),
             rec.rate_hz(),
             !rec.has_reference ? ""
             : without_reference
                 ? fmt::format(", with reference angles ({} samples without)", without_reference)
                 : std::string(", with reference angles"));
  fmt::print("orientations  {}\n",
             r.orientation_source == fusion::Source::kFile
                 ? std::string("the file's quaternions")
                 : fmt::format("fused here ({}, accelerometer time constant {:g} s{})",
                               fusion::SourceName(r.orientation_source),
                               r.fusion_tau_acc_s,
                               r.fusion_tau_acc_s == params.fusion.tau_acc_s
                                   ? ""
                                   : ", chosen: the carrying angle most constant"));
  if (!r.gyro_heading_rad.empty())
    fmt::print(
        "gyro heading  {:.1f} deg (range) turned by the orientations without their gyros (a 9D "
        "filter's magnetometer), taken out before the heading model\n",
        GyroHeadingRangeRad(r) * kRadToDeg);
  if (r.gyro_lowpass_hz > 0) {
    std::string tried;
    for (const LowpassTrial& t : r.gyro_lowpass_tried)
      tried += fmt::format(
          "{}{}",
          tried.empty() ? "axis spread " : ", ",
          std::isinf(t.axis_spread_deg)
              ? fmt::format("{} refused", LowpassLabel(t.cutoff_hz))
              : fmt::format("{} {:.2f} deg", LowpassLabel(t.cutoff_hz), t.axis_spread_deg));
    fmt::print(
        "gyro low-pass {:.2f} Hz for the constraint (a sensor that wobbles on its segment){}\n",
        r.gyro_lowpass_hz,
        tried.empty() ? "" : " (" + tried + ")");
  }
}

// the axes, their spread and the angles' uncertainty
void PrintAxesReport(const PipelineResult& r) {
  const CalibrationResult& c = r.calibration;
  if (r.joint_model == JointModel::kHinge) {
    const HingeResult& h = r.hinge;
    fmt::print(kHingeJointLine);
    fmt::print("axis (S1)     [{:+.4f} {:+.4f} {:+.4f}]\n", c.j1_S1.x(), c.j1_S1.y(), c.j1_S1.z());
    fmt::print("axis (S2)     [{:+.4f} {:+.4f} {:+.4f}]\n", c.j2_S2.x(), c.j2_S2.y(), c.j2_S2.z());
    fmt::print(
        "hinge fit     axis seen from the two sensors {:.2f} deg apart (RMS), angle spread "
        "{:.1f} deg, axis {:.1f} deg from the vertical (RMS; the heading offset is observable "
        "to the extent it tilts)\n",
        h.rms_misfit_deg,
        h.angle_spread_deg,
        h.axis_tilt_deg);
    fmt::print(
        "axis spread   {:.2f} deg (jackknife standard error, tenths left out by time {:.2f}, "
        "angle {:.2f})\n",
        c.axis_spread.max_deg(),
        c.axis_spread.time_deg,
        c.axis_spread.fe_deg);
    fmt::print(
        "angle         uncertainty {:.2f} deg (the axis's jackknife {:.2f} deg, with the "
        "orientations' error the misfit shows{})\n",
        r.angle_uncertainty.fe_deg,
        r.angle_se.fe_deg,
        SaturationPart(r));
  } else {
    fmt::print("j1 (S1)       [{:+.4f} {:+.4f} {:+.4f}]\n", c.j1_S1.x(), c.j1_S1.y(), c.j1_S1.z());
    fmt::print("j2 (S2)       [{:+.4f} {:+.4f} {:+.4f}]\n", c.j2_S2.x(), c.j2_S2.y(), c.j2_S2.z());
    fmt::print("carrying      {:.2f} deg\n", c.carrying_angle_deg);
    fmt::print(
        "axis spread   {:.2f} deg (jackknife standard error, tenths left out by time {:.2f}, FE "
        "{:.2f}, PS {:.2f})\n",
        c.axis_spread.max_deg(),
        c.axis_spread.time_deg,
        c.axis_spread.fe_deg,
        c.axis_spread.ps_deg);
    fmt::print(
        "angles        uncertainty FE {:.2f} deg, PS {:.2f} deg (the axes' jackknife {:.2f} / "
        "{:.2f} deg, with the orientations' error the carrying angle shows{})\n",
        r.angle_uncertainty.fe_deg,
        r.angle_uncertainty.ps_deg,
        r.angle_se.fe_deg,
        r.angle_se.ps_deg,
        SaturationPart(r));
  }
}

// the heading model
void PrintHeadingReport(const PipelineResult& r) {
  const CalibrationResult& c = r.calibration;
  fmt::print(
      "heading       delta(t) = {:.3f} deg/s * (t - {:.2f} s) + {:.2f} deg over the recording\n",
      c.a_rad_s * kRadToDeg,
      c.t_ref_s,
      c.b_rad * kRadToDeg);
  std::string detail;
  for (const auto& [name, value] : r.model_bic)
    detail += fmt::format("{}{} {:.1f}", detail.empty() ? "BIC: " : ", ", name, value);
  if (!r.smoother.delta_rad.empty())
    detail = fmt::format(
        "smoother q {:.0e} rad^2/s^3, {} jumps, chosen by cross-validation of {} "
        "models",
        r.smoother.q_rad2_s3,
        r.smoother.jump_t_rel_s.size(),
        r.smoother.tried.size());
  fmt::print("heading model {}{}{}\n",
             r.heading_model,
             r.knot_spacing_s > 0 ? fmt::format(", knots every {:.1f} s", r.knot_spacing_s) : "",
             detail.empty() ? "" : " (" + detail + ")");
}

// what screening found and did: held samples, glitches, dropped rows, gaps, quaternion lag,
// saturated gyros, spikes
void PrintScreeningReport(const PipelineResult& r, const Recording& rec) {
  if (!r.screening.held_samples.empty())
    fmt::print(
        "held          {} samples bridged (a dropout's repeats; first: sample {}, t = {:.3f} s)\n",
        r.screening.held_samples.size(),
        r.screening.held_samples.front(),
        rec.t_s[r.screening.held_samples.front()]);
  if (rec.glitch_rows)
    fmt::print(
        "glitches      {} rows dropped (a repeated time stamp or a non-unit quaternion; the first "
        "on line {})\n",
        rec.glitch_rows,
        rec.first_glitch_line);
  if (rec.dropped_rows)
    fmt::print(
        "dropped       {} rows with a missing IMU value (the first on line {}): lost samples, "
        "gaps in the time column\n",
        rec.dropped_rows,
        rec.first_dropped_line);
  if (!r.screening.gaps.empty()) {
    const auto& gaps = r.screening.gaps;
    size_t missing = 0;
    for (const TimeGap& g : gaps) missing += g.missing;
    const TimeGap& longest = *std::max_element(
        gaps.begin(), gaps.end(), [](auto& a, auto& b) { return a.duration_s < b.duration_s; });
    fmt::print(
        "gaps          {} in the time column, about {} samples missing (longest {:.3f} s, before "
        "t = {:.3f} s){}\n",
        gaps.size(),
        missing,
        longest.duration_s,
        rec.t_s[longest.sample],
        r.orientation_source == fusion::Source::kFile
            ? ""
            : fmt::format("; fusion bridged those up to {:.1f} s and restarted after longer ones",
                          kLongTimeGapS));
  }
  for (int i = 0; i < 2; ++i) {
    const int lag = r.screening.quat_lag_samples[i];
    if (lag == 0) continue;
    fmt::print(
        "aligned       sensor {}'s quaternions were {:.0f} ms ({} sample{}) {} its gyro: taken "
        "from the rows that far {} (gyro vs orientation mismatch {:.3f} -> {:.3f})\n",
        i + 1,
        1e3 * std::abs(lag) / rec.rate_hz(),
        std::abs(lag),
        std::abs(lag) == 1 ? "" : "s",
        lag > 0 ? "behind" : "ahead of",
        lag > 0 ? "later" : "earlier",
        r.screening.quat_lag_mismatch[i][0],
        r.screening.quat_lag_mismatch[i][1]);
  }
  for (const GyroSaturation& g : r.screening.saturation)
    fmt::print(
        "saturated     gyro {} {} at {:.2f} rad/s ({:.0f} deg/s) in {} runs, {} samples "
        "(first t = {:.3f} s): the rate beyond its range is lost, so the orientations "
        "and angles {}\n",
        g.sensor,
        "xyz"[g.axis],
        g.range_rad_s,
        g.range_rad_s * kRadToDeg,
        g.runs.size(),
        g.samples(),
        rec.t_s[g.runs.front().first],
        r.orientation_source == fusion::Source::kFile
            ? "after each run are off until the file's fusion recovers"
            : "are off within each run and shortly after (fused here: the rate beyond the "
              "range completed from the inclination either side of the run, the time after it "
              "from a fusion run backwards; the rotation about the vertical is not recovered)");
  if (!r.screening.spike_samples.empty())
    fmt::print("despiked      {} gyro samples (first: sample {}, t = {:.3f} s)\n",
               r.screening.spike_samples.size(),
               r.screening.spike_samples.front(),
               rec.t_s[r.screening.spike_samples.front()]);
}

// the solver, the excitation, the signs, the zero point and the heading model's time
void PrintSolverReport(const PipelineResult& r,
                       const PipelineParams& params,
                       const Recording& rec,
                       const CalibrateOptions& o) {
  const CalibrationResult& c = r.calibration;
  if (r.joint_model == JointModel::kHinge) {
    fmt::print("solver        hinge: {} iterations\n", c.iterations);
    fmt::print("excitation    RMS hinge rate {:.1f} deg/s\n", c.rms_fe_rate_deg_s);
  } else {
    fmt::print(
        "solver        {}: {} iterations (best of {} starts), {:.2f} ms, RMS residual "
        "{:.4f} rad/s\n",
        c.solver,
        c.iterations,
        c.starts,
        c.solve_ms,
        c.rms_residual);
    fmt::print(
        "excitation    RMS FE rate {:.1f} deg/s, PS rate {:.1f} deg/s; sigma_min/max {:.2e}\n",
        c.rms_fe_rate_deg_s,
        c.rms_ps_rate_deg_s,
        c.singular_values[5] / c.singular_values[0]);
  }
  fmt::print("signs         {}\n", r.signs.how);
  fmt::print(
      "zero point    {}\n",
      r.angles.zeroed_from_reference
          ? fmt::format(
                "reference angles at t = {:.3f} s (sample {})", rec.t_s[r.zero_index], r.zero_index)
      : r.joint_model == JointModel::kHinge
          ? fmt::format("the hinge angle is 0 at t = {:.3f} s (sample {})",
                        rec.t_s[r.zero_index],
                        r.zero_index)
          : std::string("neutral pose of the axes (FE/PS offsets arbitrary)"));
  if (std::isfinite(r.reference_clock.lag_s))
    fmt::print(
        "reference     its clock {:+.1f} ms from the IMUs' (the angles' difference from it spreads "
        "{:.2f} deg as recorded, {:.2f} deg at that lag)\n",
        1e3 * r.reference_clock.lag_s,
        r.reference_clock.spread_at_zero_deg,
        r.reference_clock.spread_at_lag_deg);
  // (the seed's section 2.4 tracker runs only for linear+tracking; the smoother has no windows)
  if (!r.heading.windows.empty())
    fmt::print("tracking      {} windows of {:.2f} s every {:.2f} s, {:.2f} ms\n",
               r.heading.windows.size(),
               params.tracking.window_s,
               params.tracking.step_s,
               r.tracking_ms);
  else
    fmt::print("model time    {:.2f} ms (choosing and fitting the heading model)\n", r.tracking_ms);
  fmt::print("wrote         {}{}\n", o.out, o.angles.empty() ? "" : " and " + o.angles);
}

int RunCalibrate() {
  CalibrateOptions& o = g_calibrate;
  o.recording = o.recordings.front();
  if (o.recordings.size() == 2) o.recording += " + " + o.recordings[1];
  CheckOutputPaths(o.recordings, {{"--out", o.out}, {"--angles", o.angles}, {"--mot", o.mot}});
  const Recording rec = WithSensor2Lag(ReadUserRecording(o), o);
  const PipelineParams params = PipelineParamsFromCli(o, rec);
  if (o.online) return RunCalibrateOnline(rec, params);
  const PipelineResult r = RunPipeline(rec, params);
  const CalibrationResult& c = r.calibration;
  if (!c.usable()) {
    std::cerr << fmt::format(
        "elbowcal: {}: cannot calibrate: {} (RMS residual {:.3g} rad/s, {} samples, {:.1f} s)\n",
        o.recording,
        RefusalMessage(c, r.joint_model),
        c.rms_residual,
        rec.size(),
        rec.duration_s());
    return 3;
  }
  WriteCalibrateOutputs(r, params, rec, o);
  PrintRecordingReport(r, params, rec, o);
  PrintAxesReport(r);
  PrintHeadingReport(r);
  PrintScreeningReport(r, rec);
  PrintSolverReport(r, params, rec, o);
  return 0;
}

struct CompareOptions {
  std::string result, angles, truth;
} g_compare;

// against a recording's reference angles (real data with motion capture): the seed's Table 1
int CompareWithReference(const std::string& angles_csv, const std::string& recording_csv) {
  const Recording rec = ReadRecordingCsv(recording_csv);
  if (!rec.has_reference)
    throw InputError(
        recording_csv, 0, "", "has no reference angles (fe_deg, carrying_deg, ps_deg)");
  PipelineResult r;
  ReadAnglesCsv(angles_csv, &r);
  if (r.angles.fe_deg.size() != rec.size())
    throw InputError(
        angles_csv,
        0,
        "",
        fmt::format(
            "{} rows, but {} has {} samples", r.angles.fe_deg.size(), recording_csv, rec.size()));
  // (over the samples with reference angles)
  std::vector<double> fe, ps, beta, ref_beta;
  size_t without_estimate = 0;
  for (size_t k = 0; k < rec.size(); ++k) {
    if (std::isnan(r.angles.fe_deg[k])) {  // an online run's rows before it was ready
      ++without_estimate;
      continue;
    }
    if (!rec.HasReferenceAt(k)) continue;
    fe.push_back(Wrap180(r.angles.fe_deg[k] - rec.ref_fe_deg[k]));
    ps.push_back(Wrap180(r.angles.ps_deg[k] - rec.ref_ps_deg[k]));
    beta.push_back(r.angles.carrying_deg[k]);
    ref_beta.push_back(rec.ref_carrying_deg[k]);
  }
  if (fe.empty())
    throw InputError(angles_csv, 0, "", "no row with both an estimate and reference angles");
  const Summary fe_error = Summarize(fe), ps_error = Summarize(ps), b = Summarize(beta),
                rb = Summarize(ref_beta);
  fmt::print("against the reference angles of {} (the seed's Table 1 columns{}{})\n",
             recording_csv,
             fe.size() + without_estimate < rec.size()
                 ? fmt::format("; {} samples without reference left out",
                               rec.size() - fe.size() - without_estimate)
                 : "",
             without_estimate ? fmt::format("; {} rows without an estimate (not ready) left out",
                                            without_estimate)
                              : "");
  // a hinge's angles have no PS and no carrying angle (NaN): its angle is against FE
  const bool hinge = std::isnan(ps_error.mean) && std::isnan(b.mean);
  fmt::print("{} offset {:+.3f} deg, std {:.3f} deg\n",
             hinge ? "hinge error  " : "FE error     ",
             fe_error.mean,
             fe_error.std);
  if (!hinge) {
    fmt::print("PS error      offset {:+.3f} deg, std {:.3f} deg\n", ps_error.mean, ps_error.std);
    fmt::print("stdev(beta)   IMU {:.3f} deg (mean {:.2f}), reference {:.3f} deg (mean {:.2f})\n",
               b.std,
               b.mean,
               rb.std,
               rb.mean);
  }
  // (an online run's rows before it was ready have no estimate: no lag is looked for there)
  const ReferenceClock clock = without_estimate == 0
                                   ? EstimateReferenceClock(rec, r.angles, UniformSpacing(rec.t_s))
                                   : ReferenceClock{};
  if (std::isfinite(clock.lag_s))
    fmt::print(
        "reference lag {:+.1f} ms: the reference's clock behind the IMUs' (the error's spread, FE "
        "and PS pooled, {:.3f} deg as recorded, {:.3f} deg at that lag)\n",
        1e3 * clock.lag_s,
        clock.spread_at_zero_deg,
        clock.spread_at_lag_deg);
  return 0;
}

int RunCompare() {
  const CompareOptions& o = g_compare;
  if (o.truth.size() > 4 && o.truth.substr(o.truth.size() - 4) == ".csv")
    return CompareWithReference(o.angles, o.truth);
  const Truth truth = TruthFromJson(o.truth);
  PipelineResult r;
  {
    std::ifstream in(o.result);
    if (!in) throw InputError(o.result, 0, "", "cannot open result file");
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    const bool hinge = !j.is_discarded() && j.value("joint_model", "elbow") == "hinge";
    const char* second = hinge ? "j1_in_s2" : "j2";
    if (j.is_discarded() || !j.contains("j1") || !j.contains(second))
      throw InputError(o.result,
                       0,
                       "",
                       hinge ? "not a calibrate result (needs j1, j1_in_s2)"
                             : "not a calibrate result (needs j1, j2)");
    if (hinge) r.joint_model = JointModel::kHinge;
    for (int i = 0; i < 3; ++i) {
      r.calibration.j1_S1[i] = j["j1"][i].get<double>();
      r.calibration.j2_S2[i] = j[second][i].get<double>();
    }
    r.calibration.converged = j.value("converged", false);
    r.calibration.identifiable = j.value("identifiable", false);
    r.calibration.iterations = j.value("iterations", 0);
    r.calibration.solve_ms = j.value("solve_ms", 0.0);
  }
  ReadAnglesCsv(o.angles, &r);
  if (r.angles.fe_deg.size() != truth.t_s.size())
    throw InputError(
        o.angles,
        0,
        "",
        fmt::format(
            "{} rows, but the truth has {} samples", r.angles.fe_deg.size(), truth.t_s.size()));
  const size_t without_estimate = static_cast<size_t>(std::count_if(
      r.angles.fe_deg.begin(), r.angles.fe_deg.end(), [](double x) { return std::isnan(x); }));
  if (without_estimate > 0)
    throw InputError(o.angles,
                     0,
                     "",
                     fmt::format("{} rows have no estimate (an online run before it was ready): "
                                 "compare against the recording's reference angles instead",
                                 without_estimate));
  const TrialMetrics m = ComputeMetrics(truth, r);
  if (m.hinge) {
    fmt::print("axis error    hinge axis to the true FE axis {:.3f} deg (up to sign)\n",
               m.axis1_err_deg);
    fmt::print("heading       delta error RMS {:.3f} deg, max {:.3f} deg\n",
               m.delta_rms_deg,
               m.delta_max_deg);
    fmt::print("hinge error   offset {:+.3f} deg, std {:.3f} deg, RMS {:.3f} deg (against FE)\n",
               m.fe_offset_deg,
               m.fe_std_deg,
               m.fe_rms_deg);
    return 0;
  }
  fmt::print("axis errors   j1 {:.3f} deg, j2 {:.3f} deg (up to sign)\n",
             m.axis1_err_deg,
             m.axis2_err_deg);
  fmt::print("heading       delta error RMS {:.3f} deg, max {:.3f} deg\n",
             m.delta_rms_deg,
             m.delta_max_deg);
  fmt::print("FE error      offset {:+.3f} deg, std {:.3f} deg, RMS {:.3f} deg\n",
             m.fe_offset_deg,
             m.fe_std_deg,
             m.fe_rms_deg);
  fmt::print("PS error      offset {:+.3f} deg, std {:.3f} deg, RMS {:.3f} deg\n",
             m.ps_offset_deg,
             m.ps_std_deg,
             m.ps_rms_deg);
  fmt::print("carrying      mean error {:+.3f} deg, std {:.3f} deg (truth {:.1f} deg)\n",
             m.carrying_err_deg,
             m.carrying_std_deg,
             truth.carrying_angle_deg);
  return 0;
}

struct SweepCliOptions {
  std::string file, out, shard;
  int jobs = 0;
  size_t save_first = 1;
  bool quiet = false;
} g_sweep;

struct MergeOptions {
  std::vector<std::string> dirs;
  std::string out;
} g_merge;

struct GateOptions {
  std::string file;
  int jobs = 0;
} g_gate;

struct PlotOptions {
  std::string angles, truth, out, title, dir;
} g_plot_trial, g_plot_sweep;

int RunSweepCommand() {
  const SweepCliOptions& o = g_sweep;
  const Sweep sweep = LoadSweep(o.file);
  SweepOptions so;
  so.out_dir = o.out;
  so.jobs = o.jobs;
  so.save_first = o.save_first;
  so.progress = !o.quiet;
  if (!o.shard.empty()) {
    const size_t slash = o.shard.find('/');
    const std::string bad = "--shard: expected K/N with 0 <= K < N, got '" + o.shard + "'";
    if (slash == std::string::npos) throw std::invalid_argument(bad);
    uint64_t k = 0, n = 0;
    try {
      k = ParseUnsigned(o.shard.substr(0, slash), "--shard");
      n = ParseUnsigned(o.shard.substr(slash + 1), "--shard");
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument(bad);
    }
    if (n == 0 || k >= n) throw std::invalid_argument(bad);
    so.shard_index = k;
    so.shard_count = n;
  }
  const std::vector<TrialRow> rows = RunSweep(sweep, so);
  fmt::print("{}", SummaryMarkdown(sweep, rows));
  fmt::print("\nwrote {}/trials.csv, summary.md, summary.json\n", o.out);
  return 0;
}

int RunMerge() {
  // the merged directory must not be one of the shards it reads
  CheckOutputPaths(g_merge.dirs, {{"--out", g_merge.out}});
  const std::vector<TrialRow> rows = MergeSweeps(g_merge.dirs, g_merge.out);
  fmt::print("merged {} trials from {} directories into {}\n",
             rows.size(),
             g_merge.dirs.size(),
             g_merge.out);
  return 0;
}

int RunGate() {
  const std::vector<GateCheck> checks = RunGates(g_gate.file, g_gate.jobs);
  int failed = 0;
  fmt::print("{:<28} {:<18} {:>10} {:>12} {:>6}  result\n",
             "gate",
             "metric",
             "worst",
             "threshold",
             "seed");
  for (const GateCheck& c : checks) {
    fmt::print("{:<28} {:<18} {:>10.4g} {:>3}{:>9.4g} {:>6}  {}\n",
               c.gate,
               c.metric,
               c.worst,
               c.is_max ? "<=" : ">=",
               c.threshold,
               c.worst_seed,
               c.passed ? "pass" : "FAIL");
    failed += !c.passed;
  }
  fmt::print("{} passed, {} failed\n", checks.size() - failed, failed);
  return failed ? 1 : 0;
}

// the plotting script, run on Debian's python3 (which has python3-matplotlib)
int RunPlotScript(std::vector<std::string> args) {
  std::string script = FindDataFile("tools/plot.py");
  if (const char* env = std::getenv("ELBOWCAL_PLOT_SCRIPT")) script = env;
  if (!std::filesystem::exists(script))
    throw InputError(script, 0, "", "plotting script not found");
  const std::string python =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  // an argument vector, no shell: titles and paths with quotes or spaces pass as they are
  std::vector<std::string> argv_s = {python, script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw InputError(python, 0, "", "cannot run the plotting script");
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return 4;
  // the script's own exit status 2 is bad input (it printed the one line); anything else is 4
  if (WIFEXITED(status) && (WEXITSTATUS(status) == 0 || WEXITSTATUS(status) == 2))
    return WEXITSTATUS(status);
  return 4;
}

// a finite number: CLI::Range lets NaN through (its comparisons are false), and NaN is the
// "not given" of --zero-at
const CLI::Validator kFinite(
    [](std::string& text) {
      const double v = std::strtod(text.c_str(), nullptr);
      return std::isfinite(v) ? std::string() : "must be a finite number, not '" + text + "'";
    },
    "FINITE");

// elbowcal simulate
void RegisterSimulate(CLI::App& app) {
  CLI::App* sim =
      app.add_subcommand("simulate", "simulate a scenario: recording CSV and truth JSON");
  sim->add_option("--scenario", g_simulate.scenario, "scenario YAML (default: built-in default)")
      ->check(CLI::ExistingFile);
  sim->add_option("--seed", g_simulate.seed, "overrides the scenario's seed");
  sim->add_option("--out", g_simulate.out, "recording CSV to write")->required();
  sim->add_option("--truth", g_simulate.truth, "truth JSON to write")->required();
}

// elbowcal sweep, merge and gate
void RegisterSweep(CLI::App& app) {
  CLI::App* sw =
      app.add_subcommand("sweep", "run a sweep of scenarios (resumes into an existing --out)");
  sw->add_option("file", g_sweep.file, "sweep YAML")->required()->check(CLI::ExistingFile);
  sw->add_option("--out", g_sweep.out, "output directory")->required();
  sw->add_option("--jobs", g_sweep.jobs, "parallel trials (default: all cores)")
      ->check(CLI::Range(1, 1024));
  sw->add_option("--shard", g_sweep.shard, "K/N: run trials K, K+N, K+2N, ... (K from 0)");
  sw->add_option("--save-first",
                 g_sweep.save_first,
                 "keep recording, truth, result, angles of the first N trials");
  sw->add_flag("--quiet", g_sweep.quiet, "no progress output");

  CLI::App* mg = app.add_subcommand("merge", "join sweep shards into one directory");
  mg->add_option("dirs", g_merge.dirs, "shard directories")
      ->required()
      ->check(CLI::ExistingDirectory);
  mg->add_option("--out", g_merge.out, "output directory")->required();

  CLI::App* gt =
      app.add_subcommand("gate", "run accuracy regression gates; non-zero exit on failure");
  gt->add_option("file", g_gate.file, "gates YAML")->required()->check(CLI::ExistingFile);
  gt->add_option("--jobs", g_gate.jobs, "parallel trials (default: all cores)");
}

// elbowcal plot and compare
void RegisterPlotAndCompare(CLI::App& app) {
  CLI::App* pl = app.add_subcommand("plot", "draw PNGs (python3-matplotlib)");
  pl->require_subcommand(1);
  CLI::App* pt = pl->add_subcommand("trial", "the seed's Fig. 2 for one trial, with delta(t)");
  pt->add_option("--angles", g_plot_trial.angles, "angles CSV of calibrate")
      ->required()
      ->check(CLI::ExistingFile);
  pt->add_option("--truth",
                 g_plot_trial.truth,
                 "truth JSON of simulate, or a recording CSV with reference angles (real data)")
      ->required()
      ->check(CLI::ExistingFile);
  pt->add_option("--out", g_plot_trial.out, "PNG to write")->required();
  pt->add_option("--title", g_plot_trial.title, "figure title");
  CLI::App* ps = pl->add_subcommand("sweep", "each metric against each varied key");
  ps->add_option("dir", g_plot_sweep.dir, "sweep output directory")
      ->required()
      ->check(CLI::ExistingDirectory);

  CLI::App* cmp =
      app.add_subcommand("compare", "compare a calibrate result with a simulation's truth");
  cmp->add_option("result", g_compare.result, "result JSON of calibrate")
      ->required()
      ->check(CLI::ExistingFile);
  cmp->add_option("angles", g_compare.angles, "angles CSV of calibrate")
      ->required()
      ->check(CLI::ExistingFile);
  cmp->add_option("truth",
                  g_compare.truth,
                  "truth JSON of simulate, or a recording CSV with reference angles (real data)")
      ->required()
      ->check(CLI::ExistingFile);
}

// calibrate's input options: the recording, its format and the conversions of others' files
CLI::App* RegisterCalibrateInput(CLI::App& app) {
  CLI::App* cal = app.add_subcommand(
      "calibrate", "identify j1, j2 and the heading offset; track it; compute the elbow angles");
  cal->add_option("recording",
                  g_calibrate.recordings,
                  "recording: elbowcal CSV, OpenSim .sto, generic CSV (--columns), or two "
                  "exports of one sensor each, proximal first: Xsens MT Manager .txt, RepoIMU "
                  "(--format repoimu) (see README)")
      ->required()
      ->expected(1, 2)
      ->check(CLI::ExistingFile);
  cal->add_option(
         "--format", g_calibrate.format, "elbowcal, sto, xsens or generic (default: by extension)")
      ->check(CLI::IsMember({"elbowcal", "sto", "xsens", "repoimu", "generic"}));
  cal->add_flag("--drop-glitches",
                g_calibrate.drop_glitches,
                "drop the glitch rows of a RepoIMU export or a generic CSV (a time stamp "
                "repeating the previous one's, a quaternion that is not a unit one), counted in "
                "result.json's glitch_rows, instead of refusing the file");
  cal->add_option("--sensors",
                  g_calibrate.sensors,
                  ".sto: the IMU columns NAME1,NAME2 (default: the first two)")
      ->delimiter(',')
      ->expected(2);
  cal->add_option("--columns",
                  g_calibrate.columns,
                  "generic CSV: NAME=COLUMN,... or a YAML file mapping elbowcal's column names to "
                  "the file's");
  cal->add_option(
         "--quat-order", g_calibrate.quat_order, "quaternion order in the file: wxyz or xyzw")
      ->check(CLI::IsMember({"wxyz", "xyzw"}));
  cal->add_option("--quat-kind",
                  g_calibrate.quat_kind,
                  "active (sensor to earth, v_E = q v_S q^-1) or passive (earth to sensor, JPL)")
      ->check(CLI::IsMember({"active", "passive"}));
  cal->add_option(
         "--frame", g_calibrate.frame, "the file's earth frame: enu, nwu, ned or yup (OpenSim)")
      ->check(CLI::IsMember({"enu", "nwu", "ned", "yup"}));
  cal->add_option("--time-scale",
                  g_calibrate.time_scale,
                  "generic: seconds per unit of the time column (0.001 for ms)")
      ->check(CLI::PositiveNumber)
      ->check(kFinite);
  cal->add_option(
         "--gyro-unit", g_calibrate.gyro_unit, "generic: the gyro columns' unit: rad/s or deg/s")
      ->check(CLI::IsMember({"rad/s", "deg/s"}));
  cal->add_option("--acc-unit",
                  g_calibrate.acc_unit,
                  "generic: the accelerometer columns' unit: m/s2 or g (9.80665 m/s^2)")
      ->check(CLI::IsMember({"m/s2", "g"}));
  return cal;
}

// a named option's value read by from_name, whose message (it lists the accepted names) becomes
// the flag's error
template <typename FromName>
auto Named(const std::string& flag, const std::string& value, FromName from_name) {
  try {
    return from_name(value);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError(flag, e.what());
  }
}

// a flag setting a named field
template <typename E>
void AddNamed(CLI::App* app,
              const std::string& flag,
              E& field,
              E (*from_name)(const std::string&),
              const std::string& help) {
  app->add_option_function<std::string>(
      flag,
      [flag, &field, from_name](const std::string& v) { field = Named(flag, v, from_name); },
      help);
}

// calibrate's outputs and the estimator's options
void RegisterCalibrateEstimator(CLI::App* cal) {
  cal->add_option("--mot", g_calibrate.mot, "OpenSim .mot of the angles to write");
  cal->add_option("--out", g_calibrate.out, "result JSON to write")->required();
  cal->add_option(
      "--angles", g_calibrate.angles, "angles CSV to write (t, fe, carrying, ps, delta)");
  PipelineParams& p = g_calibrate.params;
  AddNamed(cal, "--solver", p.calibration.solver, SolverFromName, "gn (Gauss-Newton) or ceres");
  cal->add_option("--window", p.tracking.window_s, "heading tracking window [s]")
      ->check(CLI::Range(0.1, 600.0))
      ->check(kFinite);
  cal->add_option("--step", p.tracking.step_s, "heading tracking step [s]")
      ->check(CLI::Range(0.01, 600.0))
      ->check(kFinite);
  AddNamed(cal,
           "--heading-model",
           p.heading_model,
           HeadingModelFromName,
           "linear (the seed), pwl, spline, smoother (wandering and jumping offsets), or auto (the "
           "smoother, falling back to the seed's line by cross-validation; default)");
  AddNamed(cal,
           "--gyro-heading",
           p.gyro_heading,
           GyroHeadingFromName,
           "take the heading the orientations turn by without their gyros (a 9D filter's "
           "magnetometer corrections) out of delta(t) before it is modelled: off, on, or auto "
           "(where the seed's line then fits better; default)");
  cal->add_option_function<std::string>(
      "--gyro-lowpass",
      [&p](const std::string& v) {
        p.gyro_lowpass = Named("--gyro-lowpass", v, [&p](const std::string& name) {
          return GyroLowpassFromName(name, &p.gyro_lowpass_hz);
        });
      },
      "low-pass the gyros for the joint constraint (a sensor that wobbles on a soft mount: "
      "foam, skin): off, a cut-off in Hz, or auto (where the gyros as recorded give a refused "
      "or poorly pinned answer, the half-octave cut-off from 8 to 2 Hz whose axes the data pin "
      "best; default)");
  AddNamed(cal,
           "--joint",
           p.joint,
           JointModelFromName,
           "the joint model: elbow (2-DoF), hinge (1-DoF), or auto (the elbow where it is "
           "identifiable, the hinge where the elbow's answer is degenerate and a hinge fits; "
           "default)");
  cal->add_option_function<double>(
         "--knots",
         [&p](double s) { SetKnotSpacing(p, s); },
         "knot spacing of pwl and spline [s] (default 2 and 4)")
      ->check(CLI::Range(0.2, 600.0))
      ->check(kFinite);
  cal->add_option_function<std::string>(
      "--loss",
      [&p](const std::string& v) { SetLoss(p, Named("--loss", v, LossFromName)); },
      "robust loss against spikes and dropouts: none, huber, cauchy");
  cal->add_option_function<double>(
         "--loss-scale",
         [&p](double scale) { SetLossScale(p, scale); },
         "residual scale of the robust loss [rad/s]")
      ->check(CLI::Range(1e-6, 100.0))
      ->check(kFinite);
  cal->add_flag("--online",
                g_calibrate.online,
                "stream the samples through the online calibrator (sliding window, warm starts)");
  cal->add_option_function<std::vector<double>>(
         "--carrying-range",
         [&p](const std::vector<double>& range) {
           if (!(range[0] >= 0 && range[1] > range[0] && range[1] <= 90))
             throw CLI::ValidationError("--carrying-range",
                                        "expected MIN,MAX with 0 <= MIN < MAX <= 90");
           p.calibration.min_abs_carrying_deg = range[0];
           p.calibration.max_abs_carrying_deg = range[1];
         },
         "accepted |carrying angle| MIN,MAX [deg] (default 0,30: human elbows 5 to 20 deg, "
         "mechanical 2-DoF joints 0)")
      ->delimiter(',')
      ->expected(2)
      ->check(kFinite);
  cal->add_option("--max-axis-spread",
                  p.calibration.max_axis_spread_deg,
                  "refuse axes whose jackknife spread (leaving out a tenth of the recording by "
                  "time, FE or PS angle) exceeds this [deg] (default 5)")
      ->check(CLI::Range(1e-3, 90.0))
      ->check(kFinite);
  cal->add_option_function<std::string>(
      "--fusion",
      [&p](const std::string& v) {
        p.orientation_source = Named("--fusion", v, fusion::SourceFromName);
      },
      "orientations: file (the quaternion columns), 6d (gyro + acc) or 9d (+ mag); default "
      "file when the recording has quaternions, else 6d");
  cal->add_flag_callback(
      "--no-despike",
      [&p] { p.screening.despike = false; },
      "keep gyro spikes (default: a Hampel filter replaces them, listed in the result)");
  cal->add_flag_callback(
      "--no-reference",
      [&p] { p.use_reference = false; },
      "ignore reference angles: signs from anatomy, zero point from the axes");
  cal->add_option("--zero-at",
                  p.zero_at_s,
                  "the time [s, the recording's clock] whose reference angles set the zero point "
                  "(eqs. 14, 15; default the first sample)")
      ->check(kFinite);
  cal->add_option("--sensor2-lag",
                  g_calibrate.sensor2_lag_s,
                  "sensor 2's samples lag sensor 1's by this much [s] (clocks not synchronized): "
                  "each sample of sensor 1 is paired with sensor 2's this much later (a whole "
                  "number of samples of a time column without gaps; negative: sensor 2 leads)")
      ->check(kFinite);
}

}  // namespace

void RegisterCommands(CLI::App& app) {
  RegisterSimulate(app);
  RegisterSweep(app);
  RegisterPlotAndCompare(app);
  RegisterCalibrateEstimator(RegisterCalibrateInput(app));
}

int RunSelectedCommand(CLI::App& app) {
  try {
    if (app.got_subcommand("simulate")) return RunSimulate();
    if (app.got_subcommand("calibrate")) return RunCalibrate();
    if (app.got_subcommand("compare")) return RunCompare();
    if (app.got_subcommand("sweep")) return RunSweepCommand();
    if (app.got_subcommand("merge")) return RunMerge();
    if (app.got_subcommand("gate")) return RunGate();
    if (app.got_subcommand("plot")) {
      CLI::App* pl = app.get_subcommand("plot");
      if (pl->got_subcommand("trial")) {
        std::vector<std::string> a = {"trial",
                                      "--angles",
                                      g_plot_trial.angles,
                                      "--truth",
                                      g_plot_trial.truth,
                                      "--out",
                                      g_plot_trial.out};
        if (!g_plot_trial.title.empty()) a.insert(a.end(), {"--title", g_plot_trial.title});
        return RunPlotScript(a);
      }
      return RunPlotScript({"sweep", g_plot_sweep.dir});
    }
  } catch (const std::bad_alloc&) {
    std::cerr << "elbowcal: error: out of memory: the input needs more memory than this machine "
                 "has (a recording, sweep or model far larger than intended?)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "elbowcal: error: " << RenderOptions(e.what(), Frontend::kCli) << "\n";
    return 2;
  }
  return 1;
}

}  // namespace elbowcal
