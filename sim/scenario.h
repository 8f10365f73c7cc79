// Scenario: everything one simulated trial needs, one struct per section, with defaults and units.
//
// Loaded from YAML by a validating loader: an unknown key, a wrong type or an out-of-range value is
// a ConfigError (common/yaml_config.h) naming the file, the key and what is accepted. The same
// keys, written as dotted paths ("motion.speed"), are what a sweep varies.
#pragma once

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/formats.h"
#include "common/yaml_config.h"
#include "estimator/pipeline.h"

namespace elbowcal {

// The named fields' values; each has one table of names (what the YAML files spell), read by
// XFromName (std::invalid_argument listing the accepted names) and printed by XName.
enum class MotionKind {
  kPickAndPlace,  // pick_and_place: the seed's task
  kDrinking,      // drinking
  kRandom,        // random: band-limited random motion of every joint
  kFeOnly,        // fe_only: flexion/extension only
  kPsOnly,        // ps_only: pronation/supination only
  kShoulderOnly,  // shoulder_only: the elbow still
  kFeShoulder,    // fe_shoulder: flexion with the shoulder moving, PS still
  kReplay,        // replay: joint angles from a CSV file
};
enum class MotionSpeed { kSlow, kMedium, kFast };  // slow, medium, fast
enum class MountingMode {
  kRandom,  // random: uniformly random sensor orientations (mounting stream)
  kFixed,   // fixed: each mount's quat
};
enum class HeadingKind {
  kNone,
  kConstant,
  kRamp,
  kSinusoid,
  kSteps,
  kRandomWalk,  // random_walk
  kWander,
  kJumps,
};
enum class HeadingPreset {
  kNone,            // none (or ""): s1 and s2 as given
  kPaperWorstCase,  // paper_worst_case: sensor 2 ramps by 80 deg, sensor 1 undisturbed
};
enum class OrientationSource { kInjected, kFusion6d, kFusion9d };  // injected, fusion6d, fusion9d
enum class DisturbanceKind { kDipole, kSteel, kRandomDipoles };    // dipole, steel, random_dipoles

MotionKind MotionKindFromName(const std::string& name);
std::string MotionKindName(MotionKind kind);
MotionSpeed MotionSpeedFromName(const std::string& name);
std::string MotionSpeedName(MotionSpeed speed);
MountingMode MountingModeFromName(const std::string& name);
std::string MountingModeName(MountingMode mode);
HeadingKind HeadingKindFromName(const std::string& name);
std::string HeadingKindName(HeadingKind kind);
HeadingPreset HeadingPresetFromName(const std::string& name);  // "" is none
std::string HeadingPresetName(HeadingPreset preset);
OrientationSource OrientationSourceFromName(const std::string& name);
std::string OrientationSourceName(OrientationSource source);
DisturbanceKind DisturbanceKindFromName(const std::string& name);
std::string DisturbanceKindName(DisturbanceKind kind);

struct ModelParams {
  std::string file;                  // MJCF file; empty: the shipped models/arm.xml
  double carrying_angle_deg = 12.0;  // fixed rotation about x' between FE and PS hinge [deg]
  double upper_arm_length_m = 0.30;  // shoulder to elbow [m]
  double forearm_length_m = 0.26;    // elbow to wrist [m]
};

// A sensor on a soft pad (foam, skin): a lightly damped rotation theta of the sensor on its
// segment, driven by the segment's motion, per axis of the sensor's coordinates:
//   theta'' + 2 zeta w_n theta' + w_n^2 theta = -inertial alpha_S + tilt_per_m_s2 (z_S x f_S) + n
// (the products per component; n a white drive)
// with alpha_S the segment's angular acceleration and f_S the specific force at the site (its
// mean over the trial taken out: the pad's mean tilt is part of the mounting), z_S the pad's
// normal. The sensor lags the segment's turns (inertial) and its centre of mass above the pad
// tips it under the site's acceleration (tilt_per_m_s2, the height over the squared radius of
// gyration, about x and y). Fitted to the real foam pads of the shared chain recordings
// (docs/scenarios.md): a resonance at 10 to 12 Hz, damping ratio 0.05 to 0.1.
struct PadParams {
  double natural_hz = 0;  // the resonance; 0: no pad [Hz]
  double damping_ratio = 0.1;
  // the share of the segment's angular acceleration the sensor lags, about x, y, z
  std::array<double, 3> inertial = {1, 1, 1};
  std::array<double, 3> tilt_per_m_s2 = {0, 0, 0};  // about x, y, z [rad/s^2 per m/s^2]
  // a white drive of angular acceleration on every axis, its density [rad/s^2/sqrt(Hz)]: the
  // motion's content near the pad's resonance (impacts, jerks, tremor) that the simulator's
  // smooth motions lack; on the real chain it is the 35 to 40 % of the wobble the segment's
  // measured motion does not explain (mounting stream)
  double drive_rad_s2_sqrthz = 0;
};

struct SensorMount {
  // distance of the site from the segment's distal joint (elbow for S1, wrist for S2) [m]
  double distance_from_distal_m = 0.08;
  // radial offset of the site from the segment's long axis (skin surface) [m]
  double radial_offset_m = 0.04;
  // q_BS, [w, x, y, z]: orientation of the sensor on its segment; used when mode is fixed
  std::array<double, 4> quat = {1, 0, 0, 0};
  // soft tissue: the sensor turns on its segment with the joint angle (FE for S1, PS for S2),
  // by this much per 90 deg of the joint's deviation from its mean, about a random axis [deg]
  double soft_tissue_deg = 0.0;
  // a loose mount: a band-limited random rotation of the sensor on its segment, RMS [deg]
  double loose_deg = 0.0;
  double loose_bandwidth_hz = 3.0;  // its highest frequency [Hz]
  PadParams pad;                    // a soft pad under the sensor (off by default)
};

struct MountingParams {
  MountingMode mode = MountingMode::kRandom;
  SensorMount s1;  // upper arm sensor, near the elbow
  SensorMount s2;  // forearm sensor, near the wrist
};

struct MotionParams {
  MotionKind kind = MotionKind::kPickAndPlace;
  MotionSpeed speed = MotionSpeed::kMedium;  // of the tasks (pick_and_place, drinking)
  double duration_s = 0.0;       // 0: the speed's default (17, 12, 7 s) or the replay file's span
  double rate_hz = 100.0;        // output sample rate [Hz]
  double amplitude_deg = 40.0;   // random and degenerate motions: half range per joint [deg]
  double bandwidth_hz = 0.8;     // random and degenerate motions: highest frequency [Hz]
  double variability_deg = 5.0;  // task motions: random variation of each keyframe [deg]
  std::string file;              // replay: CSV with t, shoulder_*_deg, fe_deg, ps_deg
};

struct GyroParams {
  double noise_density_rad_s_sqrthz = 1.75e-4;  // white noise (Xsens MTw: 0.01 deg/s/sqrt(Hz))
  double bias_rad_s = 3.5e-3;                   // std of the constant bias per axis (0.2 deg/s)
  double bias_walk_rad_s2_sqrthz = 1.0e-5;      // bias random walk density
};

struct AccelerometerParams {
  double noise_density_m_s2_sqrthz = 2.0e-3;  // white noise (Xsens MTw: 200 ug/sqrt(Hz))
  double bias_m_s2 = 0.02;                    // std of the constant bias per axis [m/s^2]
};

struct MagnetometerParams {
  double noise_density_ut_sqrthz = 0.02;  // white noise (Xsens MTw: 0.2 mGauss/sqrt(Hz)) [uT]
  double bias_ut = 0.3;  // std of the constant residual hard-iron offset per axis [uT]
};

struct OrientationNoiseParams {
  // where the CSV's orientations come from: injected (the truth with the injected heading and
  // inclination errors below and in heading:), fusion6d or fusion9d (this project's filter on
  // the simulated raw gyro, accelerometer and magnetometer signals: the errors emerge, and the
  // heading section is not used)
  OrientationSource source = OrientationSource::kInjected;
  double inclination_deg = 0.2;  // std of the time-varying inclination error [deg]
  double correlation_s = 1.0;    // time constant of the (Gauss-Markov) inclination error [s]
  // fusion9d: the filter's magnetometer heading correction, its time constant [s] and whether
  // it rejects disturbed samples (this project's filter: 9 s, on). An outside filter that
  // follows the field quickly (1 s, no rejection) turns with every local disturbance, as the
  // 9D orientations of real recordings indoors do (tens of degrees within a minute)
  double mag_tau_s = 9.0;
  bool mag_rejection = true;
  // how the CSV stores the quaternions: wxyz (the README's convention) or xyzw in the w, x, y, z
  // columns (a convention mistake, as a test input)
  QuatOrder quat_order = QuatOrder::kWxyz;
};

// Transmission and sensor artefacts, as Poisson events per sensor, from the noise stream.
struct ArtifactParams {
  double spikes_per_s = 0.0;    // gyro spikes: one sample off by spike_rad_s in a random direction
  double spike_rad_s = 2.0;     // spike magnitude [rad/s]
  double dropouts_per_s = 0.0;  // dropouts: the sensor's gyro and orientation hold their last value
  double dropout_s = 0.1;       // dropout duration [s]
  double spike_at_s = -1.0;     // >= 0: one spike of spike_rad_s on sensor 1's gyro at this time
  // gaps: the samples of both sensors are lost (a wireless logger's dropped packets): the rows
  // are missing from the recording and from the truth's per-sample arrays
  double gaps_per_s = 0.0;
  double gap_s = 0.5;  // gap duration [s]
};

struct SensorErrorParams {
  GyroParams gyro;
  AccelerometerParams accelerometer;
  MagnetometerParams magnetometer;
  OrientationNoiseParams orientation;
  ArtifactParams artifacts;
};

// Heading error injected into one sensor: q_meas = Rz(delta_i(t)) * q_true.
struct HeadingParams {
  HeadingKind kind = HeadingKind::kNone;
  double offset_deg = 0.0;      // constant part [deg]
  double rate_deg_s = 0.0;      // ramp slope [deg/s]
  double amplitude_deg = 0.0;   // sinusoid amplitude [deg]; steps: height of each step [deg]
  double period_s = 30.0;       // sinusoid period [s]; steps: time between steps [s]
  double phase_deg = 0.0;       // sinusoid phase [deg]
  double transition_s = 0.5;    // steps: duration of each smooth transition [s]
  double walk_deg_sqrts = 2.0;  // random_walk density [deg/sqrt(s)]
  // wander: a band-limited random heading (sum of sines, frequencies uniform in [low, high]) whose
  // range (max - min over the trial) is amplitude_deg; indoors 80 to 160 deg at 0.02 to 0.15 Hz
  double wander_low_hz = 0.02;
  double wander_high_hz = 0.15;
  // jumps: this many sudden changes at random times, each of a random size in [min, max] deg with
  // a random sign, completed within transition_s
  int jumps = 2;
  double jump_min_deg = 30.0;
  double jump_max_deg = 90.0;
};

struct HeadingDisturbance {
  // paper_worst_case: sensor 2 ramps by 80 deg over the trial, sensor 1 undisturbed (the seed's
  // worst case); none: s1 and s2 as given
  HeadingPreset preset = HeadingPreset::kNone;
  HeadingParams s1;
  HeadingParams s2;
};

// One source of magnetic disturbance in the room (world coordinates: x towards magnetic north when
// declination_deg is 0, z up, the floor at z = 0).
//   dipole:          a permanent magnet (a loudspeaker, a motor), moment_am2 = [mx, my, mz]
//   steel:           a ferromagnetic object (a table top, a cabinet, a radiator) magnetized by the
//                    earth's field: a box of size_m, its induced moment moment_am2 (a number)
//                    along the earth's field, spread over dipoles every grid_m
//   random_dipoles:  remanent dipoles of random directions every grid_m in a box of size_m, each
//                    of RMS moment moment_am2 (a reinforced floor, the building's steel), drawn
//                    from magnetic.layout_seed
struct MagneticDisturbance {
  DisturbanceKind kind = DisturbanceKind::kDipole;
  std::string name;  // for the reader only
  std::array<double, 3> center_m = {0, 0, 0};
  std::array<double, 3> moment_am2 = {0, 0, 0};  // dipole
  double strength_am2 = 0;                       // steel, random_dipoles (key moment_am2)
  std::array<double, 3> size_m = {0.1, 0.1, 0.1};
  double grid_m = 0.1;
};

// The field the magnetometers see: the earth's (homogeneous) plus the disturbances, B(p) in uT.
struct MagneticParams {
  double earth_ut = 49.0;        // magnitude of the earth's field [uT] (central Europe)
  double dip_deg = 66.0;         // inclination of the field below the horizontal [deg]
  double declination_deg = 0.0;  // magnetic north from world x towards y [deg]
  uint64_t layout_seed = 1;      // the random_dipoles draw: the same room for every trial
  double scale = 1.0;            // multiplies every disturbance's moment (for sweeps)
  double shift_z_m = 0.0;        // moves every disturbance up (for sweeps) [m]
  std::vector<MagneticDisturbance> disturbances;
};

struct ReferenceParams {
  bool enabled = true;     // write reference angles (fe_deg, carrying_deg, ps_deg) into the CSV
  double noise_deg = 0.0;  // white noise on the reference angles [deg] (optical system error)
  // markers occluded: the reference angles missing (NaN; empty fields in the CSV)
  double occlusions_per_s = 0.0;  // occlusions starting per second (random times)
  double occlusion_s = 0.5;       // each one's length [s]
  double occluded_start_s = 0.0;  // the first seconds occluded as well
};

// Seeds of the separate random streams; -1: derived from Scenario::seed. Setting one changes that
// stream alone (a new noise draw over the same motion, say).
struct StreamSeeds {
  int64_t motion = -1;
  int64_t mounting = -1;
  int64_t noise = -1;
  int64_t disturbance = -1;
};

struct Scenario {
  std::string name = "default";
  uint64_t seed = 1;
  StreamSeeds seeds;
  ModelParams model;
  MountingParams mounting;
  MotionParams motion;
  SensorErrorParams sensors;
  HeadingDisturbance heading;
  MagneticParams magnetic;
  ReferenceParams reference;
  // the estimator's options for the trial (the scenario's `estimator` keys, named as the CLI's
  // flags; the rest at their defaults)
  PipelineParams estimator;
  // `estimator.online`: the online calibrator also runs on the trial (online_* metrics)
  bool online = false;

  // the trial duration after defaults are resolved [s]
  double ResolvedDuration() const;
  // Throws ConfigError naming the key where the fields do not go together as the YAML loader
  // requires (a replayed motion without its file, a preset beside s1 / s2 headings). Simulate
  // calls it.
  void Validate() const;
};

// The built-in default scenario (scenarios/default.yaml spells out the same).
Scenario DefaultScenario();

// Parses a scenario from a YAML node; `file` is used in error messages only.
Scenario ScenarioFromYaml(const YAML::Node& node, const std::string& file);
Scenario LoadScenario(const std::string& path);

// Every valid dotted key of a scenario, for error messages and sweep validation.
std::vector<std::string> ScenarioKeys();

}  // namespace elbowcal
