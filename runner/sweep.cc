#include "runner/sweep.h"

#include <fcntl.h>
#include <fmt/core.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/json_values.h"
#include "common/recording.h"
#include "common/stats.h"
#include "estimator/pipeline.h"
#include "runner/internal/parallel.h"
#include "runner/results_io.h"
#include "runner/trial.h"

namespace elbowcal {
namespace fs = std::filesystem;
namespace {

std::string Scalar(const YAML::Node& n) { return n.IsScalar() ? n.Scalar() : YAML::Dump(n); }

std::vector<std::string> MetricNames() {
  std::vector<std::string> names;
  for (const auto& [name, value] : TrialMetrics{}.Columns()) names.push_back(name);
  return names;
}

std::string CsvHeader(const Sweep& s) {
  std::string h = "trial,seed";
  for (const SweepAxis& a : s.axes) h += "," + a.key;
  for (const std::string& m : MetricNames()) h += "," + m;
  return h + ",total_ms";
}

std::string CsvRow(const TrialRow& r) {
  std::string line = fmt::format("{},{}", r.trial, r.seed);
  for (const std::string& l : r.labels) line += "," + l;
  for (const auto& [name, v] : r.metrics)
    line += std::isnan(v) ? ",nan" : fmt::format(",{:.6g}", v);
  return line + fmt::format(",{:.3f}", r.total_ms);
}

std::vector<std::string> SplitComma(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return f;
}

// one row of trials.csv, strictly: trial and seed whole numbers, the trial one of this sweep's,
// numbers or nan in the metric columns (path and line_no for the message)
TrialRow RowFromCsv(const Sweep& s, const std::string& line, const std::string& path, int line_no) {
  const std::vector<std::string> metrics = MetricNames();
  const std::vector<std::string> f = SplitComma(line);
  if (f.size() != 2 + s.axes.size() + metrics.size() + 1)
    throw InputError(path, line_no, "", "wrong number of fields");
  auto whole = [&](const std::string& x, const char* column) {
    uint64_t v = 0;
    const auto [end, ec] = std::from_chars(x.data(), x.data() + x.size(), v);
    if (x.empty() || ec != std::errc() || end != x.data() + x.size())
      throw InputError(path, line_no, column, "not a whole number: '" + x + "'");
    return v;
  };
  auto number = [&](const std::string& x, const std::string& column) {
    if (x == "nan") return std::nan("");
    double v = 0;
    const auto [end, ec] = std::from_chars(x.data(), x.data() + x.size(), v);
    if (x.empty() || ec != std::errc() || end != x.data() + x.size())
      throw InputError(path, line_no, column, "not a number: '" + x + "'");
    return v;
  };
  TrialRow r;
  r.trial = whole(f[0], "trial");
  if (r.trial >= s.num_trials())
    throw InputError(
        path,
        line_no,
        "trial",
        fmt::format("trial {} is not one of this sweep's {}", r.trial, s.num_trials()));
  r.seed = whole(f[1], "seed");
  for (size_t a = 0; a < s.axes.size(); ++a) r.labels.push_back(f[2 + a]);
  for (size_t m = 0; m < metrics.size(); ++m)
    r.metrics.emplace_back(metrics[m], number(f[2 + s.axes.size() + m], metrics[m]));
  r.total_ms = number(f.back(), "total_ms");
  return r;
}

// rows of a trials.csv written by this sweep; an incomplete last line (interrupted write) is
// dropped, a foreign header, a malformed row or a trial listed twice is an error
std::vector<TrialRow> ReadTrialsCsv(const Sweep& s, const std::string& path) {
  std::vector<TrialRow> rows;
  std::ifstream in(path);
  if (!in) return rows;
  std::stringstream buf;
  buf << in.rdbuf();
  std::string text = buf.str();
  if (!text.empty() && text.back() != '\n') text.erase(text.rfind('\n') + 1);
  std::stringstream lines(text);
  std::string line;
  std::set<size_t> seen;
  int line_no = 0;
  while (std::getline(lines, line)) {
    ++line_no;
    if (line_no == 1) {
      if (line != CsvHeader(s))
        throw InputError(path, 1, "", "written by a different sweep (header differs)");
      continue;
    }
    TrialRow r = RowFromCsv(s, line, path, line_no);
    if (!seen.insert(r.trial).second)
      throw InputError(path, line_no, "trial", fmt::format("trial {} appears twice", r.trial));
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string ResolvedSweepYaml(const Sweep& s) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << s.name;
  e << YAML::Key << "base" << YAML::Value << s.base;
  e << YAML::Key << "vary" << YAML::Value << YAML::BeginMap;
  for (const SweepAxis& a : s.axes) {
    e << YAML::Key << a.key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const YAML::Node& v : a.values) e << v;
    e << YAML::EndSeq;
  }
  e << YAML::EndMap;
  e << YAML::Key << "seeds" << YAML::Value << YAML::Flow << s.seeds;
  e << YAML::Key << "table1" << YAML::Value << s.table1;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

double MetricOf(const TrialRow& r, const std::string& name) {
  for (const auto& [n, v] : r.metrics)
    if (n == name) return v;
  return std::nan("");
}

class Progress {
 public:
  Progress(size_t total, bool enabled) : total_(total), enabled_(enabled), tty_(isatty(2)) {
    start_ = last_ = std::chrono::steady_clock::now();
  }
  void Update(size_t done) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double since = std::chrono::duration<double>(now - last_).count();
    const bool final = done == total_;
    if (!final && since < (tty_ ? 0.2 : 10.0)) return;
    last_ = now;
    const double rate = elapsed > 0 ? done_this_run_(done) / elapsed : 0;
    const double eta = rate > 0 ? (total_ - done) / rate : 0;
    if (tty_) {
      const int width = 30, filled = total_ ? static_cast<int>(width * done / total_) : width;
      std::fprintf(stderr,
                   "\r[%s%s] %zu/%zu  %.1f trials/s  ETA %s ",
                   std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(),
                   done,
                   total_,
                   rate,
                   Eta(eta).c_str());
      if (final) std::fprintf(stderr, "\n");
    } else {
      std::fprintf(stderr,
                   "sweep: %zu/%zu trials, %.1f trials/s, ETA %s\n",
                   done,
                   total_,
                   rate,
                   Eta(eta).c_str());
    }
  }
  void SetAlreadyDone(size_t n) { already_ = n; }

 private:
  double done_this_run_(size_t done) const { return static_cast<double>(done - already_); }
  static std::string Eta(double s) {
    const int t = static_cast<int>(std::lround(s));
    return t >= 3600 ? fmt::format("{}h{:02}m", t / 3600, t / 60 % 60)
                     : fmt::format("{}m{:02}s", t / 60, t % 60);
  }
  size_t total_;
  bool enabled_, tty_;
  size_t already_ = 0;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace

size_t Sweep::num_trials() const {
  size_t n = seeds.size();
  for (const SweepAxis& a : axes) n *= a.values.size();
  return n;
}

std::vector<size_t> Sweep::Combination(size_t trial) const {
  std::vector<size_t> idx(axes.size());
  size_t rest = trial / seeds.size();
  for (size_t a = axes.size(); a-- > 0;) {
    idx[a] = rest % axes[a].values.size();
    rest /= axes[a].values.size();
  }
  return idx;
}

uint64_t Sweep::SeedOf(size_t trial) const { return seeds[trial % seeds.size()]; }

Scenario Sweep::ScenarioOf(size_t trial) const {
  YAML::Node node = YAML::Clone(base);
  if (!node.IsMap()) node = YAML::Node(YAML::NodeType::Map);
  const std::vector<size_t> idx = Combination(trial);
  for (size_t a = 0; a < axes.size(); ++a)
    SetYamlKey(node, axes[a].key, YAML::Clone(axes[a].values[idx[a]]));
  node["seed"] = SeedOf(trial);
  std::string where = file;
  for (size_t a = 0; a < axes.size(); ++a)
    where += (a ? ", " : " (") + axes[a].key + "=" + axes[a].labels[idx[a]];
  if (!axes.empty()) where += ")";
  return ScenarioFromYaml(node, where);
}

std::string Sweep::Fingerprint() const { return ResolvedSweepYaml(*this); }

namespace {
Sweep ParseSweep(const std::string& path);
}  // namespace

Sweep LoadSweep(const std::string& path) {
  return WithYamlErrors(path, [&] { return ParseSweep(path); });
}

namespace {
Sweep ParseSweep(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path, "sweep");
  if (!root.IsMap()) throw ConfigError(path, "", "expected a map with base, set, vary, seeds");
  const std::set<std::string> known = {"name", "base", "set", "vary", "seeds", "table1"};
  for (const auto& kv : root) {
    if (!known.count(kv.first.as<std::string>()))
      throw ConfigError(path,
                        kv.first.as<std::string>(),
                        "unknown key (accepted: name, base, set, vary, seeds, table1)",
                        kv.first.Mark().line + 1);
  }
  Sweep s;
  s.file = path;
  s.name = root["name"] ? root["name"].as<std::string>() : fs::path(path).stem().string();
  // base: a scenario file (relative to the sweep file) or an inline scenario tree
  const YAML::Node base = root["base"];
  if (!base || base.IsNull()) {
    s.base = YAML::Node(YAML::NodeType::Map);
  } else if (base.IsScalar()) {
    fs::path p = base.as<std::string>();
    if (p.is_relative()) p = fs::path(path).parent_path() / p;
    std::error_code ec;  // a name the file system refuses (too long, say) is no file either
    if (!fs::is_regular_file(p, ec))
      throw ConfigError(path, "base", "file '" + p.string() + "' does not exist");
    s.base = LoadYamlFile(p.string(), "scenario");
    // files named in the base are relative to it: make them absolute
    for (const char* k : {"model", "motion"}) {
      if (s.base[k] && s.base[k]["file"] && s.base[k]["file"].IsScalar()) {
        fs::path f = s.base[k]["file"].as<std::string>();
        if (f.is_relative()) s.base[k]["file"] = (p.parent_path() / f).string();
      }
    }
  } else if (base.IsMap()) {
    s.base = YAML::Clone(base);
  } else {
    throw ConfigError(path, "base", "expected a scenario file name or a scenario map");
  }
  if (root["set"]) {
    if (!root["set"].IsMap()) throw ConfigError(path, "set", "expected a map of scenario keys");
    OverlayYaml(s.base, root["set"], path, "set");
  }
  const std::vector<std::string> keys = ScenarioKeys();
  if (root["vary"]) {
    if (!root["vary"].IsMap())
      throw ConfigError(path, "vary", "expected a map of scenario keys to lists or ranges");
    for (const auto& kv : root["vary"]) {
      SweepAxis a;
      a.key = kv.first.as<std::string>();
      const int line = kv.first.Mark().line + 1;
      if (std::find(keys.begin(), keys.end(), a.key) == keys.end() || a.key == "seed")
        throw ConfigError(path, "vary." + a.key, "not a scenario key that can be varied", line);
      const YAML::Node v = kv.second;
      if (v.IsSequence()) {
        for (const YAML::Node& x : v) {
          if (!x.IsScalar())
            throw ConfigError(path, "vary." + a.key, "list values must be scalars", line);
          a.values.push_back(x);
        }
      } else if (v.IsMap() && v["from"] && v["to"] && v["step"] && v.size() == 3) {
        double from, to, step;
        if (!YAML::convert<double>::decode(v["from"], from) ||
            !YAML::convert<double>::decode(v["to"], to) ||
            !YAML::convert<double>::decode(v["step"], step) || step <= 0 || to < from)
          throw ConfigError(
              path, "vary." + a.key, "a range needs numbers from <= to and step > 0", line);
        const int n = static_cast<int>(std::floor((to - from) / step + 1e-9)) + 1;
        if (n > 10000)
          throw ConfigError(path, "vary." + a.key, "range has more than 10000 values", line);
        for (int i = 0; i < n; ++i) a.values.push_back(YAML::Node(from + i * step));
      } else {
        throw ConfigError(
            path, "vary." + a.key, "expected a list [..] or a range {from, to, step}", line);
      }
      if (a.values.empty()) throw ConfigError(path, "vary." + a.key, "no values", line);
      for (const YAML::Node& x : a.values) a.labels.push_back(Scalar(x));
      s.axes.push_back(std::move(a));
    }
  }
  const YAML::Node seeds = root["seeds"];
  if (!seeds) {
    s.seeds = {1};
  } else if (seeds.IsScalar()) {
    int n = 0;
    if (!YAML::convert<int>::decode(seeds, n) || n < 1 || n > 1000000)
      throw ConfigError(path, "seeds", "expected a count >= 1 or a list of seeds");
    for (int i = 1; i <= n; ++i) s.seeds.push_back(i);
  } else if (seeds.IsSequence()) {
    for (const YAML::Node& x : seeds) {
      long long v = 0;
      if (!YAML::convert<long long>::decode(x, v) || v < 0)
        throw ConfigError(path, "seeds", "seeds must be non-negative integers");
      s.seeds.push_back(static_cast<uint64_t>(v));
    }
  } else {
    throw ConfigError(path, "seeds", "expected a count or a list");
  }
  if (s.seeds.empty()) throw ConfigError(path, "seeds", "no seeds");
  if (root["table1"]) s.table1 = root["table1"].as<bool>();
  // validate every combination before anything runs (seeds do not change validity)
  for (size_t t = 0; t < s.num_trials(); t += s.seeds.size()) s.ScenarioOf(t);
  return s;
}
}  // namespace

namespace {

// An exclusive lock on DIR/.lock for as long as one sweep (or merge) writes into DIR: a second
// one into the same directory is refused at once instead of racing it.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::string& dir) {
    const std::string path = (fs::path(dir) / ".lock").string();
    fd_ = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(path, 0, "", "cannot create the directory's lock file");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw InputError(dir,
                       0,
                       "",
                       "another elbowcal sweep or merge is writing into this directory "
                       "(it holds " +
                           path + "); wait for it or use another {--out}");
    }
  }
  ~DirectoryLock() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the lock
  }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace

std::vector<TrialRow> RunSweep(const Sweep& sweep, const SweepOptions& o) {
  if (o.shard_count == 0 || o.shard_index >= o.shard_count)
    throw ConfigError("{--shard}", "", "K/N needs 0 <= K < N");
  fs::create_directories(o.out_dir);
  const DirectoryLock lock(o.out_dir);
  const std::string fingerprint = sweep.Fingerprint();
  const std::string sweep_file = (fs::path(o.out_dir) / "sweep.yaml").string();
  const std::string csv_path = (fs::path(o.out_dir) / "trials.csv").string();
  {
    std::ifstream in(sweep_file);
    if (in) {
      std::stringstream b;
      b << in.rdbuf();
      if (b.str() != fingerprint)
        throw InputError(
            o.out_dir, 0, "", "holds results of a different sweep; use another {--out}");
    } else {
      WriteFileAtomically(sweep_file, fingerprint);
    }
  }

  // resume: what this directory already holds
  std::vector<TrialRow> rows = ReadTrialsCsv(sweep, csv_path);
  std::set<size_t> done;
  for (const TrialRow& r : rows) done.insert(r.trial);
  std::vector<size_t> todo;
  size_t shard_total = 0;
  for (size_t t = o.shard_index; t < sweep.num_trials(); t += o.shard_count) {
    ++shard_total;
    if (!done.count(t)) todo.push_back(t);
  }

  // rewrite the rows kept so far (drops a torn last line), then append as trials finish
  {
    std::string text = CsvHeader(sweep) + "\n";
    for (const TrialRow& r : rows) text += CsvRow(r) + "\n";
    WriteFileAtomically(csv_path, text);
  }
  std::FILE* csv = std::fopen(csv_path.c_str(), "a");
  if (!csv) throw InputError(csv_path, 0, "", "cannot append");

  std::mutex mu;
  size_t finished = shard_total - todo.size();
  Progress progress(shard_total, o.progress);
  progress.SetAlreadyDone(finished);
  auto run = [&](size_t i) {
    const size_t t = todo[i];
    const Scenario sc = sweep.ScenarioOf(t);
    const TrialOutput out = RunTrial(sc);
    TrialRow row;
    row.trial = t;
    row.seed = sweep.SeedOf(t);
    const std::vector<size_t> idx = sweep.Combination(t);
    for (size_t a = 0; a < sweep.axes.size(); ++a)
      row.labels.push_back(sweep.axes[a].labels[idx[a]]);
    row.metrics = out.metrics.Columns();
    row.total_ms = out.metrics.total_ms;
    // the row as trials.csv holds it, so that a resumed or merged sweep summarizes the same
    // numbers as an uninterrupted one
    row = RowFromCsv(sweep, CsvRow(row), csv_path, 0);
    if (t < o.save_first) {
      const fs::path dir = fs::path(o.out_dir) / "trials" / fmt::format("{:04}", t);
      fs::create_directories(dir);
      WriteRecordingCsv(out.simulation.recording, (dir / "recording.csv").string());
      WriteFileAtomically((dir / "truth.json").string(), TruthToJson(out.simulation.truth, sc));
      WriteFileAtomically((dir / "result.json").string(),
                          PipelineResultToJson(out.result, out.params, out.simulation.recording));
      if (out.result.calibration.usable())
        WriteFileAtomically((dir / "angles.csv").string(),
                            AnglesToCsv(out.result, out.simulation.recording));
    }
    std::lock_guard<std::mutex> lock(mu);
    std::fprintf(csv, "%s\n", CsvRow(row).c_str());
    std::fflush(csv);
    rows.push_back(std::move(row));
    progress.Update(++finished);
  };
  try {
    ParallelFor(todo.size(), o.jobs, run);
  } catch (...) {
    std::fclose(csv);
    throw;
  }
  std::fclose(csv);
  if (todo.empty()) progress.Update(finished);

  // the final file in trial order
  std::sort(rows.begin(), rows.end(), [](const TrialRow& a, const TrialRow& b) {
    return a.trial < b.trial;
  });
  std::string text = CsvHeader(sweep) + "\n";
  for (const TrialRow& r : rows) text += CsvRow(r) + "\n";
  WriteFileAtomically(csv_path, text);
  WriteSummaries(sweep, rows, o.out_dir);
  return rows;
}

std::vector<TrialRow> MergeSweeps(const std::vector<std::string>& dirs,
                                  const std::string& out_dir) {
  if (dirs.empty()) throw InputError("merge", 0, "", "no shard directories given");
  std::string fingerprint;
  std::vector<TrialRow> rows;
  std::set<size_t> seen;
  Sweep sweep;
  for (const std::string& d : dirs) {
    const std::string sf = (fs::path(d) / "sweep.yaml").string();
    std::ifstream in(sf);
    if (!in) throw InputError(sf, 0, "", "not a sweep directory (no sweep.yaml)");
    std::stringstream b;
    b << in.rdbuf();
    if (fingerprint.empty()) {
      fingerprint = b.str();
      sweep = LoadSweep(sf);
    } else if (b.str() != fingerprint) {
      throw InputError(sf, 0, "", "a different sweep than " + dirs.front());
    }
    for (TrialRow& r : ReadTrialsCsv(sweep, (fs::path(d) / "trials.csv").string())) {
      if (!seen.insert(r.trial).second)
        throw InputError(d, 0, "", fmt::format("trial {} appears in two shards", r.trial));
      rows.push_back(std::move(r));
    }
  }
  std::sort(rows.begin(), rows.end(), [](const TrialRow& a, const TrialRow& b) {
    return a.trial < b.trial;
  });
  fs::create_directories(out_dir);
  const DirectoryLock lock(out_dir);
  WriteFileAtomically((fs::path(out_dir) / "sweep.yaml").string(), fingerprint);
  std::string text = CsvHeader(sweep) + "\n";
  for (const TrialRow& r : rows) text += CsvRow(r) + "\n";
  WriteFileAtomically((fs::path(out_dir) / "trials.csv").string(), text);
  WriteSummaries(sweep, rows, out_dir);
  return rows;
}

std::string SummaryMarkdown(const Sweep& sweep, const std::vector<TrialRow>& rows) {
  std::string md = fmt::format("# Sweep `{}`\n\n{} trials of {} ({} seeds per combination).\n\n",
                               sweep.name,
                               rows.size(),
                               sweep.num_trials(),
                               sweep.seeds.size());
  // groups by the varied keys, in trial order
  std::vector<std::vector<std::string>> order;
  std::map<std::vector<std::string>, std::vector<const TrialRow*>> groups;
  for (const TrialRow& r : rows) {
    if (!groups.count(r.labels)) order.push_back(r.labels);
    groups[r.labels].push_back(&r);
  }
  const std::vector<std::string> shown = {"axis1_err_deg",
                                          "axis2_err_deg",
                                          "delta_rms_deg",
                                          "fe_rms_deg",
                                          "ps_rms_deg",
                                          "carrying_std_deg"};
  md +=
      "Median (max) over the seeds of each combination; angle metrics over identifiable trials "
      "only.\n\n|";
  for (const SweepAxis& a : sweep.axes) md += " " + a.key + " |";
  md += " n | identifiable | converged | signs ok |";
  for (const std::string& m : shown) md += " " + m + " |";
  md += " solve_ms |\n|";
  for (size_t i = 0; i < sweep.axes.size() + 4 + shown.size() + 1; ++i) md += "---|";
  md += "\n";
  for (const auto& labels : order) {
    const auto& g = groups[labels];
    md += "|";
    for (const std::string& l : labels) md += " " + l + " |";
    size_t ident = 0, conv = 0, signs = 0;
    for (const TrialRow* r : g) {
      ident += MetricOf(*r, "identifiable") > 0.5;
      conv += MetricOf(*r, "converged") > 0.5;
      signs += MetricOf(*r, "signs_ok") > 0.5;
    }
    md += fmt::format(" {} | {:.0f}% | {:.0f}% | {:.0f}% |",
                      g.size(),
                      100.0 * ident / g.size(),
                      100.0 * conv / g.size(),
                      100.0 * signs / g.size());
    for (const std::string& m : shown) {
      std::vector<double> v;
      for (const TrialRow* r : g) v.push_back(MetricOf(*r, m));
      const Summary s = Summarize(v);
      md += std::isnan(s.median) ? " - |" : fmt::format(" {:.2f} ({:.2f}) |", s.median, s.max);
    }
    std::vector<double> ms;
    for (const TrialRow* r : g) ms.push_back(MetricOf(*r, "solve_ms"));
    md += fmt::format(" {:.2f} |\n", Summarize(ms).median);
  }
  if (sweep.table1) {
    // the seed's Table 1: deviations between inertial and optical angles [deg]
    struct Col {
      const char* title;
      const char* metric;
      double seed[4];  // Min, Max, Mean, St. Dev.
    };
    const Col cols[] = {{"Std FE", "fe_std_deg", {2.25, 5.74, 3.43, 0.95}},
                        {"Std PS", "ps_std_deg", {4.86, 7.88, 6.63, 0.75}},
                        {"Offset FE", "fe_offset_deg", {-0.60, 8.79, 4.09, 2.95}},
                        {"Offset PS", "ps_offset_deg", {-8.13, -3.22, -5.16, 1.53}},
                        {"stdev(beta)", "carrying_std_deg", {1.06, 3.67, 2.14, 0.73}}};
    md += "\n## The seed's Table 1 beside this sweep\n\n";
    md +=
        "Deviations [deg] of the estimated angles from the truth (ours; simulated) and from the "
        "optical "
        "reference (seed; 12 real trials). Offset: mean error after the zero point at the first "
        "sample; Std: its standard deviation; stdev(beta): standard deviation of the estimated "
        "carrying angle.\n\n";
    md += "| | ";
    for (const Col& c : cols) md += fmt::format("{} ours | {} seed | ", c.title, c.title);
    md += "\n|---|";
    for (size_t i = 0; i < std::size(cols); ++i) md += "---|---|";
    md += "\n";
    const char* names[] = {"Min", "Max", "Mean", "St. Dev."};
    std::vector<Summary> stats;
    for (const Col& c : cols) {
      std::vector<double> v;
      for (const TrialRow& r : rows) v.push_back(MetricOf(r, c.metric));
      stats.push_back(Summarize(v));
    }
    for (int i = 0; i < 4; ++i) {
      md += fmt::format("| {} |", names[i]);
      for (size_t c = 0; c < std::size(cols); ++c) {
        const Summary& s = stats[c];
        const double ours = i == 0 ? s.min : i == 1 ? s.max : i == 2 ? s.mean : s.std;
        md += fmt::format(" {:.2f} | {:.2f} |", ours, cols[c].seed[i]);
      }
      md += "\n";
    }
  }
  return md;
}

void WriteSummaries(const Sweep& sweep, const std::vector<TrialRow>& rows, const std::string& dir) {
  WriteFileAtomically((fs::path(dir) / "summary.md").string(), SummaryMarkdown(sweep, rows));
  using nlohmann::json;
  json j;
  j["sweep"] = sweep.name;
  j["trials"] = rows.size();
  j["trials_total"] = sweep.num_trials();
  json groups = json::array();
  std::map<std::vector<std::string>, std::vector<const TrialRow*>> by;
  std::vector<std::vector<std::string>> order;
  for (const TrialRow& r : rows) {
    if (!by.count(r.labels)) order.push_back(r.labels);
    by[r.labels].push_back(&r);
  }
  for (const auto& labels : order) {
    json g;
    for (size_t a = 0; a < sweep.axes.size(); ++a) g["keys"][sweep.axes[a].key] = labels[a];
    g["n"] = by[labels].size();
    for (const std::string& m : MetricNames()) {
      std::vector<double> v;
      for (const TrialRow* r : by[labels]) v.push_back(MetricOf(*r, m));
      const Summary s = Summarize(v);
      auto num = [](double x) { return JsonNumber<json>(x); };
      g["metrics"][m] = {{"mean", num(s.mean)},
                         {"median", num(s.median)},
                         {"min", num(s.min)},
                         {"max", num(s.max)},
                         {"std", num(s.std)},
                         {"n", s.n}};
    }
    groups.push_back(g);
  }
  j["groups"] = groups;
  WriteFileAtomically((fs::path(dir) / "summary.json").string(), j.dump(1) + "\n");
}

}  // namespace elbowcal
