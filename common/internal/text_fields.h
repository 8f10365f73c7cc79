// The text layer every recording reader shares (internal: not installed): lines, fields, numbers,
// and the checks of one sample's values, each throwing InputError with the file, line and column.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "common/recording.h"

namespace elbowcal {

std::string Trim(std::string_view s);
std::string Lower(std::string s);
// fields separated by sep, each trimmed; a trailing separator gives an empty last field
std::vector<std::string> SplitFields(const std::string& line, char sep);
// the same as views into line (valid while it is), into *fields (reused: no allocation per line)
void SplitFieldViews(std::string_view line, char sep, std::vector<std::string_view>* fields);
// blank, or a comment starting with '#'
bool IsBlankOrComment(const std::string& line);
// removes a trailing '\r' and, on the first line (line_number 1), a UTF-8 byte order mark
void CleanLine(int line_number, std::string* line);

// a text file's lines with their numbers (1-based), cleaned (CleanLine)
struct NumberedLine {
  int number;
  std::string text;
};
std::vector<NumberedLine> ReadNumberedLines(const std::string& path);

// the whole field as a finite number, else InputError "not a number" / "value is not finite"
double ParseNumber(std::string_view field,
                   const std::string& path,
                   int line,
                   const std::string& column);

// the same for a value that may be missing (an optical reference whose markers were occluded):
// an empty field, nan, NaN, NA or null gives NaN
double ParseOptionalNumber(std::string_view field,
                           const std::string& path,
                           int line,
                           const std::string& column);

// The checks of one sample's values (the reader's and CheckRecording's, written once).
// t must exceed the previous sample's time (has_previous false: the first sample)
void CheckTimeIncreases(bool has_previous,
                        double previous,
                        double t,
                        const std::string& path,
                        int line,
                        const std::string& column);
// every component finite and within +-limit: "<what> <value> <unit> is beyond any <device>'s
// range (<limit> <unit>)"; columns: the three components' names
struct RangeCheck {
  double limit;
  const char* what;
  const char* unit;
  const char* device;
};
inline constexpr RangeCheck kGyroRange = {kMaxGyroRadS, "angular rate", "rad/s", "gyroscope"};
inline constexpr RangeCheck kAccRange = {kMaxAccMS2, "specific force", "m/s^2", "accelerometer"};
inline constexpr RangeCheck kMagRange = {1e12, "magnetic field", "(any unit)", "magnetometer"};
void CheckRange(const Eigen::Vector3d& v,
                const RangeCheck& range,
                const std::string& path,
                int line,
                const std::array<std::string, 3>& columns);
// a norm within kQuatNormTolerance of 1; returns the quaternion renormalized where it is not
// unit already (to 1e-12: unit ones pass bitwise, so that files round trip)
Eigen::Quaterniond CheckedUnit(const Eigen::Quaterniond& q,
                               const std::string& path,
                               int line,
                               const std::string& column);
// at least kMinRecordingSamples samples
void CheckSampleCount(size_t n, const std::string& path, int line);

}  // namespace elbowcal
