// The online calibrator: a sliding window with warm starts, per-sample checks, its verdicts.
#include "estimator/online.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/pipeline.h"
#include "runner/trial.h"
#include "sim/simulator.h"
#include "test_scenarios.h"
#include "tests/test_paths.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

TEST(OnlineTest, ConvergesToTheOfflineSolutionInConstantMemory) {
  for (const char* kind : {"pick_and_place", "random"}) {
    Scenario sc = DefaultScenario();
    sc.motion.kind = MotionKindFromName(kind);
    sc.motion.duration_s = 30;
    const Simulation sim = Simulate(sc);
    const CalibrationResult offline = Calibrate(sim.recording);
    ASSERT_TRUE(offline.usable());
    OnlineParams p;
    const OnlineRun run = RunOnline(sim.recording, p, offline.j1_S1, offline.j2_S2);
    // converged once and stayed: the first refit after min_duration_s is already within 2 deg
    ASSERT_FALSE(std::isnan(run.convergence_s)) << kind;
    EXPECT_LE(run.convergence_s, p.calibration.min_duration_s + 2 * p.update_s) << kind;
    const OnlineEstimate& last = run.estimates.back();
    EXPECT_TRUE(last.ready);
    // an 8 s window sees less motion than the whole recording: within 2 deg of the truth
    constexpr double kOnlineAxisTolDeg = 2.0;
    EXPECT_LT(AngleBetweenAxes(last.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, kOnlineAxisTolDeg)
        << kind;
    EXPECT_LT(AngleBetweenAxes(last.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, kOnlineAxisTolDeg)
        << kind;
    // delta follows the injected drift (modulo 360 deg)
    const size_t k = sim.recording.size() - 1;
    EXPECT_LT(std::abs(Wrap180(last.delta_rad * kRadToDeg - sim.truth.delta_deg[k])), 3.0) << kind;
    // signs stay continuous from refit to refit
    for (size_t i = 1; i < run.estimates.size(); ++i) {
      if (!run.estimates[i - 1].ready || !run.estimates[i].ready) continue;
      ASSERT_GT(run.estimates[i].j1_S1.dot(run.estimates[i - 1].j1_S1), 0.9) << i;
    }
  }
}

// with reference angles the online angles carry the offline zero point and signs (eqs. 14, 15):
// after convergence they agree with the truth, not just up to an arbitrary offset
TEST(OnlineTest, UsesTheReferenceAnglesForSignsAndZeroPoint) {
  constexpr double kAngleTolDeg = 2.0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = MotionKind::kDrinking;  // the anatomical sign rule fails on drinking (README)
    sc.motion.duration_s = 30;
    const Simulation sim = Simulate(sc);
    const CalibrationResult offline = Calibrate(sim.recording);
    const OnlineRun run = RunOnline(sim.recording, OnlineParams{}, offline.j1_S1, offline.j2_S2);
    double fe2 = 0, ps2 = 0;
    size_t n = 0;
    for (size_t k = sim.recording.size() / 2; k < sim.recording.size(); ++k) {
      const OnlineEstimate& e = run.estimates[k];
      ASSERT_TRUE(e.ready && e.zeroed_from_reference) << "seed " << seed << " sample " << k;
      fe2 += std::pow(Wrap180(e.fe_deg - sim.truth.fe_deg[k]), 2);
      ps2 += std::pow(Wrap180(e.ps_deg - sim.truth.ps_deg[k]), 2);
      ++n;
    }
    EXPECT_LT(std::sqrt(fe2 / n), kAngleTolDeg) << "seed " << seed;
    EXPECT_LT(std::sqrt(ps2 / n), kAngleTolDeg) << "seed " << seed;
    // without them: the neutral pose, an arbitrary zero point
    Recording bare = sim.recording;
    bare.has_reference = false;
    const OnlineRun b = RunOnline(bare, OnlineParams{}, offline.j1_S1, offline.j2_S2);
    EXPECT_FALSE(b.estimates.back().zeroed_from_reference);
  }
}

// without reference angles the common sign comes from the offline rule (a hanging upper arm),
// voted on every sample so far: a short first window may decide otherwise (on the default
// recording it did, FE = -truth - 90 deg to the end), but the stream's end has the offline
// answer's signs and angles. Before the vote, seeds 1 and 2 ended with both axes reversed.
TEST(OnlineTest, WithoutReferenceTheSignsAreTheOfflineOnes) {
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    Recording bare = Simulate(sc).recording;
    bare.has_reference = false;
    const PipelineResult offline = RunPipeline(bare);
    ASSERT_TRUE(offline.calibration.usable()) << "seed " << seed;
    const Eigen::Vector3d& j1 = offline.calibration.j1_S1;
    const Eigen::Vector3d& j2 = offline.calibration.j2_S2;
    const OnlineRun run = RunOnline(bare, OnlineParams{}, j1, j2);
    const OnlineEstimate& last = run.estimates.back();
    ASSERT_TRUE(last.ready) << "seed " << seed;
    EXPECT_GT(last.j1_S1.dot(j1), 0.99) << "seed " << seed;
    EXPECT_GT(last.j2_S2.dot(j2), 0.99) << "seed " << seed;
    // both axes flip at most once, and before the last quarter of the stream
    size_t flips = 0, settled = 0;
    for (size_t k = 1; k < bare.size(); ++k) {
      const OnlineEstimate &a = run.estimates[k - 1], &b = run.estimates[k];
      if (a.ready && b.ready && a.j1_S1.dot(b.j1_S1) < 0) ++flips, settled = k;
    }
    EXPECT_LE(flips, 1u) << "seed " << seed;
    EXPECT_LT(settled, bare.size() * 3 / 4) << "seed " << seed;
    // from then on the same neutral-pose zero point: the angles agree as the axes do (2 deg)
    double fe2 = 0, ps2 = 0;
    size_t n = 0;
    for (size_t k = std::max(settled, bare.size() / 2); k < bare.size(); ++k, ++n) {
      fe2 += std::pow(Wrap180(run.estimates[k].fe_deg - offline.angles.fe_deg[k]), 2);
      ps2 += std::pow(Wrap180(run.estimates[k].ps_deg - offline.angles.ps_deg[k]), 2);
    }
    EXPECT_LT(std::sqrt(fe2 / n), 2.0) << "seed " << seed;
    EXPECT_LT(std::sqrt(ps2 / n), 2.0) << "seed " << seed;
  }
}

// A 9D-like wandering heading (120 deg range, which the gyros do not see) defeats the window's
// line: without the gyro heading the last window is refused and the angles are lost; with it
// (the default) the online estimate follows the truth (measured on three seeds: axes 0.04 to
// 0.57 deg off at the end, FE 0.42 to 0.47 deg RMS and delta 0.26 to 0.48 deg RMS over the second
// half, against FE 46 to 73 deg without it)
TEST(OnlineTest, GyroHeadingTakesOutAWanderingHeading) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = MotionKind::kRandom;
    sc.motion.duration_s = 40;
    sc.motion.rate_hz = 40;
    sc.heading.preset = HeadingPreset::kNone;
    sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
    const Simulation sim = Simulate(sc);
    const Truth& t = sim.truth;
    OnlineParams off;
    off.gyro_heading = false;
    const OnlineRun without = RunOnline(sim.recording, off, t.j1_S1, t.j2_S2);
    const OnlineRun with = RunOnline(sim.recording, OnlineParams{}, t.j1_S1, t.j2_S2);
    const OnlineEstimate& last = with.estimates.back();
    ASSERT_TRUE(last.ready) << "seed " << seed;
    EXPECT_LT(AngleBetweenAxes(last.j1_S1, t.j1_S1, true) * kRadToDeg, 1.0) << "seed " << seed;
    EXPECT_LT(AngleBetweenAxes(last.j2_S2, t.j2_S2, true) * kRadToDeg, 1.0) << "seed " << seed;
    auto rms_second_half = [&](const OnlineRun& run, bool delta) {
      double e2 = 0;
      size_t n = 0;
      for (size_t k = sim.recording.size() / 2; k < sim.recording.size(); ++k, ++n) {
        const OnlineEstimate& e = run.estimates[k];
        const double err =
            delta ? e.delta_rad * kRadToDeg - t.delta_deg[k] : e.fe_deg - t.fe_deg[k];
        e2 += std::pow(Wrap180(err), 2);
      }
      return std::sqrt(e2 / n);
    };
    EXPECT_LT(rms_second_half(with, false), 1.5) << "seed " << seed;
    EXPECT_LT(rms_second_half(with, true), 1.5) << "seed " << seed;
    EXPECT_GT(rms_second_half(without, false), 3 * rms_second_half(with, false)) << "seed " << seed;
  }
}

// exchanged sensors (the forearm's signals as sensor 1's) fit the constraint as well as the right
// ones; the window's reference angles tell, as offline (ScreeningTest.ExchangedSensorsAreNamed):
// not ready. Before this check the last estimate was ready, its FE angle 37 deg RMS off.
TEST(OnlineTest, ExchangedSensorsAreNotReady) {
  for (uint64_t seed : {1, 2}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    Recording rec = Simulate(sc).recording;
    const CalibrationResult offline = Calibrate(rec);
    const OnlineEstimate right =
        RunOnline(rec, OnlineParams{}, offline.j1_S1, offline.j2_S2).estimates.back();
    EXPECT_TRUE(right.ready) << "seed " << seed;
    EXPECT_FALSE(right.sensors_exchanged) << "seed " << seed;
    std::swap(rec.w_S1, rec.w_S2);
    std::swap(rec.q_E1S1, rec.q_E2S2);
    const OnlineRun run = RunOnline(rec, OnlineParams{}, offline.j2_S2, offline.j1_S1);
    size_t ready = 0;
    for (const OnlineEstimate& e : run.estimates) ready += e.ready;
    EXPECT_EQ(ready, 0u) << "seed " << seed;
    EXPECT_TRUE(run.estimates.back().sensors_exchanged) << "seed " << seed;
  }
}

// the reference angles' other mistakes, as offline (ScreeningTest.ReferenceAnglesInRadiansAreNamed,
// ScreeningTest.ReferenceFarFromTheAnglesIsRefused): in radians, or 0.5 s ahead of the IMUs (an
// optical system's clock). Before, the online estimate was ready with every angle off by the
// zero point's error; now no window is ready, and the reason names the mistake.
TEST(OnlineTest, ReferenceMistakesAreNotReady) {
  const Recording rec = Simulate(DefaultScenario()).recording;
  const CalibrationResult offline = Calibrate(rec);
  Recording radians = rec, ahead = rec;
  for (size_t k = 0; k < rec.size(); ++k) {
    radians.ref_fe_deg[k] *= kDegToRad;
    radians.ref_carrying_deg[k] *= kDegToRad;
    radians.ref_ps_deg[k] *= kDegToRad;
  }
  const size_t shift = std::lround(0.5 * rec.rate_hz());
  for (size_t k = 0; k < rec.size(); ++k) {
    const size_t j = std::min(rec.size() - 1, k + shift);
    ahead.ref_fe_deg[k] = rec.ref_fe_deg[j];
    ahead.ref_carrying_deg[k] = rec.ref_carrying_deg[j];
    ahead.ref_ps_deg[k] = rec.ref_ps_deg[j];
  }
  const OnlineRun right = RunOnline(rec, OnlineParams{}, offline.j1_S1, offline.j2_S2);
  EXPECT_TRUE(right.estimates.back().ready);
  EXPECT_FALSE(right.estimates.back().reference_mistake);
  EXPECT_EQ(Why(right.reference_verdict), "");
  const struct {
    const Recording* rec;
    const char* reason;
  } cases[] = {{&radians, "look like radians"}, {&ahead, "0.50 s earlier"}};
  for (const auto& c : cases) {
    const OnlineRun run = RunOnline(*c.rec, OnlineParams{}, offline.j1_S1, offline.j2_S2);
    size_t ready = 0;
    for (const OnlineEstimate& e : run.estimates) ready += e.ready;
    EXPECT_EQ(ready, 0u) << c.reason;
    EXPECT_TRUE(run.estimates.back().reference_mistake) << c.reason;
    EXPECT_FALSE(run.estimates.back().sensors_exchanged) << c.reason;
    EXPECT_NE(Why(run.reference_verdict).find(c.reason), std::string::npos)
        << Why(run.reference_verdict);
  }
}

// the offline verdict's axis spread on each window: rigid mounts are ready with a spread of a few
// tenths of a degree; a loose mount (2 deg RMS, seed 2: its windows pass the other checks) is not
// ready where its axes spread beyond a limit of 3 deg, and no ready estimate has a spread above it
TEST(OnlineTest, AxisSpreadIsPartOfTheVerdict) {
  constexpr double kLimitDeg = 3.0;  // (the default is 5: this loose mount's windows spread 3 to 5)
  auto run = [](double loose_deg) {
    Scenario sc = DefaultScenario();
    sc.seed = 2;
    sc.motion.kind = MotionKind::kRandom;
    sc.motion.duration_s = 30;
    sc.heading.preset = HeadingPreset::kNone;
    sc.mounting.s2.loose_deg = loose_deg;
    const Simulation sim = Simulate(sc);
    OnlineParams params;
    params.calibration.max_axis_spread_deg = kLimitDeg;
    return RunOnline(sim.recording, params, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY());
  };
  const OnlineRun rigid = run(0);
  EXPECT_TRUE(rigid.estimates.back().ready);
  EXPECT_LT(rigid.estimates.back().axis_spread.max_deg(), 1.0);
  const OnlineRun loose = run(2);
  const double limit = kLimitDeg;
  int refused_by_spread = 0;
  for (const OnlineEstimate& e : loose.estimates) {
    if (e.ready) {
      EXPECT_LE(e.axis_spread.max_deg(), limit);
    }
    if (e.updated && !e.identifiable && e.axis_spread.max_deg() > limit) ++refused_by_spread;
  }
  EXPECT_GT(refused_by_spread, 0);
  EXPECT_FALSE(loose.estimates.back().ready);
}

// A sample the offline reader would refuse is refused per sample, naming it, and leaves the
// calibrator as it was (before: one NaN gyro sample made fe_deg NaN for the rest of the stream
// while ready was true; non-unit quaternions and time going back were taken silently)
TEST(OnlineTest, BadSamplesAreRefusedAndLeaveNoTrace) {
  const Simulation sim = Simulate(DefaultScenario());
  const Recording& rec = sim.recording;
  auto sample = [&](size_t k) {
    OnlineSample s;
    s.t_s = rec.t_s[k];
    s.w_S1 = rec.w_S1[k];
    s.w_S2 = rec.w_S2[k];
    s.q_E1S1 = rec.q_E1S1[k];
    s.q_E2S2 = rec.q_E2S2[k];
    return s;
  };
  OnlineCalibrator clean, dirty;
  const size_t bad_at = rec.size() / 2;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<std::string, std::function<void(OnlineSample*)>>> faults = {
      {"gyr1 [rad/s] is not finite", [&](OnlineSample* s) { s->w_S1.x() = nan; }},
      {"gyr2 [rad/s] is out of range", [](OnlineSample* s) { s->w_S2.y() = 1e308; }},
      {"quat1 is not finite", [&](OnlineSample* s) { s->q_E1S1.w() = nan; }},
      {"quat2 is not a unit quaternion", [](OnlineSample* s) { s->q_E2S2.coeffs() *= 0.5; }},
      {"t must increase", [](OnlineSample* s) { s->t_s -= 1.0; }},
      {"t is not finite", [](OnlineSample* s) { s->t_s = INFINITY; }},
  };
  OnlineEstimate last_clean, last_dirty;
  for (size_t k = 0; k < rec.size(); ++k) {
    last_clean = clean.Push(sample(k));
    if (k == bad_at) {
      for (const auto& [message, fault] : faults) {
        OnlineSample s = sample(k + 1);
        fault(&s);
        try {
          dirty.Push(s);
          ADD_FAILURE() << "accepted: " << message;
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
          EXPECT_NE(std::string(e.what()).find("online sample " + std::to_string(k)),
                    std::string::npos)
              << e.what();
        }
      }
    }
    last_dirty = dirty.Push(sample(k));
    if (last_dirty.ready) {
      ASSERT_TRUE(std::isfinite(last_dirty.fe_deg)) << k;
    }
  }
  // the refused samples left nothing: the same estimate as the clean stream's, bit for bit
  EXPECT_TRUE(last_dirty.ready);
  EXPECT_EQ(last_dirty.fe_deg, last_clean.fe_deg);
  EXPECT_EQ(last_dirty.j1_S1, last_clean.j1_S1);
}

// a bad option is named when the calibrator is made, not at its first refit mid-stream
TEST(OnlineTest, BadOptionsAreNamedAtConstruction) {
  auto message = [](auto change) {
    OnlineParams p;
    change(p);
    try {
      OnlineCalibrator calibrator(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message([](OnlineParams& p) { p.window_s = 0; }).rfind("online.window_s", 0), 0u);
  EXPECT_EQ(message([](OnlineParams& p) {
              p.calibration.max_starts = 0;
            }).rfind("calibration.max_starts", 0),
            0u);
}

TEST(OnlineTest, ResetEqualsAFreshInstance) {
  const Simulation sim = Simulate(DefaultScenario());
  const Recording& r = sim.recording;
  OnlineCalibrator used, fresh;
  for (size_t k = 0; k < r.size(); ++k)
    used.Push({r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]});
  used.Reset();
  EXPECT_EQ(used.buffered(), 0u);
  EXPECT_EQ(used.updates(), 0);
  for (size_t k = 0; k < r.size(); ++k) {
    const OnlineSample s{r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]};
    const OnlineEstimate a = used.Push(s), b = fresh.Push(s);
    ASSERT_EQ(a.ready, b.ready) << k;
    ASSERT_EQ(a.identifiable, b.identifiable) << k;
    ASSERT_EQ(a.fe_deg, b.fe_deg) << k;
    ASSERT_EQ(a.j1_S1, b.j1_S1) << k;
  }
}

TEST(OnlineTest, BufferHoldsExactlyTheLastWindow) {
  // the buffer holds the samples no older than window_s before the newest, counted here from
  // the time stamps independently of the ring buffer
  OnlineParams p;
  p.window_s = 2.0;
  p.max_rate_hz = 100;
  OnlineCalibrator cal(p);
  const Simulation sim = Simulate(DefaultScenario());
  const Recording& r = sim.recording;
  for (size_t k = 0; k < r.size(); ++k) {
    cal.Push({r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]});
    size_t expected = 0;
    for (size_t i = 0; i <= k; ++i)
      if (r.t_s[k] - r.t_s[i] <= p.window_s) ++expected;
    ASSERT_EQ(cal.buffered(),
              std::min(expected, static_cast<size_t>(p.window_s * p.max_rate_hz) + 1))
        << "sample " << k;
  }
  EXPECT_GT(cal.updates(), 0);
}

TEST(OnlineTest, FusesRawSamples) {
  // raw gyro and accelerometer in, no quaternions: the calibrator's own 6D filters
  Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  sc.motion.duration_s = 30;
  const Simulation sim = Simulate(sc);
  Recording raw = sim.recording;
  raw.q_E1S1.clear();
  raw.q_E2S2.clear();
  OnlineParams p;
  EXPECT_THROW(RunOnline(raw, p, sim.truth.j1_S1, sim.truth.j2_S2), InputError);
  p.orientation_source = fusion::Source::k6D;
  EXPECT_THROW(OnlineCalibrator{p}, std::invalid_argument);  // no sample time
  p.sample_time_s = 1.0 / sc.motion.rate_hz;
  const OnlineRun run = RunOnline(raw, p, sim.truth.j1_S1, sim.truth.j2_S2, 3.0);
  EXPECT_FALSE(std::isnan(run.convergence_s));
  const OnlineEstimate& last = run.estimates.back();
  ASSERT_TRUE(last.ready);
  EXPECT_LT(AngleBetweenAxes(last.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, 3.0);
  EXPECT_LT(AngleBetweenAxes(last.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, 3.0);
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

// Sensors that wobble on their segments (the simulator's loose mount at 10 Hz, 3 deg RMS, both,
// as GyroLowpassTest.WobblingSensorsAreAnsweredWithTheirUncertainty): with the gyros as recorded
// the online windows are refused (the degenerate carrying angle); with the default the refused
// windows' gyros are low-passed, as offline, and part of the stream's second half is ready
// (measured on seeds 2 to 4: 37-48 %, FE / PS error std 6.4-9.2 / 6.6-7.1 deg against the truth:
// twice offline's 2.9-4.3 / 3.5-6.2 on the whole recording; an 8 s window pins a wobbling mount
// less well).
TEST(OnlineTest, WobblingSensorsAreAnsweredLowPassed) {
  for (uint64_t seed = 2; seed <= 4; ++seed) {
    const Simulation sim = Simulate(WobblingMounts(seed));
    const Truth& t = sim.truth;
    OnlineParams raw;
    raw.gyro_lowpass = false;
    const OnlineRun off = RunOnline(sim.recording, raw, t.j1_S1, t.j2_S2);
    const OnlineRun on = RunOnline(sim.recording, OnlineParams{}, t.j1_S1, t.j2_S2);
    const size_t n = sim.recording.size();
    size_t ready_off = 0, ready_on = 0, lowpassed = 0;
    std::vector<double> fe, ps;
    for (size_t k = n / 2; k < n; ++k) {
      ready_off += off.estimates[k].ready;
      const OnlineEstimate& e = on.estimates[k];
      if (!e.ready) continue;
      ++ready_on;
      lowpassed += e.lowpass_hz > 0;
      fe.push_back(Wrap180(e.fe_deg - t.fe_deg[k]));
      ps.push_back(Wrap180(e.ps_deg - t.ps_deg[k]));
    }
    EXPECT_LT(ready_off, (n - n / 2) / 4) << seed;
    EXPECT_GT(ready_on, (n - n / 2) / 4) << seed;
    EXPECT_GT(lowpassed, 0u) << seed;
    EXPECT_LT(Summarize(fe).std, 10.0) << seed;
    EXPECT_LT(Summarize(ps).std, 10.0) << seed;
  }
}

// The axes are the same in every window: combined over the ready windows
// (OnlineParams::axes_memory_s), with the heading line carried across windows
// (heading_memory_s), they pin a wobbling mount better than one 8 s window does, and the angles
// with them are more accurate, as their stated uncertainty says. Measured on seeds 2 to 4 over the
// stream's second half (the same ready rows): the larger axis's error to the truth 8.1 / 4.4 /
// 8.7 deg (median) from each window's own axes, 5.9 / 5.4 / 2.8 combined; FE error std 9.2 / 6.4
// / 4.8 -> 4.8 / 4.3 / 3.2 deg, PS 6.6 / 7.2 / 7.1 -> 5.3 / 5.5 / 4.7 (offline on the whole
// recording: FE 2.9-4.3, PS 3.5-6.2); stated FE 3.2 / 2.9 / 2.6 -> 2.8 / 2.3 / 2.3.
TEST(OnlineTest, CombinedAxesPinAWobblingMountBetterThanOneWindow) {
  struct Run {
    double axes_deg = 0, fe_std = 0, ps_std = 0, stated_fe = 0, se = 0;
    size_t ready = 0;
  };
  auto run = [](const Simulation& sim, double memory_s) {
    const Truth& t = sim.truth;
    OnlineParams p;
    p.axes_memory_s = memory_s;
    const OnlineRun r = RunOnline(sim.recording, p, t.j1_S1, t.j2_S2);
    const size_t n = sim.recording.size();
    std::vector<double> axes, fe, ps, stated, se;
    for (size_t k = n / 2; k < n; ++k) {
      const OnlineEstimate& e = r.estimates[k];
      if (!e.ready) continue;
      axes.push_back(std::max(AngleBetweenAxes(e.j1_S1, t.j1_S1, true),
                              AngleBetweenAxes(e.j2_S2, t.j2_S2, true)) *
                     kRadToDeg);
      fe.push_back(Wrap180(e.fe_deg - t.fe_deg[k]));
      ps.push_back(Wrap180(e.ps_deg - t.ps_deg[k]));
      stated.push_back(e.angle_uncertainty.fe_deg);
      se.push_back(e.axes_se_deg);
      if (memory_s == 0) {
        EXPECT_EQ(e.axes_windows, 0);
      }
    }
    Run x;
    x.ready = fe.size();
    if (x.ready == 0) return x;
    x.axes_deg = Median(axes);
    x.fe_std = Summarize(fe).std;
    x.ps_std = Summarize(ps).std;
    x.stated_fe = Median(stated);
    x.se = Median(se);
    return x;
  };
  double axes_own = 0, axes_combined = 0;  // the median axis errors, summed over the seeds
  for (uint64_t seed = 2; seed <= 4; ++seed) {
    const Simulation sim = Simulate(WobblingMounts(seed));
    const Run own = run(sim, 0.0), combined = run(sim, OnlineParams{}.axes_memory_s);
    ASSERT_GT(own.ready, 0u) << seed;
    ASSERT_EQ(combined.ready, own.ready) << seed;  // the verdict is the window's own
    EXPECT_LT(combined.fe_std, own.fe_std) << seed;
    EXPECT_LT(combined.ps_std, own.ps_std) << seed;
    EXPECT_LT(combined.stated_fe, own.stated_fe) << seed;
    axes_own += own.axes_deg;
    axes_combined += combined.axes_deg;
  }
  EXPECT_LT(axes_combined, 0.75 * axes_own);
}

// A sensor that moves on its segment mid-stream (sensor 2 turned by 25 deg in its own
// coordinates from half-time on): the combined axes no longer fit the windows after the move,
// which answer with their own axes and forget the earlier windows as they go, so that the axes
// follow the new mount's within a window's length and end there rather than between the old and
// the new.
TEST(OnlineTest, AMovedMountIsFollowedWithinAWindow) {
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 40;
  const Simulation sim = Simulate(sc);
  Recording rec = sim.recording;
  const Eigen::Quaterniond q_S2old_S2new(
      Eigen::AngleAxisd(25 * kDegToRad, Eigen::Vector3d(1, 2, 0).normalized()));
  const size_t n = rec.size();
  for (size_t k = n / 2; k < n; ++k) {
    rec.w_S2[k] = q_S2old_S2new.conjugate() * rec.w_S2[k];
    rec.q_E2S2[k] = rec.q_E2S2[k] * q_S2old_S2new;
  }
  const Eigen::Vector3d j2_new = q_S2old_S2new.conjugate() * sim.truth.j2_S2;
  const OnlineRun run = RunOnline(rec, OnlineParams{}, sim.truth.j1_S1, j2_new);
  // before the move: the old axes, combined over the windows so far
  const OnlineEstimate& before = run.estimates[n / 2 - 1];
  ASSERT_TRUE(before.ready);
  EXPECT_GT(before.axes_windows, 10);
  EXPECT_LT(AngleBetweenAxes(before.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, 1.0);
  // at the end: the new mount's, from the windows after the move only
  const OnlineEstimate& last = run.estimates.back();
  ASSERT_TRUE(last.ready);
  EXPECT_LT(AngleBetweenAxes(last.j2_S2, j2_new, true) * kRadToDeg, 1.0);
  EXPECT_LT(AngleBetweenAxes(last.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, 1.0);
  // within 1 deg of the new mount's from this long after the move on
  double settled_s = 0;
  for (size_t k = n / 2; k < n; ++k)
    if (!run.estimates[k].ready ||
        AngleBetweenAxes(run.estimates[k].j2_S2, j2_new, true) * kRadToDeg > 1.0)
      settled_s = rec.t_s[k] - rec.t_s[n / 2];
  // (measured: 8.0 s, the windows that straddle the move fitting neither mount)
  EXPECT_LT(settled_s, 1.5 * OnlineParams{}.window_s);
  // without the misfit rule, the combination would still hold the old mount's windows
  OnlineParams never;
  never.memory_misfit_factor = 1e9;
  const OnlineRun kept_run = RunOnline(rec, never, sim.truth.j1_S1, j2_new);
  const OnlineEstimate& kept = kept_run.estimates.back();
  // (measured: 9.0 deg from the new mount's j2 at the end)
  EXPECT_GT(AngleBetweenAxes(kept.j2_S2, j2_new, true) * kRadToDeg, 5.0);
}

// The online answer states its angles' uncertainty per window as offline does (the jackknife
// over the window's folds with the carrying angle's std): larger where the sensors wobble, of the
// size of the true error, and windows stated beyond the limit are refused.
TEST(OnlineTest, WindowsStateTheirAnglesUncertainty) {
  struct Stated {
    double stated_fe = 0, stated_ps = 0, error_fe = 0, error_ps = 0;
    size_t ready = 0;
  };
  auto run = [](const Scenario& sc, const OnlineParams& p) {
    const Simulation sim = Simulate(sc);
    const Truth& t = sim.truth;
    const OnlineRun r = RunOnline(sim.recording, p, t.j1_S1, t.j2_S2);
    std::vector<double> ufe, ups, fe, ps;
    const size_t n = sim.recording.size();
    Stated s;
    for (size_t k = n / 2; k < n; ++k) {
      const OnlineEstimate& e = r.estimates[k];
      if (!e.ready) continue;
      EXPECT_TRUE(std::isfinite(e.angle_uncertainty.fe_deg) && e.angle_uncertainty.fe_deg > 0);
      EXPECT_LE(e.angle_uncertainty.max_deg(), p.max_angle_uncertainty_deg);
      ufe.push_back(e.angle_uncertainty.fe_deg);
      ups.push_back(e.angle_uncertainty.ps_deg);
      fe.push_back(Wrap180(e.fe_deg - t.fe_deg[k]));
      ps.push_back(Wrap180(e.ps_deg - t.ps_deg[k]));
    }
    s.ready = fe.size();
    if (s.ready == 0) return s;
    s.stated_fe = Median(ufe);
    s.stated_ps = Median(ups);
    s.error_fe = Summarize(fe).std;
    s.error_ps = Summarize(ps).std;
    return s;
  };
  for (uint64_t seed = 2; seed <= 4; ++seed) {
    Scenario rigid = WobblingMounts(seed);
    for (SensorMount* m : {&rigid.mounting.s1, &rigid.mounting.s2}) m->loose_deg = 0;
    const Stated r = run(rigid, OnlineParams{});
    const Stated w = run(WobblingMounts(seed), OnlineParams{});
    ASSERT_GT(r.ready, 0u) << seed;
    ASSERT_GT(w.ready, 0u) << seed;
    // measured: the stated uncertainty is 1.4 to 2.3 times below the true error's std over the
    // second half (whose neutral-pose offset also moves from window to window), rigid and
    // wobbling alike (as offline: README's results); a wobbling mount's is 11 to 15 times
    // a rigid one's
    for (const Stated& x : {r, w}) {
      EXPECT_GT(x.error_fe, x.stated_fe) << seed;
      EXPECT_LT(x.error_fe, 4 * x.stated_fe) << seed;
      EXPECT_GT(x.error_ps, x.stated_ps) << seed;
      EXPECT_LT(x.error_ps, 4 * x.stated_ps) << seed;
    }
    EXPECT_GT(w.stated_fe, 5 * r.stated_fe) << seed;
    EXPECT_GT(w.stated_ps, 5 * r.stated_ps) << seed;
    // a limit below what the windows state: none is answered
    OnlineParams strict;
    strict.max_angle_uncertainty_deg = 1.0;
    EXPECT_EQ(run(WobblingMounts(seed), strict).ready, 0u) << seed;
  }
}

// The hinge online (OnlineParams::joint kHinge): flexion with the shoulder moving, which the
// elbow model cannot answer, followed window by window as offline's hinge answers it: the axes
// within 2 deg of offline's soon after the first window, the hinge angle's error std against the
// truth within twice offline's, and nothing claimed about PS or the carrying angle (measured on
// seeds 1 and 2: 0.34 / 0.36 deg, offline 0.21 / 0.29; with each window's own axes, not combined
// as the elbow's, 0.30 / 0.39). Without reference angles the axis's sign is arbitrary: the angle
// is right up to its sign.
TEST(OnlineTest, AHingeIsFollowedWindowByWindow) {
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = MotionKind::kFeShoulder;
    sc.motion.duration_s = 30;
    const Simulation sim = Simulate(sc);
    PipelineParams hinge;
    hinge.joint = JointModel::kHinge;
    const PipelineResult offline = RunPipeline(sim.recording, hinge);
    ASSERT_TRUE(offline.calibration.usable()) << Why(offline);
    const TrialMetrics mo = ComputeMetrics(sim.truth, offline);
    const OnlineParams p = OnlineParamsFrom(hinge);
    ASSERT_EQ(p.joint, JointModel::kHinge);
    const OnlineRun run =
        RunOnline(sim.recording, p, offline.calibration.j1_S1, offline.calibration.j2_S2);
    EXPECT_LT(run.convergence_s, 10.0) << seed;  // (measured 3 s: the first window's)
    std::vector<double> err;
    for (size_t k = 0; k < run.estimates.size(); ++k) {
      const OnlineEstimate& e = run.estimates[k];
      if (!e.ready) continue;
      EXPECT_EQ(e.joint_model, JointModel::kHinge);
      EXPECT_TRUE(std::isnan(e.ps_deg) && std::isnan(e.carrying_deg));
      err.push_back(e.fe_deg - sim.truth.fe_deg[k]);
    }
    ASSERT_GT(err.size(), sim.recording.size() / 2) << seed;
    EXPECT_LT(Summarize(err).std, 2 * mo.fe_std_deg + 0.1) << seed;
    // the elbow model online has no answer for it
    EXPECT_FALSE(
        RunOnline(
            sim.recording, OnlineParams{}, offline.calibration.j1_S1, offline.calibration.j2_S2)
            .estimates.back()
            .ready)
        << seed;
    // without reference angles: right up to the sign
    Recording bare = sim.recording;
    bare.has_reference = false;
    const OnlineRun b = RunOnline(bare, p, offline.calibration.j1_S1, offline.calibration.j2_S2);
    std::vector<double> plus, minus;
    for (size_t k = 0; k < b.estimates.size(); ++k) {
      if (!b.estimates[k].ready) continue;
      plus.push_back(b.estimates[k].fe_deg - sim.truth.fe_deg[k]);
      minus.push_back(b.estimates[k].fe_deg + sim.truth.fe_deg[k]);
    }
    EXPECT_LT(std::min(Summarize(plus).std, Summarize(minus).std), 2 * mo.fe_std_deg + 0.1) << seed;
  }
  OnlineParams automatic;
  automatic.joint = JointModel::kAuto;
  EXPECT_THROW(OnlineCalibrator{automatic}, std::invalid_argument);
}

// A gyro at its range: the rate beyond it is lost, so the orientations and angles are off from
// the run until the filter recovers; those estimates are not ready. Each run from the third at
// the range on is found (by its fifth sample, or its end where it is entered gently), and the
// gyros within their range show none. (On the real pendulum's clipped pair the ready rows'
// hinge angle error std 10.8 -> 6.9 deg: tools/pendulum.py --online.)
TEST(OnlineTest, AClippedGyroRunIsNotAnsweredUntilTheFilterRecovers) {
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    Scenario sc = Random(60, 100, seed);
    sc.sensors.orientation.source = OrientationSource::kFusion6d;
    const Simulation sim = Simulate(sc);
    Recording clipped = sim.recording;
    double peak = 0;
    for (const Eigen::Vector3d& w : clipped.w_S2) peak = std::max(peak, std::abs(w.z()));
    const std::vector<fusion::ClippedRun> runs = ClipGyroAxis(&clipped.w_S2, 2, 0.8 * peak);
    ASSERT_GE(runs.size(), 3u) << seed;
    OnlineParams p;
    p.orientation_source = fusion::Source::k6D;
    p.sample_time_s = 0.01;
    // the gyros within their range: no run found (a natural peak is no plateau)
    const OnlineRun clean = RunOnline(sim.recording, p, sim.truth.j1_S1, sim.truth.j2_S2);
    for (const OnlineEstimate& e : clean.estimates) ASSERT_FALSE(e.gyro_clipped) << seed;
    const OnlineRun guarded = RunOnline(clipped, p, sim.truth.j1_S1, sim.truth.j2_S2);
    // (from the third run at the range on, as offline: the settling's first second after each)
    for (size_t i = 2; i < runs.size(); ++i)
      for (size_t k = runs[i].last + 1; k <= runs[i].last + 100 && k < guarded.estimates.size();
           ++k)
        EXPECT_TRUE(guarded.estimates[k].gyro_clipped) << seed << " sample " << k;
    for (const OnlineEstimate& e : guarded.estimates) {
      if (e.gyro_clipped) {
        EXPECT_FALSE(e.ready) << seed;
      }
    }
    // 0: not looked for
    p.clipped_settle_s = 0;
    const OnlineRun unguarded = RunOnline(clipped, p, sim.truth.j1_S1, sim.truth.j2_S2);
    for (const OnlineEstimate& e : unguarded.estimates) ASSERT_FALSE(e.gyro_clipped) << seed;
  }
}

// A planar swing (the pendulum's: shoulder flexion and FE about parallel horizontal axes) between
// swings whose axis tilts: its windows alone cannot tell the hinge's mirror answer from its own
// (heading unobservable), and hold the axes the tilting windows told, with their heading line.
TEST(OnlineTest, AWindowThatCannotTellTheAxesHoldsTheCombinedOnes) {
  const std::string path = TempPath("online_test_swing.csv");
  {
    std::ofstream f(path);
    f.precision(10);
    f << "t,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,fe_deg,ps_deg\n";
    for (int i = 0; i <= 6000; ++i) {
      const double t = 0.01 * i;
      const double tilting = 1 - std::clamp(std::min(t - 13, 47 - t) / 2, 0.0, 1.0);
      f << t << "," << 20 * std::sin(2 * kPi * 0.7 * t) << ","
        << tilting * 25 * std::sin(2 * kPi * 0.31 * t + 1) << ","
        << tilting * 30 * std::sin(2 * kPi * 0.23 * t + 2) << ","
        << 60 + 35 * std::sin(2 * kPi * 1.1 * t + 0.8) << ",0\n";
    }
  }
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kReplay;
  sc.motion.file = path;
  const Simulation sim = Simulate(sc);
  std::filesystem::remove(path);
  const Recording& rec = sim.recording;
  const std::vector<double>& truth = sim.truth.fe_deg;
  OnlineParams p;
  p.joint = JointModel::kHinge;
  struct Run {
    double ready = 0, held = 0, held_error_std = 0;
  };
  auto run = [&](double memory_s) {
    p.axes_memory_s = memory_s;
    OnlineCalibrator cal(p);
    std::vector<double> plus, minus, held_plus, held_minus;
    Run r;
    for (size_t k = 0; k < rec.size(); ++k) {
      OnlineSample s;
      s.t_s = rec.t_s[k];
      s.w_S1 = rec.w_S1[k];
      s.w_S2 = rec.w_S2[k];
      s.q_E1S1 = rec.q_E1S1[k];
      s.q_E2S2 = rec.q_E2S2[k];
      const OnlineEstimate e = cal.Push(s);
      if (!e.ready) continue;
      r.ready += 1.0 / rec.size();
      if (!e.axes_held) continue;
      EXPECT_EQ(e.window_refusal, Refusal::kHeadingUnobservable) << s.t_s;
      r.held += 1.0 / rec.size();
      held_plus.push_back(e.fe_deg - truth[k]);
      held_minus.push_back(e.fe_deg + truth[k]);
    }
    if (!held_plus.empty())
      r.held_error_std = std::min(Summarize(held_plus).std, Summarize(held_minus).std);
    return r;
  };
  // each window on its own: the planar half never answered (measured 57 % ready)
  const Run own = run(0.0);
  EXPECT_EQ(own.held, 0.0);
  EXPECT_LT(own.ready, 0.7);
  // with the combination: the planar windows hold its axes (measured 95 % ready, 38 % held,
  // their angle 0.23 deg from the truth)
  const Run combined = run(60.0);
  EXPECT_GT(combined.ready, 0.9);
  EXPECT_GT(combined.held, 0.3);
  EXPECT_LT(combined.held_error_std, 1.0);
}

}  // namespace
}  // namespace elbowcal
