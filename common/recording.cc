#include "common/recording.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "common/internal/column_groups.h"
#include "common/internal/text_fields.h"

namespace elbowcal {
namespace {

// the three components' names of a vector column group: "gyr1" -> gyr1_x, gyr1_y, gyr1_z
std::array<std::string, 3> Components(const std::string& group) {
  return {group + "_x", group + "_y", group + "_z"};
}

}  // namespace

InputError::InputError(std::string file, int line, std::string column, const std::string& reason)
    : std::runtime_error([&] {
        // appended piece by piece (operator+ chains trip a GCC 12 -Wrestrict false positive)
        std::string where = file;
        if (line > 0) where.append(":").append(std::to_string(line));
        if (!column.empty()) where.append(": column '").append(column).append("'");
        return where.append(": ").append(reason);
      }()),
      file_(std::move(file)),
      line_(line),
      column_(std::move(column)) {}

double Recording::rate_hz() const {
  if (t_s.size() < 2) return 0.0;
  std::vector<double> dt(t_s.size() - 1);
  for (size_t k = 0; k + 1 < t_s.size(); ++k) dt[k] = t_s[k + 1] - t_s[k];
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return 1.0 / dt[dt.size() / 2];
}

std::vector<TimeGap> Recording::TimeGaps() const {
  std::vector<TimeGap> gaps;
  if (t_s.size() < 3) return gaps;
  const double step = 1.0 / rate_hz();
  for (size_t k = 1; k < t_s.size(); ++k) {
    const double dt = t_s[k] - t_s[k - 1];
    if (dt < kTimeGapFactor * step) continue;
    gaps.push_back({k, dt, static_cast<size_t>(std::max(1.0, std::round(dt / step) - 1))});
  }
  return gaps;
}

Recording Recording::Slice(size_t begin, size_t end) const {
  end = std::min(end, size());
  begin = std::min(begin, end);
  std::vector<size_t> indices(end - begin);
  for (size_t i = 0; i < indices.size(); ++i) indices[i] = begin + i;
  return Select(indices);
}

Recording Recording::Select(const std::vector<size_t>& indices) const {
  auto pick = [&](const auto& v) { return SelectIndices(v, indices); };
  Recording r;
  r.t_s = pick(t_s);
  r.w_S1 = pick(w_S1);
  r.w_S2 = pick(w_S2);
  r.q_E1S1 = pick(q_E1S1);
  r.q_E2S2 = pick(q_E2S2);
  r.acc_S1 = pick(acc_S1);
  r.acc_S2 = pick(acc_S2);
  r.mag_S1 = pick(mag_S1);
  r.mag_S2 = pick(mag_S2);
  r.rates_from_orientations = rates_from_orientations;
  r.has_reference = has_reference;
  if (has_reference) {
    r.ref_fe_deg = pick(ref_fe_deg);
    r.ref_carrying_deg = pick(ref_carrying_deg);
    r.ref_ps_deg = pick(ref_ps_deg);
  }
  return r;
}

Recording Recording::PairSensor2Later(long rows) const {
  const size_t m = static_cast<size_t>(std::labs(rows));
  if (m + 2 > size())
    throw std::invalid_argument("sensor 2's lag of " + std::to_string(rows) +
                                " samples leaves fewer than two of the recording's " +
                                std::to_string(size()));
  std::vector<size_t> one, two;
  for (size_t k = 0; k + m < size(); ++k) {
    one.push_back(rows >= 0 ? k : k + m);
    two.push_back(rows >= 0 ? k + m : k);
  }
  Recording r = Select(one);
  const Recording s2 = Select(two);
  r.w_S2 = s2.w_S2;
  r.q_E2S2 = s2.q_E2S2;
  r.acc_S2 = s2.acc_S2;
  r.mag_S2 = s2.mag_S2;
  return r;
}

size_t Recording::ReferenceMissing() const {
  if (!has_reference) return 0;
  return std::count_if(
      ref_fe_deg.begin(), ref_fe_deg.end(), [](double v) { return std::isnan(v); });
}

double RowValues::Parse(std::string_view field, const std::string& column) {
  const double v = ParseOptionalNumber(field, path_, line_, column);
  if (std::isnan(v) && missing_column_.empty()) missing_column_ = column;
  return v;
}

void RowValues::Drop(Recording* rec) const {
  if (rec->dropped_rows++ == 0)
    rec->first_dropped_line = line_, rec->first_dropped_column = missing_column_;
}

Recording ReadRecordingCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open recording");
  return ReadRecordingCsv(in, path);
}

Recording ReadRecordingCsv(std::istream& in, const std::string& path) {
  // header: the first line that is neither blank nor a comment
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    CleanLine(++line_no, &line);
    if (IsBlankOrComment(line)) continue;
    header = SplitFields(line, ',');
    break;
  }
  if (header.empty()) throw InputError(path, 0, "", "no header row (expected column names)");
  const int header_line = line_no;

  std::map<std::string, size_t> index;
  for (size_t c = 0; c < header.size(); ++c) {
    if (!index.emplace(header[c], c).second && !header[c].empty())
      throw InputError(path, header_line, header[c], "column appears twice in the header");
  }
  const ColumnLayout layout(
      index, [](const std::string& name) { return name; }, ColumnRules{}, path, header_line);
  std::vector<size_t> base = {layout.at("t")};
  for (const ColumnGroup* g : {&kGyro1Columns, &kGyro2Columns})
    for (size_t c : layout.columns(*g)) base.push_back(c);
  const std::vector<size_t>& quat_cols = layout.columns(kQuatColumns);
  const std::vector<size_t>& acc_cols = layout.columns(kAccColumns);
  const std::vector<size_t>& mag_cols = layout.columns(kMagColumns);
  Recording rec;
  rec.has_reference = layout.has(kReferenceColumns);
  std::array<size_t, 3> ref{};
  if (rec.has_reference) std::copy_n(layout.columns(kReferenceColumns).begin(), 3, ref.begin());

  std::vector<int> lines;  // each sample's line, for CheckRecording's messages
  std::vector<std::string_view> fields;
  while (std::getline(in, line)) {
    CleanLine(++line_no, &line);
    if (IsBlankOrComment(line)) continue;
    SplitFieldViews(line, ',', &fields);
    if (fields.size() != header.size())
      throw InputError(path,
                       line_no,
                       "",
                       "expected " + std::to_string(header.size()) + " fields, found " +
                           std::to_string(fields.size()));
    // (a row with a missing IMU value is a lost sample, RowValues; t itself must be a number)
    RowValues row(path, line_no);
    auto parse = [&](size_t c) { return row.Parse(fields[c], header[c]); };
    // (the components in column order, so that the first missing one is named)
    auto vec3 = [&](const std::vector<size_t>& cols, size_t first) {
      const double x = parse(cols[first]), y = parse(cols[first + 1]), z = parse(cols[first + 2]);
      return Eigen::Vector3d(x, y, z);
    };
    auto quat = [&](size_t first) {
      const double w = parse(quat_cols[first]), x = parse(quat_cols[first + 1]),
                   y = parse(quat_cols[first + 2]), z = parse(quat_cols[first + 3]);
      return Eigen::Quaterniond(w, x, y, z);
    };
    const double t = ParseNumber(fields[base[0]], path, line_no, header[base[0]]);
    const Eigen::Vector3d w1 = vec3(base, 1), w2 = vec3(base, 4);
    Eigen::Quaterniond q1, q2;
    Eigen::Vector3d a1, a2, m1, m2;
    if (!quat_cols.empty()) q1 = quat(0), q2 = quat(4);
    if (!acc_cols.empty()) a1 = vec3(acc_cols, 0), a2 = vec3(acc_cols, 3);
    if (!mag_cols.empty()) m1 = vec3(mag_cols, 0), m2 = vec3(mag_cols, 3);
    if (row.lost()) {
      row.Drop(&rec);
      continue;
    }
    rec.t_s.push_back(t);
    rec.w_S1.push_back(w1);
    rec.w_S2.push_back(w2);
    if (!quat_cols.empty()) {
      rec.q_E1S1.push_back(q1);
      rec.q_E2S2.push_back(q2);
    }
    if (!acc_cols.empty()) {
      rec.acc_S1.push_back(a1);
      rec.acc_S2.push_back(a2);
    }
    if (!mag_cols.empty()) {
      rec.mag_S1.push_back(m1);
      rec.mag_S2.push_back(m2);
    }
    if (rec.has_reference) {
      auto optional = [&](size_t c) {
        return ParseOptionalNumber(fields[c], path, line_no, header[c]);
      };
      rec.ref_fe_deg.push_back(optional(ref[0]));
      rec.ref_carrying_deg.push_back(optional(ref[1]));
      rec.ref_ps_deg.push_back(optional(ref[2]));
    }
    lines.push_back(line_no);
  }
  CheckRecording(rec, path, lines, line_no);
  return rec;
}

void CheckRecording(Recording& rec,
                    const std::string& source,
                    const std::vector<int>& lines,
                    int last_line) {
  const size_t n = rec.size();
  // rows dropped for a missing value until too few are left: the column named, not the count
  if (rec.dropped_rows > 0 && n < kMinRecordingSamples)
    throw InputError(source,
                     rec.first_dropped_line,
                     rec.first_dropped_column,
                     "value missing (empty or nan) in " + std::to_string(rec.dropped_rows) +
                         " rows, which are dropped as lost samples: " + std::to_string(n) +
                         " left (at least " + std::to_string(kMinRecordingSamples) + " needed)");
  auto length = [&](size_t m, const char* name, bool optional) {
    if ((optional && m == 0) || m == n) return;
    throw InputError(
        source, 0, name, "has " + std::to_string(m) + " samples, t has " + std::to_string(n));
  };
  length(rec.w_S1.size(), "gyr1", false);
  length(rec.w_S2.size(), "gyr2", false);
  length(rec.q_E1S1.size(), "quat1", true);
  length(rec.q_E2S2.size(), "quat2", rec.q_E1S1.empty());
  length(rec.acc_S1.size(), "acc1", true);
  length(rec.acc_S2.size(), "acc2", rec.acc_S1.empty());
  length(rec.mag_S1.size(), "mag1", true);
  length(rec.mag_S2.size(), "mag2", rec.mag_S1.empty());
  if (rec.q_E1S1.size() != rec.q_E2S2.size()) throw InputError(source, 0, "quat2", "missing");
  if (rec.acc_S1.size() != rec.acc_S2.size()) throw InputError(source, 0, "acc2", "missing");
  if (rec.mag_S1.size() != rec.mag_S2.size()) throw InputError(source, 0, "mag2", "missing");
  if (!rec.has_quat() && !rec.has_acc())
    throw InputError(source, 0, "quat1", "required (or acc1 and acc2 to fuse orientations)");
  if (rec.has_mag() && !rec.has_acc())
    throw InputError(source, 0, "acc1", "required with mag1 and mag2");
  if (rec.has_reference) {
    length(rec.ref_fe_deg.size(), "fe_deg", false);
    length(rec.ref_carrying_deg.size(), "carrying_deg", false);
    length(rec.ref_ps_deg.size(), "ps_deg", false);
  }
  // the components' names, once (not per sample)
  const std::array<std::string, 3> gyr1 = Components("gyr1"), gyr2 = Components("gyr2"),
                                   acc1 = Components("acc1"), acc2 = Components("acc2"),
                                   mag1 = Components("mag1"), mag2 = Components("mag2");
  for (size_t k = 0; k < n; ++k) {
    const int line = k < lines.size() ? lines[k] : static_cast<int>(k) + 1;
    CheckTimeIncreases(k > 0, k > 0 ? rec.t_s[k - 1] : 0.0, rec.t_s[k], source, line, "t");
    CheckRange(rec.w_S1[k], kGyroRange, source, line, gyr1);
    CheckRange(rec.w_S2[k], kGyroRange, source, line, gyr2);
    if (rec.has_acc()) {
      CheckRange(rec.acc_S1[k], kAccRange, source, line, acc1);
      CheckRange(rec.acc_S2[k], kAccRange, source, line, acc2);
    }
    if (rec.has_mag()) {
      CheckRange(rec.mag_S1[k], kMagRange, source, line, mag1);
      CheckRange(rec.mag_S2[k], kMagRange, source, line, mag2);
    }
    if (rec.has_quat()) {
      rec.q_E1S1[k] = CheckedUnit(rec.q_E1S1[k], source, line, "quat1_w");
      rec.q_E2S2[k] = CheckedUnit(rec.q_E2S2[k], source, line, "quat2_w");
    }
    if (rec.has_reference) {
      // a sample missing any of the three has none
      bool missing = false;
      for (auto [v, name] : {std::pair{rec.ref_fe_deg[k], "fe_deg"},
                             std::pair{rec.ref_carrying_deg[k], "carrying_deg"},
                             std::pair{rec.ref_ps_deg[k], "ps_deg"}}) {
        if (std::isnan(v))
          missing = true;
        else if (!std::isfinite(v))
          throw InputError(source, line, name, "value is not finite");
      }
      if (missing)
        rec.ref_fe_deg[k] = rec.ref_carrying_deg[k] = rec.ref_ps_deg[k] =
            std::numeric_limits<double>::quiet_NaN();
    }
  }
  // reference columns without a single value: no reference
  if (rec.has_reference && n > 0 && rec.ReferenceMissing() == n) {
    rec.has_reference = false;
    rec.ref_fe_deg.clear();
    rec.ref_carrying_deg.clear();
    rec.ref_ps_deg.clear();
  }
  CheckSampleCount(n, source, last_line);
}

std::string RecordingToCsv(const Recording& rec) {
  std::string out;
  out.reserve(rec.size() * 420 + 256);
  out +=
      "# elbowcal recording: gyr [rad/s] in sensor coordinates, quat = q_EiSi (Hamilton, w "
      "first)";
  if (rec.has_acc()) out += ", acc [m/s^2] specific force";
  if (rec.has_mag()) out += ", mag [uT]";
  out += "\n";
  // the groups in the reader's order (common/internal/column_groups.h)
  out += "t";
  for (const ColumnGroup* g : {&kGyro1Columns, &kGyro2Columns})
    for (const std::string& name : g->names) out += "," + name;
  auto group = [&](bool present, const ColumnGroup& g) {
    if (present)
      for (const std::string& name : g.names) out += "," + name;
  };
  group(rec.has_quat(), kQuatColumns);
  group(rec.has_acc(), kAccColumns);
  group(rec.has_mag(), kMagColumns);
  group(rec.has_reference, kReferenceColumns);
  out += '\n';
  char buf[32];
  bool first = true;
  auto put = [&](double x) {
    if (!first) out += ',';
    first = false;
    const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), x);  // shortest round trip
    out.append(buf, end);
  };
  auto put3 = [&](const Eigen::Vector3d& v) { put(v.x()), put(v.y()), put(v.z()); };
  auto put4 = [&](const Eigen::Quaterniond& q) { put(q.w()), put(q.x()), put(q.y()), put(q.z()); };
  for (size_t k = 0; k < rec.size(); ++k) {
    first = true;
    put(rec.t_s[k]);
    put3(rec.w_S1[k]);
    put3(rec.w_S2[k]);
    if (rec.has_quat()) put4(rec.q_E1S1[k]), put4(rec.q_E2S2[k]);
    if (rec.has_acc()) put3(rec.acc_S1[k]), put3(rec.acc_S2[k]);
    if (rec.has_mag()) put3(rec.mag_S1[k]), put3(rec.mag_S2[k]);
    if (rec.has_reference) {
      put(rec.ref_fe_deg[k]);
      put(rec.ref_carrying_deg[k]);
      put(rec.ref_ps_deg[k]);
    }
    out += '\n';
  }
  return out;
}

void WriteRecordingCsv(const Recording& rec, const std::string& path) {
  WriteFileAtomically(path, RecordingToCsv(rec));
}

namespace {

// a temporary name in path's directory, unique per process and call (two writers never share
// one), short (a legal 255-byte file name must not become an illegal one)
std::string TemporaryName(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  const std::string name =
      ".elbowcal-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".tmp";
  return (dir / name).string();
}

// The temporaries being written, for RemoveTemporariesOnSignal: fixed storage, since a signal
// handler may neither allocate nor lock.
constexpr int kMaxTemporaries = 16;
char g_temporaries[kMaxTemporaries][4096];
std::atomic<bool> g_temporary_used[kMaxTemporaries];

int RegisterTemporary(const std::string& path) {
  for (int i = 0; i < kMaxTemporaries; ++i) {
    bool expected = false;
    if (path.size() < sizeof(g_temporaries[i]) &&
        g_temporary_used[i].compare_exchange_strong(expected, true)) {
      std::memcpy(g_temporaries[i], path.c_str(), path.size() + 1);
      return i;
    }
  }
  return -1;  // not registered: a signal may then leave it behind
}
void UnregisterTemporary(int slot) {
  if (slot >= 0) g_temporary_used[slot] = false;
}

extern "C" void RemoveTemporariesAndReraise(int signal) {
  for (int i = 0; i < kMaxTemporaries; ++i)
    if (g_temporary_used[i]) ::unlink(g_temporaries[i]);
  std::signal(signal, SIG_DFL);
  std::raise(signal);
}

// an existing path that is not a regular file (a symlink is resolved to its target): the rename
// would replace a FIFO, a device or a directory with a regular file
std::string Destination(const std::string& path) {
  std::error_code ec;
  std::filesystem::path p = path;
  if (std::filesystem::is_symlink(std::filesystem::symlink_status(p, ec))) {
    p = std::filesystem::canonical(p, ec);
    if (ec) throw InputError(path, 0, "", "is a symbolic link whose target cannot be resolved");
  }
  const std::filesystem::file_status st = std::filesystem::status(p, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw InputError(path,
                     0,
                     "",
                     "exists and is not a regular file (a directory, FIFO or device): elbowcal "
                     "writes whole files by a rename, which would replace it; give a file's path");
  return p.string();
}

}  // namespace

void RemoveTemporariesOnSignal() {
  for (int signal : {SIGINT, SIGTERM, SIGHUP}) std::signal(signal, RemoveTemporariesAndReraise);
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  WriteFilesAtomically({{path, content}});
}

void WriteFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files) {
  // every content to its temporary first; any failure removes them all and touches no file
  std::vector<std::string> tmps, targets;
  std::vector<int> slots;
  auto discard = [&] {
    for (const std::string& t : tmps) std::remove(t.c_str());
    for (int slot : slots) UnregisterTemporary(slot);
  };
  for (const auto& file : files) targets.push_back(Destination(file.first));
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string& path = files[i].first;
    const std::string& content = files[i].second;
    tmps.push_back(TemporaryName(targets[i]));
    slots.push_back(RegisterTemporary(tmps.back()));
    std::ofstream f(tmps.back(), std::ios::binary | std::ios::trunc);
    if (!f) {
      discard();
      throw InputError(path, 0, "", "cannot write file");
    }
    f.write(content.data(), static_cast<std::streamsize>(content.size()));
    f.flush();
    if (!f) {
      f.close();
      discard();
      throw InputError(path, 0, "", "writing failed");
    }
  }
  // then into place
  for (size_t i = 0; i < files.size(); ++i) {
    std::error_code ec;
    std::filesystem::rename(tmps[i], targets[i], ec);
    if (ec) {
      for (size_t j = i; j < tmps.size(); ++j) std::remove(tmps[j].c_str());
      for (int slot : slots) UnregisterTemporary(slot);
      throw InputError(
          files[i].first, 0, "", "cannot move the finished file into place: " + ec.message());
    }
  }
  for (int slot : slots) UnregisterTemporary(slot);
}

void CheckOutputPaths(const std::vector<std::string>& inputs,
                      const std::vector<std::pair<std::string, std::string>>& outputs) {
  // the same file: the same absolute, normalized path, links resolved where they exist
  auto resolved = [](const std::string& p) {
    std::error_code ec;
    const std::filesystem::path abs = std::filesystem::absolute(p, ec);
    const std::filesystem::path c = std::filesystem::weakly_canonical(abs, ec);
    return (ec ? abs : c).lexically_normal();
  };
  auto same = [&](const std::string& a, const std::string& b) {
    return resolved(a) == resolved(b);
  };
  for (size_t i = 0; i < outputs.size(); ++i) {
    const auto& [flag, path] = outputs[i];
    if (path.empty()) continue;
    for (const std::string& in : inputs)
      if (same(path, in)) throw InputError(path, 0, "", flag + " would overwrite the input " + in);
    for (size_t j = 0; j < i; ++j)
      if (!outputs[j].second.empty() && same(path, outputs[j].second))
        throw InputError(path, 0, "", flag + " and " + outputs[j].first + " name the same file");
  }
}

}  // namespace elbowcal
