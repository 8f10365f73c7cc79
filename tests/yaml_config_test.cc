// The configuration files' common reading (common/yaml_config.h): one-line errors naming file,
// key and line; the dotted keys and overlays the sweeps and scenario files use.
#include "common/yaml_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <string>

#include "tests/test_paths.h"

namespace elbowcal {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(YamlConfigTest, AFileThatCannotBeReadIsNamedWithItsLine) {
  const std::string missing = TempPath("no_such.yaml");
  EXPECT_NE(ErrorOf([&] { LoadYamlFile(missing, "scenario"); }).find(missing), std::string::npos);
  const std::string bad = TempPath("bad.yaml");
  std::ofstream(bad) << "a: 1\nb: [2, 3\n";
  const std::string e = ErrorOf([&] { LoadYamlFile(bad, "scenario"); });
  EXPECT_NE(e.find(bad), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;  // one line
  const std::string twice = TempPath("twice.yaml");
  std::ofstream(twice) << "motion:\n  kind: random\n  kind: drinking\n";
  const std::string d = ErrorOf([&] { LoadYamlFile(twice, "scenario"); });
  EXPECT_NE(d.find("motion.kind"), std::string::npos) << d;
  EXPECT_NE(d.find(twice + ":3"), std::string::npos) << d;
}

TEST(YamlConfigTest, AnAliasBombIsRefusedBeforeItIsCopied) {
  // each level doubles the one below: 2^30 leaves through aliases
  std::string text = "a0: &a0 [x, x]\n";
  for (int i = 1; i <= 30; ++i)
    text += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [*a" + std::to_string(i - 1) +
            ", *a" + std::to_string(i - 1) + "]\n";
  const YAML::Node node = YAML::Load(text);
  const std::string e = ErrorOf([&] { CheckYamlSize(node, "bomb.yaml"); });
  EXPECT_NE(e.find("bomb.yaml"), std::string::npos) << e;
  EXPECT_NO_THROW(CheckYamlSize(YAML::Load("a: [1, 2, 3]"), "small.yaml"));
}

TEST(YamlConfigTest, DottedKeysAndOverlaysSetLeaves) {
  YAML::Node base = YAML::Load("motion: {kind: random, speed: slow}\nseed: 1");
  SetYamlKey(base, "motion.duration_s", YAML::Node(30));
  SetYamlKey(base, "sensors.gyro.noise", YAML::Node(0.1));  // maps created on the way
  EXPECT_EQ(base["motion"]["duration_s"].as<int>(), 30);
  EXPECT_EQ(base["motion"]["kind"].as<std::string>(), "random");  // the rest kept
  EXPECT_EQ(base["sensors"]["gyro"]["noise"].as<double>(), 0.1);
  EXPECT_THROW(SetYamlKey(base, "a.", YAML::Node(1)), std::invalid_argument);
  // an overlay overrides only the leaves it names, dotted or nested
  OverlayYaml(base, YAML::Load("motion: {speed: fast}\nreference.enabled: false"), "f.yaml", "set");
  EXPECT_EQ(base["motion"]["speed"].as<std::string>(), "fast");
  EXPECT_EQ(base["motion"]["kind"].as<std::string>(), "random");
  EXPECT_FALSE(base["reference"]["enabled"].as<bool>());
  const std::string e =
      ErrorOf([&] { OverlayYaml(base, YAML::Load("{'a..b': 1}"), "f.yaml", "set"); });
  EXPECT_NE(e.find("f.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("set"), std::string::npos) << e;
}

TEST(YamlConfigTest, ALoadersYamlErrorNamesTheFileAndLine) {
  const YAML::Node node = YAML::Load("a:\n  b: [1, 2]\n");
  const std::string e = ErrorOf([&] {
    WithYamlErrors("f.yaml", [&] { return node["a"]["b"].as<int>(); });  // a list, not a number
  });
  EXPECT_NE(e.find("f.yaml"), std::string::npos) << e;
}

}  // namespace
}  // namespace elbowcal
