// Readers of other tools' files, on files written here the way those tools write them.
#include "common/formats.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <tuple>

#include "common/rotation.h"
#include "estimator/pipeline.h"
#include "sim/simulator.h"
#include "test_paths.h"
#include "tests/test_errors.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

Simulation Simulated(OrientationSource source = OrientationSource::kInjected, bool drift = true) {
  Scenario sc = DefaultScenario();
  sc.sensors.orientation.source = source;
  if (!drift) sc.heading.preset = HeadingPreset::kNone;
  return Simulate(sc);
}

// an OpenSense orientation file: q of each IMU in OpenSim's ground frame (y up)
void WriteSto(const std::string& path, const Recording& r) {
  const Eigen::Quaterniond q_YZ = ZUpFromFrame(EarthFrame::kYup).conjugate();
  std::ofstream f(path);
  f << "DataRate=100.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.4\nendheader\n";
  f << "time\thumerus_r_imu\tradius_r_imu\n";
  f.precision(17);
  for (size_t k = 0; k < r.size(); ++k) {
    f << r.t_s[k];
    for (const Eigen::Quaterniond& q0 : {r.q_E1S1[k], r.q_E2S2[k]}) {
      const Eigen::Quaterniond q = q_YZ * q0;
      f << "\t" << q.w() << "," << q.x() << "," << q.y() << "," << q.z();
    }
    f << "\n";
  }
}

TEST(FormatsTest, StoOrientationsRoundTripAndRatesComeFromThem) {
  const Simulation sim = Simulated(OrientationSource::kInjected, false);
  const std::string path = TempPath("formats_test_a.sto");
  WriteSto(path, sim.recording);
  const Recording r = ReadOpenSimSto(path);
  ASSERT_EQ(r.size(), sim.recording.size());
  EXPECT_FALSE(r.has_acc());
  double err2 = 0, w2 = 0;
  for (size_t k = 0; k < r.size(); ++k) {
    ASSERT_LT(AngleBetween(r.q_E1S1[k], sim.recording.q_E1S1[k]), 1e-12) << k;
    ASSERT_LT(AngleBetween(r.q_E2S2[k], sim.recording.q_E2S2[k]), 1e-12) << k;
    err2 += (r.w_S2[k] - sim.truth.w_S2[k]).squaredNorm();
    w2 += sim.truth.w_S2[k].squaredNorm();
  }
  // the orientations carry the injected inclination noise (0.2 deg, 1 s correlation): the
  // derived rate differs from the true one by that error's rate, a few percent of the motion's
  // (a drifting heading would add its rate about the vertical)
  EXPECT_LT(std::sqrt(err2 / w2), 0.05);
  // and they calibrate
  const PipelineResult p = RunPipeline(r);
  ASSERT_TRUE(p.calibration.usable()) << Why(p);
  EXPECT_LT(AngleBetweenAxes(p.calibration.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, 2.0);
  EXPECT_LT(AngleBetweenAxes(p.calibration.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, 2.0);
}

// A .sto with the seed's 80 deg heading drift: the rates derived from the orientations carry the
// drift's rate about the vertical, which the pipeline takes out (d delta / dt ez of its own
// heading model), so that it calibrates as the same recording with its gyros does (the axes
// within 1.5 deg of the gyros' answer; before, refused for an implausible carrying angle).
TEST(FormatsTest, StoWithADriftingHeadingCalibratesAsWithItsGyros) {
  const Simulation sim = Simulated(OrientationSource::kInjected, true);
  const std::string path = TempPath("formats_test_drift.sto");
  WriteSto(path, sim.recording);
  const Recording r = ReadOpenSimSto(path);
  ASSERT_TRUE(r.rates_from_orientations);
  const PipelineResult gyros = RunPipeline(sim.recording);
  const PipelineResult sto = RunPipeline(r);
  ASSERT_TRUE(gyros.calibration.usable()) << Why(gyros);
  ASSERT_TRUE(sto.calibration.usable()) << Why(sto);
  EXPECT_LT(AngleBetweenAxes(sto.calibration.j1_S1, gyros.calibration.j1_S1, true) * kRadToDeg,
            1.5);
  EXPECT_LT(AngleBetweenAxes(sto.calibration.j2_S2, gyros.calibration.j2_S2, true) * kRadToDeg,
            1.5);
  EXPECT_LT(AngleBetweenAxes(sto.calibration.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, 1.5);
  EXPECT_LT(AngleBetweenAxes(sto.calibration.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, 1.5);
  std::filesystem::remove(path);
}

TEST(FormatsTest, RatesFromOrientationsAreExactForAConstantRate) {
  // q(t) = Exp(w t): central differences give w exactly
  const Eigen::Vector3d w(0.3, -1.2, 0.7);
  std::vector<double> t;
  std::vector<Eigen::Quaterniond> q;
  for (int k = 0; k < 50; ++k) {
    t.push_back(0.01 * k);
    q.push_back(AxisAngle(w.norm() * t.back(), w));
  }
  for (const Eigen::Vector3d& v : RatesFromOrientations(t, q)) EXPECT_LT((v - w).norm(), 1e-9);
}

TEST(FormatsTest, StoPicksSensorsByNameAndNamesWhatIsMissing) {
  const Simulation sim = Simulated();
  const std::string path = TempPath("formats_test_b.sto");
  WriteSto(path, sim.recording);
  ImportOptions o;
  o.sensors = {"radius_r_imu", "humerus_r_imu"};
  const Recording swapped = ReadOpenSimSto(path, o);
  EXPECT_LT(AngleBetween(swapped.q_E1S1[5], sim.recording.q_E2S2[5]), 1e-12);
  o.sensors = {"humerus_r_imu", "ulna_imu"};
  const std::string e = ErrorOf([&] { ReadOpenSimSto(path, o); });
  EXPECT_NE(e.find("column 'ulna_imu'"), std::string::npos) << e;
  EXPECT_NE(e.find("humerus_r_imu, radius_r_imu"), std::string::npos) << e;
  std::ofstream(TempPath("formats_test_c.sto")) << "time\ta\tb\n0\t1,0,0,0\t1,0,0,0\n";
  EXPECT_NE(ErrorOf([&] { ReadOpenSimSto(TempPath("formats_test_c.sto")); }).find("endheader"),
            std::string::npos);
}

// an MT Manager export of one sensor: comments, tab-separated, PacketCounter from `first`
// (wrapping at 65536), SampleTimeFine in 1e-4 s, skipping the rows in `drop`
void WriteXsens(const std::string& path,
                const Recording& r,
                int sensor,
                int first,
                const std::vector<size_t>& drop = {}) {
  std::ofstream f(path);
  f << "// General information:\n//  MT Manager version: 2022.0.0\n// Device information:\n"
       "//  DeviceId: 00B4000"
    << sensor << "\n// Update Rate: 100.00Hz\n";
  f << "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\tMag_Y\tMag_"
       "Z"
       "\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n";
  f.precision(17);
  for (size_t k = 0; k < r.size(); ++k) {
    if (std::find(drop.begin(), drop.end(), k) != drop.end()) continue;
    const Eigen::Vector3d& a = sensor == 1 ? r.acc_S1[k] : r.acc_S2[k];
    const Eigen::Vector3d& w = sensor == 1 ? r.w_S1[k] : r.w_S2[k];
    const Eigen::Vector3d& m = sensor == 1 ? r.mag_S1[k] : r.mag_S2[k];
    const Eigen::Quaterniond& q = sensor == 1 ? r.q_E1S1[k] : r.q_E2S2[k];
    f << (first + k) % 65536 << "\t" << 123456 + 100 * k << "\t" << a.x() << "\t" << a.y() << "\t"
      << a.z() << "\t" << w.x() << "\t" << w.y() << "\t" << w.z() << "\t" << m.x() / 49 << "\t"
      << m.y() / 49 << "\t" << m.z() / 49 << "\t" << q.w() << "\t" << q.x() << "\t" << q.y() << "\t"
      << q.z() << "\n";
  }
}

TEST(FormatsTest, XsensPairIsJoinedByPacketCounterAcrossItsWrap) {
  const Simulation sim = Simulated(OrientationSource::kFusion9d);
  const Recording& r = sim.recording;
  WriteXsens(TempPath("formats_test_s1.txt"), r, 1, 65500);
  WriteXsens(
      TempPath("formats_test_s2.txt"), r, 2, 65500, {40, 41});  // two packets lost on sensor 2
  const Recording x =
      ReadXsensPair(TempPath("formats_test_s1.txt"), TempPath("formats_test_s2.txt"));
  ASSERT_EQ(x.size(), r.size() - 2);
  ASSERT_TRUE(x.has_quat() && x.has_acc() && x.has_mag());
  for (size_t k : {0ul, 39ul, 40ul, 100ul, x.size() - 1}) {
    const size_t src = k < 40 ? k : k + 2;
    EXPECT_NEAR(x.t_s[k], 0.01 * src, 1e-9) << k;
    EXPECT_LT((x.w_S2[k] - r.w_S2[src]).norm(), 1e-12) << k;
    EXPECT_LT(AngleBetween(x.q_E2S2[k], r.q_E2S2[src]), 1e-12) << k;
  }
  // the files' pair calibrates like the original (one packet pair fewer changes little)
  const PipelineResult p = RunPipeline(x);
  ASSERT_TRUE(p.calibration.usable()) << Why(p);
  EXPECT_LT(AngleBetweenAxes(p.calibration.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, 2.0);
  // files not recorded together
  WriteXsens(TempPath("formats_test_s3.txt"), r, 2, 1000);
  const std::string e = ErrorOf(
      [&] { ReadXsensPair(TempPath("formats_test_s1.txt"), TempPath("formats_test_s3.txt")); });
  EXPECT_NE(e.find("no packet counter in common"), std::string::npos) << e;
}

// Counters that step back are rows out of order, not a wrap: SampleTimeFine 300 ticks back on one
// row had been taken as a 32-bit wrap (a 429,497 s gap: the default run grew to gigabytes), and
// two forearm rows swapped or a counter of 1e300 (undefined as an integer) answered on a third of
// the samples without a word. A wrap is a step back by more than half the counter's range.
TEST(FormatsTest, XsensCountersOutOfOrderAreRefused) {
  const Simulation sim = Simulated(OrientationSource::kFusion9d);
  const Recording& r = sim.recording;
  WriteXsens(TempPath("formats_test_o1.txt"), r, 1, 100);
  WriteXsens(TempPath("formats_test_o2.txt"), r, 2, 100);
  std::vector<std::string> lines;
  {
    std::ifstream in(TempPath("formats_test_o2.txt"));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  const size_t header = 6, row = header + 50;  // a data row well inside the file
  auto with = [&](const std::function<void(std::vector<std::string>*)>& change) {
    std::vector<std::string> v = lines;
    change(&v);
    std::ofstream out(TempPath("formats_test_o3.txt"));
    for (const std::string& l : v) out << l << "\n";
    return ErrorOf(
        [&] { ReadXsensPair(TempPath("formats_test_o1.txt"), TempPath("formats_test_o3.txt")); });
  };
  auto set_field = [](std::string* line, int field, const std::string& value) {
    std::vector<std::string> f;
    std::stringstream ss(*line);
    for (std::string x; std::getline(ss, x, '\t');) f.push_back(x);
    f[field] = value;
    std::string out;
    for (size_t i = 0; i < f.size(); ++i) out += (i ? "\t" : "") + f[i];
    *line = out;
  };
  const std::string back = with([&](std::vector<std::string>* v) {
    set_field(&(*v)[row], 1, std::to_string(123456 + 100 * 50 - 300 - 100));
  });
  EXPECT_NE(back.find("column 'SampleTimeFine'"), std::string::npos) << back;
  EXPECT_NE(back.find("must increase"), std::string::npos) << back;
  const std::string swapped =
      with([&](std::vector<std::string>* v) { std::swap((*v)[row], (*v)[row + 1]); });
  EXPECT_NE(swapped.find("column 'PacketCounter'"), std::string::npos) << swapped;
  EXPECT_NE(swapped.find("steps back from 151 to 150"), std::string::npos) << swapped;
  const std::string huge =
      with([&](std::vector<std::string>* v) { set_field(&(*v)[row], 0, "1e300"); });
  EXPECT_NE(huge.find("expected a whole number in [0, 65536)"), std::string::npos) << huge;
  const std::string repeated = with(
      [&](std::vector<std::string>* v) { set_field(&(*v)[row], 0, std::to_string(100 + 49)); });
  EXPECT_NE(repeated.find("repeats"), std::string::npos) << repeated;
  // a real wrap of SampleTimeFine (2^32 ticks) is still one
  const std::string wrapped = with([&](std::vector<std::string>* v) {
    for (size_t i = header; i < v->size(); ++i) {
      const long long fine = 4294967296LL - 5000 + 100LL * static_cast<long long>(i - header);
      set_field(&(*v)[i], 1, std::to_string(fine % 4294967296LL));
    }
  });
  EXPECT_EQ(wrapped, "") << wrapped;
}

TEST(FormatsTest, GenericCsvConvertsOrderKindFrameAndTime) {
  // another program's CSV: its own names, quaternion columns q1..q4 holding x y z w, earth-to-
  // sensor quaternions in a north-east-down frame, time in milliseconds, no gyro columns
  const Simulation sim = Simulated();
  const Recording& r = sim.recording;
  const Eigen::Quaterniond q_NZ = ZUpFromFrame(EarthFrame::kNed).conjugate();
  const std::string path = TempPath("formats_test_generic.csv");
  {
    std::ofstream f(path);
    f << "time_ms;ua_q1;ua_q2;ua_q3;ua_q4;fa_q1;fa_q2;fa_q3;fa_q4\n";
    f.precision(17);
    for (size_t k = 0; k < r.size(); ++k) {
      f << 1000 * r.t_s[k];
      for (const Eigen::Quaterniond& q0 : {r.q_E1S1[k], r.q_E2S2[k]}) {
        const Eigen::Quaterniond q = (q_NZ * q0).conjugate();  // q_SN
        f << ";" << q.x() << ";" << q.y() << ";" << q.z() << ";" << q.w();
      }
      f << "\n";
    }
  }
  ImportOptions o;
  // the map names the four columns in the README's slots w, x, y, z; --quat-order xyzw says
  // what they hold
  o.columns = {{"t", "time_ms"},
               {"quat1_w", "ua_q1"},
               {"quat1_x", "ua_q2"},
               {"quat1_y", "ua_q3"},
               {"quat1_z", "ua_q4"},
               {"quat2_w", "fa_q1"},
               {"quat2_x", "fa_q2"},
               {"quat2_y", "fa_q3"},
               {"quat2_z", "fa_q4"}};
  o.quat_order = QuatOrder::kXyzw;
  o.quat_kind = QuatKind::kPassive;
  o.frame = EarthFrame::kNed;
  o.time_scale = 1e-3;
  const Recording g = ReadGenericCsv(path, o);
  ASSERT_EQ(g.size(), r.size());
  for (size_t k = 0; k < g.size(); k += 37) {
    EXPECT_NEAR(g.t_s[k], r.t_s[k], 1e-12);
    EXPECT_LT(AngleBetween(g.q_E1S1[k], r.q_E1S1[k]), 1e-12) << k;
    EXPECT_LT(AngleBetween(g.q_E2S2[k], r.q_E2S2[k]), 1e-12) << k;
  }
  // rates from the orientations, as for .sto
  EXPECT_GT(g.w_S1[200].norm(), 0);
  // a mapping to a column the file does not have, and a name elbowcal does not know
  o.columns["quat2_w"] = "fa_w";
  EXPECT_NE(ErrorOf([&] { ReadGenericCsv(path, o); }).find("column 'fa_w'"), std::string::npos);
  o.columns.erase("quat2_w");
  o.columns["quaternion_w"] = "x";
  EXPECT_NE(ErrorOf([&] { ReadGenericCsv(path, o); }).find("not an elbowcal column"),
            std::string::npos);
}

// every reader ends with the same checks (common/text_fields.h): the same bad values in an
// elbowcal CSV and read as a generic CSV give the same message at the same line
TEST(FormatsTest, EveryReaderRefusesBadValuesWithTheSameMessage) {
  const Recording r = Simulated().recording;
  for (auto [row, column, value, what] :
       {std::tuple{3, 2, "1e200", "column 'gyr1_y': angular rate 1e+200 rad/s is beyond"},
        std::tuple{4, 7, "0.5", "column 'quat1_w': quaternion norm"},
        std::tuple{5, 0, "0", "column 't': time must increase strictly"}}) {
    std::istringstream in(RecordingToCsv(r));
    std::ostringstream out;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (n == row) {  // the header is line 1
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        f[column] = value;
        line.clear();
        for (size_t c = 0; c < f.size(); ++c) line += (c ? "," : "") + f[c];
      }
      out << line << "\n";
    }
    const std::string path = TempPath("formats_test_bad_values.csv");
    std::ofstream(path) << out.str();
    const std::string own = ErrorOf([&] { ReadRecordingCsv(path); });
    const std::string generic = ErrorOf([&] { ReadGenericCsv(path, {}); });
    EXPECT_NE(own.find(path + ":" + std::to_string(row) + ": " + what), std::string::npos) << own;
    EXPECT_EQ(own, generic);
  }
}

// and both drop the same rows with a missing IMU value (lost samples)
TEST(FormatsTest, EveryReaderDropsTheSameLostRows) {
  const Recording r = Simulated().recording;
  std::istringstream in(RecordingToCsv(r));
  std::ostringstream out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (n == 10 || n == 11 || n == 20) {  // the header is line 2 (after a comment)
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      f[n == 20 ? 8 : 3] = n == 20 ? "nan" : "";
      line.clear();
      for (size_t c = 0; c < f.size(); ++c) line += (c ? "," : "") + f[c];
    }
    out << line << "\n";
  }
  const std::string path = TempPath("formats_test_lost_rows.csv");
  std::ofstream(path) << out.str();
  const Recording own = ReadRecordingCsv(path), generic = ReadGenericCsv(path, {});
  for (const Recording* g : {&own, &generic}) {
    EXPECT_EQ(g->size(), r.size() - 3);
    EXPECT_EQ(g->dropped_rows, 3u);
    EXPECT_EQ(g->first_dropped_line, 10);
    EXPECT_EQ(g->t_s[7], r.t_s[9]);  // rows 7 and 8 (lines 10, 11) dropped
  }
}

// Exported orientations with glitches: a repeated time stamp and a quaternion whose markers were
// lost (norm 0.5). Refused by default, naming the line; dropped and counted where asked.
TEST(FormatsTest, GlitchRowsAreRefusedOrDroppedAndCounted) {
  const Simulation sim = Simulated();
  const Recording& r = sim.recording;
  const std::string path = TempPath("formats_test_glitches.csv");
  {
    std::ofstream f(path);
    f << "t,quat1_w,quat1_x,quat1_y,quat1_z,quat2_w,quat2_x,quat2_y,quat2_z\n";
    f.precision(17);
    for (size_t k = 0; k < r.size(); ++k) {
      auto row = [&](double scale) {
        f << r.t_s[k];
        for (const Eigen::Quaterniond& q : {r.q_E1S1[k], r.q_E2S2[k]})
          f << "," << scale * q.w() << "," << scale * q.x() << "," << scale * q.y() << ","
            << scale * q.z();
        f << "\n";
      };
      row(k == 200 ? 0.5 : 1.0);  // line 202: markers lost
      if (k == 300) row(1.0);     // line 303: the time stamp repeated
    }
  }
  ImportOptions o;
  EXPECT_NE(ErrorOf([&] { ReadGenericCsv(path, o); }).find(":202:"), std::string::npos);
  o.drop_glitches = true;
  const Recording g = ReadGenericCsv(path, o);
  EXPECT_EQ(g.glitch_rows, 2u);
  EXPECT_EQ(g.first_glitch_line, 202);
  EXPECT_EQ(g.size(), r.size() - 1);  // the repeat's first row kept, the lost sample gone
  std::filesystem::remove(path);
  // a repeat alone (no lost markers) is named as the logger's, with the option that drops it
  {
    std::ofstream f(path);
    f << "t,quat1_w,quat1_x,quat1_y,quat1_z,quat2_w,quat2_x,quat2_y,quat2_z\n";
    for (const char* t : {"0", "0.01", "0.01"}) f << t << ",1,0,0,0,1,0,0,0\n";
  }
  const std::string repeat = ErrorOf([&] { ReadGenericCsv(path, ImportOptions{}); });
  EXPECT_NE(repeat.find(":4: column 't': repeats the previous time stamp"), std::string::npos)
      << repeat;
  EXPECT_NE(repeat.find("{--drop-glitches}"), std::string::npos) << repeat;
  std::filesystem::remove(path);
}

// the options a format does not take are refused before reading, each named as a flag token
TEST(FormatsTest, OptionsAFormatDoesNotTakeAreNamed) {
  ImportOptions drop;
  drop.drop_glitches = true;
  EXPECT_NO_THROW(CheckImportOptions(FileFormat::kRepoImu, drop));
  EXPECT_NO_THROW(CheckImportOptions(FileFormat::kGeneric, drop));
  EXPECT_NE(ErrorOf([&] {
              CheckImportOptions(FileFormat::kXsens, drop);
            }).find("{--drop-glitches} drops"),
            std::string::npos);
  ImportOptions units;
  units.gyro_unit = GyroUnit::kDegPerS;
  EXPECT_NO_THROW(CheckImportOptions(FileFormat::kGeneric, units));
  EXPECT_NE(ErrorOf([&] { CheckImportOptions(FileFormat::kRepoImu, units); }).find("{--gyro-unit}"),
            std::string::npos);
  ImportOptions order;
  order.quat_order = QuatOrder::kXyzw;
  EXPECT_NO_THROW(CheckImportOptions(FileFormat::kGeneric, order));
  EXPECT_NE(
      ErrorOf([&] { CheckImportOptions(FileFormat::kElbowcal, order); }).find("{--quat-order}"),
      std::string::npos);
  ImportOptions sensors;
  sensors.sensors = {"a", "b"};
  EXPECT_NO_THROW(CheckImportOptions(FileFormat::kSto, sensors));
  EXPECT_NE(ErrorOf([&] { CheckImportOptions(FileFormat::kGeneric, sensors); }).find("{--sensors}"),
            std::string::npos);
}

TEST(FormatsTest, MotFileIsOpenSims) {
  const std::string mot = AnglesToMot({0, 0.01}, {10, 11}, {12, 12}, {-5, -6}, {1, 1}, "trial");
  std::istringstream in(mot);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  ASSERT_EQ(lines.size(), 9u);
  EXPECT_EQ(lines[0], "trial");
  EXPECT_EQ(lines[2], "nRows=2");
  EXPECT_EQ(lines[3], "nColumns=5");
  EXPECT_EQ(lines[4], "inDegrees=yes");
  EXPECT_EQ(lines[5], "endheader");
  EXPECT_EQ(lines[6], "time\telbow_flexion\tcarrying_angle\tpro_sup\theading_offset");
  EXPECT_EQ(lines[8], "0.01\t11\t12\t-6\t1");
}

TEST(FormatsTest, FormatTablesThrowOnUnknownNames) {
  EXPECT_EQ(FormatOfPath("a/B.STO", false), FileFormat::kSto);
  EXPECT_EQ(FormatOfPath("x.txt", false), FileFormat::kXsens);
  EXPECT_EQ(FormatOfPath("x.csv", true), FileFormat::kGeneric);
  EXPECT_EQ(FormatOfPath("x.csv", false), FileFormat::kElbowcal);
  EXPECT_THROW(EarthFrameFromName("NED"), std::invalid_argument);
  EXPECT_THROW(QuatOrderFromName("zyxw"), std::invalid_argument);
  EXPECT_THROW(FileFormatFromName("c3d"), std::invalid_argument);
  EXPECT_NE(ErrorOf([] { ReadRecordingAs(FileFormat::kXsens, {"one.txt"}); }).find("2 files"),
            std::string::npos);
}

}  // namespace
}  // namespace elbowcal
