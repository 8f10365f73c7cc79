#include "common/yaml_config.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <set>
#include <vector>

#include "common/internal/text_fields.h"

namespace elbowcal {

ConfigError::ConfigError(const std::string& file,
                         const std::string& key,
                         const std::string& reason,
                         int line)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : "") +
                         (key.empty() ? "" : ": key '" + key + "'") + ": " + reason) {}

void RejectDuplicateKeys(const YAML::Node& node, const std::string& file, const std::string& path) {
  // yaml-cpp keeps both entries of a repeated key and answers with the first: refuse instead
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "(non-scalar key)";
      const std::string where = path.empty() ? key : path + "." + key;
      if (!seen.insert(key).second)
        throw ConfigError(file,
                          where,
                          "appears twice in the same map",
                          kv.first.Mark().line >= 0 ? kv.first.Mark().line + 1 : 0);
      RejectDuplicateKeys(kv.second, file, where);
    }
  } else if (node.IsSequence()) {
    for (size_t i = 0; i < node.size(); ++i)
      RejectDuplicateKeys(node[i], file, path + "[" + std::to_string(i) + "]");
  }
}

void CheckYamlSize(const YAML::Node& node, const std::string& file) {
  // aliases share nodes: count visits, not distinct nodes, and stop at the budget; and refuse
  // depth beyond any configuration's before the stack overflows (an alias of itself is a cycle)
  constexpr int kMaxDepth = 256;
  size_t visited = 0;
  std::function<void(const YAML::Node&, int)> walk = [&](const YAML::Node& n, int depth) {
    if (++visited > kMaxYamlNodes)
      throw ConfigError(file,
                        "",
                        "expands to more than " + std::to_string(kMaxYamlNodes) +
                            " YAML nodes (nested aliases?): not a configuration file");
    if (depth > kMaxDepth)
      throw ConfigError(file,
                        "",
                        "nested deeper than " + std::to_string(kMaxDepth) +
                            " levels (an alias of itself?): not a configuration file");
    if (n.IsMap()) {
      for (const auto& kv : n) {
        walk(kv.first, depth + 1);
        walk(kv.second, depth + 1);
      }
    } else if (n.IsSequence()) {
      for (const auto& v : n) walk(v, depth + 1);
    }
  };
  walk(node, 0);
}

YAML::Node LoadYamlFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", "cannot open " + what + " file");
  YAML::Node node;
  try {
    node = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    // yaml-cpp's guard against deep recursion reports itself as "bad file"
    if (e.msg.rfind(YAML::ErrorMsg::BAD_FILE, 0) == 0)
      throw ConfigError(
          path, "", "not valid YAML: nested too deeply for the parser", e.mark.line + 1);
    throw ConfigError(path, "", "not valid YAML: " + e.msg, e.mark.line + 1);
  }
  CheckYamlSize(node, path);
  RejectDuplicateKeys(node, path);
  return node;
}

void SetYamlKey(YAML::Node root, const std::string& dotted_key, const YAML::Node& value) {
  const std::vector<std::string> parts = SplitFields(dotted_key, '.');
  if (parts.empty() || std::find(parts.begin(), parts.end(), "") != parts.end())
    throw std::invalid_argument("key '" + dotted_key + "' has an empty part");
  YAML::Node cur = root;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    if (!cur[parts[i]] || !cur[parts[i]].IsMap()) cur[parts[i]] = YAML::Node(YAML::NodeType::Map);
    cur.reset(cur[parts[i]]);
  }
  cur[parts.back()] = value;
}

void OverlayYaml(YAML::Node base,
                 const YAML::Node& over,
                 const std::string& file,
                 const std::string& section) {
  std::function<void(const YAML::Node&, const std::string&)> apply =
      [&](const YAML::Node& node, const std::string& prefix) {
        for (const auto& kv : node) {
          const YAML::Node& k = kv.first;
          const std::string name = k.IsScalar() ? k.Scalar() : "";
          if (name.empty() || (!k.Tag().empty() && k.Tag() != "?" && k.Tag() != "!"))
            throw ConfigError(
                file,
                section + (prefix.empty() ? "" : "." + prefix.substr(0, prefix.size() - 1)),
                "expected plain key names, found " +
                    (name.empty() ? std::string("an empty or non-scalar key")
                                  : "the tagged key '" + k.Tag() + " " + name + "'"),
                k.Mark().line + 1);
          const std::string key = prefix + name;
          if (kv.second.IsMap()) {
            apply(kv.second, key + ".");
            continue;
          }
          try {
            SetYamlKey(base, key, YAML::Clone(kv.second));
          } catch (const std::invalid_argument& e) {
            throw ConfigError(file, section + "." + key, e.what(), k.Mark().line + 1);
          }
        }
      };
  apply(over, "");
}

}  // namespace elbowcal
