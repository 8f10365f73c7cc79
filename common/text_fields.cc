#include "common/internal/text_fields.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace elbowcal {

std::string Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void SplitFieldViews(std::string_view text, char sep, std::vector<std::string_view>* fields) {
  fields->clear();
  if (text.empty()) return;
  auto trim = [](std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
  };
  for (size_t start = 0;;) {
    const size_t end = text.find(sep, start);
    fields->push_back(trim(text.substr(start, end == std::string_view::npos ? end : end - start)));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
}

std::vector<std::string> SplitFields(const std::string& line, char sep) {
  std::vector<std::string_view> views;
  SplitFieldViews(line, sep, &views);
  return std::vector<std::string>(views.begin(), views.end());
}

bool IsBlankOrComment(const std::string& line) {
  const std::string s = Trim(line);
  return s.empty() || s[0] == '#';
}

void CleanLine(int line_number, std::string* line) {
  if (!line->empty() && line->back() == '\r') line->pop_back();
  // a UTF-8 byte order mark (spreadsheet exports) is not part of the first column's name
  if (line_number == 1 && line->rfind("\xEF\xBB\xBF", 0) == 0) line->erase(0, 3);
}

std::vector<NumberedLine> ReadNumberedLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file");
  std::vector<NumberedLine> lines;
  std::string s;
  int n = 0;
  while (std::getline(in, s)) {
    CleanLine(++n, &s);
    lines.push_back({n, s});
  }
  return lines;
}

double ParseNumber(std::string_view f,
                   const std::string& path,
                   int line,
                   const std::string& column) {
  double v = 0;
  const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
  if (f.empty() || ec != std::errc() || end != f.data() + f.size())
    throw InputError(path, line, column, "not a number: '" + std::string(f) + "'");
  if (!std::isfinite(v))
    throw InputError(path, line, column, "value is not finite: '" + std::string(f) + "'");
  return v;
}

double ParseOptionalNumber(std::string_view f,
                           const std::string& path,
                           int line,
                           const std::string& column) {
  for (std::string_view missing : {"", "nan", "NaN", "NAN", "-nan", "NA", "null"})
    if (f == missing) return std::numeric_limits<double>::quiet_NaN();
  return ParseNumber(f, path, line, column);
}

void CheckTimeIncreases(bool has_previous,
                        double previous,
                        double t,
                        const std::string& path,
                        int line,
                        const std::string& column) {
  if (!std::isfinite(t)) throw InputError(path, line, column, "value is not finite");
  if (has_previous && !(t > previous))
    throw InputError(path,
                     line,
                     column,
                     "time must increase strictly (previous " + std::to_string(previous) + ")");
}

void CheckRange(const Eigen::Vector3d& v,
                const RangeCheck& range,
                const std::string& path,
                int line,
                const std::array<std::string, 3>& columns) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(v[i])) throw InputError(path, line, columns[i], "value is not finite");
    if (std::abs(v[i]) > range.limit) {
      std::ostringstream msg;
      msg << range.what << " " << v[i] << " " << range.unit << " is beyond any " << range.device
          << "'s range (" << range.limit << " " << range.unit << ")";
      throw InputError(path, line, columns[i], msg.str());
    }
  }
}

Eigen::Quaterniond CheckedUnit(const Eigen::Quaterniond& q,
                               const std::string& path,
                               int line,
                               const std::string& column) {
  const double n = q.norm();
  if (!std::isfinite(n) || std::abs(n - 1.0) > kQuatNormTolerance)
    throw InputError(path,
                     line,
                     column,
                     "quaternion norm " + std::to_string(n) + " is not 1 (tolerance " +
                         std::to_string(kQuatNormTolerance) + ")");
  return std::abs(n - 1.0) > 1e-12 ? q.normalized() : q;
}

void CheckSampleCount(size_t n, const std::string& path, int line) {
  if (n < kMinRecordingSamples)
    throw InputError(path,
                     line,
                     "",
                     "too few samples: " + std::to_string(n) + " (at least " +
                         std::to_string(kMinRecordingSamples) + " needed)");
}

}  // namespace elbowcal
