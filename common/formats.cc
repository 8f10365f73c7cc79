#include "common/formats.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "common/internal/column_groups.h"
#include "common/internal/text_fields.h"
#include "common/names.h"
#include "common/rotation.h"

namespace elbowcal {
namespace {

// the header's delimiter: a tab, else a semicolon, else a comma
char DelimiterOf(const std::string& header) {
  if (header.find('\t') != std::string::npos) return '\t';
  if (header.find(';') != std::string::npos) return ';';
  return ',';
}

// the file's quaternion (a, b, c, d as stored) in the README's convention
Eigen::Quaterniond Convert(const double v[4], const ImportOptions& o, EarthFrame frame) {
  Eigen::Quaterniond q = o.quat_order == QuatOrder::kWxyz
                             ? Eigen::Quaterniond(v[0], v[1], v[2], v[3])
                             : Eigen::Quaterniond(v[3], v[0], v[1], v[2]);
  if (o.quat_kind == QuatKind::kPassive) q = q.conjugate();
  return ZUpFromFrame(frame) * q;
}

// a vector column group's three names in a file
std::array<std::string, 3> Names(const std::vector<std::string>& header,
                                 const std::vector<size_t>& cols,
                                 size_t first = 0) {
  return {header[cols[first]], header[cols[first + 1]], header[cols[first + 2]]};
}

const char* kCanonical[] = {"t",       "gyr1_x",  "gyr1_y",  "gyr1_z",  "gyr2_x",       "gyr2_y",
                            "gyr2_z",  "quat1_w", "quat1_x", "quat1_y", "quat1_z",      "quat2_w",
                            "quat2_x", "quat2_y", "quat2_z", "acc1_x",  "acc1_y",       "acc1_z",
                            "acc2_x",  "acc2_y",  "acc2_z",  "mag1_x",  "mag1_y",       "mag1_z",
                            "mag2_x",  "mag2_y",  "mag2_z",  "fe_deg",  "carrying_deg", "ps_deg"};

}  // namespace

namespace {

constexpr NameTable<QuatOrder, 2> kQuatOrders = {
    {{QuatOrder::kWxyz, "wxyz"}, {QuatOrder::kXyzw, "xyzw"}}};
constexpr NameTable<QuatKind, 2> kQuatKinds = {
    {{QuatKind::kActive, "active"}, {QuatKind::kPassive, "passive"}}};
constexpr NameTable<EarthFrame, 4> kFrames = {{{EarthFrame::kEnu, "enu"},
                                               {EarthFrame::kNwu, "nwu"},
                                               {EarthFrame::kNed, "ned"},
                                               {EarthFrame::kYup, "yup"}}};
constexpr NameTable<GyroUnit, 2> kGyroUnits = {
    {{GyroUnit::kRadPerS, "rad/s"}, {GyroUnit::kDegPerS, "deg/s"}}};
constexpr NameTable<AccUnit, 2> kAccUnits = {{{AccUnit::kMPerS2, "m/s2"}, {AccUnit::kG, "g"}}};
constexpr NameTable<FileFormat, 5> kFormats = {{{FileFormat::kElbowcal, "elbowcal"},
                                                {FileFormat::kSto, "sto"},
                                                {FileFormat::kXsens, "xsens"},
                                                {FileFormat::kRepoImu, "repoimu"},
                                                {FileFormat::kGeneric, "generic"}}};

}  // namespace

QuatOrder QuatOrderFromName(const std::string& name) {
  return ParseName(kQuatOrders, name, "quaternion order");
}
QuatKind QuatKindFromName(const std::string& name) {
  return ParseName(kQuatKinds, name, "quaternion kind");
}
EarthFrame EarthFrameFromName(const std::string& name) {
  return ParseName(kFrames, name, "earth frame");
}
FileFormat FileFormatFromName(const std::string& name) {
  return ParseName(kFormats, name, "format");
}
std::string FileFormatName(FileFormat f) { return PrintName(kFormats, f); }
GyroUnit GyroUnitFromName(const std::string& name) {
  return ParseName(kGyroUnits, name, "gyro unit");
}
AccUnit AccUnitFromName(const std::string& name) {
  return ParseName(kAccUnits, name, "accelerometer unit");
}
double RadPerSPer(GyroUnit unit) { return unit == GyroUnit::kDegPerS ? M_PI / 180.0 : 1.0; }
double MPerS2Per(AccUnit unit) { return unit == AccUnit::kG ? 9.80665 : 1.0; }

FileFormat FormatOfPath(const std::string& path, bool have_column_map) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext == ".sto") return FileFormat::kSto;
  if (ext == ".txt") return FileFormat::kXsens;
  return have_column_map ? FileFormat::kGeneric : FileFormat::kElbowcal;
}

Eigen::Quaterniond ZUpFromFrame(EarthFrame frame) {
  const double h = std::sqrt(0.5);
  switch (frame) {
    case EarthFrame::kEnu:
    case EarthFrame::kNwu:
      return Eigen::Quaterniond::Identity();
    case EarthFrame::kNed:
      // 180 deg about (1, 1, 0) / sqrt(2): (n, e, d) -> (e, n, -d)
      return Eigen::Quaterniond(0, h, h, 0);
    case EarthFrame::kYup:
      // 90 deg about x: y (up) -> z
      return Eigen::Quaterniond(h, h, 0, 0);
  }
  throw std::logic_error("ZUpFromFrame: unhandled frame");
}

std::vector<Eigen::Vector3d> RatesFromOrientations(const std::vector<double>& t,
                                                   const std::vector<Eigen::Quaterniond>& q) {
  const size_t n = q.size();
  std::vector<Eigen::Vector3d> w(n, Eigen::Vector3d::Zero());
  if (n < 2) return w;
  for (size_t k = 0; k < n; ++k) {
    const size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? n - 1 : k + 1;
    w[k] = RotationVector(q[a].conjugate() * q[b]) / (t[b] - t[a]);
  }
  return w;
}

Recording ReadOpenSimSto(const std::string& path, const ImportOptions& o) {
  const std::vector<NumberedLine> lines = ReadNumberedLines(path);
  size_t i = 0;
  while (i < lines.size() && Lower(Trim(lines[i].text)) != "endheader") ++i;
  if (i == lines.size())
    throw InputError(path, 0, "", "not an OpenSim .sto file: no 'endheader' line");
  ++i;
  while (i < lines.size() && Trim(lines[i].text).empty()) ++i;
  if (i == lines.size()) throw InputError(path, 0, "", "no column header after 'endheader'");
  const int header_line = lines[i].number;
  const std::vector<std::string> header = SplitFields(lines[i].text, '\t');
  auto column = [&](const std::string& name) -> std::optional<size_t> {
    for (size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) return c;
    return std::nullopt;
  };
  const std::optional<size_t> time = column("time");
  if (!time) throw InputError(path, header_line, "time", "required column is missing");
  std::vector<size_t> imu;
  if (o.sensors.empty()) {
    for (size_t c = 0; c < header.size() && imu.size() < 2; ++c)
      if (c != *time) imu.push_back(c);
    if (imu.size() < 2)
      throw InputError(path,
                       header_line,
                       "",
                       "two IMU columns needed, the file has " + std::to_string(imu.size()));
  } else {
    if (o.sensors.size() != 2)
      throw std::invalid_argument("{--sensors}: expected two names, NAME1,NAME2");
    for (const std::string& name : o.sensors) {
      const std::optional<size_t> c = column(name);
      if (!c) {
        std::string have;
        for (size_t k = 0; k < header.size(); ++k)
          if (k != *time) have += (have.empty() ? "" : ", ") + header[k];
        throw InputError(path, header_line, name, "no such IMU column (the file has " + have + ")");
      }
      imu.push_back(*c);
    }
  }

  Recording r;
  std::vector<int> sample_lines;
  for (++i; i < lines.size(); ++i) {
    const std::string& text = lines[i].text;
    if (Trim(text).empty()) continue;
    const int ln = lines[i].number;
    const std::vector<std::string> f = SplitFields(text, '\t');
    if (f.size() != header.size())
      throw InputError(path,
                       ln,
                       "",
                       "expected " + std::to_string(header.size()) +
                           " tab-separated fields, found " + std::to_string(f.size()));
    const double t = ParseNumber(f[*time], path, ln, "time");
    CheckTimeIncreases(!r.t_s.empty(), r.t_s.empty() ? 0.0 : r.t_s.back(), t, path, ln, "time");
    Eigen::Quaterniond q[2];
    for (int s = 0; s < 2; ++s) {
      const std::vector<std::string> parts = SplitFields(f[imu[s]], ',');
      if (parts.size() != 4)
        throw InputError(
            path, ln, header[imu[s]], "expected a quaternion 'w,x,y,z', found '" + f[imu[s]] + "'");
      double v[4];
      for (int k = 0; k < 4; ++k) v[k] = ParseNumber(parts[k], path, ln, header[imu[s]]);
      q[s] = CheckedUnit(Convert(v, o, EarthFrame::kYup), path, ln, header[imu[s]]);
    }
    r.t_s.push_back(t);
    r.q_E1S1.push_back(q[0]);
    r.q_E2S2.push_back(q[1]);
    sample_lines.push_back(ln);
  }
  r.w_S1 = RatesFromOrientations(r.t_s, r.q_E1S1);
  r.w_S2 = RatesFromOrientations(r.t_s, r.q_E2S2);
  r.rates_from_orientations = true;
  CheckRecording(r, path, sample_lines, lines.empty() ? 0 : lines.back().number);
  return r;
}

namespace {

// one Xsens MT Manager export
struct XsensFile {
  std::string path;
  double rate_hz = 0;  // from the "Update Rate" / "Sample rate" comment, 0 if none
  bool has_counter = false, has_time = false, has_acc = false, has_mag = false, has_quat = false;
  std::vector<long long> counter;  // unwrapped
  std::vector<double> time_s;      // SampleTimeFine, unwrapped, in seconds
  std::vector<Eigen::Vector3d> gyr, acc, mag;
  std::vector<Eigen::Quaterniond> quat;
  std::vector<int> line;
};

XsensFile ReadXsens(const std::string& path, const ImportOptions& o) {
  XsensFile x;
  x.path = path;
  const std::vector<NumberedLine> lines = ReadNumberedLines(path);
  size_t i = 0;
  for (; i < lines.size(); ++i) {
    const std::string s = Trim(lines[i].text);
    if (s.empty()) continue;
    if (s.rfind("//", 0) != 0) break;
    // "// Update Rate: 100.00Hz" or "// Sample rate: 100"
    const std::string l = Lower(s);
    for (const char* key : {"update rate:", "sample rate:"}) {
      const size_t p = l.find(key);
      if (p == std::string::npos) continue;
      const std::string v = Trim(l.substr(p + std::string(key).size()));
      double hz = 0;
      std::from_chars(v.data(), v.data() + v.size(), hz);
      if (hz > 0) x.rate_hz = hz;
    }
  }
  if (i == lines.size()) throw InputError(path, 0, "", "no column header (an Xsens export?)");
  const int header_line = lines[i].number;
  const char sep = DelimiterOf(lines[i].text);
  const std::vector<std::string> header = SplitFields(lines[i].text, sep);
  auto column = [&](const char* name) -> std::optional<size_t> {
    for (size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) return c;
    return std::nullopt;
  };
  auto triple = [&](const char* a, const char* b, const char* c, bool required) {
    std::vector<size_t> cols;
    for (const char* n : {a, b, c}) {
      const std::optional<size_t> k = column(n);
      if (!k) {
        if (required || !cols.empty())
          throw InputError(path, header_line, n, "required column is missing");
        return cols;
      }
      cols.push_back(*k);
    }
    return cols;
  };
  const std::vector<size_t> gyr = triple("Gyr_X", "Gyr_Y", "Gyr_Z", true);
  const std::vector<size_t> acc = triple("Acc_X", "Acc_Y", "Acc_Z", false);
  const std::vector<size_t> mag = triple("Mag_X", "Mag_Y", "Mag_Z", false);
  std::vector<size_t> quat;
  for (const char* n : {"Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3"}) {
    const std::optional<size_t> k = column(n);
    if (k)
      quat.push_back(*k);
    else if (!quat.empty())
      throw InputError(path, header_line, n, "required column is missing");
  }
  const std::optional<size_t> counter = column("PacketCounter"), fine = column("SampleTimeFine");
  x.has_counter = counter.has_value();
  x.has_time = fine.has_value();
  x.has_acc = !acc.empty();
  x.has_mag = !mag.empty();
  x.has_quat = quat.size() == 4;

  const std::array<std::string, 3> gyr_names = Names(header, gyr),
                                   acc_names = x.has_acc ? Names(header, acc)
                                                         : std::array<std::string, 3>{},
                                   mag_names = x.has_mag ? Names(header, mag)
                                                         : std::array<std::string, 3>{};
  long long counter_wraps = 0, previous_counter = -1;
  long long time_wraps = 0, previous_fine = -1;
  for (++i; i < lines.size(); ++i) {
    if (Trim(lines[i].text).empty()) continue;
    const int ln = lines[i].number;
    const std::vector<std::string> f = SplitFields(lines[i].text, sep);
    if (f.size() < header.size())
      throw InputError(path,
                       ln,
                       "",
                       "expected " + std::to_string(header.size()) + " fields, found " +
                           std::to_string(f.size()));
    auto num = [&](size_t c) { return ParseNumber(f[c], path, ln, header[c]); };
    auto vec = [&](const std::vector<size_t>& c) {
      return Eigen::Vector3d(num(c[0]), num(c[1]), num(c[2]));
    };
    // an unsigned counter of `range` values that only increases: a step back of more than half
    // the range is its wrap; any other step back, or a repeat, is a row out of order
    auto unwrap = [&](size_t column, long long range, long long* previous, long long* wraps) {
      const double v = num(column);
      if (!(v >= 0 && v < static_cast<double>(range)) || v != std::floor(v))
        throw InputError(
            path,
            ln,
            header[column],
            "expected a whole number in [0, " + std::to_string(range) + "), found " + f[column]);
      const long long c = static_cast<long long>(v);
      if (*previous >= 0 && c <= *previous) {
        if (*previous - c > range / 2) {
          *wraps += range;
        } else {
          throw InputError(path,
                           ln,
                           header[column],
                           (c == *previous ? "repeats the previous row's " : "steps back from ") +
                               std::to_string(*previous) + (c == *previous ? "" : " to ") +
                               (c == *previous ? std::string() : std::to_string(c)) +
                               ": it must increase (rows out of order, or a duplicated packet)");
        }
      }
      *previous = c;
      return c + *wraps;
    };
    // 16-bit packet counter
    if (counter) x.counter.push_back(unwrap(*counter, 65536, &previous_counter, &counter_wraps));
    // 32-bit count of 1e-4 s
    if (fine)
      x.time_s.push_back(
          1e-4 * static_cast<double>(unwrap(*fine, 4294967296LL, &previous_fine, &time_wraps)));
    x.gyr.push_back(vec(gyr));
    CheckRange(x.gyr.back(), kGyroRange, path, ln, gyr_names);
    if (x.has_acc) {
      x.acc.push_back(vec(acc));
      CheckRange(x.acc.back(), kAccRange, path, ln, acc_names);
    }
    if (x.has_mag) {
      x.mag.push_back(vec(mag));
      CheckRange(x.mag.back(), kMagRange, path, ln, mag_names);
    }
    if (x.has_quat) {
      const double v[4] = {num(quat[0]), num(quat[1]), num(quat[2]), num(quat[3])};
      x.quat.push_back(CheckedUnit(Convert(v, o, o.frame), path, ln, header[quat[0]]));
    }
    x.line.push_back(ln);
  }
  return x;
}

}  // namespace

Recording ReadXsensPair(const std::string& path1,
                        const std::string& path2,
                        const ImportOptions& o) {
  const XsensFile a = ReadXsens(path1, o), b = ReadXsens(path2, o);
  // pairs of rows: by packet counter when both have one, else row by row
  std::vector<std::pair<size_t, size_t>> pairs;
  if (a.has_counter && b.has_counter) {
    size_t j = 0;
    for (size_t i = 0; i < a.counter.size(); ++i) {
      while (j < b.counter.size() && b.counter[j] < a.counter[i]) ++j;
      if (j < b.counter.size() && b.counter[j] == a.counter[i]) pairs.emplace_back(i, j);
    }
    if (pairs.empty())
      throw InputError(path2,
                       0,
                       "PacketCounter",
                       "no packet counter in common with " + path1 + " (not recorded together?)");
  } else {
    if (a.gyr.size() != b.gyr.size())
      throw InputError(path2,
                       0,
                       "",
                       "has " + std::to_string(b.gyr.size()) + " rows, " + path1 + " has " +
                           std::to_string(a.gyr.size()) +
                           ": without PacketCounter the rows are paired one by one");
    for (size_t i = 0; i < a.gyr.size(); ++i) pairs.emplace_back(i, i);
  }
  for (const char* what : {"Acc", "Mag", "Quat"}) {
    const bool in_a = what[0] == 'A' ? a.has_acc : what[0] == 'M' ? a.has_mag : a.has_quat;
    const bool in_b = what[0] == 'A' ? b.has_acc : what[0] == 'M' ? b.has_mag : b.has_quat;
    if (in_a != in_b)
      throw InputError(in_a ? path2 : path1,
                       0,
                       std::string(what) + "_*",
                       "columns missing here but present in " + (in_a ? path1 : path2));
  }
  if (!a.has_quat && !a.has_acc)
    throw InputError(path1,
                     0,
                     "Quat_q0",
                     "required column is missing (or export Acc_* to fuse the orientations)");
  if (!a.has_time && !(a.has_counter && a.rate_hz > 0))
    throw InputError(path1,
                     0,
                     "SampleTimeFine",
                     "required column is missing (or PacketCounter with an 'Update Rate' line)");

  Recording r;
  std::vector<int> sample_lines;
  for (const auto& [i, j] : pairs) {
    const double t = a.has_time ? a.time_s[i] - a.time_s[pairs.front().first]
                                : (a.counter[i] - a.counter[pairs.front().first]) / a.rate_hz;
    CheckTimeIncreases(!r.t_s.empty(),
                       r.t_s.empty() ? 0.0 : r.t_s.back(),
                       t,
                       path1,
                       a.line[i],
                       a.has_time ? "SampleTimeFine" : "PacketCounter");
    r.t_s.push_back(t);
    sample_lines.push_back(a.line[i]);
    r.w_S1.push_back(a.gyr[i]);
    r.w_S2.push_back(b.gyr[j]);
    if (a.has_quat) r.q_E1S1.push_back(a.quat[i]), r.q_E2S2.push_back(b.quat[j]);
    if (a.has_acc) r.acc_S1.push_back(a.acc[i]), r.acc_S2.push_back(b.acc[j]);
    if (a.has_mag) r.mag_S1.push_back(a.mag[i]), r.mag_S2.push_back(b.mag[j]);
  }
  CheckRecording(r, path1, sample_lines, a.line.empty() ? 0 : a.line.back());
  return r;
}

namespace {

// One RepoIMU file: per data row its line, time, acc, gyro, mag.
struct RepoImuFile {
  std::vector<int> line;
  std::vector<double> t;
  std::vector<Eigen::Vector3d> acc, gyr, mag;
};

RepoImuFile ReadRepoImu(const std::string& path) {
  const std::vector<NumberedLine> lines = ReadNumberedLines(path);
  if (lines.size() < 2 || lines[0].text.rfind("Time;", 0) != 0)
    throw InputError(
        path,
        1,
        "",
        "not a RepoIMU export: expected a first row 'Time;Vicon Orientation;...' and a "
        "row of units");
  // the group names' positions: Time, Vicon Orientation (4), IMU Acceleration, Gyroscope,
  // Magnetometer (3 each)
  const std::vector<std::string> groups = SplitFields(lines[0].text, ';');
  const char* expected[] = {"Time",
                            "Vicon Orientation",
                            "",
                            "",
                            "",
                            "IMU Acceleration",
                            "",
                            "",
                            "IMU Gyroscope",
                            "",
                            "",
                            "IMU Magnetometer"};
  for (size_t i = 0; i < std::size(expected); ++i)
    if (i >= groups.size() || Trim(groups[i]) != expected[i])
      throw InputError(path,
                       1,
                       i < groups.size() ? groups[i] : "",
                       std::string("expected the column group '") + expected[i] + "' in field " +
                           std::to_string(i + 1));
  static const char* kNames[14] = {"Time",
                                   "Vicon W",
                                   "Vicon X",
                                   "Vicon Y",
                                   "Vicon Z",
                                   "IMU Acceleration X",
                                   "IMU Acceleration Y",
                                   "IMU Acceleration Z",
                                   "IMU Gyroscope X",
                                   "IMU Gyroscope Y",
                                   "IMU Gyroscope Z",
                                   "IMU Magnetometer X",
                                   "IMU Magnetometer Y",
                                   "IMU Magnetometer Z"};
  RepoImuFile f;
  for (size_t i = 2; i < lines.size(); ++i) {
    if (Trim(lines[i].text).empty()) continue;
    const std::vector<std::string> fields = SplitFields(lines[i].text, ';');
    if (fields.size() < 14)
      throw InputError(path,
                       lines[i].number,
                       "",
                       "expected 14 fields (time, 4 Vicon, 3 each of acc, gyro, mag), got " +
                           std::to_string(fields.size()));
    double v[14];
    // (the optical columns are not the IMU's and are not read: exports carry glitches there)
    for (int c = 0; c < 14; ++c)
      if (c == 0 || c > 4) v[c] = ParseNumber(fields[c], path, lines[i].number, kNames[c]);
    f.line.push_back(lines[i].number);
    f.t.push_back(v[0]);
    f.acc.emplace_back(v[5], v[6], v[7]);
    f.gyr.emplace_back(v[8], v[9], v[10]);
    f.mag.emplace_back(v[11], v[12], v[13]);
  }
  return f;
}

}  // namespace

Recording ReadRepoImuPair(const std::string& path1,
                          const std::string& path2,
                          const ImportOptions& o) {
  const RepoImuFile a = ReadRepoImu(path1), b = ReadRepoImu(path2);
  if (a.t.size() != b.t.size())
    throw InputError(path2,
                     0,
                     "Time",
                     "has " + std::to_string(b.t.size()) + " rows, " + path1 + " has " +
                         std::to_string(a.t.size()) + ": the two files are paired row by row");
  Recording r;
  std::vector<int> sample_lines;
  for (size_t i = 0; i < a.t.size(); ++i) {
    if (std::abs(a.t[i] - b.t[i]) > 1e-9 * std::max(1.0, std::abs(a.t[i])))
      throw InputError(path2,
                       b.line[i],
                       "Time",
                       "differs from " + path1 + "'s on its line " + std::to_string(a.line[i]) +
                           ": the two files must share the time column");
    if (!r.t_s.empty() && a.t[i] == r.t_s.back() && o.drop_glitches) {
      if (r.glitch_rows++ == 0) r.first_glitch_line = a.line[i];
      continue;
    }
    if (!r.t_s.empty() && a.t[i] == r.t_s.back())
      throw InputError(path1,
                       a.line[i],
                       "Time",
                       "repeats the previous time stamp (the logger's repeat): drop such rows "
                       "with {--drop-glitches}");
    CheckTimeIncreases(
        !r.t_s.empty(), r.t_s.empty() ? 0.0 : r.t_s.back(), a.t[i], path1, a.line[i], "Time");
    r.t_s.push_back(a.t[i]);
    sample_lines.push_back(a.line[i]);
    r.w_S1.push_back(a.gyr[i]);
    r.w_S2.push_back(b.gyr[i]);
    r.acc_S1.push_back(a.acc[i]);
    r.acc_S2.push_back(b.acc[i]);
    r.mag_S1.push_back(a.mag[i]);
    r.mag_S2.push_back(b.mag[i]);
  }
  CheckRecording(r, path1, sample_lines, a.line.empty() ? 0 : a.line.back());
  return r;
}

// A glitch of an optical or exported orientation file (ImportOptions::drop_glitches): a row
// repeating the previous row's time stamp, or a quaternion that is not a unit one (a marker
// lost: norms of 0.1 to 0.97 in public optical data). qa, qb: the row's quaternions, or null.
bool IsGlitch(const Recording& r, double t, const double* qa, const double* qb) {
  if (!r.t_s.empty() && t == r.t_s.back()) return true;
  for (const double* q : {qa, qb}) {
    if (!q) continue;
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(std::abs(norm - 1) <= kQuatNormTolerance)) return true;
  }
  return false;
}

namespace {

// A generic CSV's header resolved: each elbowcal column's index in the file (its name mapped by
// --columns, else its own), which groups are present, the rules checked (a group all or none, t
// always, gyros for both sensors or neither, quaternions where the gyros are missing, quaternions
// or accelerometers).
struct GenericLayout {
  std::map<std::string, size_t> col;
  bool gyro = false, quat = false, acc = false, mag = false, ref = false;
};

GenericLayout ResolveGenericColumns(const std::vector<std::string>& header,
                                    const ImportOptions& o,
                                    const std::string& path,
                                    int header_line) {
  GenericLayout layout;
  std::map<std::string, size_t>& col = layout.col;
  for (const char* name : kCanonical) {
    const auto m = o.columns.find(name);
    const std::string file_name = m == o.columns.end() ? name : m->second;
    const auto it = std::find(header.begin(), header.end(), file_name);
    if (it != header.end())
      col[name] = static_cast<size_t>(it - header.begin());
    else if (m != o.columns.end())
      throw InputError(
          path, header_line, file_name, std::string("column missing (mapped to ") + name + ")");
  }
  // the rules (common/internal/column_groups.h), the columns named as the file has them; the
  // gyros may be missing where quaternions are
  const ColumnLayout rules(
      col,
      [&](const std::string& name) {
        const auto m = o.columns.find(name);
        return m == o.columns.end() ? name : m->second;
      },
      ColumnRules{.gyro_required = false},
      path,
      header_line);
  const bool g1 = rules.has(kGyro1Columns), has_quat = rules.has(kQuatColumns),
             has_acc = rules.has(kAccColumns), has_mag = rules.has(kMagColumns),
             has_ref = rules.has(kReferenceColumns);
  layout.gyro = g1;
  layout.quat = has_quat;
  layout.acc = has_acc;
  layout.mag = has_mag;
  layout.ref = has_ref;
  return layout;
}

}  // namespace

Recording ReadGenericCsv(const std::string& path, const ImportOptions& o) {
  for (const auto& entry : o.columns) {
    const std::string& name = entry.first;  // (clang 14 cannot capture a structured binding)
    if (std::find_if(std::begin(kCanonical), std::end(kCanonical), [&](const char* c) {
          return name == c;
        }) == std::end(kCanonical)) {
      std::string accepted;
      for (const char* c : kCanonical) accepted += (accepted.empty() ? "" : ", ") + std::string(c);
      throw std::invalid_argument("{--columns}: '" + name +
                                  "' is not an elbowcal column (accepted: " + accepted + ")");
    }
  }
  const std::vector<NumberedLine> lines = ReadNumberedLines(path);
  size_t i = 0;
  while (i < lines.size() && (Trim(lines[i].text).empty() || Trim(lines[i].text)[0] == '#')) ++i;
  if (i == lines.size()) throw InputError(path, 0, "", "no header row (expected column names)");
  const int header_line = lines[i].number;
  const char sep = DelimiterOf(lines[i].text);
  const std::vector<std::string> header = SplitFields(lines[i].text, sep);
  const GenericLayout layout = ResolveGenericColumns(header, o, path, header_line);
  const std::map<std::string, size_t>& col = layout.col;
  const bool g1 = layout.gyro, has_quat = layout.quat, has_acc = layout.acc, has_mag = layout.mag,
             has_ref = layout.ref;
  Recording r;
  r.has_reference = has_ref;
  // the file's names of a group's three columns, once (not per line)
  auto names = [&](const char* x, const char* y, const char* z) {
    return col.count(x)
               ? std::array<std::string, 3>{header[col.at(x)], header[col.at(y)], header[col.at(z)]}
               : std::array<std::string, 3>{};
  };
  const std::array<std::string, 3> gyr1 = names("gyr1_x", "gyr1_y", "gyr1_z"),
                                   gyr2 = names("gyr2_x", "gyr2_y", "gyr2_z"),
                                   acc1 = names("acc1_x", "acc1_y", "acc1_z"),
                                   acc2 = names("acc2_x", "acc2_y", "acc2_z"),
                                   mag1 = names("mag1_x", "mag1_y", "mag1_z"),
                                   mag2 = names("mag2_x", "mag2_y", "mag2_z");
  const double gyro_scale = RadPerSPer(o.gyro_unit), acc_scale = MPerS2Per(o.acc_unit);
  std::vector<int> sample_lines;
  for (++i; i < lines.size(); ++i) {
    const std::string s = Trim(lines[i].text);
    if (s.empty() || s[0] == '#') continue;
    const int ln = lines[i].number;
    const std::vector<std::string> f = SplitFields(lines[i].text, sep);
    if (f.size() != header.size())
      throw InputError(path,
                       ln,
                       "",
                       "expected " + std::to_string(header.size()) + " fields, found " +
                           std::to_string(f.size()));
    // (a row with a missing IMU value is a lost sample, RowValues; t itself must be a number)
    RowValues row(path, ln);
    auto num = [&](const char* name) { return row.Parse(f[col.at(name)], header[col.at(name)]); };
    // (the components in column order, so that the first missing one is named)
    auto vec = [&](const char* x, const char* y, const char* z) {
      const double vx = num(x), vy = num(y), vz = num(z);
      return Eigen::Vector3d(vx, vy, vz);
    };
    const double t = ParseNumber(f[col.at("t")], path, ln, header[col.at("t")]) * o.time_scale;
    Eigen::Vector3d w1 = Eigen::Vector3d::Zero(), w2 = w1, a1 = w1, a2 = w1, m1 = w1, m2 = w1;
    double qa[4], qb[4];
    if (g1) w1 = vec("gyr1_x", "gyr1_y", "gyr1_z"), w2 = vec("gyr2_x", "gyr2_y", "gyr2_z");
    w1 *= gyro_scale;
    w2 *= gyro_scale;
    if (has_quat) {
      const char* names1[4] = {"quat1_w", "quat1_x", "quat1_y", "quat1_z"};
      const char* names2[4] = {"quat2_w", "quat2_x", "quat2_y", "quat2_z"};
      for (int c = 0; c < 4; ++c) qa[c] = num(names1[c]), qb[c] = num(names2[c]);
    }
    if (has_acc) a1 = vec("acc1_x", "acc1_y", "acc1_z"), a2 = vec("acc2_x", "acc2_y", "acc2_z");
    a1 *= acc_scale;
    a2 *= acc_scale;
    if (has_mag) m1 = vec("mag1_x", "mag1_y", "mag1_z"), m2 = vec("mag2_x", "mag2_y", "mag2_z");
    if (row.lost()) {
      row.Drop(&r);
      continue;
    }
    if (o.drop_glitches && IsGlitch(r, t, has_quat ? qa : nullptr, has_quat ? qb : nullptr)) {
      if (r.glitch_rows++ == 0) r.first_glitch_line = ln;
      continue;
    }
    if (!r.t_s.empty() && t == r.t_s.back())
      throw InputError(path,
                       ln,
                       header[col.at("t")],
                       "repeats the previous time stamp (the logger's repeat): drop such rows "
                       "with {--drop-glitches}");
    CheckTimeIncreases(
        !r.t_s.empty(), r.t_s.empty() ? 0.0 : r.t_s.back(), t, path, ln, header[col.at("t")]);
    r.t_s.push_back(t);
    sample_lines.push_back(ln);
    if (g1) {
      r.w_S1.push_back(w1);
      r.w_S2.push_back(w2);
      CheckRange(r.w_S1.back(), kGyroRange, path, ln, gyr1);
      CheckRange(r.w_S2.back(), kGyroRange, path, ln, gyr2);
    }
    if (has_quat) {
      r.q_E1S1.push_back(CheckedUnit(Convert(qa, o, o.frame), path, ln, header[col.at("quat1_w")]));
      r.q_E2S2.push_back(CheckedUnit(Convert(qb, o, o.frame), path, ln, header[col.at("quat2_w")]));
    }
    if (has_acc) {
      r.acc_S1.push_back(a1);
      r.acc_S2.push_back(a2);
      CheckRange(r.acc_S1.back(), kAccRange, path, ln, acc1);
      CheckRange(r.acc_S2.back(), kAccRange, path, ln, acc2);
    }
    if (has_mag) {
      r.mag_S1.push_back(m1);
      r.mag_S2.push_back(m2);
      CheckRange(r.mag_S1.back(), kMagRange, path, ln, mag1);
      CheckRange(r.mag_S2.back(), kMagRange, path, ln, mag2);
    }
    if (has_ref) {
      auto optional = [&](const char* name) {
        return ParseOptionalNumber(f[col.at(name)], path, ln, header[col.at(name)]);
      };
      r.ref_fe_deg.push_back(optional("fe_deg"));
      r.ref_carrying_deg.push_back(optional("carrying_deg"));
      r.ref_ps_deg.push_back(optional("ps_deg"));
    }
  }
  if (!g1) {
    r.w_S1 = RatesFromOrientations(r.t_s, r.q_E1S1);
    r.w_S2 = RatesFromOrientations(r.t_s, r.q_E2S2);
    r.rates_from_orientations = true;
  }
  CheckRecording(r, path, sample_lines, lines.empty() ? 0 : lines.back().number);
  return r;
}

void CheckImportOptions(FileFormat format, const ImportOptions& o) {
  const ImportOptions defaults;
  if (format == FileFormat::kElbowcal &&
      (o.quat_order != defaults.quat_order || o.quat_kind != defaults.quat_kind ||
       o.frame != defaults.frame))
    throw std::invalid_argument(
        "{--quat-order}, {--quat-kind} and {--frame} convert other programs' files: elbowcal's "
        "CSV is in the README's convention (use {--format generic} to read this one as "
        "another's)");
  if (format != FileFormat::kGeneric &&
      (o.gyro_unit != defaults.gyro_unit || o.acc_unit != defaults.acc_unit ||
       o.time_scale != defaults.time_scale))
    throw std::invalid_argument(
        "{--gyro-unit}, {--acc-unit} and {--time-scale} convert a generic CSV ({--columns}, "
        "{--format generic}); elbowcal's CSV, .sto, Xsens and RepoIMU exports have fixed units");
  if (!o.sensors.empty() && format != FileFormat::kSto)
    throw std::invalid_argument("{--sensors} names the two IMU columns of an OpenSim .sto; " +
                                FileFormatName(format) + " files have one pair of sensors");
  if (o.drop_glitches && format != FileFormat::kRepoImu && format != FileFormat::kGeneric)
    throw std::invalid_argument(
        "{--drop-glitches} drops the glitch rows of a RepoIMU export or a generic CSV (repeated "
        "time stamps, non-unit quaternions); elbowcal's CSV, .sto and Xsens exports refuse them");
}

Recording ReadRecordingAs(FileFormat format,
                          const std::vector<std::string>& paths,
                          const ImportOptions& options) {
  const size_t need = format == FileFormat::kXsens || format == FileFormat::kRepoImu ? 2 : 1;
  if (paths.size() != need)
    throw std::invalid_argument("format " + FileFormatName(format) + " needs " +
                                std::to_string(need) +
                                (need == 1 ? " file" : " files (one per sensor)") + ", got " +
                                std::to_string(paths.size()));
  switch (format) {
    case FileFormat::kElbowcal:
      return ReadRecordingCsv(paths[0]);
    case FileFormat::kSto:
      return ReadOpenSimSto(paths[0], options);
    case FileFormat::kXsens:
      return ReadXsensPair(paths[0], paths[1], options);
    case FileFormat::kRepoImu:
      return ReadRepoImuPair(paths[0], paths[1], options);
    case FileFormat::kGeneric:
      return ReadGenericCsv(paths[0], options);
  }
  throw std::logic_error("ReadRecordingAs: unhandled format");
}

std::string AnglesToMot(const std::vector<double>& t,
                        const std::vector<double>& fe,
                        const std::vector<double>& carrying,
                        const std::vector<double>& ps,
                        const std::vector<double>& delta,
                        const std::string& name) {
  std::string out = name + "\nversion=1\nnRows=" + std::to_string(t.size()) +
                    "\nnColumns=5\ninDegrees=yes\nendheader\n"
                    "time\telbow_flexion\tcarrying_angle\tpro_sup\theading_offset\n";
  char buf[32];
  auto put = [&](double x, char end) {
    const auto [p, ec] = std::to_chars(buf, buf + sizeof(buf), x);
    out.append(buf, p);
    out += end;
  };
  for (size_t k = 0; k < t.size(); ++k) {
    put(t[k], '\t');
    put(fe[k], '\t');
    put(carrying[k], '\t');
    put(ps[k], '\t');
    put(delta[k], '\n');
  }
  return out;
}

}  // namespace elbowcal
