// What real recordings need: a verdict that means the same at any length, rate and time offset;
// every reason the verdict gives; no confident wrong answer on convention mistakes, loose mounts,
// degenerate motion or spikes; heading offsets that wander and jump as they do indoors.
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
#include "estimator/screening.h"
#include "fusion/recording_fusion.h"
#include "runner/trial.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

Scenario Random(double duration_s, double rate_hz, uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.kind = "random";
  sc.motion.duration_s = duration_s;
  sc.motion.rate_hz = rate_hz;
  sc.heading.preset = "";
  sc.heading.s2 = {.kind = "ramp", .rate_deg_s = 0.2};
  return sc;
}

double SvRatio(const CalibrationResult& c) { return c.singular_values[5] / c.singular_values[0]; }

// The verdict's condition number depends on the motion, not on how long or how fast it was
// recorded: the same kind of motion from 3 s to 1 h and 10 Hz to 2 kHz stays identifiable, with
// sigma_min / sigma_max within a factor kSvSpread of each other (measured spread: 2.6).
TEST(VerdictTest, SameAtAnyLengthAndRate) {
  constexpr double kSvSpread = 10.0;
  struct Case {
    double duration_s, rate_hz;
  };
  const Case cases[] = {{3, 2000}, {10, 10}, {20, 100}, {66, 40}, {300, 100}, {3600, 10}};
  double lo = 1, hi = 0;
  for (const Case& c : cases) {
    Scenario sc = Random(c.duration_s, c.rate_hz, 1);
    sc.estimator.heading_model = "linear";
    const TrialOutput t = RunTrial(sc);
    const CalibrationResult& r = t.result.calibration;
    EXPECT_TRUE(r.identifiable) << c.duration_s << " s at " << c.rate_hz << " Hz: " << r.reason;
    EXPECT_LT(t.metrics.axis1_err_deg, 2.0) << c.duration_s << " s at " << c.rate_hz << " Hz";
    lo = std::min(lo, SvRatio(r));
    hi = std::max(hi, SvRatio(r));
  }
  EXPECT_LT(hi / lo, kSvSpread) << "sigma ratio from " << lo << " to " << hi;
}

TEST(VerdictTest, TimeOffsetChangesNothing) {
  const Simulation sim = Simulate(Random(20, 100, 2));
  Recording shifted = sim.recording;
  for (double& t : shifted.t_s) t += 1e5;
  CalibrationParams p;
  const CalibrationResult a = Calibrate(sim.recording, p), b = Calibrate(shifted, p);
  EXPECT_EQ(a.identifiable, b.identifiable);
  EXPECT_NEAR(SvRatio(a), SvRatio(b), 1e-6 * SvRatio(a));
  EXPECT_LT(AngleBetweenAxes(a.j1_S1, b.j1_S1, true), 1e-6);
}

// every reason Diagnose gives, each from data that cause it
std::string ReasonOf(const Scenario& sc) {
  const TrialOutput t = RunTrial(sc);
  EXPECT_FALSE(t.result.calibration.usable());
  return t.result.calibration.reason;
}

TEST(VerdictTest, TooShort) {
  Scenario sc = Random(1.5, 100, 1);
  EXPECT_NE(ReasonOf(sc).find("too short"), std::string::npos);
}

TEST(VerdictTest, ElbowDoesNotMove) {
  // with the elbow still, the best fit is the degenerate j1 || j2 (any hinge rates then fit the
  // shoulder's motion): refused either for the stillness or for the implausible carrying angle
  Scenario sc = Random(20, 100, 1);
  sc.motion.kind = "shoulder_only";
  const std::string reason = ReasonOf(sc);
  EXPECT_TRUE(reason.find("the elbow does not move") != std::string::npos ||
              reason.find("implausible carrying angle: -89") != std::string::npos ||
              reason.find("implausible carrying angle: 89") != std::string::npos)
      << reason;
}

TEST(VerdictTest, OneHingeOnlyIsRefusedWhateverTheShoulderDoes) {
  // flexion alone: the degenerate j1 || j2 fits perfectly (carrying ~90 deg) or PS is not excited;
  // pronation alone likewise
  for (const char* kind : {"fe_only", "fe_shoulder", "ps_only"}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      Scenario sc = Random(20, 100, seed);
      sc.motion.kind = kind;
      sc.estimator.joint = "elbow";  // (auto answers flexion with a moving shoulder as a hinge)
      const std::string reason = ReasonOf(sc);
      const bool named = reason.find("implausible carrying angle") != std::string::npos ||
                         reason.find("only") != std::string::npos ||
                         reason.find("ill-conditioned") != std::string::npos;
      EXPECT_TRUE(named) << kind << " seed " << seed << ": " << reason;
    }
  }
}

TEST(VerdictTest, LooseMountGivesNoConfidentAnswer) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = Random(30, 40, seed);
    sc.mounting.s1.loose_deg = sc.mounting.s2.loose_deg = 20;
    sc.mounting.s1.loose_bandwidth_hz = sc.mounting.s2.loose_bandwidth_hz = 1;
    const TrialOutput t = RunTrial(sc);
    const double err = std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg);
    // either refused, or not wrong by more than the wobble itself
    EXPECT_TRUE(!t.result.calibration.usable() || err < 20)
        << "seed " << seed << ": axes " << err << " deg off, reported usable";
  }
}

TEST(VerdictTest, ImplausibleCarryingAngleNamesTheOption) {
  Scenario sc = Random(20, 100, 1);
  sc.model.carrying_angle_deg = 12;
  const Simulation sim = Simulate(sc);
  PipelineParams p;
  p.calibration.max_abs_carrying_deg = 5;  // a mechanical joint's range
  const PipelineResult r = RunPipeline(sim.recording, p);
  EXPECT_FALSE(r.calibration.identifiable);
  EXPECT_NE(r.calibration.reason.find("--carrying-range"), std::string::npos)
      << r.calibration.reason;
}

TEST(VerdictTest, ConstraintMisfitIsRefused) {
  // sensor 2's orientations from another trial: nothing fits, whatever the axes
  const Simulation a = Simulate(Random(20, 100, 1)), b = Simulate(Random(20, 100, 7));
  Recording mixed = a.recording;
  mixed.w_S2 = b.recording.w_S2;
  mixed.q_E2S2 = b.recording.q_E2S2;
  PipelineParams p;
  p.screening.check_conventions = false;  // the residual check alone
  const PipelineResult r = RunPipeline(mixed, p);
  EXPECT_FALSE(r.calibration.usable());
  EXPECT_FALSE(r.calibration.reason.empty());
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
    EXPECT_NE(r.calibration.reason.find(c.expect), std::string::npos) << r.calibration.reason;
  }
  // and the untouched recording passes, with a mismatch far below the threshold
  const ScreeningResult ok = ScreenRecording(sim.recording);
  EXPECT_TRUE(ok.conventions_ok);
  EXPECT_LT(ok.rate_mismatch[0], 0.5 * ScreeningParams{}.max_rate_mismatch);
  EXPECT_LT(ok.rate_mismatch[1], 0.5 * ScreeningParams{}.max_rate_mismatch);
}

TEST(ScreeningTest, XyzwFromTheSimulatorIsRefused) {
  Scenario sc = DefaultScenario();
  sc.sensors.orientation.quat_order = "xyzw";
  const TrialOutput t = RunTrial(sc);
  EXPECT_FALSE(t.result.calibration.usable());
  EXPECT_NE(t.result.calibration.reason.find("x, y, z, w"), std::string::npos);
}

TEST(ScreeningTest, OneLargeSpikeIsReplacedAndNamed) {
  Scenario sc = DefaultScenario();
  sc.motion.duration_s = 15;
  sc.sensors.artifacts.spike_at_s = 7.3;
  sc.sensors.artifacts.spike_rad_s = 30;
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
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
  ASSERT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
  EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.0);
  EXPECT_LT(t.metrics.fe_rms_deg, 1.0);
  // a sensor at rest that repeats a sample or two is no dropout; clean data have no holds
  EXPECT_TRUE(ScreenRecording(Simulate(DefaultScenario()).recording).held_samples.empty());
}

// samples lost in the time column (a wireless logger's dropped packets)
Scenario WithGaps(double gap_s, uint64_t seed) {
  Scenario sc = Random(60, 100, seed);
  sc.sensors.orientation.source = "fusion6d";  // raw signals in the recording, fused on the sensor
  sc.sensors.artifacts.gaps_per_s = 0.1;
  sc.sensors.artifacts.gap_s = gap_s;
  return sc;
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
    sc.estimator.fusion = "6d";
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << c.gap_s << " s: " << t.result.calibration.reason;
    EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.5) << c.gap_s;
    EXPECT_LT(t.metrics.fe_rms_deg, c.angles_deg) << c.gap_s << " s";
    EXPECT_LT(t.metrics.ps_rms_deg, c.angles_deg) << c.gap_s << " s";
  }
}

// the heading smoother over a gap: its empty blocks carry no information (they gave 0 / 0, and
// the recording was refused as "pronation/supination is not excited (RMS rate 0.00 deg/s)")
TEST(ScreeningTest, SmootherAcrossAGap) {
  Scenario sc = WithGaps(2.0, 3);
  sc.estimator.heading_model = "smoother";
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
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
    sc.sensors.orientation.source = "fusion6d";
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
    ASSERT_TRUE(r.calibration.usable()) << "seed " << seed << ": " << r.calibration.reason;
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
  ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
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
    EXPECT_NE(r.calibration.reason.find("two sensors exchanged"), std::string::npos)
        << r.calibration.reason;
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
    ASSERT_TRUE(right.calibration.usable()) << right.calibration.reason;
    EXPECT_TRUE(std::isnan(ReferenceInRadiansRatio(rec, right.angles))) << "seed " << seed;
    for (std::vector<double>* ref : {&rec.ref_fe_deg, &rec.ref_carrying_deg, &rec.ref_ps_deg})
      for (double& x : *ref) x *= kDegToRad;
    const PipelineResult r = RunPipeline(rec);
    EXPECT_FALSE(r.calibration.identifiable) << "seed " << seed;
    EXPECT_NE(r.calibration.reason.find("look like radians"), std::string::npos)
        << r.calibration.reason;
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
    EXPECT_NE(r.calibration.reason.find("offset in time"), std::string::npos)
        << r.calibration.reason;
    EXPECT_NE(r.calibration.reason.find(lag), std::string::npos) << r.calibration.reason;
    EXPECT_TRUE(r.angles.fe_deg.empty()) << lag;
  }
  EXPECT_TRUE(ahead_by(10).calibration.usable());

  Recording doubled = rec;
  for (double& x : doubled.ref_fe_deg) x *= 2;
  const PipelineResult d = RunPipeline(doubled);
  EXPECT_FALSE(d.calibration.identifiable);
  EXPECT_NE(d.calibration.reason.find("another convention"), std::string::npos)
      << d.calibration.reason;

  Recording columns = rec;
  std::swap(columns.ref_fe_deg, columns.ref_ps_deg);
  const PipelineResult c = RunPipeline(columns);
  EXPECT_FALSE(c.calibration.identifiable);
  EXPECT_NE(c.calibration.reason.find("fe_deg and ps_deg that are exchanged"), std::string::npos)
      << c.calibration.reason;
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
    ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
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
    ASSERT_TRUE(right.calibration.usable()) << right.calibration.reason;
    for (long rows : {1, 2, 5}) {
      const Recording late = synced.PairSensor2Later(-rows);  // sensor 2's rows from earlier
      const PipelineResult r = RunPipeline(late);
      EXPECT_FALSE(r.calibration.identifiable) << "seed " << seed << ", " << rows << " rows";
      char option[64];
      std::snprintf(option, sizeof(option), "--sensor2-lag %.3f", rows / 100.0);
      EXPECT_NE(r.calibration.reason.find("offset in time"), std::string::npos)
          << r.calibration.reason;
      EXPECT_NE(r.calibration.reason.find(option), std::string::npos) << r.calibration.reason;
      // paired again: the synchronized answer, on the rows both have
      const PipelineResult fixed = RunPipeline(late.PairSensor2Later(rows));
      ASSERT_TRUE(fixed.calibration.usable()) << fixed.calibration.reason;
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
  sc.heading.s2 = {.kind = "wander", .amplitude_deg = 120};
  const Recording late = Simulate(sc).recording.PairSensor2Later(-1);
  const PipelineResult r = RunPipeline(late);
  EXPECT_FALSE(r.calibration.identifiable);
  EXPECT_NE(r.calibration.reason.find("--sensor2-lag 0.025"), std::string::npos)
      << r.calibration.reason;
  const PipelineResult fixed = RunPipeline(late.PairSensor2Later(1));
  EXPECT_TRUE(fixed.calibration.usable()) << fixed.calibration.reason;
}

// heading offsets as they are indoors
struct HeadingCase {
  double fe_rms_deg, delta_rms_deg, axis_deg;
};

HeadingCase Median(std::vector<HeadingCase> v) {
  auto med = [&](auto field) {
    std::vector<double> x;
    for (const HeadingCase& c : v) x.push_back(c.*field);
    std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
    return x[x.size() / 2];
  };
  return {
      med(&HeadingCase::fe_rms_deg), med(&HeadingCase::delta_rms_deg), med(&HeadingCase::axis_deg)};
}

// the heading model alone: without the gyros' turn (PipelineParams::gyro_heading), which takes an
// injected heading out before it is modelled (GyroHeadingTest)
HeadingCase RunHeading(Scenario sc) {
  sc.estimator.gyro_heading = "off";
  const TrialOutput t = RunTrial(sc);
  EXPECT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
  return {t.metrics.fe_rms_deg,
          t.metrics.delta_rms_deg,
          std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg)};
}

// 30 s of pick-and-place with two jumps of 30 to 90 deg within 0.3 s on sensor 2's heading
Scenario TwoJumps(uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.duration_s = 30;
  sc.heading.preset = "";
  sc.heading.s2 = {.kind = "jumps", .transition_s = 0.3};
  return sc;
}

TEST(IndoorHeadingTest, TwoSuddenJumps) {
  // two jumps of 30 to 90 deg within 0.3 s in 30 s of pick-and-place (measured over 6 seeds:
  // medians FE RMS 0.4 deg, axes 0.3 deg, delta RMS 1.0 deg; worst delta RMS 1.5 deg)
  std::vector<HeadingCase> v;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    v.push_back(RunHeading(TwoJumps(seed)));
    EXPECT_LE(v.back().delta_rms_deg, 3.0) << "seed " << seed;
  }
  const HeadingCase m = Median(v);
  EXPECT_LE(m.fe_rms_deg, 1.5);
  EXPECT_LE(m.axis_deg, 1.5);
  EXPECT_LE(m.delta_rms_deg, 2.0);
}

// Within a jump the blocks' line fits poorly and the path search passed through the other branch
// of the periodic cost for 0.2 s (seed 10 of the heading_jumps sweep: delta RMS 10.5 deg, FE RMS
// 7.5 deg); at the ends of a fast sinusoid it started on the other branch (heading_period, 10 s,
// seed 3: FE RMS 119 deg, answered). Measured now: delta 1.2 / 1.4 deg, FE 0.9 deg.
TEST(IndoorHeadingTest, NoOtherBranchInAJumpOrAtTheEnds) {
  for (double size_deg : {60.0, 90.0}) {
    Scenario sc = DefaultScenario();
    sc.seed = 10;
    sc.motion.duration_s = 30;
    sc.heading.preset = "";
    sc.heading.s2 = {.kind = "jumps", .transition_s = 0.3, .jump_min_deg = size_deg};
    const HeadingCase c = RunHeading(sc);
    EXPECT_LT(c.delta_rms_deg, 2.5) << size_deg;
    EXPECT_LT(c.fe_rms_deg, 1.0) << size_deg;
  }
  Scenario sc = DefaultScenario();
  sc.seed = 3;
  sc.motion.speed = "slow";
  sc.heading.preset = "";
  sc.heading.s2 = {.kind = "sinusoid", .amplitude_deg = 80, .period_s = 10};
  const HeadingCase c = RunHeading(sc);
  EXPECT_LT(c.delta_rms_deg, 3.0);
  EXPECT_LT(c.fe_rms_deg, 3.0);
}

TEST(IndoorHeadingTest, WanderingHeadingWithinOneAndAHalfOfASlowDrift) {
  std::vector<HeadingCase> wander, drift;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    Scenario sc = Random(66, 40, seed);
    drift.push_back(RunHeading(sc));
    sc.heading.s1 = {.kind = "wander", .amplitude_deg = 60};
    sc.heading.s2 = {.kind = "wander", .amplitude_deg = 120};
    wander.push_back(RunHeading(sc));
  }
  // 1.5x, plus 0.1 deg: both are a few tenths of a degree, where a ratio alone is noise
  // (measured medians: 0.41 vs 0.27 deg)
  const HeadingCase w = Median(wander), d = Median(drift);
  EXPECT_LE(w.fe_rms_deg, 1.5 * d.fe_rms_deg + 0.1) << "drift " << d.fe_rms_deg;
  EXPECT_LE(w.axis_deg, 1.5);
}

TEST(IndoorHeadingTest, CleanDriftIsTheSeedsLine) {
  // the heading model never makes a clean drift worse than the seed's line: it is the line there
  // (the gyro heading off, as the seed)
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Scenario sc = Random(66, 40, seed);
    sc.estimator.gyro_heading = "off";
    const TrialOutput a = RunTrial(sc);
    sc.estimator.heading_model = "linear";
    const TrialOutput l = RunTrial(sc);
    EXPECT_EQ(a.result.heading_model, "linear") << "seed " << seed;
    EXPECT_LE(a.metrics.delta_rms_deg, l.metrics.delta_rms_deg + 1e-9) << "seed " << seed;
  }
}

// The gyro heading under auto is taken out unless the orientations as given fit the seed's line
// better on strong evidence. A clean drift injected into the orientations is the magnetometer's
// kind of error (the gyros do not see it): where the line fits both about equally it is taken
// out, and the line then fits the gyros' bias drift, which carries their noise integrated. That
// costs a little (measured over seeds 1 to 4: delta RMS 0.03-0.13 -> 0.03-0.28 deg, FE RMS
// within 1.34x); where it is taken out the answer stays within these bounds of the seed's.
TEST(IndoorHeadingTest, CleanDriftWithTheGyroHeadingCostsLittle) {
  constexpr double kDeltaExtraDeg = 0.25, kFeRatio = 1.5;
  int taken_out = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Scenario sc = Random(66, 40, seed);
    const TrialOutput a = RunTrial(sc);
    sc.estimator.gyro_heading = "off";
    const TrialOutput off = RunTrial(sc);
    ASSERT_TRUE(a.result.calibration.usable()) << a.result.calibration.reason;
    taken_out += !a.result.gyro_heading_rad.empty();
    EXPECT_LE(a.metrics.delta_rms_deg, off.metrics.delta_rms_deg + kDeltaExtraDeg) << seed;
    EXPECT_LE(a.metrics.fe_rms_deg, kFeRatio * off.metrics.fe_rms_deg) << seed;
  }
  EXPECT_GE(taken_out, 2);  // (3 of 4)
}

TEST(IndoorHeadingTest, LongRecordingIsCalibrated) {
  Scenario sc = Random(600, 100, 1);
  sc.estimator.gyro_heading = "off";  // the smoother's cost on a long recording
  sc.heading.s1 = {.kind = "wander", .amplitude_deg = 60};
  sc.heading.s2 = {.kind = "wander", .amplitude_deg = 120};
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
  EXPECT_EQ(t.result.heading_model, "smoother");
  EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.0);
  EXPECT_LT(t.metrics.fe_rms_deg, 1.5);
}

// A generator that is not the simulator: a mechanical 2-DoF chain (perpendicular hinges, carrying
// angle 0, as the real chain's recordings), analytic orientations, rates from central
// differences at 1e-5 s, 40 Hz, its own noise on the gyros and orientations, and a 9D-like
// relative heading given as a function of time. Reference angles are the chain's own.
// orientation noise: white per sample, std jitter_rad per axis (about the horizontal axes only
// unless jitter_heading); gyro noise: white, std gyro_noise_rad_s per axis
Recording ChainRecording(double duration_s,
                         double (*delta_rad)(double),
                         uint64_t seed,
                         Eigen::Vector3d* j1_S1,
                         Eigen::Vector3d* j2_S2,
                         double jitter_rad = 0.003,
                         bool jitter_heading = false,
                         double gyro_noise_rad_s = 0.005) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Quaterniond q_B1S1 = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  const Eigen::Quaterniond q_B2S2 = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  *j1_S1 = q_B1S1.conjugate() * Eigen::Vector3d::UnitZ();
  *j2_S2 = q_B2S2.conjugate() * Eigen::Vector3d::UnitY();
  auto joints = [](double t, double* fe, double* ps) {
    *fe = 1.2 + 0.8 * std::sin(0.9 * t) + 0.3 * std::sin(2.3 * t + 1);
    *ps = 0.7 * std::sin(0.6 * t + 0.5) + 0.3 * std::sin(1.9 * t);
  };
  auto pose = [&](double t, Eigen::Quaterniond* q1, Eigen::Quaterniond* q2) {
    const Eigen::Quaterniond q_EB1 =
        AxisAngle(0.5 * std::sin(0.4 * t), Eigen::Vector3d(1, 0.3, 0)) *
        AxisAngle(0.3 * std::sin(0.23 * t), Eigen::Vector3d(0, 1, 0.2)) *
        AxisAngle(0.6 * std::sin(0.17 * t), Eigen::Vector3d::UnitZ());
    double fe, ps;
    joints(t, &fe, &ps);
    *q1 = q_EB1 * q_B1S1;
    *q2 = q_EB1 * QuaternionFromEulerZXY({fe, 0.0, ps}) * q_B2S2;
  };
  Recording rec;
  rec.has_reference = true;
  constexpr double kRate = 40, h = 1e-5;
  for (int k = 0; k <= static_cast<int>(duration_s * kRate); ++k) {
    const double t = k / kRate;
    Eigen::Quaterniond q1, q2, a1, a2, b1, b2;
    pose(t, &q1, &q2);
    pose(t - h, &a1, &a2);
    pose(t + h, &b1, &b2);
    auto rate = [](const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
      const Eigen::AngleAxisd aa(a.conjugate() * b);
      return Eigen::Vector3d(aa.axis() * aa.angle() / (2 * h));
    };
    auto jitter = [&](double std_rad) {
      const Eigen::Vector3d v(g(rng), g(rng), jitter_heading ? g(rng) : 0.0);
      return AxisAngle(std_rad * v.norm(), v);
    };
    rec.t_s.push_back(t);
    rec.w_S1.push_back(rate(a1, b1) + gyro_noise_rad_s * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    rec.w_S2.push_back(rate(a2, b2) + gyro_noise_rad_s * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    rec.q_E1S1.push_back(jitter(jitter_rad) * q1);
    rec.q_E2S2.push_back(Rz(-delta_rad(t)) * jitter(jitter_rad) * q2);  // q_E1S2 = Rz(delta) q_E2S2
    double fe, ps;
    joints(t, &fe, &ps);
    rec.ref_fe_deg.push_back(fe * kRadToDeg);
    rec.ref_carrying_deg.push_back(0.0);
    rec.ref_ps_deg.push_back(ps * kRadToDeg);
  }
  return rec;
}

double Rms(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t k = 0; k < a.size(); ++k) s += std::pow(Wrap180(a[k] - b[k]), 2);
  return std::sqrt(s / a.size());
}

// Many gaps in a long recording, fused here: the fusion restarts after each, so delta may step
// there, and the smoother tests a jump at each. On the whole recording each test cost a run over
// all of it (10 min at 100 Hz with 61 jumps: 7 s); now each runs on the blocks within
// jump_test_window_s of its jump, and the answer is the one the whole recording's tests give.
TEST(IndoorHeadingTest, JumpTestsOnWindowsAgreeWithTestsOnTheWholeRecording) {
  // seed 1: the line between the jumps is chosen (q = 0: a window holds the rate at the whole
  // recording's); seed 3: a wandering rate (q = 1e-4)
  for (uint64_t seed : {1, 3}) {
    Scenario sc = Random(240, 50, seed);
    sc.sensors.orientation.source = "fusion6d";
    sc.sensors.artifacts.gaps_per_s = 0.1;
    sc.sensors.artifacts.gap_s = 0.5;
    const Recording rec = Simulate(sc).recording;
    PipelineParams params = PipelineParamsFor(sc);
    params.orientation_source = fusion::Source::k6D;
    // the smoother's jump tests alone: the orientations as fused, the gyros as recorded
    params.gyro_heading = GyroHeading::kOff;
    params.gyro_lowpass = GyroLowpass::kOff;
    const PipelineResult windows = RunPipeline(rec, params);
    params.smoother.jump_test_window_s = 1e6;  // every test on the whole recording
    const PipelineResult whole = RunPipeline(rec, params);
    ASSERT_TRUE(windows.calibration.usable()) << seed << ": " << windows.calibration.reason;
    ASSERT_TRUE(whole.calibration.usable()) << seed << ": " << whole.calibration.reason;
    EXPECT_EQ(windows.smoother.q_rad2_s3, seed == 1 ? 0.0 : 1e-4) << seed;
    EXPECT_GT(windows.smoother.jump_t_rel_s.size(), 10u) << seed;  // 25 and 18
    EXPECT_EQ(windows.smoother.jump_t_rel_s, whole.smoother.jump_t_rel_s) << seed;
    const double j1 = AngleBetweenAxes(windows.calibration.j1_S1, whole.calibration.j1_S1, true),
                 j2 = AngleBetweenAxes(windows.calibration.j2_S2, whole.calibration.j2_S2, true);
    EXPECT_LT(std::max(j1, j2) * kRadToDeg, 0.01) << seed;  // 1e-6 and 2e-4 deg
    EXPECT_LT(Rms(windows.angles.fe_deg, whole.angles.fe_deg), 0.01) << seed;
    EXPECT_LT(Rms(windows.angles.ps_deg, whole.angles.ps_deg), 0.01) << seed;
    EXPECT_LT(Rms(windows.angles.fe_deg, rec.ref_fe_deg), 2.5) << seed;  // 1.9 and 1.2 deg
    EXPECT_LT(Rms(windows.angles.ps_deg, rec.ref_ps_deg), 2.5) << seed;
  }
}

double SmoothStep(double t, double t0, double duration) {
  const double u = std::clamp((t - t0) / duration, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

// the heading model alone on the independent generator: without the gyros' turn
PipelineParams WithoutGyroHeading(HeadingModel model = HeadingModel::kAuto) {
  PipelineParams p;
  p.gyro_heading = GyroHeading::kOff;
  p.heading_model = model;
  return p;
}

TEST(OtherGeneratorTest, MechanicalChainWithNineDimensionalHeading) {
  // a slow drift, and what 9D fusion gave indoors on the real chain: a heading wandering over about
  // 100 deg in the minute at up to about 16 deg/s (0.04 and 0.1 Hz), with a 60 deg jump within 0.25
  // s
  double (*drift)(double) = [](double t) { return 0.004 * t + 0.3; };
  double (*indoor)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1) +
           60 * kDegToRad * SmoothStep(t, 31.0, 0.25);
  };
  Eigen::Vector3d j1, j2;
  auto check = [&](const Recording& rec, const PipelineResult& r, const char* what) {
    EXPECT_TRUE(r.calibration.usable()) << what << ": " << r.calibration.reason;
    if (!r.calibration.usable()) return 1e9;
    EXPECT_LT(AngleBetweenAxes(r.calibration.j1_S1, j1, true) * kRadToDeg, 0.5) << what;
    EXPECT_LT(AngleBetweenAxes(r.calibration.j2_S2, j2, true) * kRadToDeg, 0.5) << what;
    EXPECT_LT(std::abs(r.calibration.carrying_angle_deg), 2.0) << what;
    EXPECT_LT(Rms(r.angles.ps_deg, rec.ref_ps_deg), 3.0) << what;
    return Rms(r.angles.fe_deg, rec.ref_fe_deg);
  };
  const Recording slow = ChainRecording(66, drift, 4, &j1, &j2);
  const double fe_drift = check(slow, RunPipeline(slow), "drift");
  const Recording rec = ChainRecording(66, indoor, 4, &j1, &j2);
  // the heading models alone (the seed's line: FE 34 deg); measured: FE RMS 0.14 deg with the
  // drift, 1.6 deg with the indoor heading: delta is 1.1 deg RMS off, most of it in the jump's
  // 0.25 s and at the ends, and its error at the first sample (the smoother's edge) becomes a
  // constant FE offset of 1.2 deg through the zero point of eqs. (14), (15)
  const PipelineResult line = RunPipeline(rec, WithoutGyroHeading(HeadingModel::kLinear));
  const double fe_line = line.angles.fe_deg.empty() ? 1e9 : Rms(line.angles.fe_deg, rec.ref_fe_deg);
  const double fe_model = check(rec, RunPipeline(rec, WithoutGyroHeading()), "without the turn");
  EXPECT_LT(fe_drift, 1.0);
  EXPECT_LT(fe_model, 2.5);
  EXPECT_LT(fe_model, fe_line / 2) << "the seed's line: " << fe_line;
  // by default the heading the orientations turn by without the gyros is taken out first: what
  // is left is the gyros' noise integrated (0.5 deg over the minute), and the wander and the
  // jump are gone (measured: FE RMS 0.27 deg against the drift's 0.14: within 1.5x plus 0.1 deg,
  // as IndoorHeadingTest.WanderingHeadingWithinOneAndAHalfOfASlowDrift asks; over five mountings
  // the ratio is 1.2 to 4.6, median 2.0, README known limits)
  const PipelineResult turned = RunPipeline(rec);
  EXPECT_FALSE(turned.gyro_heading_rad.empty());
  EXPECT_LT(check(rec, turned, "with the turn"), 1.5 * fe_drift + 0.1) << "drift " << fe_drift;
}

// Without noise the independent generator's wandering heading is answered exactly. It was not:
// the axes and delta(t) were refined in turns (axes with delta fixed, then delta), and each round
// moved the axes by about a third of their remaining error, as a change of the axes is partly
// taken up by delta: 0.13 / 0.08 deg after the two rounds, FE RMS 0.55 deg, where the smoother
// with the true axes is exact to 0.002 deg. A joint Gauss-Newton step (RefineJointly) ends there.
TEST(OtherGeneratorTest, NoiseFreeWanderingHeadingIsExact) {
  double (*wander)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1);
  };
  Eigen::Vector3d j1, j2;
  const Recording rec = ChainRecording(66, wander, 1, &j1, &j2, 0.0, false, 0.0);
  const PipelineResult r = RunPipeline(rec, WithoutGyroHeading());
  ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
  EXPECT_EQ(r.heading_model, "smoother");
  EXPECT_LT(AngleBetweenAxes(r.calibration.j1_S1, j1, true) * kRadToDeg, 0.01);
  EXPECT_LT(AngleBetweenAxes(r.calibration.j2_S2, j2, true) * kRadToDeg, 0.01);
  EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 0.05);
  EXPECT_LT(Rms(r.angles.ps_deg, rec.ref_ps_deg), 0.05);
}

// The joint step from axes 1 deg off, on noisy data: the axes of the joint optimum, which the
// alternation of RefineAxes and SmoothHeading only approaches (measured on five mountings: 0.02
// to 0.07 deg, against 0.11 to 0.26 after the two alternations)
TEST(OtherGeneratorTest, JointRefinementReachesTheAxesOfTheData) {
  double (*wander)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1);
  };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(66, wander, seed, &j1, &j2);
    const ConstraintData d = PrepareConstraintData(rec);
    // a start 1 deg off in both axes, delta(t) the truth's plus 1 deg
    Eigen::Vector3d a = AxisAngle(kDegToRad, j1.unitOrthogonal()) * j1;
    Eigen::Vector3d b = AxisAngle(kDegToRad, j2.unitOrthogonal()) * j2;
    std::vector<double> delta(rec.size());
    for (size_t k = 0; k < rec.size(); ++k) delta[k] = wander(rec.t_s[k]) + kDegToRad;
    bool converged = false;
    RefineJointly(d, {}, 1e-3, {}, 0.01, 10, &a, &b, &delta, &converged);
    EXPECT_TRUE(converged) << seed;
    EXPECT_LT(AngleBetweenAxes(a, j1, true) * kRadToDeg, 0.15) << seed;
    EXPECT_LT(AngleBetweenAxes(b, j2, true) * kRadToDeg, 0.15) << seed;
    double e2 = 0;
    for (size_t k = 0; k < rec.size(); ++k)
      e2 += std::pow(WrapPi(delta[k] - wander(rec.t_s[k])), 2);
    EXPECT_LT(std::sqrt(e2 / rec.size()) * kRadToDeg, 0.7) << seed;
  }
}

// the independent generator's pure drift with white 0.5 deg orientation noise: the
// convention check compared 0.1 s intervals, where the noise of the slow upper arm made gyro and
// orientations "disagree" (mismatch 0.7, refused as a convention mistake); over longer intervals
// they agree. auto keeps the seed's line there (measured axis errors 0.03 to 0.09 deg)
TEST(OtherGeneratorTest, WhiteOrientationNoiseIsNoConventionMistake) {
  double (*drift)(double) = [](double t) { return 0.004 * t + 0.3; };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(66, drift, seed, &j1, &j2, 0.5 * kDegToRad, true);
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.screening.conventions_ok) << r.screening.reason;
    ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
    PipelineParams seed_method;
    seed_method.heading_model = HeadingModel::kLinear;
    const PipelineResult l = RunPipeline(rec, seed_method);
    auto worst = [&](const PipelineResult& x) {
      return std::max(AngleBetweenAxes(x.calibration.j1_S1, j1, true),
                      AngleBetweenAxes(x.calibration.j2_S2, j2, true)) *
             kRadToDeg;
    };
    EXPECT_LT(worst(r), 0.3) << "seed " << seed;
    EXPECT_LE(worst(r), worst(l) + 0.02) << "seed " << seed;
    // and the same noisy orientations stored x, y, z, w are still named as such
    Recording xyzw = rec;
    for (Eigen::Quaterniond& q : xyzw.q_E1S1) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
    for (Eigen::Quaterniond& q : xyzw.q_E2S2) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
    const ScreeningResult bad = ScreenRecording(xyzw);
    EXPECT_FALSE(bad.conventions_ok) << "seed " << seed;
    EXPECT_NE(bad.reason.find("x, y, z, w"), std::string::npos) << bad.reason;
  }
}

// the held-out cases on the independent generator, with white 0.5 deg orientation noise
// (the screening refused them as a convention mistake) and without: two jumps of +50 and -80 deg
// within 0.3 s in 30 s (measured: FE 0.32 to 0.44 deg with the gyro heading taken out, delta RMS
// 0.72 to 0.76 deg, which is the orientations' own heading noise; the heading models alone: delta
// 1.3 deg, FE 1.5 deg; axes < 0.15 deg either way); a wandering heading, seeds 1 and 3 (FE RMS 4.7
// and 5.1 deg while the axis rounds kept the first fit's q, chosen on a window's worse axes; 1.9
// and 2.2 deg with the heading models alone, most of it the zero point's offset)
TEST(OtherGeneratorTest, HeldOutCasesWithNoisyOrientations) {
  double (*jumps)(double) = [](double t) {
    return 0.004 * t + 0.3 + 50 * kDegToRad * SmoothStep(t, 9, 0.3) -
           80 * kDegToRad * SmoothStep(t, 21, 0.3);
  };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(30, jumps, seed, &j1, &j2, 0.5 * kDegToRad, true);
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
    EXPECT_LT(std::max(AngleBetweenAxes(r.calibration.j1_S1, j1, true),
                       AngleBetweenAxes(r.calibration.j2_S2, j2, true)) *
                  kRadToDeg,
              0.5)
        << "seed " << seed;
    double e2 = 0;
    for (size_t k = 0; k < rec.size(); ++k)
      e2 += std::pow(Wrap180((r.heading.delta_rad[k] - jumps(rec.t_s[k])) * kRadToDeg), 2);
    EXPECT_LT(std::sqrt(e2 / rec.size()), 2.0) << "seed " << seed;
    EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 2.0) << "seed " << seed;
  }
  double (*wander)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1);
  };
  for (uint64_t seed : {1, 3}) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(66, wander, seed, &j1, &j2);
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
    EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 3.0) << "seed " << seed;
  }
}

// a 9D filter's heading can jump within a sample (the magnetic lab at 8x, seed 2: 90 deg between
// two samples). The blocks' lines cannot step: the fit overshot beyond both levels for a block
// (delta 123 deg off, FE RMS 5.6 deg). Here: an instant 90 deg step inside a block, on the
// independent generator (measured: FE RMS 0.20 deg, worst delta error 1.8 deg; without the step
// 3.4 deg and 104 deg)
TEST(OtherGeneratorTest, HeadingStepWithinOneSample) {
  double (*step)(double) = [](double t) { return 0.004 * t + 0.3 + (t > 20.03 ? kPi / 2 : 0.0); };
  Eigen::Vector3d j1, j2;
  const Recording rec = ChainRecording(40, step, 5, &j1, &j2);
  const PipelineResult r = RunPipeline(rec);
  ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
  EXPECT_LT(AngleBetweenAxes(r.calibration.j1_S1, j1, true) * kRadToDeg, 1.0);
  EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 0.5);
  double worst = 0;
  for (size_t k = 0; k < rec.size(); ++k)
    worst =
        std::max(worst, std::abs(Wrap180((r.heading.delta_rad[k] - step(rec.t_s[k])) * kRadToDeg)));
  EXPECT_LT(worst, 10.0) << "the heading's worst error";
}

// The heading the orientations turn by without their gyros (UnexplainedHeading) is the heading
// injected into them: exactly without noise; with white orientation noise about the vertical the
// error does not accumulate (each sample's noise enters two steps, with opposite signs); across
// a time gap no turn is counted
TEST(GyroHeadingTest, UnexplainedHeadingIsTheInjectedTurn) {
  double (*indoor)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1) +
           60 * kDegToRad * SmoothStep(t, 31.0, 0.25);
  };
  Eigen::Vector3d j1, j2;
  const double gap_s = 1.5 / 40;
  // (ChainRecording turns sensor 2 by -delta: eps2 = -(delta(t) - delta(0)), eps1 = 0)
  auto worst_error = [&](const Recording& rec, size_t from, size_t to) {
    const std::vector<double> e1 = UnexplainedHeading(rec.t_s, rec.w_S1, rec.q_E1S1, gap_s);
    const std::vector<double> e2 = UnexplainedHeading(rec.t_s, rec.w_S2, rec.q_E2S2, gap_s);
    double worst = 0;
    for (size_t k = from; k < to; ++k)
      worst =
          std::max(worst, std::abs(e1[k] - e2[k] - indoor(rec.t_s[k]) + indoor(rec.t_s.front())));
    return worst * kRadToDeg;
  };
  const Recording exact = ChainRecording(66, indoor, 1, &j1, &j2, 0.0, false, 0.0);
  // (measured 0.018 deg over the 66 s: the rates' curvature between samples at 40 Hz; 0.027 deg
  // without the coning term of the gyro's step)
  EXPECT_LT(worst_error(exact, 0, exact.size()), 0.05);
  // 0.5 deg white noise about every axis: the error of each sample is its own noise and the first
  // sample's, whether early or late in the recording
  const Recording noisy = ChainRecording(66, indoor, 1, &j1, &j2, 0.5 * kDegToRad, true, 0.0);
  const size_t n = noisy.size();
  EXPECT_LT(worst_error(noisy, n - n / 10, n), 4.0);
  EXPECT_LT(worst_error(noisy, n - n / 10, n), 2 * worst_error(noisy, 0, n / 10) + 0.5);
  // 0.5 s lost during the jump: the turn over the gap is not known, and counted as none
  std::vector<size_t> kept;
  for (size_t k = 0; k < exact.size(); ++k)
    if (exact.t_s[k] < 31.0 || exact.t_s[k] > 31.5) kept.push_back(k);
  const Recording gapped = exact.Select(kept);
  const std::vector<double> e2 = UnexplainedHeading(gapped.t_s, gapped.w_S2, gapped.q_E2S2, gap_s);
  const size_t after =
      std::find_if(gapped.t_s.begin(), gapped.t_s.end(), [](double t) { return t > 31.5; }) -
      gapped.t_s.begin();
  EXPECT_EQ(e2[after], e2[after - 1]);
  EXPECT_LT(worst_error(gapped, 0, after), 0.05);
}

// By default the turn is taken out unless the seed's line fits worse then: a 9D-like heading
// injected into the orientations (the simulator's gyros do not see it) is gone before the heading
// model, which fits the gyros' bias drift that is left. The targets, on the simulator:
// two jumps of 30 to 90 deg within 0.3 s in 30 s (medians delta RMS <= 2 deg, FE <= 1.5 deg,
// axes <= 1.5 deg) and a wandering heading within 1.5x of a slow drift (measured medians: jumps
// delta 0.3 deg, FE 0.3 deg; wander FE 0.35 deg against 0.27 deg with the drift)
TEST(GyroHeadingTest, JumpsAndWanderAreTakenOut) {
  auto run = [](const Scenario& sc, bool turned) {
    const TrialOutput t = RunTrial(sc);
    EXPECT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
    EXPECT_EQ(!t.result.gyro_heading_rad.empty(), turned) << "seed " << sc.seed;
    return HeadingCase{t.metrics.fe_rms_deg,
                       t.metrics.delta_rms_deg,
                       std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg)};
  };
  std::vector<HeadingCase> jumps, wander, drift;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    jumps.push_back(run(TwoJumps(seed), true));
    Scenario r = Random(66, 40, seed);
    r.estimator.gyro_heading = "off";  // the reference: the seed's line on the clean drift
    drift.push_back(run(r, false));
    r.estimator.gyro_heading = "auto";
    r.heading.s1 = {.kind = "wander", .amplitude_deg = 60};
    r.heading.s2 = {.kind = "wander", .amplitude_deg = 120};
    wander.push_back(run(r, true));
  }
  const HeadingCase j = Median(jumps), w = Median(wander), d = Median(drift);
  EXPECT_LE(j.delta_rms_deg, 1.0);
  EXPECT_LE(j.fe_rms_deg, 1.0);
  EXPECT_LE(j.axis_deg, 0.5);
  EXPECT_LE(w.fe_rms_deg, 1.5 * d.fe_rms_deg) << "drift " << d.fe_rms_deg;
  EXPECT_LE(w.axis_deg, 0.5);
}

// What is reported is delta(t) of the orientations as given: the turn plus the model's, and the
// result's line is the least-squares line through it; forced on, a clean drift is still answered
// (the line then fits the gyros' bias drift), off leaves the orientations as they are
TEST(GyroHeadingTest, ReportedHeadingIsOfTheGivenOrientations) {
  Scenario sc = Random(66, 40, 2);
  sc.heading.s2 = {.kind = "wander", .amplitude_deg = 120};
  const Simulation sim = Simulate(sc);
  PipelineParams on;
  on.gyro_heading = GyroHeading::kOn;
  const PipelineResult r = RunPipeline(sim.recording, on);
  ASSERT_TRUE(r.calibration.usable()) << r.calibration.reason;
  ASSERT_EQ(r.gyro_heading_rad.size(), sim.recording.size());
  double e2 = 0, st = 0, sd = 0, stt = 0, std_ = 0;
  const size_t n = sim.recording.size();
  const double t0 = r.calibration.t_ref_s;
  for (size_t k = 0; k < n; ++k) {
    const double t = sim.recording.t_s[k] - t0, delta = r.heading.delta_rad[k];
    e2 += std::pow(Wrap180(delta * kRadToDeg - sim.truth.delta_deg[k]), 2);
    st += t, sd += delta, stt += t * t, std_ += t * delta;
  }
  EXPECT_LT(std::sqrt(e2 / n), 1.0);  // against 120 deg of wander
  const double a = (n * std_ - st * sd) / (n * stt - st * st);
  EXPECT_NEAR(r.calibration.a_rad_s, a, 1e-9);
  EXPECT_NEAR(WrapPi(r.calibration.b_rad - (sd - a * st) / n), 0.0, 1e-9);

  Scenario clean = Random(66, 40, 2);
  const Simulation c = Simulate(clean);
  const PipelineResult forced = RunPipeline(c.recording, on);
  ASSERT_TRUE(forced.calibration.usable()) << forced.calibration.reason;
  EXPECT_FALSE(forced.gyro_heading_rad.empty());
  PipelineParams off;
  off.gyro_heading = GyroHeading::kOff;
  EXPECT_TRUE(RunPipeline(sim.recording, off).gyro_heading_rad.empty());
}

// the soft-tissue simulation is consistent: its gyro integrates to its orientations
TEST(SoftTissueTest, GyroIntegratesToTheWobblingOrientation) {
  Scenario sc = Random(5, 1000, 1);
  sc.mounting.s2.soft_tissue_deg = 8;
  sc.mounting.s2.loose_deg = 2;
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  Eigen::Quaterniond q = t.q_ES2.front();
  for (size_t k = 0; k + 1 < t.t_s.size(); ++k) {
    const Eigen::Vector3d w = 0.5 * (t.w_S2[k] + t.w_S2[k + 1]);
    const double dt = t.t_s[k + 1] - t.t_s[k];
    q = (q * AxisAngle(w.norm() * dt, w)).normalized();
  }
  EXPECT_LT(AngleBetween(q, t.q_ES2.back()) * kRadToDeg, 0.05);
  // and it does wobble: the sensor's orientation differs from the rigid mount's
  Scenario rigid = sc;
  rigid.mounting.s2.soft_tissue_deg = rigid.mounting.s2.loose_deg = 0;
  const Simulation r = Simulate(rigid);
  double worst = 0;
  for (size_t k = 0; k < t.t_s.size(); ++k)
    worst = std::max(worst, AngleBetween(t.q_ES2[k], r.truth.q_ES2[k]) * kRadToDeg);
  EXPECT_GT(worst, 2.0);
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

// With the gyro heading left in, a heading model that cannot follow the turns the orientations
// make without their gyros is refused, naming them: the seed's line under a 40 deg wandering
// heading (before: answered with delta 9 deg RMS off, the residual check and the axis spread
// passed). The smoother follows the same wander and is answered.
TEST(GyroHeadingTest, AModelThatMissesTheTurnsIsRefused) {
  for (uint64_t seed : {1, 2}) {
    Scenario sc = Random(66, 40, seed);
    sc.heading.s2 = {.kind = "wander", .amplitude_deg = 40};
    sc.estimator.gyro_heading = "off";
    sc.estimator.heading_model = "linear";
    const TrialOutput line = RunTrial(sc);
    EXPECT_FALSE(line.result.calibration.usable()) << seed;
    EXPECT_EQ(line.result.calibration.refusal, Refusal::kHeadingNotFollowed)
        << seed << ": " << line.result.calibration.reason;
    EXPECT_GT(line.result.calibration.heading_missed_deg, 5.0) << seed;
    EXPECT_NE(line.result.calibration.reason.find("--gyro-heading on"), std::string::npos);
    sc.estimator.heading_model = "auto";
    const TrialOutput smoother = RunTrial(sc);
    EXPECT_TRUE(smoother.result.calibration.usable()) << smoother.result.calibration.reason;
  }
}

}  // namespace
}  // namespace elbowcal
