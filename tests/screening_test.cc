// The screening before the calibration: despiking, held samples, gaps, the convention check
// (quaternion order, the conjugate, units, lags), and the reference angles' mistakes.
#include "estimator/screening.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "common/rotation.h"
#include "estimator/calibration.h"
#include "estimator/heading_smoother.h"
#include "estimator/online.h"
#include "estimator/pipeline.h"
#include "fusion/recording_fusion.h"
#include "runner/trial.h"
#include "sim/simulator.h"
#include "test_scenarios.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

// samples lost in the time column (a wireless logger's dropped packets)
Scenario WithGaps(double gap_s, uint64_t seed) {
  Scenario sc = Random(60, 100, seed);
  sc.sensors.orientation.source =
      OrientationSource::kFusion6d;  // raw signals in the recording, fused on the sensor
  sc.sensors.artifacts.gaps_per_s = 0.1;
  sc.sensors.artifacts.gap_s = gap_s;
  return sc;
}

// convention mistakes are named
TEST(ScreeningTest, NamesTheConventionMistake) {
  const Simulation sim = Simulate(Random(20, 100, 3));
  struct Case {
    const char* expect;
    void (*spoil)(Recording*);
  };
  const Case cases[] = {
      {"x, y, z, w",
       [](Recording* r) {
         for (auto& q : r->q_E2S2) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
       }},
      {"conjugated",
       [](Recording* r) {
         for (auto& q : r->q_E1S1) q = q.conjugate();
       }},
      {"deg/s",
       [](Recording* r) {
         for (auto& w : r->w_S1) w *= kRadToDeg;
         for (auto& w : r->w_S2) w *= kRadToDeg;
       }},
      {"earth coordinates",
       [](Recording* r) {
         for (size_t k = 0; k < r->size(); ++k) r->w_S2[k] = r->q_E2S2[k] * r->w_S2[k];
       }},
      {"milliseconds",
       [](Recording* r) {
         for (double& t : r->t_s) t *= 1e3;
       }},
      {"microseconds",
       [](Recording* r) {
         for (double& t : r->t_s) t *= 1e6;
       }},
  };
  for (const Case& c : cases) {
    Recording rec = sim.recording;
    c.spoil(&rec);
    const PipelineResult r = RunPipeline(rec);
    EXPECT_FALSE(r.calibration.usable()) << c.expect;
    EXPECT_NE(Why(r).find(c.expect), std::string::npos) << Why(r);
  }
  // and the untouched recording passes, with a mismatch far below the threshold
  const ScreeningResult ok = ScreenRecording(sim.recording);
  EXPECT_TRUE(ok.conventions_ok);
  EXPECT_LT(ok.rate_mismatch[0], 0.5 * ScreeningParams{}.max_rate_mismatch);
  EXPECT_LT(ok.rate_mismatch[1], 0.5 * ScreeningParams{}.max_rate_mismatch);
}

TEST(ScreeningTest, XyzwFromTheSimulatorIsRefused) {
  Scenario sc = DefaultScenario();
  sc.sensors.orientation.quat_order = QuatOrder::kXyzw;
  const TrialOutput t = RunTrial(sc);
  EXPECT_FALSE(t.result.calibration.usable());
  EXPECT_NE(Why(t.result).find("x, y, z, w"), std::string::npos);
}

TEST(ScreeningTest, OneLargeSpikeIsReplacedAndNamed) {
  Scenario sc = DefaultScenario();
  sc.motion.duration_s = 15;
  sc.sensors.artifacts.spike_at_s = 7.3;
  sc.sensors.artifacts.spike_rad_s = 30;
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.0);
  ASSERT_EQ(t.result.screening.spike_samples.size(), 1u);
  EXPECT_EQ(t.result.screening.spike_samples[0], 730u);
  // on clean data nothing is replaced
  const ScreeningResult clean = ScreenRecording(Simulate(DefaultScenario()).recording);
  EXPECT_TRUE(clean.spike_samples.empty());
}

// a dropout (every signal of a sensor held for 0.1 s, as a wireless sensor repeats its last
// packet) is found and bridged: each held sample named, the bridge nearer the truth than the hold
TEST(ScreeningTest, DropoutsAreBridged) {
  Scenario sc = DefaultScenario();
  sc.seed = 3;
  sc.sensors.artifacts.dropouts_per_s = 0.5;
  const Simulation sim = Simulate(sc);
  ASSERT_GT(sim.truth.artifact_samples, 10u);
  const ScreeningResult s = ScreenRecording(sim.recording);
  // (the truth counts a sample held on both sensors twice, the screening names it once)
  EXPECT_LE(s.held_samples.size(), sim.truth.artifact_samples);
  EXPECT_GE(s.held_samples.size(), sim.truth.artifact_samples * 9 / 10);
  double held = 0, bridged = 0;
  for (size_t k : s.held_samples) {
    for (int i = 0; i < 2; ++i) {
      const Eigen::Vector3d& truth = i == 0 ? sim.truth.w_S1[k] : sim.truth.w_S2[k];
      held += ((i == 0 ? sim.recording.w_S1[k] : sim.recording.w_S2[k]) - truth).squaredNorm();
      bridged += ((i == 0 ? s.recording.w_S1[k] : s.recording.w_S2[k]) - truth).squaredNorm();
    }
  }
  EXPECT_LT(bridged, held / 4);
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.0);
  EXPECT_LT(t.metrics.fe_rms_deg, 1.0);
  // a sensor at rest that repeats a sample or two is no dropout; clean data have no holds
  EXPECT_TRUE(ScreenRecording(Simulate(DefaultScenario()).recording).held_samples.empty());
}

TEST(ScreeningTest, TimeGapsAreFound) {
  const Simulation sim = Simulate(WithGaps(2.0, 1));
  ASSERT_GT(sim.truth.gap_samples, 0u);
  const ScreeningResult s = ScreenRecording(sim.recording);
  ASSERT_FALSE(s.gaps.empty());
  size_t missing = 0;
  for (const TimeGap& g : s.gaps) {
    missing += g.missing;
    // 200 samples lost: 201 steps of 10 ms (less where a gap reaches the last sample)
    EXPECT_GT(g.duration_s, 0.015);
    EXPECT_LT(g.duration_s, 2.01 + 1e-6);
  }
  EXPECT_EQ(missing, sim.truth.gap_samples);
  // timestamps that jitter by 30% of a step have no gap
  Recording jitter = Simulate(Random(10, 100, 1)).recording;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (size_t k = 0; k < jitter.size(); ++k) jitter.t_s[k] = 0.01 * (k + u(rng));
  EXPECT_TRUE(jitter.TimeGaps().empty());
}

// Fusing the raw signals across a gap: the filter restarts after a long one, so the inclination
// is right from the first sample after it (stepping over 2 s as if they were 10 ms left tens of
// degrees that the accelerometer took seconds to correct), and the heading smoother is offered
// a jump there (each sensor's 6D heading starts afresh)
TEST(ScreeningTest, FusionRestartsAfterALongGap) {
  const Simulation sim = Simulate(WithGaps(2.0, 1));
  const std::vector<TimeGap> gaps = sim.recording.TimeGaps();
  ASSERT_FALSE(gaps.empty());
  // the worst inclination error of sensor 2 over the half second after each gap
  auto worst_after_gaps = [&](const Recording& fused) {
    double worst = 0;
    for (const TimeGap& g : gaps) {
      if (g.sample + 100 > fused.size()) continue;  // a last part of less than a second
      for (size_t k = g.sample; k < g.sample + 50; ++k) {
        const Eigen::Quaterniond e = fused.q_E2S2[k] * sim.truth.q_ES2[k].conjugate();
        worst = std::max(worst, InclinationOf(e) * kRadToDeg);
      }
    }
    return worst;
  };
  Recording fused = sim.recording;
  fusion::FuseOrientations(fused, fusion::Source::k6D, "test");
  // the same samples with their times evenly spaced: the filter steps over each gap
  Recording stepped = sim.recording;
  for (size_t k = 0; k < stepped.size(); ++k) stepped.t_s[k] = 0.01 * k;
  fusion::FuseOrientations(stepped, fusion::Source::k6D, "test");
  const double restarted = worst_after_gaps(fused), stepped_over = worst_after_gaps(stepped);
  EXPECT_LT(restarted, 6.0);  // the on-sensor filter's own: 1 to 4 deg
  EXPECT_GT(stepped_over, 3 * restarted);
  // bridged short gaps cost nothing; after long ones each sensor's heading starts afresh and
  // the angles lose a little (sweeps/gaps.yaml, 2 s gaps: FE / PS RMS 1.2 / 1.9 deg median,
  // 4.6 / 4.2 max, against 0.8 / 0.7 without gaps)
  const struct { double gap_s, angles_deg; } cases[] = {{0.05, 1.5}, {2.0, 5.0}};
  for (const auto& c : cases) {
    Scenario sc = WithGaps(c.gap_s, 2);
    sc.estimator.orientation_source = fusion::Source::k6D;
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << c.gap_s << " s: " << Why(t.result);
    EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.5) << c.gap_s;
    EXPECT_LT(t.metrics.fe_rms_deg, c.angles_deg) << c.gap_s << " s";
    EXPECT_LT(t.metrics.ps_rms_deg, c.angles_deg) << c.gap_s << " s";
  }
}

// the heading smoother over a gap: its empty blocks carry no information (they gave 0 / 0, and
// the recording was refused as "pronation/supination is not excited (RMS rate 0.00 deg/s)")
TEST(ScreeningTest, SmootherAcrossAGap) {
  Scenario sc = WithGaps(2.0, 3);
  sc.estimator.heading_model = HeadingModel::kSmoother;
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.0);
  EXPECT_LT(t.metrics.fe_rms_deg, 1.5);
}

// Two long gaps 0.6 s apart: the fusion restarts after each, so the short part between them has
// a heading of its own. With the jumps' variance spread over the blocks beside each gap and the
// path's jumps inside the part kept with the gaps' (one event), delta flipped between branches
// there (a 10 min recording with 66 gaps: FE errors of 180 deg within such parts, FE RMS 5.3 deg
// over the recording; now 1.2), and seed 1 here was refused (axis spread 10 deg). Now the part's
// FE RMS is 1.9 to 3.9 deg.
TEST(ScreeningTest, ShortPartBetweenTwoGaps) {
  for (uint64_t seed : {1, 2, 3}) {
    Scenario sc = Random(40, 100, seed);
    sc.sensors.orientation.source = OrientationSource::kFusion6d;
    const Recording full = Simulate(sc).recording;
    std::vector<size_t> keep;
    for (size_t k = 0; k < full.size(); ++k) {
      const double t = full.t_s[k] - full.t_s[0];
      if ((t < 20.0 || t >= 20.5) && (t < 21.1 || t >= 21.6)) keep.push_back(k);
    }
    const Recording rec = full.Select(keep);
    PipelineParams params;
    params.orientation_source = fusion::Source::k6D;
    const PipelineResult r = RunPipeline(rec, params);
    ASSERT_TRUE(r.calibration.usable()) << "seed " << seed << ": " << Why(r);
    double part = 0, all = 0;
    size_t n_part = 0;
    for (size_t k = 0; k < rec.size(); ++k) {
      const double e = r.angles.fe_deg[k] - rec.ref_fe_deg[k];
      all += e * e;
      const double t = rec.t_s[k] - rec.t_s[0];
      if (t > 20.5 && t < 21.1) part += e * e, ++n_part;
    }
    ASSERT_GT(n_part, 50u);
    EXPECT_LT(std::sqrt(part / n_part), 5.0) << "seed " << seed;  // the part's own
    EXPECT_LT(std::sqrt(all / rec.size()), 2.0) << "seed " << seed;
  }
}

// Optical reference angles with occluded stretches (NaN), the first samples among them: the zero
// point is the first sample that has reference angles, the signs come from those that have, and
// the angles are the ones the complete reference gives with that zero point; with --zero-at on
// a missing sample, the nearest one with reference angles. The online calibrator skips them too.
TEST(ScreeningTest, ReferenceAnglesWithOccludedSamples) {
  const Recording full = Simulate(Random(20, 100, 4)).recording;
  Recording rec = full;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t k = 0; k < rec.size(); ++k) {
    const double t = rec.t_s[k] - rec.t_s[0];
    if (t < 0.3 || (t > 5 && t < 7) || (t > 12 && t < 12.5))
      rec.ref_fe_deg[k] = rec.ref_carrying_deg[k] = rec.ref_ps_deg[k] = nan;
  }
  ASSERT_EQ(rec.ReferenceMissing(), 278u);
  const PipelineResult r = RunPipeline(rec);
  ASSERT_TRUE(r.calibration.usable()) << Why(r);
  EXPECT_EQ(r.zero_index, 30u);
  EXPECT_EQ(r.signs.how, "reference angles");
  PipelineParams at_30;
  at_30.zero_index = 30;
  const PipelineResult f = RunPipeline(full, at_30);
  ASSERT_EQ(f.angles.fe_deg.size(), r.angles.fe_deg.size());
  for (size_t k = 0; k < rec.size(); k += 97) {
    EXPECT_DOUBLE_EQ(r.angles.fe_deg[k], f.angles.fe_deg[k]) << k;
    EXPECT_DOUBLE_EQ(r.angles.ps_deg[k], f.angles.ps_deg[k]) << k;
  }
  // and they agree with the truth (the complete reference) where the reference was missing
  EXPECT_NEAR(r.angles.fe_deg[600], full.ref_fe_deg[600], 1.5);
  PipelineParams zero_at;  // 6.2 s is missing: 7.0 s is nearer than 5.0 s; from 5.5 s, 5.0 s
  zero_at.zero_at_s = rec.t_s[0] + 6.2;
  EXPECT_EQ(RunPipeline(rec, zero_at).zero_index, 700u);
  zero_at.zero_at_s = rec.t_s[0] + 5.5;
  EXPECT_EQ(RunPipeline(rec, zero_at).zero_index, 500u);
  // online: converges, its zero point and signs from the samples with reference angles
  OnlineCalibrator online;
  OnlineEstimate last;
  for (size_t k = 0; k < rec.size(); ++k) {
    OnlineSample s;
    s.t_s = rec.t_s[k];
    s.w_S1 = rec.w_S1[k], s.w_S2 = rec.w_S2[k];
    s.q_E1S1 = rec.q_E1S1[k], s.q_E2S2 = rec.q_E2S2[k];
    s.has_reference = true;  // NaN where the markers were occluded
    s.ref_fe_deg = rec.ref_fe_deg[k];
    s.ref_carrying_deg = rec.ref_carrying_deg[k];
    s.ref_ps_deg = rec.ref_ps_deg[k];
    last = online.Push(s);
  }
  ASSERT_TRUE(last.ready);
  EXPECT_TRUE(last.zeroed_from_reference);
  EXPECT_NEAR(last.fe_deg, full.ref_fe_deg.back(), 3.0);
  EXPECT_NEAR(last.ps_deg, full.ref_ps_deg.back(), 3.0);
}

// the two sensors' columns exchanged (forearm in sensor 1's): the reversed chain is a 2-DoF joint
// of the same form, so the constraint fits as well (the same residual) and the old code answered,
// 20 deg RMS off the reference angles; with reference angles it is refused, the reason naming it
TEST(ScreeningTest, ExchangedSensorsAreNamed) {
  for (uint64_t seed : {1, 2}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    Recording rec = Simulate(sc).recording;
    std::swap(rec.w_S1, rec.w_S2);
    std::swap(rec.q_E1S1, rec.q_E2S2);
    const PipelineResult r = RunPipeline(rec);
    EXPECT_FALSE(r.calibration.identifiable) << "seed " << seed;
    EXPECT_NE(Why(r).find("two sensors exchanged"), std::string::npos) << Why(r);
    EXPECT_TRUE(r.angles.fe_deg.empty());
    // without reference angles nothing can tell (the limit in the README)
    rec.has_reference = false;
    EXPECT_TRUE(RunPipeline(rec).calibration.usable()) << "seed " << seed;
  }
}

// reference angles in radians where degrees are read (the columns fe_deg, ps_deg holding
// radians): the zero point came from values 57 times too small and the answer was identifiable,
// its FE 84 deg and PS 6 deg off the truth (the default scenario). Refused now, naming radians;
// the same recording in degrees and the radians one without its reference are answered
TEST(ScreeningTest, ReferenceAnglesInRadiansAreNamed) {
  for (uint64_t seed : {1, 2, 3}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    Recording rec = Simulate(sc).recording;
    const PipelineResult right = RunPipeline(rec);
    ASSERT_TRUE(right.calibration.usable()) << Why(right);
    EXPECT_TRUE(std::isnan(ReferenceInRadiansRatio(rec, right.angles))) << "seed " << seed;
    for (std::vector<double>* ref : {&rec.ref_fe_deg, &rec.ref_carrying_deg, &rec.ref_ps_deg})
      for (double& x : *ref) x *= kDegToRad;
    const PipelineResult r = RunPipeline(rec);
    EXPECT_FALSE(r.calibration.identifiable) << "seed " << seed;
    EXPECT_NE(Why(r).find("look like radians"), std::string::npos) << Why(r);
    EXPECT_TRUE(r.angles.fe_deg.empty());
    EXPECT_NEAR(ReferenceInRadiansRatio(rec, right.angles), kRadToDeg, 0.15 * kRadToDeg)
        << "seed " << seed;
    rec.has_reference = false;
    EXPECT_TRUE(RunPipeline(rec).calibration.usable()) << "seed " << seed;
  }
}

// reference angles far from the angles (more than 20 deg RMS) where no other check names a cause:
// refused, as the zero point came from them. A reference 0.5 s ahead of the IMUs (an optical
// system's clock) was answered with exit 0 and the zero point of the wrong pose; now the lag is
// named, as for 0.3 s (15 deg RMS, but the disagreement's spread, 11.6 deg, falls to 0.3 at the
// lag). Another convention (here FE doubled) gets the general reason. The reference's FE and PS
// columns exchanged look like the sensors exchanged (the reversed chain), which the reason says.
TEST(ScreeningTest, ReferenceFarFromTheAnglesIsRefused) {
  Scenario sc = DefaultScenario();
  const Recording rec = Simulate(sc).recording;
  ASSERT_TRUE(RunPipeline(rec).calibration.usable());
  // the reference `shift` samples ahead (at 100 Hz): 0.5 s disagrees by 27 deg RMS, 0.3 s by 15
  // (its spread 11.6 deg, above the 10 deg at which a lag is looked for), 0.1 s is answered
  auto ahead_by = [&](size_t shift) {
    std::vector<size_t> rows;
    for (size_t k = 0; k + shift < rec.size(); ++k) rows.push_back(k);
    Recording ahead = rec.Select(rows);
    for (size_t k = 0; k < ahead.size(); ++k) {
      ahead.ref_fe_deg[k] = rec.ref_fe_deg[k + shift];
      ahead.ref_carrying_deg[k] = rec.ref_carrying_deg[k + shift];
      ahead.ref_ps_deg[k] = rec.ref_ps_deg[k + shift];
    }
    return RunPipeline(ahead);
  };
  for (const auto& [shift, lag] :
       {std::pair<size_t, const char*>{50, "0.50 s earlier"}, {30, "0.30 s earlier"}}) {
    const PipelineResult r = ahead_by(shift);
    EXPECT_FALSE(r.calibration.identifiable) << lag;
    EXPECT_NE(Why(r).find("offset in time"), std::string::npos) << Why(r);
    EXPECT_NE(Why(r).find(lag), std::string::npos) << Why(r);
    EXPECT_TRUE(r.angles.fe_deg.empty()) << lag;
  }
  EXPECT_TRUE(ahead_by(10).calibration.usable());

  Recording doubled = rec;
  for (double& x : doubled.ref_fe_deg) x *= 2;
  const PipelineResult d = RunPipeline(doubled);
  EXPECT_FALSE(d.calibration.identifiable);
  EXPECT_NE(Why(d).find("another convention"), std::string::npos) << Why(d);

  Recording columns = rec;
  std::swap(columns.ref_fe_deg, columns.ref_ps_deg);
  const PipelineResult c = RunPipeline(columns);
  EXPECT_FALSE(c.calibration.identifiable);
  EXPECT_NE(Why(c).find("fe_deg and ps_deg that are exchanged"), std::string::npos) << Why(c);
}

// Quaternions behind their own gyro (an on-sensor filter's latency, a logger that stamps the
// streams apart): on the default pick-and-place, 20 ms on both sensors moved j1 by 1.1 deg and
// 50 ms on sensor 2 the axes by about 2 deg (carrying angle 16.2 instead of 11.7 deg), with an
// identifiable verdict. Now the lag is found from each sensor's own gyro and quaternions and they
// are aligned: the answer of the synchronized data. Quaternions ahead of the gyro, likewise;
// synchronized ones are left as they are.
TEST(ScreeningTest, QuaternionsBehindTheirGyroAreAligned) {
  const Recording rec = Simulate(DefaultScenario()).recording;
  const PipelineResult right = RunPipeline(rec);
  ASSERT_TRUE(right.calibration.usable());
  EXPECT_EQ(right.screening.quat_lag_samples[0], 0);
  EXPECT_EQ(right.screening.quat_lag_samples[1], 0);
  // quaternion row k holds the orientation of row k - lag (the first rows repeat row 0)
  auto behind = [&](int lag1, int lag2) {
    Recording out = rec;
    for (size_t k = 0; k < rec.size(); ++k) {
      out.q_E1S1[k] = rec.q_E1S1[std::clamp<long>(static_cast<long>(k) - lag1, 0, rec.size() - 1)];
      out.q_E2S2[k] = rec.q_E2S2[std::clamp<long>(static_cast<long>(k) - lag2, 0, rec.size() - 1)];
    }
    return out;
  };
  for (const auto& [lag1, lag2] : {std::pair{2, 5}, std::pair{0, -3}}) {
    const Recording shifted = behind(lag1, lag2);
    ScreeningParams off;
    off.align_quaternions = false;
    PipelineParams before;
    before.screening = off;
    const PipelineResult was = RunPipeline(shifted, before);
    const PipelineResult r = RunPipeline(shifted);
    ASSERT_TRUE(r.calibration.usable()) << Why(r);
    EXPECT_EQ(r.screening.quat_lag_samples[0], lag1);
    EXPECT_EQ(r.screening.quat_lag_samples[1], lag2);
    const double j1 = AngleBetweenAxes(r.calibration.j1_S1, right.calibration.j1_S1, true),
                 j2 = AngleBetweenAxes(r.calibration.j2_S2, right.calibration.j2_S2, true);
    EXPECT_LT(std::max(j1, j2) * kRadToDeg, 0.05) << lag1 << " " << lag2;
    // (without the alignment: 1 to 2 deg)
    const double w1 = AngleBetweenAxes(was.calibration.j1_S1, right.calibration.j1_S1, true),
                 w2 = AngleBetweenAxes(was.calibration.j2_S2, right.calibration.j2_S2, true);
    EXPECT_GT(std::max(w1, w2) * kRadToDeg, 0.5) << lag1 << " " << lag2;
  }
}

// two clocks not synchronized: sensor 2's samples 20 ms late (two rows at 100 Hz). The answer was
// identifiable with FE / PS errors of 2.2 / 2.4 deg RMS (10 ms: 1.3 / 1.4), at 50 ms refused for
// its axis spread, the reason naming loose mounts. Now refused naming the offset and the option
// that pairs the rows again, which restores the synchronized answer.
TEST(ScreeningTest, SensorsOffsetInTimeAreNamed) {
  for (uint64_t seed : {1, 2}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    const Recording synced = Simulate(sc).recording;
    const PipelineResult right = RunPipeline(synced);
    ASSERT_TRUE(right.calibration.usable()) << Why(right);
    for (long rows : {1, 2, 5}) {
      const Recording late = synced.PairSensor2Later(-rows);  // sensor 2's rows from earlier
      const PipelineResult r = RunPipeline(late);
      EXPECT_FALSE(r.calibration.identifiable) << "seed " << seed << ", " << rows << " rows";
      char option[64];
      std::snprintf(option, sizeof(option), "--sensor2-lag %.3f", rows / 100.0);
      EXPECT_NE(Why(r).find("offset in time"), std::string::npos) << Why(r);
      EXPECT_NE(Why(r).find(option), std::string::npos) << Why(r);
      // paired again: the synchronized answer, on the rows both have
      const PipelineResult fixed = RunPipeline(late.PairSensor2Later(rows));
      ASSERT_TRUE(fixed.calibration.usable()) << Why(fixed);
      EXPECT_LT(
          AngleBetweenAxes(fixed.calibration.j1_S1, right.calibration.j1_S1, true) * kRadToDeg,
          0.2);
      EXPECT_LT(
          AngleBetweenAxes(fixed.calibration.j2_S2, right.calibration.j2_S2, true) * kRadToDeg,
          0.2);
    }
  }
}

// under a 9D-like wandering heading the seed's line fits no lag; with the gyro heading taken out
// first it does, and a one-row offset (25 ms at 40 Hz) is named
TEST(ScreeningTest, SensorsOffsetInTimeAreNamedUnderAWanderingHeading) {
  Scenario sc = Random(66, 40, 1);
  sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
  const Recording late = Simulate(sc).recording.PairSensor2Later(-1);
  const PipelineResult r = RunPipeline(late);
  EXPECT_FALSE(r.calibration.identifiable);
  EXPECT_NE(Why(r).find("--sensor2-lag 0.025"), std::string::npos) << Why(r);
  const PipelineResult fixed = RunPipeline(late.PairSensor2Later(1));
  EXPECT_TRUE(fixed.calibration.usable()) << Why(fixed);
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

// A gyro that clips at its range flattens every peak beyond it (the real pendulum's lowest
// segment at 10.5 rad/s); a smooth signal is not taken for one. Sensor 2's z clipped at 60 % of
// its largest value is found, with its range and runs; the same recordings unclipped, every
// simulated motion and both sensors, are not.
TEST(ScreeningTest, ClippedGyrosAreFound) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Recording rec = Simulate(Random(60, 100, seed)).recording;
    for (int s = 1; s <= 2; ++s)
      EXPECT_TRUE(FindGyroSaturation(s == 1 ? rec.w_S1 : rec.w_S2, s).empty()) << seed;
    double peak = 0;
    for (const Eigen::Vector3d& w : rec.w_S2) peak = std::max(peak, std::abs(w.z()));
    const double range = 0.6 * peak;
    for (Eigen::Vector3d& w : rec.w_S2) w.z() = std::clamp(w.z(), -range, range);
    const std::vector<GyroSaturation> found = FindGyroSaturation(rec.w_S2, 2);
    ASSERT_EQ(found.size(), 1u) << seed;
    EXPECT_EQ(found[0].sensor, 2);
    EXPECT_EQ(found[0].axis, 2);
    EXPECT_DOUBLE_EQ(found[0].range_rad_s, range);
    EXPECT_GE(found[0].runs.size(), 3u);
    EXPECT_TRUE(ScreenRecording(rec).saturation.size() == 1) << seed;
  }
  for (const char* kind : {"pick_and_place", "drinking"}) {
    Scenario sc = DefaultScenario();
    sc.motion.kind = MotionKindFromName(kind);
    sc.motion.duration_s = 300;
    const Recording rec = Simulate(sc).recording;
    EXPECT_TRUE(ScreenRecording(rec).saturation.empty()) << kind;
  }
}

// The orientations fused from a clipped gyro are off after each run until the fusion has pulled
// them back: the stated uncertainty takes that error from the orientations' own correction
// (SaturationErrorRms), so it grows as the true error does. Sensor 2's z clipped at 60 % of its
// largest rate, fused 6d; against the truth.
TEST(ScreeningTest, ClippedRunsRaiseTheStatedUncertaintyAsTheyRaiseTheError) {
  double worst_without = 0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = Random(60, 100, seed);
    sc.sensors.orientation.source = OrientationSource::kFusion6d;
    const Simulation sim = Simulate(sc);
    Recording clipped = sim.recording;
    double peak = 0;
    for (const Eigen::Vector3d& w : clipped.w_S2) peak = std::max(peak, std::abs(w.z()));
    ClipGyroAxis(&clipped.w_S2, 2, 0.6 * peak);
    PipelineParams params;
    params.orientation_source = fusion::Source::k6D;
    const PipelineResult a = RunPipeline(sim.recording, params);
    const PipelineResult b = RunPipeline(clipped, params);
    ASSERT_TRUE(a.calibration.usable()) << seed << ": " << Why(a);
    ASSERT_TRUE(b.calibration.usable()) << seed << ": " << Why(b);
    ASSERT_FALSE(b.screening.saturation.empty()) << seed;
    EXPECT_EQ(a.angle_uncertainty.saturation_deg, 0) << seed;
    EXPECT_GT(b.angle_uncertainty.saturation_deg, 0) << seed;
    const TrialMetrics ma = ComputeMetrics(sim.truth, a), mb = ComputeMetrics(sim.truth, b);
    const double stated_a = std::max(a.angle_uncertainty.fe_deg, a.angle_uncertainty.ps_deg);
    const double stated_b = std::max(b.angle_uncertainty.fe_deg, b.angle_uncertainty.ps_deg);
    const double err_a = std::max(ma.fe_std_deg, ma.ps_std_deg);
    const double err_b = std::max(mb.fe_std_deg, mb.ps_std_deg);
    // (measured: the clean answers' error 0.47 to 0.59 deg at a stated 0.29 to 0.33; clipped,
    // 1.05 to 2.34 deg at a stated 2.11 to 3.45, of which the clipped runs' part 1.76 to 3.34:
    // taken from the forward pass on the clipped rates, it is an upper bound of what the fusion
    // leaves with its backward pass and the lost rates completed; with the forward pass alone
    // the error was 3.25 to 4.67)
    EXPECT_GT(err_b, 1.5 * err_a) << seed;  // the clipped runs' error is still the larger part
    EXPECT_GT(stated_b, 3 * stated_a) << seed;
    EXPECT_GT(err_b / stated_b, 1.0 / 3) << seed;
    EXPECT_LT(err_b / stated_b, 2.5) << seed;
    // without that part the clipped answers' error is 1.3 to 2.0 times the rest of the stated
    const double without =
        std::sqrt(std::pow(stated_b, 2) - std::pow(b.angle_uncertainty.saturation_deg, 2));
    worst_without = std::max(worst_without, err_b / without);
  }
  EXPECT_GT(worst_without, 1.5);
}

}  // namespace
}  // namespace elbowcal
