#include "common/option_text.h"

#include <cctype>
#include <sstream>
#include <vector>

namespace elbowcal {
namespace {

// "--name value" as Python's keyword argument: name with underscores, the value quoted unless it
// is a number; --no-X is X=False, a switch alone X=True, another flag alone its name
std::string PythonKeyword(const std::string& flag, const std::string& value) {
  std::string name = flag.substr(2);
  bool negated = false;
  if (name.rfind("no-", 0) == 0) name = name.substr(3), negated = true;
  for (char& c : name)
    if (c == '-') c = '_';
  // a flag alone: a switch (its keyword set), or the option itself named
  constexpr const char* kSwitches[] = {"drop_glitches", "online"};
  if (value.empty()) {
    if (negated) return name + "=False";
    for (const char* s : kSwitches)
      if (name == s) return name + "=True";
    return name;
  }
  const bool number = !value.empty() && (std::isdigit(static_cast<unsigned char>(value[0])) ||
                                         value[0] == '-' || value[0] == '.');
  return name + "=" + (number ? value : "\"" + value + "\"");
}

// the inside of one token ("--a x --b") for Python: each flag and its value, joined
std::string RenderPython(const std::string& inside) {
  std::istringstream words(inside);
  std::vector<std::pair<std::string, std::string>> flags;
  for (std::string w; words >> w;) {
    if (w.rfind("--", 0) == 0)
      flags.emplace_back(w, "");
    else if (!flags.empty())
      flags.back().second += (flags.back().second.empty() ? "" : " ") + w;
  }
  std::string out;
  for (const auto& [flag, value] : flags)
    out += (out.empty() ? "" : ", ") + PythonKeyword(flag, value);
  return out;
}

}  // namespace

std::string RenderOptions(const std::string& message, Frontend frontend) {
  std::string out;
  size_t at = 0;
  while (true) {
    const size_t open = message.find("{--", at);
    const size_t close = open == std::string::npos ? open : message.find('}', open);
    if (close == std::string::npos) {
      out += message.substr(at);
      return out;
    }
    out += message.substr(at, open - at);
    const std::string inside = message.substr(open + 1, close - open - 1);
    out += frontend == Frontend::kCli ? inside : RenderPython(inside);
    at = close + 1;
  }
}

}  // namespace elbowcal
