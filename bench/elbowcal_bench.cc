// Solver speed and scaling. Recordings are generated outside the timed loops
// and cached per size; the machine is noisy: compare ratios from one run (bench/README.md).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "common/rotation.h"
#include "estimator/calibration.h"
#include "estimator/heading_smoother.h"
#include "estimator/heading_tracker.h"
#include "estimator/internal/kernels.h"
#include "estimator/online.h"
#include "estimator/pipeline.h"
#include "fusion/orientation_filter.h"
#include "runner/trial.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

// random motion of all joints with the default sensor errors and 80 deg drift, n samples at 100 Hz
const Simulation& RecordingOf(size_t n) {
  static std::mutex mu;
  static std::map<size_t, Simulation> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = (n - 1) / sc.motion.rate_hz;
  return cache.emplace(n, Simulate(sc)).first->second;
}

// one sample's residual, and with its Jacobian (cos/sin of delta given, as the solver
// supplies them): the pair shows what the Jacobian costs
void BM_Residual(benchmark::State& state) {
  const ConstraintData d = PrepareConstraintData(RecordingOf(1700).recording);
  const Eigen::Vector3d j1 = RecordingOf(1700).truth.j1_S1, j2 = RecordingOf(1700).truth.j2_S2;
  size_t k = 0;
  for (auto _ : state) {
    double e;
    EvaluateSampleCS(d, k, j1, j2, 0.8, 0.6, &e, nullptr);
    benchmark::DoNotOptimize(e);
    if (++k == d.size()) k = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Residual);

void BM_ResidualJacobian(benchmark::State& state) {
  const ConstraintData d = PrepareConstraintData(RecordingOf(1700).recording);
  const Eigen::Vector3d j1 = RecordingOf(1700).truth.j1_S1, j2 = RecordingOf(1700).truth.j2_S2;
  size_t k = 0;
  SampleDerivatives s;
  for (auto _ : state) {
    double e;
    EvaluateSampleCS(d, k, j1, j2, 0.8, 0.6, &e, &s);
    benchmark::DoNotOptimize(s);
    if (++k == d.size()) k = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ResidualJacobian);

// one Gauss-Newton pass: residuals, Jacobian rows and J^T J over all samples (one iteration)
void BM_NormalEquations(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  const ConstraintData d = PrepareConstraintData(RecordingOf(n).recording);
  LinearHeadingParams p;
  p.j1 = SphericalAxis::FromVector(RecordingOf(n).truth.j1_S1);
  p.j2 = SphericalAxis::FromVector(RecordingOf(n).truth.j2_S2);
  p.a_rad_s = 0.01;
  Eigen::Matrix<double, 6, 6> H;
  Eigen::Matrix<double, 6, 1> g;
  for (auto _ : state) benchmark::DoNotOptimize(EvaluateNormalEquations(d, p, &H, &g));
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["ns/sample"] =
      benchmark::Counter(double(state.iterations() * n) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_NormalEquations)->Arg(1700)->Arg(100000);

void Calibration(benchmark::State& state, const char* solver) {
  const size_t n = static_cast<size_t>(state.range(0));
  const Simulation& sim = RecordingOf(n);
  CalibrationParams p;
  p.solver = SolverFromName(solver);
  CalibrationResult r;
  for (auto _ : state) {
    r = Calibrate(sim.recording, p);
    benchmark::DoNotOptimize(r);
  }
  state.counters["iterations"] = r.iterations;
  state.counters["starts"] = r.starts;
  state.counters["axis_err_deg"] = std::max(AngleBetweenAxes(r.j1_S1, sim.truth.j1_S1, true),
                                            AngleBetweenAxes(r.j2_S2, sim.truth.j2_S2, true)) *
                                   kRadToDeg;
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations() * n), benchmark::Counter::kIsRate);
  state.SetComplexityN(static_cast<int64_t>(n));
}

void BM_CalibrateGN(benchmark::State& state) { Calibration(state, "gn"); }
void BM_CalibrateCeres(benchmark::State& state) { Calibration(state, "ceres"); }
BENCHMARK(BM_CalibrateGN)
    ->Arg(500)
    ->Arg(1700)
    ->Arg(5000)
    ->Arg(20000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);
BENCHMARK(BM_CalibrateCeres)
    ->Arg(500)
    ->Arg(1700)
    ->Arg(5000)
    ->Arg(20000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

// the local solvers alone, from the same start (the scan's best) on the same recording
void LocalSolve(benchmark::State& state, bool ceres) {
  const size_t n = static_cast<size_t>(state.range(0));
  const ConstraintData d = PrepareConstraintData(RecordingOf(n).recording);
  const CalibrationParams p;
  const LinearHeadingParams start = GlobalStarts(d, p).front();
  LocalSolution s;
  for (auto _ : state) {
    s = ceres ? SolveCeres(d, start, p) : SolveGaussNewton(d, start, p);
    benchmark::DoNotOptimize(s);
  }
  state.counters["iterations"] = s.iterations;
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations() * n), benchmark::Counter::kIsRate);
}
void BM_LocalSolveGN(benchmark::State& state) { LocalSolve(state, false); }
void BM_LocalSolveCeres(benchmark::State& state) { LocalSolve(state, true); }
BENCHMARK(BM_LocalSolveGN)->Arg(500)->Arg(1700)->Arg(20000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LocalSolveCeres)->Arg(500)->Arg(1700)->Arg(20000)->Unit(benchmark::kMillisecond);

// the start strategy alone, the part of a calibration that does not iterate
void BM_StartScan(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  const ConstraintData d = PrepareConstraintData(RecordingOf(n).recording);
  const CalibrationParams p;
  for (auto _ : state) benchmark::DoNotOptimize(GlobalStarts(d, p));
}
BENCHMARK(BM_StartScan)->Arg(500)->Arg(1700)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_TrackHeading(benchmark::State& state) {
  const size_t n = 60000;  // 10 minutes at 100 Hz
  const Simulation& sim = RecordingOf(n);
  const HeadingTrackerParams p;
  HeadingTrack track;
  for (auto _ : state) {
    track = TrackHeading(sim.recording, sim.truth.j1_S1, sim.truth.j2_S2, 0.0, 0.0, 0.0, p);
    benchmark::DoNotOptimize(track);
  }
  const double duration = sim.recording.duration_s();
  state.counters["windows/s"] = benchmark::Counter(
      double(state.iterations() * track.windows.size()), benchmark::Counter::kIsRate);
  state.counters["realtime_x"] =
      benchmark::Counter(state.iterations() * duration, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrackHeading)->Unit(benchmark::kMillisecond);

// the online calibrator: one Push per iteration over a long recording (refits included);
// range(0) = 1 the default, 0 each window on its own (no axes combined, no heading line carried)
void BM_OnlinePush(benchmark::State& state) {
  const Simulation& sim = RecordingOf(60000);
  const Recording& r = sim.recording;
  OnlineParams p;
  if (state.range(0) == 0) p.axes_memory_s = p.heading_memory_s = 0;
  OnlineCalibrator cal(p);
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal.Push({r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]}));
    if (++k == r.size()) {
      k = 0;
      cal.Reset();
    }
  }
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OnlinePush)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

// the whole pipeline (screening, calibration, heading model, angles) on the real recordings'
// shape: 66 s at 40 Hz of random motion, a slow drift (range(1) = 0) or a wandering heading
// (range(1) = 1, 60 and 120 deg ranges); range(0): 0 the seed's method, 1 auto
const Recording& RealShaped(bool wander) {
  static std::mutex mu;
  static std::map<bool, Simulation> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(wander);
  if (it != cache.end()) return it->second.recording;
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 66;
  sc.motion.rate_hz = 40;
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {.kind = HeadingKind::kRamp, .rate_deg_s = 0.2};
  if (wander) {
    sc.heading.s1 = {.kind = HeadingKind::kWander, .amplitude_deg = 60};
    sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
  }
  return cache.emplace(wander, Simulate(sc)).first->second.recording;
}

// range(0): 0 the seed's method (linear, the gyro heading off), 1 auto with the gyro heading off
// (the heading models alone), 2 the default (auto, the gyro heading auto)
void BM_Pipeline66s40Hz(benchmark::State& state) {
  const Recording& rec = RealShaped(state.range(1) == 1);
  PipelineParams p;
  p.heading_model = state.range(0) == 0 ? HeadingModel::kLinear : HeadingModel::kAuto;
  p.gyro_heading = state.range(0) == 2 ? GyroHeading::kAuto : GyroHeading::kOff;
  bool usable = false, turned = false;
  for (auto _ : state) {
    const PipelineResult r = RunPipeline(rec, p);
    usable = r.calibration.usable();
    turned = !r.gyro_heading_rad.empty();
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(HeadingModelName(p.heading_model) + ", gyro heading " +
                 GyroHeadingName(p.gyro_heading) + (turned ? " (taken out)" : "") +
                 (state.range(1) ? ", wander" : ", drift") + (usable ? "" : ", refused"));
}
BENCHMARK(BM_Pipeline66s40Hz)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond);

// the heading smoother alone (true axes), over recording lengths: cost linear in N
void BM_SmoothHeading(benchmark::State& state) {
  const Simulation& sim = RecordingOf(state.range(0));
  const ConstraintData d = PrepareConstraintData(sim.recording);
  const FixedAxesResidual f = PrepareFixedAxes(d, sim.truth.j1_S1, sim.truth.j2_S2);
  for (auto _ : state) benchmark::DoNotOptimize(SmoothHeading(d, f));
  state.SetComplexityN(state.range(0));
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations() * state.range(0)), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SmoothHeading)
    ->Arg(1700)
    ->Arg(6000)
    ->Arg(20000)
    ->Arg(60000)
    ->Complexity(benchmark::oN)
    ->Unit(benchmark::kMillisecond);

// the orientation filter of fusion/ on one sensor's raw signals: what one Update costs, 6D and 9D,
// causal (the online calibrator's use) and offline with its warm start (calibrate's)
const Simulation& RawRecording() {
  static const Simulation sim = [] {
    Scenario sc = DefaultScenario();
    sc.motion.kind = MotionKind::kRandom;
    sc.motion.duration_s = 60;
    sc.sensors.orientation.source = OrientationSource::kFusion9d;
    return Simulate(sc);
  }();
  return sim;
}

void Fusion(benchmark::State& state, bool nine) {
  const Recording& r = RawRecording().recording;
  for (auto _ : state) {
    fusion::OrientationFilter f(0.01);
    for (size_t k = 0; k < r.size(); ++k) {
      if (nine)
        f.Update(r.w_S1[k], r.acc_S1[k], r.mag_S1[k]);
      else
        f.Update(r.w_S1[k], r.acc_S1[k]);
    }
    benchmark::DoNotOptimize(f.quat9d());
  }
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations() * r.size()), benchmark::Counter::kIsRate);
}
void BM_Fusion6D(benchmark::State& state) { Fusion(state, false); }
void BM_Fusion9D(benchmark::State& state) { Fusion(state, true); }
BENCHMARK(BM_Fusion6D)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fusion9D)->Unit(benchmark::kMillisecond);

void BM_FuseOffline9D(benchmark::State& state) {
  const Recording& r = RawRecording().recording;
  for (auto _ : state)
    benchmark::DoNotOptimize(fusion::FuseOffline(r.w_S1, r.acc_S1, &r.mag_S1, 0.01));
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations() * r.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FuseOffline9D)->Unit(benchmark::kMillisecond);

// 6D offline fusion of a gyro clipped about z at 60 % of its peak: /0 the forward pass alone
// (no runs given), /1 with the runs (backward pass and the lost rate completed, twice)
void BM_FuseOfflineClipped(benchmark::State& state) {
  const Recording& r = RawRecording().recording;
  std::vector<Eigen::Vector3d> w = r.w_S1;
  double peak = 0;
  for (const Eigen::Vector3d& v : w) peak = std::max(peak, std::abs(v.z()));
  std::vector<fusion::ClippedRun> runs = ClipGyroAxis(&w, 2, 0.6 * peak);
  if (state.range(0) == 0) runs.clear();
  for (auto _ : state)
    benchmark::DoNotOptimize(
        fusion::FuseOffline(w, r.acc_S1, nullptr, 0.01, {}, fusion::kWarmStartS, runs));
  state.counters["runs"] = static_cast<double>(runs.size());
  state.counters["samples/s"] =
      benchmark::Counter(double(state.iterations() * r.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FuseOfflineClipped)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Simulate(benchmark::State& state) {
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 17;
  size_t samples = 0;
  for (auto _ : state) {
    const Simulation sim = Simulate(sc);
    samples += sim.recording.size();
    benchmark::DoNotOptimize(sim);
  }
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Simulate)->Unit(benchmark::kMillisecond);

// simulate, calibrate, track, angles, metrics: the default scenario (12 s pick-and-place)
void EndToEnd(benchmark::State& state, const char* heading_model) {
  Scenario sc = DefaultScenario();
  sc.estimator.heading_model = HeadingModelFromName(heading_model);
  double solve_ms = 0, total_ms = 0;
  for (auto _ : state) {
    const TrialOutput t = RunTrial(sc);
    solve_ms += t.metrics.solve_ms;
    total_ms += t.metrics.total_ms;
    benchmark::DoNotOptimize(t);
  }
  state.counters["trials/s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["calibration_share"] = solve_ms / total_ms;
}
// the default (heading_model auto: the seed's calibration, then the heading smoother) and the
// seed's method alone
void BM_EndToEndTrial(benchmark::State& state) { EndToEnd(state, "auto"); }
void BM_EndToEndTrialSeedMethod(benchmark::State& state) { EndToEnd(state, "linear"); }
BENCHMARK(BM_EndToEndTrial)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EndToEndTrialSeedMethod)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace elbowcal

BENCHMARK_MAIN();
