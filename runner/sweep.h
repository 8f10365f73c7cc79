// Sweeps: a base scenario, keys to vary (lists or ranges of any scenario key), a number of Monte
// Carlo seeds; trials are the Cartesian product, numbered in a fixed order, so that shards
// (--shard K/N: every N-th trial from the K-th, K counted from 0) merge into the unsharded run.
//
// A sweep file (YAML):
//   name: heading_amplitude
//   base: default.yaml            # scenario file relative to this one; absent: built-in default
//   set: {motion: {kind: drinking}}   # overrides for every trial (nested or dotted keys)
//   vary:
//     heading.s2.amplitude_deg: [0, 40, 80]          # a list
//     motion.duration_s: {from: 3, to: 30, step: 3}  # a range, both ends included
//   seeds: 10                     # seeds 1..10, or a list [4, 7]
//   table1: true                  # summary prints the seed's Table 1 beside ours
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "runner/metrics.h"
#include "sim/scenario.h"

namespace elbowcal {

struct SweepAxis {
  std::string key;                  // dotted scenario key
  std::vector<YAML::Node> values;   // scalar values
  std::vector<std::string> labels;  // the values as written in trials.csv
};

struct Sweep {
  std::string file;
  std::string name;
  YAML::Node base;  // base scenario tree with `set` applied
  std::vector<SweepAxis> axes;
  std::vector<uint64_t> seeds;
  bool table1 = false;

  size_t num_trials() const;
  // the value index along each axis, and the seed, of trial i (axes vary slowest first, seeds
  // fastest)
  std::vector<size_t> Combination(size_t trial) const;
  uint64_t SeedOf(size_t trial) const;
  Scenario ScenarioOf(size_t trial) const;
  // a canonical text of the sweep, to recognise the same sweep when resuming or merging
  std::string Fingerprint() const;
};

// Throws ConfigError naming the file and key; every trial's scenario is validated up front.
Sweep LoadSweep(const std::string& path);

struct TrialRow {
  size_t trial = 0;
  uint64_t seed = 0;
  std::vector<std::string> labels;  // per axis
  std::vector<std::pair<std::string, double>> metrics;
  double total_ms = 0;
};

struct SweepOptions {
  std::string out_dir;
  int jobs = 0;            // 0: all cores
  size_t shard_index = 0;  // K of --shard K/N
  size_t shard_count = 1;  // N
  size_t save_first = 0;   // keep recording, truth, result and angles of the first trials
  bool progress = true;
};

// Runs (or resumes) the sweep into options.out_dir: trials.csv, summary.md, summary.json.
// Returns the rows of this shard, sorted by trial.
std::vector<TrialRow> RunSweep(const Sweep& sweep, const SweepOptions& options);

// Joins shard directories into out_dir; throws when they hold different sweeps or overlap.
std::vector<TrialRow> MergeSweeps(const std::vector<std::string>& dirs, const std::string& out_dir);

// Writes summary.md and summary.json of the rows (grouped by the varied keys).
void WriteSummaries(const Sweep& sweep, const std::vector<TrialRow>& rows, const std::string& dir);
std::string SummaryMarkdown(const Sweep& sweep, const std::vector<TrialRow>& rows);

}  // namespace elbowcal
