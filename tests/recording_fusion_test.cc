// Orientations fused from a recording's raw signals (--fusion 6d / 9d).
#include "fusion/recording_fusion.h"

#include <gtest/gtest.h>

#include "common/rotation.h"
#include "fusion/orientation_filter.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

using fusion::FilterParams;
using fusion::OrientationFilter;

TEST(FusionParamsTest, DefaultIsValidAndBadValuesAreNamed) {
  EXPECT_NO_THROW(FilterParams{}.Validate());
  FilterParams p;
  p.tau_acc_s = 0;
  try {
    p.Validate();
    FAIL() << "tau_acc_s = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tau_acc_s"), std::string::npos) << e.what();
  }
  p = FilterParams{};
  p.mag_rejection_factor = 0.5;
  try {
    p.Validate();
    FAIL() << "mag_rejection_factor = 0.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mag_rejection_factor"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OrientationFilter(0.0), std::invalid_argument);
}

TEST(RecordingFusionTest, CalibrateFusesRawSignalsWhenTheFileHasNoQuaternions) {
  Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  Simulation sim = Simulate(sc);
  Recording raw = sim.recording;
  raw.q_E1S1.clear();
  raw.q_E2S2.clear();
  EXPECT_EQ(fusion::DefaultSource(raw), fusion::Source::k6D);
  EXPECT_THROW(fusion::RequireColumns(raw, fusion::Source::kFile, "x.csv"), InputError);
  Recording nine = raw;
  fusion::FuseOrientations(nine, fusion::Source::k9D, "x.csv");
  // what the simulator wrote is the same filter on the same signals (the sample time, from the
  // time stamps here, differs in its last bits, and the filter's timers with it)
  for (size_t k = 0; k < nine.size(); k += 50)
    EXPECT_LT(AngleBetween(nine.q_E1S1[k], sim.recording.q_E1S1[k]), 1e-4);
  Recording no_mag = raw;
  no_mag.mag_S1.clear();
  no_mag.mag_S2.clear();
  EXPECT_THROW(fusion::RequireColumns(no_mag, fusion::Source::k9D, "x.csv"), InputError);
  EXPECT_THROW(fusion::SourceFromName("9D"), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal
