#include "runner/sweep.h"

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "runner/gates.h"
#include "runner/internal/parallel.h"
#include "test_paths.h"

namespace elbowcal {
namespace {

// every index exactly once on several threads; the first exception comes back and stops the
// remaining indices
TEST(ParallelForTest, RunsEveryIndexOnceAndRethrows) {
  std::vector<std::atomic<int>> count(1000);
  ParallelFor(count.size(), 4, [&](size_t i) { ++count[i]; });
  for (const std::atomic<int>& c : count) EXPECT_EQ(c.load(), 1);
  // after a throw no index is started: on one thread exactly the eleven up to the throwing one
  // (on more, how many the others start before the throw is seen depends on scheduling: this
  // asserted fewer than all 100000 on two threads, and failed when the thrower was descheduled)
  for (int jobs : {1, 2}) {
    std::atomic<int> started{0};
    EXPECT_THROW(ParallelFor(100000,
                             jobs,
                             [&](size_t i) {
                               ++started;
                               if (i == 10) throw std::runtime_error("trial 10");
                             }),
                 std::runtime_error);
    if (jobs == 1) {
      EXPECT_EQ(started.load(), 11);
    }
  }
  ParallelFor(0, 2, [](size_t) { FAIL() << "no index to run"; });
}
namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p = TempPath("sweep_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string WriteSweep(const fs::path& dir, const std::string& body) {
  const fs::path f = dir / "sweep.in.yaml";
  std::ofstream(f) << body;
  return f.string();
}

const char* kSmallSweep = R"(
name: small
set: {motion: {kind: random, duration_s: 4}}
vary:
  model.carrying_angle_deg: [5, 15]
  motion.speed: [slow, fast]
seeds: 2
)";

// trials.csv without the timing columns (solve_ms, total_ms), which differ from run to run
std::string WithoutTimings(const fs::path& dir) {
  std::ifstream in(dir / "trials.csv");
  std::string line, out;
  std::vector<size_t> drop;
  bool header = true;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (header) {
      for (size_t i = 0; i < f.size(); ++i)
        if (f[i] == "solve_ms" || f[i] == "total_ms") drop.push_back(i);
      header = false;
    }
    for (size_t i = 0; i < f.size(); ++i)
      if (std::find(drop.begin(), drop.end(), i) == drop.end()) out += f[i] + ",";
    out += "\n";
  }
  return out;
}

TEST(SweepTest, CartesianProductInFixedOrder) {
  const fs::path d = TempDir("product");
  const Sweep s = LoadSweep(WriteSweep(d, kSmallSweep));
  EXPECT_EQ(s.num_trials(), 8u);
  // seeds vary fastest, then the last axis
  EXPECT_EQ(s.SeedOf(0), 1u);
  EXPECT_EQ(s.SeedOf(1), 2u);
  EXPECT_EQ(s.Combination(2), (std::vector<size_t>{0, 1}));
  EXPECT_EQ(s.Combination(4), (std::vector<size_t>{1, 0}));
  EXPECT_EQ(s.ScenarioOf(5).model.carrying_angle_deg, 15);
  EXPECT_EQ(s.ScenarioOf(5).motion.speed, MotionSpeed::kSlow);
  EXPECT_EQ(s.ScenarioOf(5).seed, 2u);
  EXPECT_EQ(s.ScenarioOf(5).motion.kind, MotionKind::kRandom);
}

TEST(SweepTest, RangesExpandInclusively) {
  const fs::path d = TempDir("range");
  const Sweep s =
      LoadSweep(WriteSweep(d, "vary: {motion.duration_s: {from: 4, to: 10, step: 2}}\n"));
  ASSERT_EQ(s.axes.size(), 1u);
  EXPECT_EQ(s.axes[0].values.size(), 4u);
  EXPECT_EQ(s.ScenarioOf(3).motion.duration_s, 10);
}

TEST(SweepTest, ResultsDoNotDependOnJobs) {
  const fs::path d = TempDir("jobs");
  const Sweep s = LoadSweep(WriteSweep(d, kSmallSweep));
  SweepOptions o;
  o.progress = false;
  o.out_dir = (d / "one").string();
  o.jobs = 1;
  RunSweep(s, o);
  o.out_dir = (d / "two").string();
  o.jobs = 2;
  RunSweep(s, o);
  EXPECT_EQ(WithoutTimings(d / "one"), WithoutTimings(d / "two"));
  EXPECT_TRUE(fs::exists(d / "one" / "summary.md"));
  EXPECT_TRUE(fs::exists(d / "one" / "summary.json"));
}

TEST(SweepTest, MergedShardsEqualTheUnshardedRun) {
  const fs::path d = TempDir("shards");
  const Sweep s = LoadSweep(WriteSweep(d, kSmallSweep));
  SweepOptions o;
  o.progress = false;
  o.out_dir = (d / "all").string();
  RunSweep(s, o);
  std::vector<std::string> shards;
  for (size_t k = 0; k < 3; ++k) {
    o.out_dir = (d / ("shard" + std::to_string(k))).string();
    o.shard_index = k;
    o.shard_count = 3;
    const std::vector<TrialRow> rows = RunSweep(s, o);
    for (const TrialRow& r : rows) EXPECT_EQ(r.trial % 3, k);
    shards.push_back(o.out_dir);
  }
  MergeSweeps(shards, (d / "merged").string());
  EXPECT_EQ(WithoutTimings(d / "all"), WithoutTimings(d / "merged"));
  // the same shard twice overlaps
  EXPECT_THROW(MergeSweeps({shards[0], shards[0]}, (d / "bad").string()), InputError);
}

TEST(SweepTest, ResumesAnInterruptedSweepAndLosesNothing) {
  const fs::path d = TempDir("resume");
  const Sweep s = LoadSweep(WriteSweep(d, kSmallSweep));
  SweepOptions o;
  o.progress = false;
  o.out_dir = (d / "fresh").string();
  RunSweep(s, o);
  // an interrupted run: a shard's worth of rows and a torn last line
  o.out_dir = (d / "resumed").string();
  o.shard_index = 0;
  o.shard_count = 2;
  RunSweep(s, o);
  std::ofstream(d / "resumed" / "trials.csv", std::ios::app) << "3,2,15,sl";
  o.shard_index = 0;
  o.shard_count = 1;
  const std::vector<TrialRow> rows = RunSweep(s, o);
  EXPECT_EQ(rows.size(), s.num_trials());
  EXPECT_EQ(WithoutTimings(d / "fresh"), WithoutTimings(d / "resumed"));
}

// summary.json without its timing fields (keys ending in _ms)
nlohmann::json SummaryWithoutTimings(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  nlohmann::json j = nlohmann::json::parse(in);
  std::function<void(nlohmann::json&)> strip = [&](nlohmann::json& v) {
    if (v.is_object()) {
      for (auto it = v.begin(); it != v.end();) {
        if (it.key().size() > 3 && it.key().substr(it.key().size() - 3) == "_ms")
          it = v.erase(it);
        else
          strip(*it++);
      }
    } else if (v.is_array()) {
      for (auto& x : v) strip(x);
    }
  };
  strip(j);
  return j;
}

TEST(SweepTest, ResumedAndMergedSummariesEqualTheUninterruptedOne) {
  const fs::path d = TempDir("summaries");
  const Sweep s = LoadSweep(WriteSweep(d, kSmallSweep));
  SweepOptions o;
  o.progress = false;
  o.out_dir = (d / "fresh").string();
  RunSweep(s, o);
  o.out_dir = (d / "resumed").string();
  o.shard_count = 2;
  RunSweep(s, o);
  o.shard_count = 1;
  RunSweep(s, o);
  std::vector<std::string> shards;
  for (size_t k = 0; k < 2; ++k) {
    o.out_dir = (d / ("shard" + std::to_string(k))).string();
    o.shard_index = k;
    o.shard_count = 2;
    RunSweep(s, o);
    shards.push_back(o.out_dir);
  }
  MergeSweeps(shards, (d / "merged").string());
  EXPECT_EQ(SummaryWithoutTimings(d / "fresh"), SummaryWithoutTimings(d / "resumed"));
  EXPECT_EQ(SummaryWithoutTimings(d / "fresh"), SummaryWithoutTimings(d / "merged"));
}

TEST(SweepTest, ResumeRefusesAMalformedTrialsFile) {
  const fs::path d = TempDir("malformed");
  const Sweep s = LoadSweep(WriteSweep(d, kSmallSweep));
  SweepOptions o;
  o.progress = false;
  o.out_dir = (d / "out").string();
  RunSweep(s, o);
  std::string text;
  {
    std::ifstream in(d / "out" / "trials.csv");
    std::stringstream b;
    b << in.rdbuf();
    text = b.str();
  }
  const std::string first_row =
      text.substr(text.find('\n') + 1, text.find('\n', text.find('\n') + 1) - text.find('\n'));
  auto refused = [&](const std::string& csv, const std::string& fragment) {
    std::ofstream(d / "out" / "trials.csv") << csv;
    try {
      RunSweep(s, o);
      ADD_FAILURE() << "accepted a trials.csv with " << fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  refused(text + first_row, "appears twice");
  std::string out_of_range = first_row;
  out_of_range.replace(0, out_of_range.find(','), "999");
  refused(text + out_of_range, "not one of this sweep's");
  std::string not_a_number = first_row;
  not_a_number.replace(0, not_a_number.find(','), "x1");
  refused(text + not_a_number, "not a whole number");
}

TEST(SweepTest, RefusesADirectoryOfAnotherSweep) {
  const fs::path d = TempDir("other");
  SweepOptions o;
  o.progress = false;
  o.out_dir = (d / "out").string();
  RunSweep(LoadSweep(WriteSweep(d, kSmallSweep)), o);
  const Sweep other =
      LoadSweep(WriteSweep(d, "set: {motion: {kind: random, duration_s: 4}}\nseeds: 1\n"));
  EXPECT_THROW(RunSweep(other, o), InputError);
}

std::string SweepError(const std::string& body) {
  const fs::path d = TempDir("errors");
  try {
    LoadSweep(WriteSweep(d, body));
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(SweepTest, BadSweepFilesNameTheKey) {
  EXPECT_NE(SweepError("colour: red\n").find("'colour'"), std::string::npos);
  EXPECT_NE(SweepError("vary: {motion.sped: [1, 2]}\n").find("vary.motion.sped"),
            std::string::npos);
  EXPECT_NE(SweepError("base: nowhere.yaml\n").find("does not exist"), std::string::npos);
  EXPECT_NE(SweepError("vary: {motion.speed: [slow, warp]}\n").find("motion.speed"),
            std::string::npos);
  EXPECT_NE(SweepError("vary: {motion.duration_s: {from: 5, to: 1, step: 1}}\n").find("range"),
            std::string::npos);
  EXPECT_NE(SweepError("seeds: 0\n").find("seeds"), std::string::npos);
}

}  // namespace
}  // namespace elbowcal
