// Recording: the measurements of the two IMUs, and the CSV file format that carries them.
//
// This is where the simulator and the estimator meet, and how real IMU data enters the
// estimator. Columns (header row, any order, '#' comment lines allowed, other columns ignored):
//   t                           time [s], strictly increasing
//   gyr1_x gyr1_y gyr1_z        angular rate of sensor 1 in S1 coordinates [rad/s]
//   gyr2_x gyr2_y gyr2_z        angular rate of sensor 2 in S2 coordinates [rad/s]
//   quat1_w quat1_x quat1_y quat1_z   q_E1S1, Hamilton, maps S1 coordinates to sensor 1's earth
//   quat2_w quat2_x quat2_y quat2_z   frame E1 (z up); likewise q_E2S2
//   acc1_x .. acc2_z            optional: accelerometers, specific force [m/s^2], sensor
//                               coordinates
//   mag1_x .. mag2_z            optional: magnetometers [any unit, the same for both], sensor
//                               coordinates (needs the accelerometer columns)
//   fe_deg carrying_deg ps_deg  optional reference angles from another system [deg]
// The quaternion columns are optional when the accelerometer columns are present: the
// orientations are then computed by fusion (fusion/recording_fusion.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <istream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace elbowcal {

// Samples missing from a recording (a wireless sensor's lost packets): the step to `sample` is
// kTimeGapFactor or more times the recording's median step.
constexpr double kTimeGapFactor = 1.5;
// a gap longer than this [s] is long: its motion is unknown (fusion restarts after it, and the
// heading offset may jump across it); a shorter one is bridged
constexpr double kLongTimeGapS = 0.1;
struct TimeGap {
  size_t sample;      // the first sample after the gap
  double duration_s;  // t[sample] - t[sample - 1]
  size_t missing;     // how many samples of the median step are missing: round(duration / step) - 1
  bool is_long() const { return duration_s > kLongTimeGapS; }
};

struct Recording {
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> w_S1;       // gyroscope of sensor 1 [rad/s], S1 coordinates
  std::vector<Eigen::Vector3d> w_S2;       // gyroscope of sensor 2 [rad/s], S2 coordinates
  std::vector<Eigen::Quaterniond> q_E1S1;  // orientation of S1 in its own earth frame E1
  std::vector<Eigen::Quaterniond> q_E2S2;  // orientation of S2 in its own earth frame E2
  // optional raw signals, sensor coordinates (empty when the file has none)
  std::vector<Eigen::Vector3d> acc_S1, acc_S2;  // specific force [m/s^2]
  std::vector<Eigen::Vector3d> mag_S1, mag_S2;  // magnetic field [any unit]

  // optional reference angles (e.g. optical motion capture), ISB z-x'-y'' [deg]; NaN (all three)
  // where a sample has none (occluded markers)
  // the gyro columns were derived from the orientations (RatesFromOrientations: a .sto, a generic
  // CSV without gyro columns), not measured: they turn exactly as the orientations do
  bool rates_from_orientations = false;
  bool has_reference = false;
  std::vector<double> ref_fe_deg;
  std::vector<double> ref_carrying_deg;
  std::vector<double> ref_ps_deg;
  // rows the reader dropped as lost samples (an IMU value missing: empty or nan), the first's
  // line; their times are gaps
  size_t dropped_rows = 0;
  int first_dropped_line = 0;
  std::string first_dropped_column;  // the first missing value's column in that row
  // rows the reader dropped as glitches where asked to (ImportOptions::drop_glitches: a repeated
  // time stamp), the first's line
  size_t glitch_rows = 0;
  int first_glitch_line = 0;
  bool HasReferenceAt(size_t k) const { return has_reference && !std::isnan(ref_fe_deg[k]); }
  size_t ReferenceMissing() const;  // samples without reference angles (0 without the columns)

  size_t size() const { return t_s.size(); }
  bool has_quat() const { return !q_E1S1.empty(); }
  bool has_acc() const { return !acc_S1.empty(); }
  bool has_mag() const { return !mag_S1.empty(); }
  double duration_s() const { return t_s.empty() ? 0.0 : t_s.back() - t_s.front(); }
  // median sample rate [Hz]; 0 for fewer than two samples
  double rate_hz() const;
  // the gaps in t_s, in time order (none for fewer than three samples)
  std::vector<TimeGap> TimeGaps() const;
  // keeps samples [begin, end)
  Recording Slice(size_t begin, size_t end) const;
  // keeps the samples at these indices, in this order (each < size())
  Recording Select(const std::vector<size_t>& indices) const;
  // sensor 2's samples paired with sensor 1's `rows` rows earlier (rows > 0: sensor 2's samples
  // lag; < 0: they lead), the rows left unpaired at the ends dropped; reference angles and time
  // stay sensor 1's. Throws std::invalid_argument when |rows| leaves fewer than two rows.
  Recording PairSensor2Later(long rows) const;
};

// One row's IMU values as a reader parses them (both CSV readers): a missing value (an empty
// field, nan, ...) makes the row a lost sample, which Drop counts in the recording (its time then
// becomes a gap); the row's first missing value's column is kept for the message.
class RowValues {
 public:
  RowValues(const std::string& path, int line) : path_(path), line_(line) {}
  double Parse(std::string_view field, const std::string& column);
  bool lost() const { return !missing_column_.empty(); }
  // counts the lost row in rec (the first's line and column kept)
  void Drop(Recording* rec) const;

 private:
  const std::string& path_;
  int line_;
  std::string missing_column_;
};

// The elements of v at these indices, in this order (each < v.size()); empty stays empty (an
// optional column group not present)
template <typename T>
std::vector<T> SelectIndices(const std::vector<T>& v, const std::vector<size_t>& indices) {
  std::vector<T> out;
  if (v.empty()) return out;
  out.reserve(indices.size());
  for (size_t k : indices) out.push_back(v[k]);
  return out;
}

// A file the user gave us is malformed: carries the file, the line (1-based, 0 if none) and the
// column name (empty if none), and renders all three in what().
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string column, const std::string& reason);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& column() const { return column_; }

 private:
  std::string file_;
  int line_;
  std::string column_;
};

// minimum number of samples a recording file must hold
constexpr size_t kMinRecordingSamples = 10;
// quaternions whose norm is further than this from 1 are rejected, others are normalized
constexpr double kQuatNormTolerance = 1e-2;
// gyro values beyond this are rejected [rad/s] (MEMS gyroscopes end near 35 rad/s)
constexpr double kMaxGyroRadS = 1e3;
// accelerometer values beyond this are rejected [m/s^2] (MEMS accelerometers end near 16 g)
constexpr double kMaxAccMS2 = 2e3;

Recording ReadRecordingCsv(const std::string& path);
// The same from a stream; `name` stands for the file in messages.
Recording ReadRecordingCsv(std::istream& in, const std::string& name);

// The checks every reader ends with, also for a recording built in memory (the Python module's
// arrays): lengths, finite values, strictly increasing time, gyro, accelerometer and magnetometer
// ranges, quaternion norms (renormalized where not unit already), at least kMinRecordingSamples.
// Throws InputError naming `source`, the sample's line (lines[k]; without lines, the sample
// number, 1-based) and the column; last_line is the line a too-short recording is reported at.
void CheckRecording(Recording& rec,
                    const std::string& source,
                    const std::vector<int>& lines = {},
                    int last_line = 0);
// Writes all columns with full double precision (round trips bitwise); the file appears
// complete or not at all.
void WriteRecordingCsv(const Recording& rec, const std::string& path);

// The CSV text WriteRecordingCsv writes.
std::string RecordingToCsv(const Recording& rec);

// Writes `content` to `path` through a temporary file (unique per writer) and a rename, so that a
// reader never sees a half-written file. Throws InputError when the file cannot be written.
void WriteFileAtomically(const std::string& path, const std::string& content);
// Several files as one: (path, content) pairs, all written to temporaries before any is moved
// into place, so that a failure leaves none of them written. A path that is a symbolic link is
// written through to its target; one that exists and is not a regular file (a directory, FIFO or
// device) is refused (InputError), since the rename would replace it.
void WriteFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files);
// Installs handlers of SIGINT, SIGTERM and SIGHUP that remove the temporaries being written and
// then end the process as the signal would (for programs; the library installs none itself).
void RemoveTemporariesOnSignal();
// Refuses (InputError) an output path that names an input, or the same file as another output:
// outputs are (flag, path) pairs for the message; empty paths are skipped.
void CheckOutputPaths(const std::vector<std::string>& inputs,
                      const std::vector<std::pair<std::string, std::string>>& outputs);

}  // namespace elbowcal
