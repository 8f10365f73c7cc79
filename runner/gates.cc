#include "runner/gates.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <set>

#include "runner/internal/parallel.h"
#include "runner/trial.h"
#include "sim/scenario.h"

namespace elbowcal {

namespace {
std::vector<GateCheck> RunGatesChecked(const std::string& path, int jobs);
}  // namespace

std::vector<GateCheck> RunGates(const std::string& path, int jobs) {
  return WithYamlErrors(path, [&] { return RunGatesChecked(path, jobs); });
}

namespace {
std::vector<GateCheck> RunGatesChecked(const std::string& path, int jobs) {
  const YAML::Node root = LoadYamlFile(path, "gates");
  if (!root["gates"] || !root["gates"].IsSequence())
    throw ConfigError(path, "gates", "expected a list of gates");
  std::set<std::string> metric_names;
  for (const auto& [name, v] : TrialMetrics{}.Columns()) metric_names.insert(name);

  struct Job {
    size_t gate;
    Scenario scenario;
  };
  struct Gate {
    std::string name;
    std::vector<std::pair<std::string, double>> max, min;
  };
  std::vector<Gate> gates;
  std::vector<Job> work;
  for (size_t g = 0; g < root["gates"].size(); ++g) {
    const YAML::Node n = root["gates"][g];
    const std::string where = "gates[" + std::to_string(g) + "]";
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (k != "name" && k != "scenario" && k != "set" && k != "seeds" && k != "max" && k != "min")
        throw ConfigError(
            path, where + "." + k, "unknown key (accepted: name, scenario, set, seeds, max, min)");
    }
    Gate gate;
    gate.name = n["name"] ? n["name"].as<std::string>() : where;
    for (const char* bound : {"max", "min"}) {
      if (!n[bound]) continue;
      for (const auto& kv : n[bound]) {
        const std::string m = kv.first.as<std::string>();
        if (!metric_names.count(m))
          throw ConfigError(path, where + "." + bound + "." + m, "not a trial metric");
        double v = 0;
        if (!YAML::convert<double>::decode(kv.second, v))
          throw ConfigError(path, where + "." + bound + "." + m, "expected a number");
        (std::string(bound) == "max" ? gate.max : gate.min).emplace_back(m, v);
      }
    }
    if (gate.max.empty() && gate.min.empty())
      throw ConfigError(path, where, "a gate needs max or min thresholds");
    std::vector<uint64_t> seeds = {1};
    if (n["seeds"]) seeds = n["seeds"].as<std::vector<uint64_t>>();
    // the scenario: inline overrides of the default, or a scenario file (relative to this one)
    // with `set:` overrides on top
    YAML::Node base(YAML::NodeType::Map);
    std::string scenario_file = path;
    if (n["scenario"] && n["scenario"].IsScalar()) {
      std::filesystem::path f = n["scenario"].as<std::string>();
      if (f.is_relative()) f = std::filesystem::path(path).parent_path() / f;
      scenario_file = f.string();
      base = LoadYamlFile(scenario_file, "scenario");
    } else if (n["scenario"]) {
      base = YAML::Clone(n["scenario"]);
    }
    if (n["set"]) {
      // leaf by leaf, so that a nested map overrides only the keys it names
      OverlayYaml(base, n["set"], path, "gates." + gate.name + ".set");
    }
    for (uint64_t s : seeds) {
      YAML::Node sc = YAML::Clone(base);
      sc["seed"] = s;
      work.push_back({gates.size(), ScenarioFromYaml(sc, scenario_file + " (" + gate.name + ")")});
    }
    gates.push_back(gate);
  }

  // run all trials in parallel
  std::vector<TrialMetrics> metrics(work.size());
  ParallelFor(
      work.size(), jobs, [&](size_t i) { metrics[i] = RunTrial(work[i].scenario).metrics; });

  std::vector<GateCheck> checks;
  for (size_t g = 0; g < gates.size(); ++g) {
    for (bool is_max : {true, false}) {
      for (const auto& [m, threshold] : is_max ? gates[g].max : gates[g].min) {
        GateCheck c{gates[g].name, m, is_max, is_max ? -INFINITY : INFINITY, threshold, 0, true};
        for (size_t i = 0; i < work.size(); ++i) {
          if (work[i].gate != g) continue;
          double v = NAN;
          for (const auto& [name, value] : metrics[i].Columns())
            if (name == m) v = value;
          const bool worse = std::isnan(v) || (is_max ? v > c.worst : v < c.worst);
          if (worse && !std::isnan(c.worst)) {
            c.worst = v;
            c.worst_seed = work[i].scenario.seed;
          }
        }
        c.passed = !std::isnan(c.worst) && (is_max ? c.worst <= threshold : c.worst >= threshold);
        checks.push_back(c);
      }
    }
  }
  return checks;
}
}  // namespace

}  // namespace elbowcal
