// The Python module's C++ half (pybind11): recordings as dicts of numpy arrays, calibrate with the
// CLI's options, simulate, the online calibrator. elbowcal/__init__.py is the Python half.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>

#include "common/formats.h"
#include "common/option_text.h"
#include "common/recording.h"
#include "common/rotation.h"
#include "estimator/online.h"
#include "estimator/pipeline.h"
#include "frontend/refusal_messages.h"
#include "runner/results_io.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace py = pybind11;

namespace elbowcal {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// numpy arrays out
Array Column(const std::vector<double>& v) {
  Array a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}
Array Rows(const std::vector<Eigen::Vector3d>& v) {
  Array a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  double* p = a.mutable_data();
  for (const Eigen::Vector3d& x : v) *p++ = x.x(), *p++ = x.y(), *p++ = x.z();
  return a;
}
Array Rows(const std::vector<Eigen::Quaterniond>& v) {
  Array a({static_cast<py::ssize_t>(v.size()), py::ssize_t{4}});
  double* p = a.mutable_data();
  for (const Eigen::Quaterniond& q : v) *p++ = q.w(), *p++ = q.x(), *p++ = q.y(), *p++ = q.z();
  return a;
}

py::dict RecordingToDict(const Recording& r) {
  py::dict d;
  d["t"] = Column(r.t_s);
  d["gyr1"] = Rows(r.w_S1);
  d["gyr2"] = Rows(r.w_S2);
  if (r.has_quat()) d["quat1"] = Rows(r.q_E1S1), d["quat2"] = Rows(r.q_E2S2);
  if (r.has_acc()) d["acc1"] = Rows(r.acc_S1), d["acc2"] = Rows(r.acc_S2);
  if (r.has_mag()) d["mag1"] = Rows(r.mag_S1), d["mag2"] = Rows(r.mag_S2);
  if (r.has_reference) {
    d["fe_deg"] = Column(r.ref_fe_deg);
    d["carrying_deg"] = Column(r.ref_carrying_deg);
    d["ps_deg"] = Column(r.ref_ps_deg);
  }
  return d;
}

// numpy arrays in: (N,) or (N, width), named in messages
Array Get(const py::dict& d, const char* key, int width, bool required) {
  if (!d.contains(key) || d[key].is_none()) {
    if (required) throw std::invalid_argument(std::string("calibrate: '") + key + "' is required");
    return Array();
  }
  Array a = py::cast<Array>(d[key]);
  const bool ok = width == 0 ? a.ndim() == 1 : (a.ndim() == 2 && a.shape(1) == width);
  if (!ok)
    throw std::invalid_argument(std::string("'") + key + "' must have shape " +
                                (width == 0 ? "(N,)" : "(N, " + std::to_string(width) + ")"));
  return a;
}

Recording RecordingFromDict(const py::dict& d) {
  Recording r;
  const Array t = Get(d, "t", 0, true);
  r.t_s.assign(t.data(), t.data() + t.shape(0));
  auto vectors = [&](const char* key, std::vector<Eigen::Vector3d>& out, bool required) {
    const Array a = Get(d, key, 3, required);
    if (a.size() == 0) return;
    for (py::ssize_t k = 0; k < a.shape(0); ++k)
      out.emplace_back(a.at(k, 0), a.at(k, 1), a.at(k, 2));
  };
  auto quats = [&](const char* key, std::vector<Eigen::Quaterniond>& out) {
    const Array a = Get(d, key, 4, false);
    if (a.size() == 0) return;
    for (py::ssize_t k = 0; k < a.shape(0); ++k)
      out.emplace_back(a.at(k, 0), a.at(k, 1), a.at(k, 2), a.at(k, 3));
  };
  vectors("gyr1", r.w_S1, true);
  vectors("gyr2", r.w_S2, true);
  quats("quat1", r.q_E1S1);
  quats("quat2", r.q_E2S2);
  vectors("acc1", r.acc_S1, false);
  vectors("acc2", r.acc_S2, false);
  vectors("mag1", r.mag_S1, false);
  vectors("mag2", r.mag_S2, false);
  const Array fe = Get(d, "fe_deg", 0, false), ca = Get(d, "carrying_deg", 0, false),
              ps = Get(d, "ps_deg", 0, false);
  if (fe.size() || ca.size() || ps.size()) {
    if (!(fe.size() && ca.size() && ps.size()))
      throw std::invalid_argument("reference angles need all of fe_deg, carrying_deg, ps_deg");
    r.has_reference = true;
    r.ref_fe_deg.assign(fe.data(), fe.data() + fe.shape(0));
    r.ref_carrying_deg.assign(ca.data(), ca.data() + ca.shape(0));
    r.ref_ps_deg.assign(ps.data(), ps.data() + ps.shape(0));
  }
  CheckRecording(r, "<arrays>");
  return r;
}

py::dict ReadRecording(const std::vector<std::string>& paths,
                       const std::string& format,
                       const std::vector<std::string>& sensors,
                       const std::map<std::string, std::string>& columns,
                       const std::string& quat_order,
                       const std::string& quat_kind,
                       const std::string& frame,
                       double time_scale,
                       const std::string& gyro_unit,
                       const std::string& acc_unit,
                       bool drop_glitches) {
  // a name's parse error naming the keyword
  auto named = [](const char* key, auto parse, const std::string& value) {
    try {
      return parse(value);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(key) + ": " + e.what());
    }
  };
  ImportOptions o;
  o.quat_order = named("quat_order", QuatOrderFromName, quat_order);
  o.quat_kind = named("quat_kind", QuatKindFromName, quat_kind);
  o.frame = named("frame", EarthFrameFromName, frame);
  o.sensors = sensors;
  o.columns = columns;
  o.time_scale = time_scale;
  o.gyro_unit = named("gyro_unit", GyroUnitFromName, gyro_unit);
  o.acc_unit = named("acc_unit", AccUnitFromName, acc_unit);
  o.drop_glitches = drop_glitches;
  if (paths.empty()) throw std::invalid_argument("read_recording: no file given");
  const FileFormat f =
      format.empty() ? FormatOfPath(paths.front(), !columns.empty()) : FileFormatFromName(format);
  CheckImportOptions(f, o);
  return RecordingToDict(ReadRecordingAs(f, paths, o));
}

// the same settings, pipeline and writer as `elbowcal calibrate`: the result's JSON text (parsed
// in Python) and the angles
py::tuple PyCalibrate(const py::dict& recording, PipelineParams params, double sensor2_lag_s) {
  const Recording rec = WithSensor2Lag(RecordingFromDict(recording), sensor2_lag_s);
  params.orientation_source = params.orientation_source.value_or(fusion::DefaultSource(rec));
  fusion::RequireColumns(rec, *params.orientation_source, "<arrays>");
  PipelineResult r;
  {
    py::gil_scoped_release release;
    r = RunPipeline(rec, params);
  }
  if (!r.calibration.usable())
    return py::make_tuple(PipelineResultToJson(r, params, rec, Frontend::kPython), py::none());
  std::vector<double> delta(r.heading.delta_rad.size());
  for (size_t k = 0; k < delta.size(); ++k) delta[k] = Wrap180(r.heading.delta_rad[k] * kRadToDeg);
  py::dict angles;
  angles["t"] = Column(rec.t_s);
  angles["fe_deg"] = Column(r.angles.fe_deg);
  angles["carrying_deg"] = Column(r.angles.carrying_deg);
  angles["ps_deg"] = Column(r.angles.ps_deg);
  angles["delta_deg"] = Column(delta);
  return py::make_tuple(PipelineResultToJson(r, params, rec, Frontend::kPython), angles);
}

// scenario: a path, or YAML/JSON text of a scenario tree (the Python half dumps a dict as JSON)
py::tuple PySimulate(const std::string& path,
                     const std::string& text,
                     std::optional<uint64_t> seed) {
  Scenario sc = DefaultScenario();
  if (!path.empty()) {
    sc = LoadScenario(path);
  } else if (!text.empty()) {
    YAML::Node n;
    try {
      n = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw ConfigError("<dict>", "", "not a scenario: " + e.msg);
    }
    CheckYamlSize(n, "<dict>");
    RejectDuplicateKeys(n, "<dict>");
    sc = ScenarioFromYaml(n, "<dict>");
  }
  if (seed) sc.seed = *seed;
  Simulation sim;
  {
    py::gil_scoped_release release;
    sim = elbowcal::Simulate(sc);
  }
  return py::make_tuple(RecordingToDict(sim.recording), TruthToJson(sim.truth, sc));
}

py::dict EstimateToDict(const OnlineEstimate& e, const Verdict& reference) {
  py::dict d;
  d["ready"] = e.ready;
  d["identifiable"] = e.identifiable;
  d["sensors_exchanged"] = e.sensors_exchanged;  // the window's reference angles say so
  // the window's reference angles name a mistake (the exchange, radians, a clock offset, ...)
  d["lowpass_hz"] = e.lowpass_hz;
  d["reference_reason"] =
      e.reference_mistake
          ? RefusalMessage(
                reference.refusal, reference.detail, JointModel::kElbow, Frontend::kPython)
          : std::string();
  d["axis_spread_deg"] = e.axis_spread.max_deg();  // of the last refit's window
  // the angles' stated uncertainty on the last refit's window [deg]
  d["fe_uncertainty_deg"] = e.angle_uncertainty.fe_deg;
  d["ps_uncertainty_deg"] = e.angle_uncertainty.ps_deg;
  d["updated"] = e.updated;
  // the axes' combination over windows (OnlineParams::axes_memory_s): how many, its SE [deg]
  d["axes_windows"] = e.axes_windows;
  d["axes_se_deg"] = e.axes_se_deg;
  // the last refit's window on its own: its refusal ("none" where it is answered by itself), and
  // whether the answer holds the combined axes because it alone cannot tell them
  d["window_refusal"] = RefusalName(e.window_refusal);
  d["axes_held"] = e.axes_held;
  // a gyro at its range in a run that ended less than clipped_settle_s ago: not ready
  d["gyro_clipped"] = e.gyro_clipped;
  d["j1"] = Rows(std::vector<Eigen::Vector3d>{e.j1_S1}).attr("reshape")(3);
  d["j2"] = Rows(std::vector<Eigen::Vector3d>{e.j2_S2}).attr("reshape")(3);
  d["delta_deg"] = Wrap180(e.delta_rad * kRadToDeg);       // the gyro heading included
  d["gyro_heading_deg"] = e.gyro_heading_rad * kRadToDeg;  // taken out so far (not wrapped)
  d["joint_model"] = JointModelName(e.joint_model);
  d["fe_deg"] = e.fe_deg;
  d["carrying_deg"] = e.carrying_deg;
  d["ps_deg"] = e.ps_deg;
  d["zeroed_from_reference"] = e.zeroed_from_reference;
  return d;
}

class PyOnline {
 public:
  PyOnline(double window_s,
           double update_s,
           const std::string& fusion_source,
           double sample_time_s,
           double max_rate_hz,
           double axes_memory_s,
           const PipelineParams& params) {
    OnlineParams p = OnlineParamsFrom(params);  // as offline
    p.window_s = window_s;
    p.axes_memory_s = axes_memory_s;
    p.update_s = update_s;
    p.max_rate_hz = max_rate_hz;
    p.orientation_source = source_ = fusion::SourceFromName(fusion_source);
    p.sample_time_s = sample_time_s;
    cal_.emplace(p);
  }
  py::dict Push(double t,
                const Array& gyr1,
                const Array& gyr2,
                const std::optional<Array>& quat1,
                const std::optional<Array>& quat2,
                const std::optional<Array>& acc1,
                const std::optional<Array>& acc2,
                const std::optional<Array>& mag1,
                const std::optional<Array>& mag2,
                std::optional<double> fe_deg,
                std::optional<double> carrying_deg,
                std::optional<double> ps_deg) {
    auto v3 = [](const Array& a, const char* name) {
      if (a.size() != 3)
        throw std::invalid_argument(std::string("push: '") + name + "' needs 3 values");
      return Eigen::Vector3d(a.data()[0], a.data()[1], a.data()[2]);
    };
    OnlineSample s;
    s.t_s = t;
    s.w_S1 = v3(gyr1, "gyr1");
    s.w_S2 = v3(gyr2, "gyr2");
    if (quat1 && quat2) {
      if (quat1->size() != 4 || quat2->size() != 4)
        throw std::invalid_argument("push: quaternions need 4 values [w, x, y, z]");
      const double* a = quat1->data();
      const double* b = quat2->data();
      s.q_E1S1 = Eigen::Quaterniond(a[0], a[1], a[2], a[3]).normalized();
      s.q_E2S2 = Eigen::Quaterniond(b[0], b[1], b[2], b[3]).normalized();
    } else if (!filter_needed()) {
      throw std::invalid_argument("push: quat1 and quat2 are required (or fusion '6d' / '9d')");
    }
    if (acc1) s.acc_S1 = v3(*acc1, "acc1");
    if (acc2) s.acc_S2 = v3(*acc2, "acc2");
    if (mag1) s.mag_S1 = v3(*mag1, "mag1");
    if (mag2) s.mag_S2 = v3(*mag2, "mag2");
    if (filter_needed() && !(acc1 && acc2))
      throw std::invalid_argument("push: acc1 and acc2 are required when fusing");
    if (fe_deg && carrying_deg && ps_deg) {
      s.has_reference = true;
      s.ref_fe_deg = *fe_deg, s.ref_carrying_deg = *carrying_deg, s.ref_ps_deg = *ps_deg;
    }
    last_ = cal_->Push(s);
    return EstimateToDict(last_, cal_->reference_verdict());
  }
  py::dict estimate() const { return EstimateToDict(last_, cal_->reference_verdict()); }
  void Reset() {
    cal_->Reset();
    last_ = OnlineEstimate{};
  }
  size_t buffered() const { return cal_->buffered(); }
  int updates() const { return cal_->updates(); }

 private:
  bool filter_needed() const { return source_ != fusion::Source::kFile; }
  std::optional<OnlineCalibrator> cal_;
  fusion::Source source_ = fusion::Source::kFile;
  OnlineEstimate last_;
};

}  // namespace
}  // namespace elbowcal

PYBIND11_MODULE(_elbowcal, m) {
  using namespace elbowcal;
  m.doc() = "elbowcal's C++ core; use the elbowcal package (see its docstring)";
  // bad input: ValueError with the CLI's one-line message
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, RenderOptions(e.what(), Frontend::kPython).c_str());
    } catch (const ConfigError& e) {
      PyErr_SetString(PyExc_ValueError, RenderOptions(e.what(), Frontend::kPython).c_str());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, RenderOptions(e.what(), Frontend::kPython).c_str());
    }
  });

  // the estimator's options, each property one of calibrate()'s keywords (the CLI's flag of that
  // name), names as text, unset ones at PipelineParams' defaults
  using P = PipelineParams;
  py::class_<P>(m, "Options")
      .def(py::init<>())
      .def_property(
          "solver",
          [](const P& p) { return SolverName(p.calibration.solver); },
          [](P& p, const std::string& v) { p.calibration.solver = SolverFromName(v); })
      .def_property(
          "window",
          [](const P& p) { return p.tracking.window_s; },
          [](P& p, double v) { p.tracking.window_s = v; })
      .def_property(
          "step",
          [](const P& p) { return p.tracking.step_s; },
          [](P& p, double v) { p.tracking.step_s = v; })
      .def_property(
          "heading_model",
          [](const P& p) { return HeadingModelName(p.heading_model); },
          [](P& p, const std::string& v) { p.heading_model = HeadingModelFromName(v); })
      .def_property(
          "gyro_heading",
          [](const P& p) { return GyroHeadingName(p.gyro_heading); },
          [](P& p, const std::string& v) { p.gyro_heading = GyroHeadingFromName(v); })
      .def_property_readonly("gyro_lowpass_hz", [](const P& p) { return p.gyro_lowpass_hz; })
      .def("set_gyro_lowpass",
           [](P& p, const std::string& v) {
             p.gyro_lowpass = GyroLowpassFromName(v, &p.gyro_lowpass_hz);
           })
      .def_property(
          "joint",
          [](const P& p) { return JointModelName(p.joint); },
          [](P& p, const std::string& v) { p.joint = JointModelFromName(v); })
      .def("set_knots", [](P& p, double spacing_s) { SetKnotSpacing(p, spacing_s); })
      .def_property(
          "loss",
          [](const P& p) { return LossName(p.calibration.loss); },
          [](P& p, const std::string& v) { SetLoss(p, LossFromName(v)); })
      .def_property(
          "loss_scale",
          [](const P& p) { return p.calibration.loss_scale_rad_s; },
          [](P& p, double v) { SetLossScale(p, v); })
      .def("set_carrying_range",
           [](P& p, double lo, double hi) {
             if (!(lo >= 0 && hi > lo && hi <= 90))
               throw std::invalid_argument(
                   "carrying_range: expected (MIN, MAX) with 0 <= MIN < MAX <= 90");
             p.calibration.min_abs_carrying_deg = lo;
             p.calibration.max_abs_carrying_deg = hi;
           })
      .def_property(
          "max_axis_spread",
          [](const P& p) { return p.calibration.max_axis_spread_deg; },
          [](P& p, double v) { p.calibration.max_axis_spread_deg = v; })
      .def_property(
          "despike",
          [](const P& p) { return p.screening.despike; },
          [](P& p, bool v) { p.screening.despike = v; })
      .def_readwrite("reference", &P::use_reference)
      .def_readwrite("zero_at", &P::zero_at_s)
      .def("set_fusion", [](P& p, const std::string& v) {
        // "": the default (the file's quaternions when the recording has them, else 6d)
        p.orientation_source.reset();
        if (!v.empty()) p.orientation_source = fusion::SourceFromName(v);
      });

  m.def("read_recording",
        &ReadRecording,
        py::arg("paths"),
        py::arg("format"),
        py::arg("sensors"),
        py::arg("columns"),
        py::arg("quat_order"),
        py::arg("quat_kind"),
        py::arg("frame"),
        py::arg("time_scale"),
        py::arg("gyro_unit"),
        py::arg("acc_unit"),
        py::arg("drop_glitches"));
  m.def("calibrate",
        &PyCalibrate,
        py::arg("recording"),
        py::arg("options"),
        py::arg("sensor2_lag_s"));
  m.def("simulate", &PySimulate, py::arg("path"), py::arg("text"), py::arg("seed"));

  py::class_<PyOnline>(m, "OnlineCalibrator")
      .def(py::init<double,
                    double,
                    const std::string&,
                    double,
                    double,
                    double,
                    const PipelineParams&>(),
           py::arg("window_s"),
           py::arg("update_s"),
           py::arg("fusion"),
           py::arg("sample_time_s"),
           py::arg("max_rate_hz"),
           py::arg("axes_memory_s"),
           py::arg("options"))
      .def("push",
           &PyOnline::Push,
           py::arg("t"),
           py::arg("gyr1"),
           py::arg("gyr2"),
           py::arg("quat1") = py::none(),
           py::arg("quat2") = py::none(),
           py::arg("acc1") = py::none(),
           py::arg("acc2") = py::none(),
           py::arg("mag1") = py::none(),
           py::arg("mag2") = py::none(),
           py::arg("fe_deg") = py::none(),
           py::arg("carrying_deg") = py::none(),
           py::arg("ps_deg") = py::none())
      .def_property_readonly("estimate", &PyOnline::estimate)
      .def_property_readonly("buffered", &PyOnline::buffered)
      .def_property_readonly("updates", &PyOnline::updates)
      .def("reset", &PyOnline::Reset);
}
