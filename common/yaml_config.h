// Configuration files in YAML, for every loader (scenarios, sweeps, gates, column maps): the error
// that names the file, key and line, and the loading, size and duplicate-key checks, the dotted
// keys and overlays that sweeps and scenario files use. Not the simulator's: reading a real
// recording's column map needs these and nothing of sim/.
#pragma once

#include <yaml-cpp/yaml.h>

#include <stdexcept>
#include <string>

namespace elbowcal {

// A configuration file is wrong: names the file, the key (dotted path) and the reason.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file,
              const std::string& key,
              const std::string& reason,
              int line = 0);
};

// Runs f, turning a yaml-cpp exception that escapes a loader (a node of a kind it does not expect,
// such as a tagged or null key) into a ConfigError naming the file and line.
template <typename F>
auto WithYamlErrors(const std::string& file, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const YAML::Exception& e) {
    throw ConfigError(
        file, "", "unexpected YAML: " + e.msg, e.mark.line >= 0 ? e.mark.line + 1 : 0);
  }
}

// Loads a YAML file for one of the loaders (`what`: "scenario", "sweep", ...), with one-line
// ConfigErrors for a file that cannot be opened, invalid YAML, nesting deeper than the parser
// takes, a tree that expands through aliases to more than kMaxYamlNodes nodes (an alias bomb is
// refused before anything copies it) and duplicated keys.
constexpr size_t kMaxYamlNodes = 200000;
YAML::Node LoadYamlFile(const std::string& path, const std::string& what);
// The size check alone: throws ConfigError naming the file when the tree (aliases expanded)
// has more than kMaxYamlNodes nodes; stops counting there.
void CheckYamlSize(const YAML::Node& node, const std::string& file);

// Throws ConfigError (file, dotted key, line) for a key that appears twice in one map, anywhere
// below node (yaml-cpp would silently take the first).
void RejectDuplicateKeys(const YAML::Node& node,
                         const std::string& file,
                         const std::string& path = "");

// Sets a dotted key ("motion.speed") in a YAML tree, creating maps on the way. Throws
// std::invalid_argument for a key with an empty part ("", "a..b", "a.").
void SetYamlKey(YAML::Node root, const std::string& dotted_key, const YAML::Node& value);
// Merges the map `over` into `base` leaf by leaf (nested maps override only the keys they name;
// dotted keys allowed at any level). Throws ConfigError naming file and section for a key that
// is not a plain non-empty name.
void OverlayYaml(YAML::Node base,
                 const YAML::Node& over,
                 const std::string& file,
                 const std::string& section);

}  // namespace elbowcal
