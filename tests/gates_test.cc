// The accuracy gates: scenarios whose metrics must stay within their bounds.
#include "runner/gates.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/yaml_config.h"
#include "test_paths.h"

namespace elbowcal {
namespace {

namespace fs = std::filesystem;

TEST(GatesTest, FailingThresholdIsReportedWithValue) {
  const fs::path d = TempPath("gates_test");
  fs::create_directories(d);
  const fs::path f = d / "gates.yaml";
  std::ofstream(f)
      << "gates:\n  - name: strict\n    scenario: {motion: {kind: random, duration_s: 4}}\n"
         "    max: {axis1_err_deg: 1.0e-9}\n    min: {identifiable: 1}\n";
  const std::vector<GateCheck> checks = RunGates(f.string(), 1);
  ASSERT_EQ(checks.size(), 2u);
  EXPECT_FALSE(checks[0].passed);  // no estimate is that exact
  EXPECT_GT(checks[0].worst, 1e-9);
  EXPECT_TRUE(checks[1].passed);
  std::ofstream(f) << "gates:\n  - name: bad\n    max: {no_such_metric: 1}\n";
  EXPECT_THROW(RunGates(f.string(), 1), ConfigError);
}

}  // namespace
}  // namespace elbowcal
