#include "sim/scenario.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "runner/sweep.h"
#include "test_paths.h"

namespace elbowcal {
namespace {

Scenario Parse(const std::string& yaml) { return ScenarioFromYaml(YAML::Load(yaml), "test.yaml"); }

// the error message of parsing `yaml`, or "" if it parsed
std::string ErrorOf(const std::string& yaml) {
  try {
    Parse(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

void ExpectErrorMentions(const std::string& yaml, const std::vector<std::string>& fragments) {
  const std::string err = ErrorOf(yaml);
  ASSERT_FALSE(err.empty()) << "accepted: " << yaml;
  for (const std::string& f : fragments) EXPECT_NE(err.find(f), std::string::npos) << err;
}

TEST(ScenarioTest, DefaultIsValidAndMatchesShippedFile) {
  const Scenario d = DefaultScenario();
  EXPECT_EQ(d.motion.kind, MotionKind::kPickAndPlace);
  EXPECT_EQ(d.heading.preset, HeadingPreset::kPaperWorstCase);
  const Scenario f = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/default.yaml");
  EXPECT_EQ(f.motion.kind, d.motion.kind);
  EXPECT_EQ(f.motion.speed, d.motion.speed);
  EXPECT_EQ(f.model.carrying_angle_deg, d.model.carrying_angle_deg);
  EXPECT_EQ(f.sensors.gyro.noise_density_rad_s_sqrthz, d.sensors.gyro.noise_density_rad_s_sqrthz);
  EXPECT_EQ(f.sensors.orientation.inclination_deg, d.sensors.orientation.inclination_deg);
  EXPECT_EQ(f.heading.preset, d.heading.preset);
  EXPECT_EQ(f.estimator.tracking.window_s, d.estimator.tracking.window_s);
  EXPECT_EQ(f.seed, d.seed);
}

TEST(ScenarioTest, ReadsValues) {
  const Scenario s = Parse(R"(
seed: 42
model: {carrying_angle_deg: 5}
motion: {kind: drinking, speed: fast}
heading:
  s1: {kind: sinusoid, amplitude_deg: 80, period_s: 20}
  s2: {kind: constant, offset_deg: 10}
mounting: {mode: fixed, s1: {quat: [0, 0, 0, 2]}}
)");
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.model.carrying_angle_deg, 5);
  EXPECT_EQ(s.motion.kind, MotionKind::kDrinking);
  EXPECT_EQ(s.ResolvedDuration(), 7.0);
  EXPECT_EQ(s.heading.preset, HeadingPreset::kNone);
  EXPECT_EQ(s.heading.s1.kind, HeadingKind::kSinusoid);
  EXPECT_EQ(s.heading.s2.offset_deg, 10);
  EXPECT_EQ(s.mounting.s1.quat[3], 1.0);  // normalized
}

// a soft pad's keys (PadParams), read and named where wrong; the shipped soft_pad.yaml loads
TEST(ScenarioTest, SoftPadKeys) {
  const Scenario s = Parse(R"(
mounting: {s2: {pad: {natural_hz: 11, damping_ratio: 0.2, inertial: [2, 0.3, 0.2],
                      tilt_per_m_s2: [-34, -6, 0], drive_rad_s2_sqrthz: 4}}}
)");
  EXPECT_EQ(s.mounting.s2.pad.natural_hz, 11);
  EXPECT_EQ(s.mounting.s2.pad.damping_ratio, 0.2);
  EXPECT_EQ(s.mounting.s2.pad.inertial[1], 0.3);
  EXPECT_EQ(s.mounting.s2.pad.tilt_per_m_s2[0], -34);
  EXPECT_EQ(s.mounting.s2.pad.drive_rad_s2_sqrthz, 4);
  EXPECT_EQ(s.mounting.s1.pad.natural_hz, 0);  // off unless given
  ExpectErrorMentions("mounting: {s1: {pad: {natural_hz: -1}}}",
                      {"mounting.s1.pad.natural_hz", "out of range"});
  ExpectErrorMentions("mounting: {s1: {pad: {tilt_per_m_s2: [1, 2]}}}",
                      {"mounting.s1.pad.tilt_per_m_s2", "[x, y, z]"});
  ExpectErrorMentions("mounting: {s1: {pad: {stiffness: 3}}}",
                      {"mounting.s1.pad.stiffness", "unknown key", "natural_hz"});
  const Scenario shipped =
      LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/soft_pad.yaml");
  EXPECT_EQ(shipped.mounting.s1.pad.natural_hz, 11);
  EXPECT_EQ(shipped.mounting.s2.pad.natural_hz, 11);
}

TEST(ScenarioTest, UnknownKeyNamesKeyAndAccepted) {
  ExpectErrorMentions("motion: {kind: random, sped: fast}",
                      {"test.yaml", "motion.sped", "unknown key", "speed"});
  ExpectErrorMentions("colour: red", {"'colour'", "unknown key"});
}

TEST(ScenarioTest, WrongTypeNamesKey) {
  ExpectErrorMentions("motion: {duration_s: long}", {"motion.duration_s", "expected a number"});
  ExpectErrorMentions("reference: {enabled: 3}", {"reference.enabled", "true or false"});
  ExpectErrorMentions("mounting: {s1: {quat: [1, 0]}}", {"mounting.s1.quat", "[w, x, y, z]"});
  ExpectErrorMentions("model: 5", {"model", "map"});
}

TEST(ScenarioTest, OutOfRangeNamesKeyAndRange) {
  ExpectErrorMentions("model: {carrying_angle_deg: 45}",
                      {"model.carrying_angle_deg", "out of range", "[-30, 30]"});
  ExpectErrorMentions("motion: {rate_hz: 1}", {"motion.rate_hz", "out of range"});
  ExpectErrorMentions("motion: {speed: ludicrous}",
                      {"motion.speed", "ludicrous", "accepted: slow, medium, fast"});
  ExpectErrorMentions("estimator: {window_s: 1, step_s: 2}", {"estimator.step_s"});
}

TEST(ScenarioTest, MissingReplayFileIsNamed) {
  ExpectErrorMentions("motion: {kind: replay, file: no_such.csv}",
                      {"motion.file", "does not exist"});
  ExpectErrorMentions("motion: {kind: replay}", {"motion.file"});
}

TEST(ScenarioTest, PresetAndExplicitHeadingConflict) {
  ExpectErrorMentions("heading: {preset: paper_worst_case, s2: {kind: ramp}}", {"heading.preset"});
}

TEST(ScenarioTest, EveryListedKeyIsAccepted) {
  // each key of ScenarioKeys(), set to a value of its own type, is known to the loader (the
  // value 1 may be out of that key's range, which is a different error)
  for (const std::string& key : ScenarioKeys()) {
    YAML::Node root(YAML::NodeType::Map);
    YAML::Node value;
    if (key == "name")
      value = "x";
    else if (key == "sensors.orientation.quat_order")
      value = "xyzw";
    else if (key == "sensors.orientation.source")
      value = "fusion9d";
    else if (key == "magnetic.disturbances")
      value = YAML::Load("[{kind: steel, center_m: [0, 0, 0.7], size_m: [1, 1, 0.02]}]");
    else if (key.find("quat") != std::string::npos)
      value = YAML::Load("[1, 0, 0, 0]");
    else if (key.find(".pad.inertial") != std::string::npos ||
             key.find(".pad.tilt_per_m_s2") != std::string::npos)
      value = YAML::Load("[1, 0, 0]");
    else if (key == "reference.enabled" || key == "estimator.online" ||
             key == "estimator.despike" || key == "sensors.orientation.mag_rejection")
      value = true;
    else if (key == "model.file" || key == "motion.file")
      continue;  // need a real file
    else if (key == "mounting.mode")
      value = "fixed";
    else if (key == "motion.kind")
      value = "random";
    else if (key == "motion.speed")
      value = "slow";
    else if (key == "heading.preset")
      value = "";
    else if (key.find(".kind") != std::string::npos)
      value = "ramp";
    else if (key == "estimator.solver")
      value = "ceres";
    else if (key == "estimator.heading_model")
      value = "spline";
    else
      value = 1;
    SetYamlKey(root, key, value);
    const std::string err = ErrorOf(YAML::Dump(root));
    EXPECT_EQ(err.find("unknown key"), std::string::npos) << key << ": " << err;
    EXPECT_EQ(err.find("expected"), std::string::npos) << key << ": " << err;
  }
}

TEST(ScenarioTest, DuplicatedKeyNamesKeyAndLine) {
  const std::string path = TempPath("scenario_test_dup.yaml");
  std::ofstream(path) << "motion:\n  kind: random\n  rate_hz: 50\n  kind: fe_only\n";
  try {
    LoadScenario(path);
    ADD_FAILURE() << "a duplicated key was accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path + ":4"), std::string::npos) << what;
    EXPECT_NE(what.find("motion.kind"), std::string::npos) << what;
    EXPECT_NE(what.find("twice"), std::string::npos) << what;
  }
}

TEST(ScenarioTest, BadYamlFileNamesFileAndLine) {
  const std::string path = TempPath("scenario_test_bad.yaml");
  std::ofstream(path) << "motion:\n  kind: [unclosed\n";
  try {
    LoadScenario(path);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

// found by fuzz/fuzz_scenario: a tagged, null map key ("!s2:") made yaml-cpp's conversion throw
// out of the loaders, a message without the file
TEST(ScenarioTest, TaggedNullKeyIsAConfigErrorNamingTheFile) {
  const std::string path = TempPath("scenario_test_tagged_key.yaml");
  std::ofstream(path) << "heading: {preset: \"\", !s2: {kind: wander}}\n";
  try {
    LoadScenario(path);
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  std::ofstream(path) << "name: s\nset: {heading: {preset: \"\", !s2: {kind: wander}}}\n";
  EXPECT_THROW(LoadSweep(path), ConfigError);
}

// found by fuzz/fuzz_scenario: an alias of itself is a cycle, which overflowed the stack of the
// size check
TEST(ScenarioTest, AliasOfItselfIsRefused) {
  const std::string path = TempPath("scenario_test_alias_cycle.yaml");
  std::ofstream(path) << "a: &a [1,1]\nb: &b [*b]\n";
  try {
    LoadScenario(path);
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("nested deeper"), std::string::npos) << e.what();
  }
}

// found by fuzz/fuzz_scenario: a base or file name the file system refuses (longer than a name
// may be) threw std::filesystem_error out of the loaders
TEST(ScenarioTest, AnUnusablePathIsAConfigError) {
  const std::string path = TempPath("scenario_test_long_name.yaml");
  const std::string name(5000, 'x');
  std::ofstream(path) << "name: s\nbase: " << name << "\n";
  EXPECT_THROW(LoadSweep(path), ConfigError);
  std::ofstream(path) << "motion: {kind: replay, file: " << name << "}\n";
  EXPECT_THROW(LoadScenario(path), ConfigError);
}

// found by fuzz/fuzz_scenario: a sweep's (or gate's) `set` key that is empty (a tag alone,
// "!x:") split into no parts and indexed past them (a crash); every dotted key with an empty
// part is refused, naming the file and the line
TEST(ScenarioTest, AnEmptySetKeyIsAConfigErrorNamingTheLine) {
  const std::string path = TempPath("scenario_test_empty_set_key.yaml");
  for (const char* set : {"{!eading_model:tude, step: 20}",
                          "{\"\": 1}",
                          "{motion: {\"\": 1}}",
                          "{\"motion..speed\": fast}",
                          "{\"motion.\": fast}"}) {
    std::ofstream(path) << "name: s\nbase: {motion: {kind: random}}\nset: " << set << "\n";
    try {
      LoadSweep(path);
      FAIL() << set << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(path + ":3"), std::string::npos) << e.what();
    }
  }
  YAML::Node root(YAML::NodeType::Map);
  EXPECT_THROW(SetYamlKey(root, "", YAML::Node(1)), std::invalid_argument);
  EXPECT_THROW(SetYamlKey(root, "a..b", YAML::Node(1)), std::invalid_argument);
  SetYamlKey(root, "a.b", YAML::Node(1));
  EXPECT_EQ(root["a"]["b"].as<int>(), 1);
}

// The named fields are enums, each with one table of names: every value prints as a name that
// reads back as itself, and a mistyped name is refused naming the ones accepted (as a file's key:
// the loader's message names the key too). A C++ scenario's fields that do not go together are
// refused as the loader refuses them: a preset beside an s2 heading (the preset replaced it)
TEST(ScenarioNamesTest, EveryValueHasOneNameAndAMistypedNameIsRefused) {
  for (int k = 0; k <= static_cast<int>(MotionKind::kReplay); ++k) {
    const auto kind = static_cast<MotionKind>(k);
    EXPECT_EQ(MotionKindFromName(MotionKindName(kind)), kind) << MotionKindName(kind);
  }
  for (int k = 0; k <= static_cast<int>(HeadingKind::kJumps); ++k) {
    const auto kind = static_cast<HeadingKind>(k);
    EXPECT_EQ(HeadingKindFromName(HeadingKindName(kind)), kind) << HeadingKindName(kind);
  }
  for (int k = 0; k <= static_cast<int>(DisturbanceKind::kRandomDipoles); ++k) {
    const auto kind = static_cast<DisturbanceKind>(k);
    EXPECT_EQ(DisturbanceKindFromName(DisturbanceKindName(kind)), kind);
  }
  for (auto source :
       {OrientationSource::kInjected, OrientationSource::kFusion6d, OrientationSource::kFusion9d})
    EXPECT_EQ(OrientationSourceFromName(OrientationSourceName(source)), source);
  EXPECT_EQ(HeadingPresetFromName(""), HeadingPreset::kNone);
  EXPECT_EQ(HeadingPresetFromName("paper_worst_case"), HeadingPreset::kPaperWorstCase);
  try {
    MotionKindFromName("pick_and_plce");
    ADD_FAILURE() << "a mistyped motion kind was read";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pick_and_place, drinking, random"), std::string::npos)
        << e.what();
  }
  const std::string yaml = TempPath("mistyped_kind.yaml");
  std::ofstream(yaml) << "motion:\n  kind: pick_and_plce\n";
  try {
    LoadScenario(yaml);
    ADD_FAILURE() << "a mistyped motion kind was loaded";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("motion.kind"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("pick_and_place"), std::string::npos) << e.what();
  }
  Scenario both = DefaultScenario();  // the paper's preset
  both.heading.s2.kind = HeadingKind::kRamp;
  EXPECT_THROW(Simulate(both), ConfigError);
  Scenario replay = DefaultScenario();
  replay.motion.kind = MotionKind::kReplay;
  EXPECT_THROW(Simulate(replay), ConfigError);
}

}  // namespace
}  // namespace elbowcal
