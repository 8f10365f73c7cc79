// The files users' tools write, read into a Recording; the angles written for OpenSim.
//
//   OpenSim / OpenSense orientation files (.sto): a header ending in `endheader`, then a
//     tab-separated table with a `time` column and one column per IMU holding "w,x,y,z"
//     (sensor to OpenSim's ground frame, y up). Quaternions only: the angular rates are derived
//     from the orientations (RatesFromOrientations).
//   Xsens MT Manager text exports, one file per sensor: `//` comment lines, then a header with
//     PacketCounter, SampleTimeFine (1e-4 s ticks), Acc_X.., Gyr_X.., Mag_X.., Quat_q0..q3
//     (q_LS: sensor to the local ENU frame, w first); the two files are paired by PacketCounter
//     (16-bit, unwrapped), else row by row.
//   RepoIMU-style exports (Szczesna et al. 2016), one file per sensor: `;`-separated, a row of
//     group names (Time, Vicon Orientation, IMU Acceleration, IMU Gyroscope, IMU Magnetometer),
//     a row of units (s; W X Y Z; X Y Z ...), then t, the optical orientation (read, not used:
//     its frame is not the IMU's), acc [m/s^2], gyro [rad/s], mag; the two files share the time
//     column row by row. No IMU orientation: it is fused (6d, 9d). Repeated time stamps (the
//     logger's repeats) are refused unless ImportOptions::drop_glitches drops them (counted in
//     Recording::glitch_rows).
//   generic CSVs: a column map from elbowcal's column names (t, gyr1_x, quat1_w, acc1_x, ...) to
//     the file's (unmapped names are taken as they are), delimiter , ; or tab, with the
//     quaternion order and kind and the earth frame converted on reading; without gyro columns
//     the rates come from the orientations, as for .sto. The order says what the four columns
//     in the slots quat*_w, _x, _y, _z hold: xyzw for files whose columns q1..q4 or q0..q3 carry
//     x, y, z, w.
//
// Conversions on reading, to the README's convention (Hamilton [w, x, y, z], sensor to a z-up
// earth frame, v_E = q v_S q^-1):
//   order xyzw:     (a, b, c, d) in the file is (x, y, z, w);
//   kind passive:   the file holds earth-to-sensor (q_SE, or JPL): the conjugate is taken;
//   frame:          q_ES = q_ZF q_FS with q_ZF mapping the file's earth frame F onto one with
//                   z up (enu, nwu: identity, both are z up; ned: 180 deg about (1, 1, 0)/sqrt2,
//                   x north -> y, y east -> x, z down -> up; yup (OpenSim): 90 deg about x).
// Gyro, accelerometer and magnetometer columns are in sensor coordinates and need no frame.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/recording.h"

namespace elbowcal {

enum class QuatOrder { kWxyz, kXyzw };
enum class QuatKind { kActive, kPassive };
enum class EarthFrame { kEnu, kNwu, kNed, kYup };
enum class GyroUnit { kRadPerS, kDegPerS };  // "rad/s", "deg/s"
enum class AccUnit { kMPerS2, kG };          // "m/s2", "g" (standard gravity, 9.80665 m/s^2)
enum class FileFormat { kElbowcal, kSto, kXsens, kRepoImu, kGeneric };

// Parse and print tables: each From* throws std::invalid_argument listing the accepted names.
QuatOrder QuatOrderFromName(const std::string& name);    // wxyz, xyzw
QuatKind QuatKindFromName(const std::string& name);      // active, passive
EarthFrame EarthFrameFromName(const std::string& name);  // enu, nwu, ned, yup
FileFormat FileFormatFromName(const std::string& name);  // elbowcal, sto, xsens, repoimu, generic
GyroUnit GyroUnitFromName(const std::string& name);      // rad/s, deg/s
AccUnit AccUnitFromName(const std::string& name);        // m/s2, g
double RadPerSPer(GyroUnit unit);                        // rad/s per unit of the file
double MPerS2Per(AccUnit unit);                          // m/s^2 per unit of the file
std::string FileFormatName(FileFormat format);

// The format of a path when none is given: .sto, .txt (Xsens), else elbowcal's CSV (generic
// when a column map is given).
FileFormat FormatOfPath(const std::string& path, bool have_column_map);

// q_ZF of the header: maps the frame's coordinates to z-up coordinates.
Eigen::Quaterniond ZUpFromFrame(EarthFrame frame);

struct ImportOptions {
  QuatOrder quat_order = QuatOrder::kWxyz;
  QuatKind quat_kind = QuatKind::kActive;
  EarthFrame frame = EarthFrame::kEnu;  // .sto files are always yup (OpenSim's ground)
  // .sto: the two IMU columns (upper arm, forearm); empty: the first two after time
  std::vector<std::string> sensors;
  // generic: elbowcal column name -> the file's column name (unmapped names are looked up as
  // they are); "time_scale" is not a column: see time_scale below
  std::map<std::string, std::string> columns;
  double time_scale = 1.0;  // generic: seconds per unit of the time column (1e-3 for ms)
  GyroUnit gyro_unit = GyroUnit::kRadPerS;  // generic: the gyro columns' unit
  AccUnit acc_unit = AccUnit::kMPerS2;      // generic: the accelerometer columns' unit
  // repoimu and generic: a row whose time stamp repeats the previous one's, and (generic) a row
  // whose quaternion is not a unit one (beyond kQuatNormTolerance), is dropped and counted
  // (Recording::glitch_rows) instead of refusing the file
  bool drop_glitches = false;
};

// Angular rate in sensor coordinates from orientations: w_S(k) = Log(q(k-1)^-1 q(k+1)) /
// (t(k+1) - t(k-1)), one-sided at the ends. Exact for a constant rate; the orientation noise is
// divided by the time step, and a changing heading error of the orientations becomes a rate error
// about the vertical (README "Other formats").
std::vector<Eigen::Vector3d> RatesFromOrientations(const std::vector<double>& t_s,
                                                   const std::vector<Eigen::Quaterniond>& q_ES);

// The readers; each throws InputError naming the file, line and column.
Recording ReadOpenSimSto(const std::string& path, const ImportOptions& options = {});
Recording ReadXsensPair(const std::string& path1,
                        const std::string& path2,
                        const ImportOptions& options = {});
Recording ReadRepoImuPair(const std::string& path1,
                          const std::string& path2,
                          const ImportOptions& options = {});
Recording ReadGenericCsv(const std::string& path, const ImportOptions& options);

// The options that apply to the format: throws std::invalid_argument naming an option given that
// the format does not take (the units and time scale are a generic CSV's, dropping glitch rows
// a RepoIMU export's or a generic CSV's, the IMU columns an OpenSim .sto's, the quaternion
// conventions other programs' files'). Each option is named as a {--flag} token (option_text.h).
void CheckImportOptions(FileFormat format, const ImportOptions& options);

// One entry point: the format, and the files it needs (two for Xsens and RepoIMU, one otherwise).
Recording ReadRecordingAs(FileFormat format,
                          const std::vector<std::string>& paths,
                          const ImportOptions& options = {});

// The elbow angles as an OpenSim motion file (.mot, tab-separated, inDegrees=yes): time,
// elbow_flexion, carrying_angle, pro_sup, heading_offset (the ISB z-x'-y'' angles of the
// README, not an OpenSim model's coordinates, whose signs and zero points may differ).
std::string AnglesToMot(const std::vector<double>& t_s,
                        const std::vector<double>& fe_deg,
                        const std::vector<double>& carrying_deg,
                        const std::vector<double>& ps_deg,
                        const std::vector<double>& delta_deg,
                        const std::string& name);

}  // namespace elbowcal
