#include "sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "common/internal/text_fields.h"
#include "common/names.h"

namespace elbowcal {
namespace {

std::string Join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

// One YAML map, read key by key; Finish() rejects the keys nobody asked for.
class Section {
 public:
  Section(YAML::Node node, std::string file, std::string path)
      : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      throw ConfigError(
          file_, path_.empty() ? "(top level)" : path_, "expected a map of keys", Line(node_));
  }

  void Number(const char* key, double& value, double lo, double hi, const char* unit) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      throw Error(key, n, "expected a number in " + Range(lo, hi, unit));
    if (v < lo || v > hi) throw Error(key, n, Fmt(v) + " is out of range " + Range(lo, hi, unit));
    value = v;
  }

  void Integer(const char* key, uint64_t& value) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    long long v = 0;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < 0)
      throw Error(key, n, "expected a non-negative integer");
    value = static_cast<uint64_t>(v);
  }

  void Count(const char* key, int& value, int lo, int hi) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    long long v = 0;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < lo || v > hi)
      throw Error(key, n, "expected a whole number in [" + Fmt(lo) + ", " + Fmt(hi) + "]");
    value = static_cast<int>(v);
  }

  void Bool(const char* key, bool& value) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v))
      throw Error(key, n, "expected true or false");
    value = v;
  }

  void String(const char* key, std::string& value) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    if (!n.IsScalar()) throw Error(key, n, "expected a string");
    value = n.as<std::string>();
  }

  void Choice(const char* key, std::string& value, const std::vector<std::string>& options) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    if (!n.IsScalar()) throw Error(key, n, "expected one of " + Join(options));
    const std::string v = n.as<std::string>();
    if (std::find(options.begin(), options.end(), v) == options.end())
      throw Error(key, n, "'" + v + "' is not one of " + Join(options));
    value = v;
  }

  // a named field: its name read by from_name (whose message lists the accepted names);
  // whether the key was given
  template <typename E>
  bool Choice(const char* key, E& value, E (*from_name)(const std::string&)) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return false;
    const YAML::Node& n = *taken;
    if (!n.IsScalar()) throw Error(key, n, "expected a name");
    try {
      value = from_name(n.as<std::string>());
    } catch (const std::invalid_argument& e) {
      throw Error(key, n, e.what());
    }
    return true;
  }

  // the estimator's gyro low-pass: off, auto, or a cut-off in Hz (a number in (0, hi_hz])
  void GyroLowpass(const char* key, elbowcal::GyroLowpass& mode, double& cutoff_hz, double hi_hz) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    const std::string expected = "expected off, auto or a number in (0, " + Fmt(hi_hz) + "] Hz";
    if (!n.IsScalar()) throw Error(key, n, expected);
    const std::string v = n.as<std::string>();
    double hz = 0;
    elbowcal::GyroLowpass m;
    try {
      m = GyroLowpassFromName(v, &hz);
    } catch (const std::invalid_argument&) {
      throw Error(key, n, "'" + v + "': " + expected);
    }
    if (m == elbowcal::GyroLowpass::kFixed && hz > hi_hz)
      throw Error(key, n, "'" + v + "': " + expected);
    mode = m;
    if (m == elbowcal::GyroLowpass::kFixed) cutoff_hz = hz;
  }

  void Quaternion(const char* key, std::array<double, 4>& q) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    if (!n.IsSequence() || n.size() != 4) throw Error(key, n, "expected [w, x, y, z]");
    double norm2 = 0;
    for (size_t i = 0; i < 4; ++i) {
      if (!YAML::convert<double>::decode(n[i], q[i]) || !std::isfinite(q[i]))
        throw Error(key, n, "expected [w, x, y, z] of numbers");
      norm2 += q[i] * q[i];
    }
    if (norm2 < 1e-12) throw Error(key, n, "quaternion must not be zero");
    for (double& x : q) x /= std::sqrt(norm2);
  }

  // [x, y, z], each in [lo, hi]
  void Vector3(const char* key, std::array<double, 3>& v, double lo, double hi, const char* unit) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    if (!n.IsSequence() || n.size() != 3)
      throw Error(key, n, "expected [x, y, z] in " + Range(lo, hi, unit));
    for (size_t i = 0; i < 3; ++i) {
      double x = 0;
      if (!YAML::convert<double>::decode(n[i], x) || !std::isfinite(x))
        throw Error(key, n, "expected [x, y, z] of numbers in " + Range(lo, hi, unit));
      if (x < lo || x > hi) throw Error(key, n, Fmt(x) + " is out of range " + Range(lo, hi, unit));
      v[i] = x;
    }
  }

  // the node of a key as given (for lists), or nothing when absent
  std::optional<YAML::Node> Raw(const char* key) { return Take(key); }
  const std::string& file() const { return file_; }
  std::string KeyOf(const std::string& key) const { return Key(key.c_str()); }

  // a file path, resolved relative to the scenario file's folder; must exist
  void ExistingFile(const char* key, std::string& value) {
    const std::optional<YAML::Node> taken = Take(key);
    if (!taken) return;
    const YAML::Node& n = *taken;
    if (!n.IsScalar()) throw Error(key, n, "expected a file path");
    std::filesystem::path p = n.as<std::string>();
    if (p.empty()) return;
    if (p.is_relative() && !file_.empty() && file_[0] != '<')
      p = std::filesystem::path(file_).parent_path() / p;
    std::error_code ec;  // a name the file system refuses (too long, say) is no file either
    if (!std::filesystem::is_regular_file(p, ec))
      throw Error(key, n, "file '" + p.string() + "' does not exist");
    value = p.string();
  }

  Section Sub(const char* key) {
    const std::optional<YAML::Node> n = Take(key);
    return Section(n ? *n : YAML::Node(), file_, Key(key));
  }

  void Finish() const {
    if (!node_ || node_.IsNull()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!taken_.count(k))
        throw ConfigError(file_,
                          Key(k.c_str()),
                          "unknown key (accepted: " + Join(Accepted()) + ")",
                          Line(kv.first));
    }
  }

  // keys this section asked for: set by the readers as they go
  std::vector<std::string> Accepted() const { return {asked_.begin(), asked_.end()}; }

 private:
  // the value of `key`, or nothing when the key is absent (or its value is null)
  std::optional<YAML::Node> Take(const char* key) {
    asked_.insert(key);
    if (!node_ || node_.IsNull()) return std::nullopt;
    // through a const node: operator[] on a mutable one would insert the key
    const YAML::Node& map = node_;
    const YAML::Node n = map[key];
    if (!n.IsDefined()) return std::nullopt;
    taken_.insert(key);
    if (n.IsNull()) return std::nullopt;
    return n;
  }
  std::string Key(const char* key) const { return path_.empty() ? key : path_ + "." + key; }
  static int Line(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }
  ConfigError Error(const char* key, const YAML::Node& n, const std::string& why) const {
    return ConfigError(file_, Key(key), why, Line(n));
  }
  static std::string Fmt(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  static std::string Range(double lo, double hi, const char* unit) {
    return "[" + Fmt(lo) + ", " + Fmt(hi) + "]" + (unit[0] ? std::string(" ") + unit : "");
  }

  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::set<std::string> taken_;
  std::set<std::string> asked_;
};

void ReadMount(Section s, SensorMount& m) {
  s.Number("distance_from_distal_m", m.distance_from_distal_m, 0.0, 0.5, "m");
  s.Number("radial_offset_m", m.radial_offset_m, 0.0, 0.2, "m");
  s.Quaternion("quat", m.quat);
  s.Number("soft_tissue_deg", m.soft_tissue_deg, 0.0, 30, "deg");
  s.Number("loose_deg", m.loose_deg, 0.0, 30, "deg");
  s.Number("loose_bandwidth_hz", m.loose_bandwidth_hz, 0.1, 20, "Hz");
  Section pad = s.Sub("pad");
  pad.Number("natural_hz", m.pad.natural_hz, 0.0, 200, "Hz");
  pad.Number("damping_ratio", m.pad.damping_ratio, 0.01, 2, "");
  pad.Vector3("inertial", m.pad.inertial, -10, 10, "");
  pad.Vector3("tilt_per_m_s2", m.pad.tilt_per_m_s2, -1000, 1000, "rad/s^2 per m/s^2");
  pad.Number("drive_rad_s2_sqrthz", m.pad.drive_rad_s2_sqrthz, 0, 1000, "rad/s^2/sqrt(Hz)");
  pad.Finish();
  s.Finish();
}

void ReadDisturbance(Section s, MagneticDisturbance& d, const YAML::Node& node) {
  s.Choice("kind", d.kind, DisturbanceKindFromName);  // first: it decides moment_am2's type
  s.String("name", d.name);
  s.Vector3("center_m", d.center_m, -100, 100, "m");
  if (d.kind == DisturbanceKind::kDipole) {
    s.Vector3("moment_am2", d.moment_am2, -1e4, 1e4, "A m^2");
  } else {
    s.Number("moment_am2", d.strength_am2, 0, 1e4, "A m^2");
    s.Vector3("size_m", d.size_m, 0.001, 100, "m");
    s.Number("grid_m", d.grid_m, 0.01, 10, "m");
    // keep the sum small enough to evaluate at every sample
    double cells = 1;
    for (double l : d.size_m) cells *= std::max(1.0, std::ceil(l / d.grid_m));
    if (cells > 20000)
      throw ConfigError(s.file(),
                        s.KeyOf("grid_m"),
                        "gives " + std::to_string(static_cast<long long>(cells)) +
                            " dipoles (at most 20000): use a coarser grid",
                        node.Mark().line + 1);
  }
  s.Finish();
}

void ReadHeading(Section s, HeadingParams& h) {
  s.Choice("kind", h.kind, HeadingKindFromName);
  s.Number("offset_deg", h.offset_deg, -3600, 3600, "deg");
  s.Number("rate_deg_s", h.rate_deg_s, -360, 360, "deg/s");
  s.Number("amplitude_deg", h.amplitude_deg, -3600, 3600, "deg");
  s.Number("period_s", h.period_s, 0.01, 1e6, "s");
  s.Number("phase_deg", h.phase_deg, -360, 360, "deg");
  s.Number("transition_s", h.transition_s, 0.0, 100, "s");
  s.Number("walk_deg_sqrts", h.walk_deg_sqrts, 0.0, 100, "deg/sqrt(s)");
  s.Number("wander_low_hz", h.wander_low_hz, 0.001, 10, "Hz");
  s.Number("wander_high_hz", h.wander_high_hz, 0.001, 10, "Hz");
  s.Count("jumps", h.jumps, 0, 1000);
  s.Number("jump_min_deg", h.jump_min_deg, 0, 360, "deg");
  s.Number("jump_max_deg", h.jump_max_deg, 0, 360, "deg");
  s.Finish();
}

}  // namespace

double Scenario::ResolvedDuration() const {
  if (motion.duration_s > 0) return motion.duration_s;
  if (motion.kind == MotionKind::kPickAndPlace || motion.kind == MotionKind::kDrinking) {
    if (motion.speed == MotionSpeed::kSlow) return 17.0;
    if (motion.speed == MotionSpeed::kFast) return 7.0;
    return 12.0;
  }
  if (motion.kind == MotionKind::kReplay) return 0.0;  // the file's span
  return 20.0;
}

namespace {

constexpr NameTable<MotionKind, 8> kMotionKinds = {{{MotionKind::kPickAndPlace, "pick_and_place"},
                                                    {MotionKind::kDrinking, "drinking"},
                                                    {MotionKind::kRandom, "random"},
                                                    {MotionKind::kFeOnly, "fe_only"},
                                                    {MotionKind::kPsOnly, "ps_only"},
                                                    {MotionKind::kShoulderOnly, "shoulder_only"},
                                                    {MotionKind::kFeShoulder, "fe_shoulder"},
                                                    {MotionKind::kReplay, "replay"}}};
constexpr NameTable<MotionSpeed, 3> kSpeeds = {
    {{MotionSpeed::kSlow, "slow"}, {MotionSpeed::kMedium, "medium"}, {MotionSpeed::kFast, "fast"}}};
constexpr NameTable<MountingMode, 2> kMountingModes = {
    {{MountingMode::kRandom, "random"}, {MountingMode::kFixed, "fixed"}}};
constexpr NameTable<HeadingKind, 8> kHeadingKinds = {{{HeadingKind::kNone, "none"},
                                                      {HeadingKind::kConstant, "constant"},
                                                      {HeadingKind::kRamp, "ramp"},
                                                      {HeadingKind::kSinusoid, "sinusoid"},
                                                      {HeadingKind::kSteps, "steps"},
                                                      {HeadingKind::kRandomWalk, "random_walk"},
                                                      {HeadingKind::kWander, "wander"},
                                                      {HeadingKind::kJumps, "jumps"}}};
constexpr NameTable<HeadingPreset, 2> kHeadingPresets = {
    {{HeadingPreset::kNone, "none"}, {HeadingPreset::kPaperWorstCase, "paper_worst_case"}}};
constexpr NameTable<OrientationSource, 3> kOrientationSources = {
    {{OrientationSource::kInjected, "injected"},
     {OrientationSource::kFusion6d, "fusion6d"},
     {OrientationSource::kFusion9d, "fusion9d"}}};
constexpr NameTable<DisturbanceKind, 3> kDisturbanceKinds = {
    {{DisturbanceKind::kDipole, "dipole"},
     {DisturbanceKind::kSteel, "steel"},
     {DisturbanceKind::kRandomDipoles, "random_dipoles"}}};

}  // namespace

MotionKind MotionKindFromName(const std::string& name) {
  return ParseName(kMotionKinds, name, "motion kind");
}
std::string MotionKindName(MotionKind kind) { return PrintName(kMotionKinds, kind); }
MotionSpeed MotionSpeedFromName(const std::string& name) {
  return ParseName(kSpeeds, name, "motion speed");
}
std::string MotionSpeedName(MotionSpeed speed) { return PrintName(kSpeeds, speed); }
MountingMode MountingModeFromName(const std::string& name) {
  return ParseName(kMountingModes, name, "mounting mode");
}
std::string MountingModeName(MountingMode mode) { return PrintName(kMountingModes, mode); }
HeadingKind HeadingKindFromName(const std::string& name) {
  return ParseName(kHeadingKinds, name, "heading kind");
}
std::string HeadingKindName(HeadingKind kind) { return PrintName(kHeadingKinds, kind); }
HeadingPreset HeadingPresetFromName(const std::string& name) {
  return name.empty() ? HeadingPreset::kNone : ParseName(kHeadingPresets, name, "heading preset");
}
std::string HeadingPresetName(HeadingPreset preset) { return PrintName(kHeadingPresets, preset); }
OrientationSource OrientationSourceFromName(const std::string& name) {
  return ParseName(kOrientationSources, name, "orientation source");
}
std::string OrientationSourceName(OrientationSource source) {
  return PrintName(kOrientationSources, source);
}
DisturbanceKind DisturbanceKindFromName(const std::string& name) {
  return ParseName(kDisturbanceKinds, name, "disturbance kind");
}
std::string DisturbanceKindName(DisturbanceKind kind) { return PrintName(kDisturbanceKinds, kind); }

void Scenario::Validate() const {
  if (motion.kind == MotionKind::kReplay && motion.file.empty())
    throw ConfigError(
        "<scenario>", "motion.file", "motion kind 'replay' needs a joint-angle CSV file");
  if (heading.preset != HeadingPreset::kNone &&
      (heading.s1.kind != HeadingKind::kNone || heading.s2.kind != HeadingKind::kNone))
    throw ConfigError("<scenario>",
                      "heading.preset",
                      "give either a preset or s1/s2, not both (the preset would replace them)");
}

Scenario DefaultScenario() {
  Scenario s;
  s.heading.preset = HeadingPreset::kPaperWorstCase;
  return s;
}

namespace {
Scenario ParseScenario(const YAML::Node& node, const std::string& file);
}  // namespace

Scenario ScenarioFromYaml(const YAML::Node& node, const std::string& file) {
  return WithYamlErrors(file, [&] { return ParseScenario(node, file); });
}

namespace {
// the seeds of the random streams, each overriding the scenario's seed where given
void ReadSeeds(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  for (auto [key, field] : {std::pair{"motion", &sc.seeds.motion},
                            {"mounting", &sc.seeds.mounting},
                            {"noise", &sc.seeds.noise},
                            {"disturbance", &sc.seeds.disturbance}}) {
    uint64_t v = 0;
    bool given = node && node["seeds"] && node["seeds"][key];
    s.Integer(key, v);
    if (given) *field = static_cast<int64_t>(v);
  }
  s.Finish();
}

// the arm's geometry (and another model file)
void ReadModel(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  s.ExistingFile("file", sc.model.file);
  s.Number("carrying_angle_deg", sc.model.carrying_angle_deg, -30, 30, "deg");
  s.Number("upper_arm_length_m", sc.model.upper_arm_length_m, 0.15, 0.5, "m");
  s.Number("forearm_length_m", sc.model.forearm_length_m, 0.12, 0.45, "m");
  s.Finish();
}

// the sensors' mountings and their soft tissue or loose mounts
void ReadMounting(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  s.Choice("mode", sc.mounting.mode, MountingModeFromName);
  ReadMount(s.Sub("s1"), sc.mounting.s1);
  ReadMount(s.Sub("s2"), sc.mounting.s2);
  s.Finish();
}

// the motion: its kind, speed, duration, rate and the replayed file
void ReadMotion(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  s.Choice("kind", sc.motion.kind, MotionKindFromName);
  s.Choice("speed", sc.motion.speed, MotionSpeedFromName);
  s.Number("duration_s", sc.motion.duration_s, 0.0, 3600, "s");
  s.Number("rate_hz", sc.motion.rate_hz, 10, 2000, "Hz");
  s.Number("amplitude_deg", sc.motion.amplitude_deg, 0.0, 90, "deg");
  s.Number("bandwidth_hz", sc.motion.bandwidth_hz, 0.05, 10, "Hz");
  s.Number("variability_deg", sc.motion.variability_deg, 0.0, 30, "deg");
  s.ExistingFile("file", sc.motion.file);
  s.Finish();
  if (sc.motion.kind == MotionKind::kReplay && sc.motion.file.empty())
    throw ConfigError(file, "motion.file", "motion kind 'replay' needs a joint-angle CSV file");
  if (sc.motion.duration_s > 0 && sc.motion.duration_s * sc.motion.rate_hz < 10)
    throw ConfigError(file, "motion.duration_s", "fewer than 10 samples at motion.rate_hz");
}

// the sensors' errors: gyros, accelerometers, magnetometers, orientations, artefacts
void ReadSensors(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  Section g = s.Sub("gyro");
  g.Number("noise_density_rad_s_sqrthz",
           sc.sensors.gyro.noise_density_rad_s_sqrthz,
           0,
           0.1,
           "rad/s/sqrt(Hz)");
  g.Number("bias_rad_s", sc.sensors.gyro.bias_rad_s, 0, 1, "rad/s");
  g.Number("bias_walk_rad_s2_sqrthz",
           sc.sensors.gyro.bias_walk_rad_s2_sqrthz,
           0,
           0.1,
           "rad/s^2/sqrt(Hz)");
  g.Finish();
  Section acc = s.Sub("accelerometer");
  acc.Number("noise_density_m_s2_sqrthz",
             sc.sensors.accelerometer.noise_density_m_s2_sqrthz,
             0,
             1,
             "m/s^2/sqrt(Hz)");
  acc.Number("bias_m_s2", sc.sensors.accelerometer.bias_m_s2, 0, 10, "m/s^2");
  acc.Finish();
  Section mag = s.Sub("magnetometer");
  mag.Number("noise_density_ut_sqrthz",
             sc.sensors.magnetometer.noise_density_ut_sqrthz,
             0,
             10,
             "uT/sqrt(Hz)");
  mag.Number("bias_ut", sc.sensors.magnetometer.bias_ut, 0, 100, "uT");
  mag.Finish();
  Section o = s.Sub("orientation");
  o.Choice("source", sc.sensors.orientation.source, OrientationSourceFromName);
  o.Number("inclination_deg", sc.sensors.orientation.inclination_deg, 0, 20, "deg");
  o.Number("correlation_s", sc.sensors.orientation.correlation_s, 0.001, 1000, "s");
  o.Number("mag_tau_s", sc.sensors.orientation.mag_tau_s, 0.01, 1000, "s");
  o.Bool("mag_rejection", sc.sensors.orientation.mag_rejection);
  o.Choice("quat_order", sc.sensors.orientation.quat_order, QuatOrderFromName);
  o.Finish();
  Section a = s.Sub("artifacts");
  a.Number("spikes_per_s", sc.sensors.artifacts.spikes_per_s, 0, 100, "1/s");
  a.Number("spike_rad_s", sc.sensors.artifacts.spike_rad_s, 0, 100, "rad/s");
  a.Number("dropouts_per_s", sc.sensors.artifacts.dropouts_per_s, 0, 10, "1/s");
  a.Number("dropout_s", sc.sensors.artifacts.dropout_s, 0, 10, "s");
  a.Number("spike_at_s", sc.sensors.artifacts.spike_at_s, -1, 1e6, "s");
  a.Number("gaps_per_s", sc.sensors.artifacts.gaps_per_s, 0, 10, "1/s");
  a.Number("gap_s", sc.sensors.artifacts.gap_s, 0, 600, "s");
  a.Finish();
  s.Finish();
}

// the injected heading errors: a preset, or each sensor's
void ReadHeadingSection(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  s.Choice("preset", sc.heading.preset, HeadingPresetFromName);
  Section s1 = s.Sub("s1");
  Section s2 = s.Sub("s2");
  const bool given = node && node["heading"] && (node["heading"]["s1"] || node["heading"]["s2"]);
  if (given && !(node["heading"]["preset"])) sc.heading.preset = HeadingPreset::kNone;
  if (given && sc.heading.preset != HeadingPreset::kNone)
    throw ConfigError(file, "heading.preset", "give either a preset or s1/s2, not both");
  ReadHeading(std::move(s1), sc.heading.s1);
  ReadHeading(std::move(s2), sc.heading.s2);
  s.Finish();
}

// the room's magnetic field and its disturbances
void ReadMagnetic(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  MagneticParams& m = sc.magnetic;
  s.Number("earth_ut", m.earth_ut, 1, 1000, "uT");
  s.Number("dip_deg", m.dip_deg, -90, 90, "deg");
  s.Number("declination_deg", m.declination_deg, -180, 180, "deg");
  s.Integer("layout_seed", m.layout_seed);
  s.Number("scale", m.scale, 0, 1000, "");
  s.Number("shift_z_m", m.shift_z_m, -100, 100, "m");
  if (const std::optional<YAML::Node> list = s.Raw("disturbances")) {
    if (!list->IsSequence())
      throw ConfigError(file,
                        "magnetic.disturbances",
                        "expected a list of disturbances ({kind: dipole|steel|random_dipoles, "
                        "...})",
                        list->Mark().line + 1);
    for (size_t i = 0; i < list->size(); ++i) {
      const YAML::Node item = (*list)[i];
      const std::string key = "magnetic.disturbances[" + std::to_string(i) + "]";
      if (!item.IsMap())
        throw ConfigError(file, key, "expected a map of keys", item.Mark().line + 1);
      m.disturbances.emplace_back();
      ReadDisturbance(Section(item, file, key), m.disturbances.back(), item);
    }
  }
  s.Finish();
}

// the optical reference: noise and occlusions
void ReadReference(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  s.Bool("enabled", sc.reference.enabled);
  s.Number("noise_deg", sc.reference.noise_deg, 0, 30, "deg");
  s.Number("occlusions_per_s", sc.reference.occlusions_per_s, 0, 10, "1/s");
  s.Number("occlusion_s", sc.reference.occlusion_s, 0.001, 60, "s");
  s.Number("occluded_start_s", sc.reference.occluded_start_s, 0, 3600, "s");
  s.Finish();
}

// the estimator's options for the trial, each key set as the CLI's flag of that name sets it
void ReadEstimator(Section s, const YAML::Node& node, const std::string& file, Scenario& sc) {
  PipelineParams& p = sc.estimator;
  s.Choice("solver", p.calibration.solver, SolverFromName);
  s.Number("window_s", p.tracking.window_s, 0.1, 600, "s");
  s.Number("step_s", p.tracking.step_s, 0.01, 600, "s");
  s.Choice("heading_model", p.heading_model, HeadingModelFromName);
  s.Choice("gyro_heading", p.gyro_heading, GyroHeadingFromName);
  s.GyroLowpass("gyro_lowpass", p.gyro_lowpass, p.gyro_lowpass_hz, 1000);
  s.Choice("joint", p.joint, JointModelFromName);
  LossKind loss = p.calibration.loss;
  s.Choice("loss", loss, LossFromName);
  SetLoss(p, loss);
  double loss_scale_rad_s = p.calibration.loss_scale_rad_s;
  s.Number("loss_scale_rad_s", loss_scale_rad_s, 1e-6, 100, "rad/s");
  SetLossScale(p, loss_scale_rad_s);
  s.Bool("online", sc.online);
  s.Bool("despike", p.screening.despike);
  fusion::Source source = p.orientation_source.value_or(fusion::Source::kFile);
  if (s.Choice("fusion", source, fusion::SourceFromName)) p.orientation_source = source;
  s.Finish();
  if (p.tracking.step_s > p.tracking.window_s)
    throw ConfigError(file, "estimator.step_s", "must not exceed estimator.window_s");
}

Scenario ParseScenario(const YAML::Node& node, const std::string& file) {
  Scenario sc = DefaultScenario();
  Section top(node, file, "");
  top.String("name", sc.name);
  top.Integer("seed", sc.seed);
  ReadSeeds(top.Sub("seeds"), node, file, sc);
  ReadModel(top.Sub("model"), node, file, sc);
  ReadMounting(top.Sub("mounting"), node, file, sc);
  ReadMotion(top.Sub("motion"), node, file, sc);
  ReadSensors(top.Sub("sensors"), node, file, sc);
  ReadHeadingSection(top.Sub("heading"), node, file, sc);
  ReadMagnetic(top.Sub("magnetic"), node, file, sc);
  ReadReference(top.Sub("reference"), node, file, sc);
  ReadEstimator(top.Sub("estimator"), node, file, sc);
  top.Finish();
  return sc;
}
}  // namespace

Scenario LoadScenario(const std::string& path) {
  return ScenarioFromYaml(LoadYamlFile(path, "scenario"), path);
}

std::vector<std::string> ScenarioKeys() {
  // kept in step with ScenarioFromYaml; scenario_test checks that each one is accepted
  return {"name",
          "seed",
          "seeds.motion",
          "seeds.mounting",
          "seeds.noise",
          "seeds.disturbance",
          "model.file",
          "model.carrying_angle_deg",
          "model.upper_arm_length_m",
          "model.forearm_length_m",
          "mounting.mode",
          "mounting.s1.distance_from_distal_m",
          "mounting.s1.radial_offset_m",
          "mounting.s1.quat",
          "mounting.s1.soft_tissue_deg",
          "mounting.s1.loose_deg",
          "mounting.s1.loose_bandwidth_hz",
          "mounting.s1.pad.natural_hz",
          "mounting.s1.pad.damping_ratio",
          "mounting.s1.pad.inertial",
          "mounting.s1.pad.tilt_per_m_s2",
          "mounting.s1.pad.drive_rad_s2_sqrthz",
          "mounting.s2.distance_from_distal_m",
          "mounting.s2.radial_offset_m",
          "mounting.s2.quat",
          "mounting.s2.soft_tissue_deg",
          "mounting.s2.loose_deg",
          "mounting.s2.loose_bandwidth_hz",
          "mounting.s2.pad.natural_hz",
          "mounting.s2.pad.damping_ratio",
          "mounting.s2.pad.inertial",
          "mounting.s2.pad.tilt_per_m_s2",
          "mounting.s2.pad.drive_rad_s2_sqrthz",
          "motion.kind",
          "motion.speed",
          "motion.duration_s",
          "motion.rate_hz",
          "motion.amplitude_deg",
          "motion.bandwidth_hz",
          "motion.variability_deg",
          "motion.file",
          "sensors.gyro.noise_density_rad_s_sqrthz",
          "sensors.gyro.bias_rad_s",
          "sensors.gyro.bias_walk_rad_s2_sqrthz",
          "sensors.accelerometer.noise_density_m_s2_sqrthz",
          "sensors.accelerometer.bias_m_s2",
          "sensors.magnetometer.noise_density_ut_sqrthz",
          "sensors.magnetometer.bias_ut",
          "sensors.orientation.source",
          "sensors.orientation.inclination_deg",
          "sensors.orientation.correlation_s",
          "sensors.orientation.mag_tau_s",
          "sensors.orientation.mag_rejection",
          "sensors.orientation.quat_order",
          "sensors.artifacts.spikes_per_s",
          "sensors.artifacts.spike_rad_s",
          "sensors.artifacts.dropouts_per_s",
          "sensors.artifacts.dropout_s",
          "sensors.artifacts.spike_at_s",
          "sensors.artifacts.gaps_per_s",
          "sensors.artifacts.gap_s",
          "magnetic.earth_ut",
          "magnetic.dip_deg",
          "magnetic.declination_deg",
          "magnetic.layout_seed",
          "magnetic.scale",
          "magnetic.shift_z_m",
          "magnetic.disturbances",
          "heading.preset",
          "heading.s1.kind",
          "heading.s1.offset_deg",
          "heading.s1.rate_deg_s",
          "heading.s1.amplitude_deg",
          "heading.s1.period_s",
          "heading.s1.phase_deg",
          "heading.s1.transition_s",
          "heading.s1.walk_deg_sqrts",
          "heading.s1.wander_low_hz",
          "heading.s1.wander_high_hz",
          "heading.s1.jumps",
          "heading.s1.jump_min_deg",
          "heading.s1.jump_max_deg",
          "heading.s2.kind",
          "heading.s2.offset_deg",
          "heading.s2.rate_deg_s",
          "heading.s2.amplitude_deg",
          "heading.s2.period_s",
          "heading.s2.phase_deg",
          "heading.s2.transition_s",
          "heading.s2.walk_deg_sqrts",
          "heading.s2.wander_low_hz",
          "heading.s2.wander_high_hz",
          "heading.s2.jumps",
          "heading.s2.jump_min_deg",
          "heading.s2.jump_max_deg",
          "reference.enabled",
          "reference.noise_deg",
          "reference.occlusions_per_s",
          "reference.occlusion_s",
          "reference.occluded_start_s",
          "estimator.solver",
          "estimator.window_s",
          "estimator.step_s",
          "estimator.heading_model",
          "estimator.gyro_heading",
          "estimator.gyro_lowpass",
          "estimator.joint",
          "estimator.loss",
          "estimator.loss_scale_rad_s",
          "estimator.online",
          "estimator.despike",
          "estimator.fusion"};
}

}  // namespace elbowcal
