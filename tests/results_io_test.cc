// What calibrate writes (runner/results_io.h): the angles CSV read back by its reader to the
// last bit, the reader's errors naming file and line, and the result JSON's numbers and refusals.
#include "runner/results_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "common/rotation.h"
#include "sim/simulator.h"
#include "tests/test_paths.h"

namespace elbowcal {
namespace {

TEST(ResultsIoTest, TheAnglesCsvReadsBackToTheLastBit) {
  const Recording rec = Simulate(DefaultScenario()).recording;
  const PipelineResult r = RunPipeline(rec);
  ASSERT_TRUE(r.calibration.usable());
  const std::string path = TempPath("angles.csv");
  std::ofstream(path) << AnglesToCsv(r, rec);
  PipelineResult back;
  ReadAnglesCsv(path, &back);
  ASSERT_EQ(back.angles.fe_deg.size(), rec.size());
  for (size_t k = 0; k < rec.size(); ++k) {
    EXPECT_EQ(back.angles.fe_deg[k], r.angles.fe_deg[k]) << k;
    EXPECT_EQ(back.angles.carrying_deg[k], r.angles.carrying_deg[k]) << k;
    EXPECT_EQ(back.angles.ps_deg[k], r.angles.ps_deg[k]) << k;
    // delta(t) written wrapped to (-180, 180] deg
    EXPECT_NEAR(Wrap180(back.heading.delta_rad[k] * kRadToDeg - r.heading.delta_rad[k] * kRadToDeg),
                0,
                1e-9)
        << k;
  }
}

TEST(ResultsIoTest, TheAnglesReaderNamesTheFileAndLine) {
  auto error_of = [](const std::string& text) {
    const std::string path = TempPath("bad_angles.csv");
    std::ofstream(path) << text;
    PipelineResult r;
    try {
      ReadAnglesCsv(path, &r);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string path = TempPath("bad_angles.csv");
  EXPECT_NE(error_of("t,fe,ps\n").find(path + ":1"), std::string::npos);
  const std::string header = "t,fe_deg,carrying_deg,ps_deg,delta_deg\n";
  const std::string bad = error_of(header + "0,1,2,3,4\n0.01,1,x,3,4\n");
  EXPECT_NE(bad.find(path + ":3"), std::string::npos) << bad;
  EXPECT_NE(bad.find("carrying_deg"), std::string::npos) << bad;
  EXPECT_NE(error_of(header + "0,1,2\n").find(path + ":2"), std::string::npos);
  EXPECT_NE(error_of("").find("header"), std::string::npos);
  // an online run's rows before it was ready: empty angles, read as NaN
  const std::string online = TempPath("online.csv");
  std::ofstream(online) << header << "0,,,,\n0.01,1,2,3,4\n";
  PipelineResult r;
  ReadAnglesCsv(online, &r);
  ASSERT_EQ(r.angles.fe_deg.size(), 2u);
  EXPECT_TRUE(std::isnan(r.angles.fe_deg[0]) && std::isnan(r.heading.delta_rad[0]));
  EXPECT_EQ(r.angles.ps_deg[1], 3);
}

TEST(ResultsIoTest, TheResultJsonHasNullsForNoNumberAndTheRefusalAsData) {
  Scenario sc = DefaultScenario();
  sc.motion.duration_s = 0.5;  // too short
  const Recording rec = Simulate(sc).recording;
  const PipelineResult r = RunPipeline(rec);
  ASSERT_FALSE(r.calibration.usable());
  const nlohmann::json j = nlohmann::json::parse(PipelineResultToJson(r, {}, rec));
  EXPECT_FALSE(j["identifiable"].get<bool>());
  EXPECT_EQ(j["refusal"]["kind"], RefusalName(r.calibration.refusal));
  EXPECT_FALSE(j["reason"].get<std::string>().empty());
  // every number is finite or null: JSON has no NaN
  std::function<void(const nlohmann::json&)> finite = [&](const nlohmann::json& v) {
    if (v.is_number_float()) {
      EXPECT_TRUE(std::isfinite(v.get<double>()));
    }
    if (v.is_structured()) {
      for (const auto& x : v) finite(x);
    }
  };
  finite(j);
}

}  // namespace
}  // namespace elbowcal
