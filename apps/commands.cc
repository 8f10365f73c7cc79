#include "apps/commands.h"

#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <numeric>

#include "common/recording.h"
#include "common/rotation.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

struct SimulateOptions {
  std::string scenario;
  int64_t seed = -1;
  std::string out;
  std::string truth;
} g_simulate;

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / v.size());
}

std::pair<double, double> MinMax(const std::vector<double>& v) {
  auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return {*lo, *hi};
}

Scenario ScenarioFromFlags(const std::string& file, int64_t seed) {
  Scenario sc = file.empty() ? DefaultScenario() : LoadScenario(file);
  if (seed >= 0) sc.seed = static_cast<uint64_t>(seed);
  return sc;
}

int RunSimulate() {
  const SimulateOptions& o = g_simulate;
  const Scenario sc = ScenarioFromFlags(o.scenario, o.seed);
  const Simulation sim = Simulate(sc);
  WriteRecordingCsv(sim.recording, o.out);
  WriteFileAtomically(o.truth, TruthToJson(sim.truth, sc));

  const Truth& t = sim.truth;
  const auto [fe_lo, fe_hi] = MinMax(t.fe_deg);
  const auto [ps_lo, ps_hi] = MinMax(t.ps_deg);
  const auto [dl_lo, dl_hi] = MinMax(t.delta_deg);
  fmt::print("scenario      {} (seed {})\n", sc.name, sc.seed);
  fmt::print("motion        {} {}, {:.1f} s at {:.0f} Hz, {} samples\n", sc.motion.kind,
             sc.motion.speed, sim.recording.duration_s(), sim.recording.rate_hz(),
             sim.recording.size());
  fmt::print("truth j1_S1   [{:+.4f} {:+.4f} {:+.4f}]\n", t.j1_S1.x(), t.j1_S1.y(), t.j1_S1.z());
  fmt::print("truth j2_S2   [{:+.4f} {:+.4f} {:+.4f}]\n", t.j2_S2.x(), t.j2_S2.y(), t.j2_S2.z());
  fmt::print("carrying      {:.1f} deg\n", t.carrying_angle_deg);
  fmt::print("FE range      {:.1f} .. {:.1f} deg\n", fe_lo, fe_hi);
  fmt::print("PS range      {:.1f} .. {:.1f} deg\n", ps_lo, ps_hi);
  fmt::print("delta         {:.1f} .. {:.1f} deg (delta1 - delta2)\n", dl_lo, dl_hi);
  std::vector<double> w1, w2;
  for (size_t k = 0; k < t.w_S1.size(); ++k) {
    w1.push_back(t.w_S1[k].norm());
    w2.push_back(t.w_S2[k].norm());
  }
  fmt::print("|w| RMS       S1 {:.1f} deg/s, S2 {:.1f} deg/s\n", Rms(w1) * kRadToDeg,
             Rms(w2) * kRadToDeg);
  fmt::print("wrote         {} and {}\n", o.out, o.truth);
  return 0;
}

}  // namespace

void RegisterCommands(CLI::App& app) {
  CLI::App* sim = app.add_subcommand("simulate", "simulate a scenario: recording CSV and truth JSON");
  sim->add_option("--scenario", g_simulate.scenario, "scenario YAML (default: built-in default)")
      ->check(CLI::ExistingFile);
  sim->add_option("--seed", g_simulate.seed, "overrides the scenario's seed");
  sim->add_option("--out", g_simulate.out, "recording CSV to write")->required();
  sim->add_option("--truth", g_simulate.truth, "truth JSON to write")->required();
}

int RunSelectedCommand(CLI::App& app) {
  try {
    if (app.got_subcommand("simulate")) return RunSimulate();
  } catch (const std::exception& e) {
    std::cerr << "elbowcal: error: " << e.what() << "\n";
    return 2;
  }
  return 1;
}

}  // namespace elbowcal
