#include "common/recording.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "common/internal/text_fields.h"
#include "test_paths.h"

namespace elbowcal {
namespace {

Recording MakeRecording(size_t n, bool reference) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 1);
  Recording r;
  for (size_t k = 0; k < n; ++k) {
    r.t_s.push_back(0.01 * k + 1.0 / 3.0);
    r.w_S1.emplace_back(g(rng), g(rng), g(rng));
    r.w_S2.emplace_back(g(rng), g(rng), g(rng));
    r.q_E1S1.push_back(Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized());
    r.q_E2S2.push_back(Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized());
  }
  r.has_reference = reference;
  if (reference) {
    for (size_t k = 0; k < n; ++k) {
      r.ref_fe_deg.push_back(g(rng) * 40);
      r.ref_carrying_deg.push_back(12 + g(rng));
      r.ref_ps_deg.push_back(g(rng) * 30);
    }
  }
  return r;
}

TEST(RecordingTest, CsvRoundTripIsBitwise) {
  for (bool ref : {false, true}) {
    const Recording a = MakeRecording(50, ref);
    const std::string path = TempPath("recording_test_roundtrip.csv");
    WriteRecordingCsv(a, path);
    const Recording b = ReadRecordingCsv(path);
    ASSERT_EQ(b.size(), a.size());
    ASSERT_EQ(b.has_reference, ref);
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a.t_s[k], b.t_s[k]);
      EXPECT_EQ(a.w_S1[k], b.w_S1[k]);
      EXPECT_EQ(a.w_S2[k], b.w_S2[k]);
      EXPECT_EQ(a.q_E1S1[k].coeffs(), b.q_E1S1[k].coeffs());
      EXPECT_EQ(a.q_E2S2[k].coeffs(), b.q_E2S2[k].coeffs());
      if (ref) {
        EXPECT_EQ(a.ref_ps_deg[k], b.ref_ps_deg[k]);
      }
    }
  }
}

TEST(RecordingTest, RawColumnsRoundTripWithOrWithoutQuaternions) {
  for (bool quats : {true, false}) {
    Recording a = MakeRecording(40, false);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> g(0, 1);
    for (size_t k = 0; k < a.size(); ++k) {
      a.acc_S1.emplace_back(g(rng), g(rng), 9.81 + g(rng));
      a.acc_S2.emplace_back(g(rng), g(rng), 9.81 + g(rng));
      a.mag_S1.emplace_back(20 + g(rng), g(rng), -45 + g(rng));
      a.mag_S2.emplace_back(20 + g(rng), g(rng), -45 + g(rng));
    }
    if (!quats) a.q_E1S1.clear(), a.q_E2S2.clear();
    const std::string path = TempPath("recording_test_raw.csv");
    WriteRecordingCsv(a, path);
    const Recording b = ReadRecordingCsv(path);
    ASSERT_EQ(b.has_quat(), quats);
    ASSERT_TRUE(b.has_acc() && b.has_mag());
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a.acc_S1[k], b.acc_S1[k]);
      EXPECT_EQ(a.acc_S2[k], b.acc_S2[k]);
      EXPECT_EQ(a.mag_S1[k], b.mag_S1[k]);
      EXPECT_EQ(a.mag_S2[k], b.mag_S2[k]);
    }
    const Recording s = b.Slice(10, 20);
    EXPECT_EQ(s.acc_S2.size(), 10u);
    EXPECT_EQ(s.q_E1S1.size(), quats ? 10u : 0u);
  }
}

TEST(RecordingTest, RawColumnGroupsComeWhole) {
  const std::string path = TempPath("recording_test_raw_groups.csv");
  auto error_of = [&](const std::string& header, const std::string& row) {
    std::ofstream f(path);
    f << header << "\n";
    for (int k = 0; k < 12; ++k) f << k << "," << row << "\n";
    f.close();
    try {
      ReadRecordingCsv(path);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string base = "t,gyr1_x,gyr1_y,gyr1_z,gyr2_x,gyr2_y,gyr2_z";
  // neither quaternions nor accelerometers
  EXPECT_NE(error_of(base, "0,0,0,0,0,0").find("column 'quat1_w'"), std::string::npos);
  // a partial accelerometer group names the missing column
  const std::string partial =
      error_of(base + ",acc1_x,acc1_y,acc1_z,acc2_x,acc2_y", "0,0,0,0,0,0,0,0,9.8,0,0");
  EXPECT_NE(partial.find("column 'acc2_z'"), std::string::npos) << partial;
  // magnetometers need accelerometers
  const std::string no_acc =
      error_of(base +
                   ",quat1_w,quat1_x,quat1_y,quat1_z,quat2_w,quat2_x,quat2_y,quat2_z,mag1_x,mag1_y,"
                   "mag1_z,mag2_x,mag2_y,mag2_z",
               "0,0,0,0,0,0,1,0,0,0,1,0,0,0,1,1,1,1,1,1");
  EXPECT_NE(no_acc.find("column 'acc1_x'"), std::string::npos) << no_acc;
  // a specific force no accelerometer gives
  const std::string absurd =
      error_of(base + ",acc1_x,acc1_y,acc1_z,acc2_x,acc2_y,acc2_z", "0,0,0,0,0,0,0,0,1e9,0,0,9.8");
  EXPECT_NE(absurd.find("column 'acc1_z'"), std::string::npos) << absurd;
}

TEST(RecordingTest, ColumnsInAnyOrderCommentsAndExtraColumns) {
  const std::string path = TempPath("recording_test_order.csv");
  std::ofstream f(path);
  f << "# from some other device\n\n";
  f << "quat2_w,quat2_x,quat2_y,quat2_z,extra,t,gyr2_x,gyr2_y,gyr2_z,gyr1_x,gyr1_y,gyr1_z,"
       "quat1_w,quat1_x,quat1_y,quat1_z\n";
  for (int k = 0; k < 12; ++k) {
    f << "1,0,0,0,hello," << 0.1 * k << ",4,5,6,1,2,3,0,1,0,0\n";
    if (k == 5) f << "# a comment in between\n";
  }
  f.close();
  const Recording r = ReadRecordingCsv(path);
  ASSERT_EQ(r.size(), 12u);
  EXPECT_FALSE(r.has_reference);
  EXPECT_EQ(r.w_S1[3], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(r.w_S2[3], Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(r.q_E1S1[3].x(), 1.0);
  EXPECT_NEAR(r.rate_hz(), 10.0, 1e-9);
}

// writes a valid 12-row file with one line replaced (row index in data rows) or the header changed
std::string WriteVariant(const std::string& name,
                         const std::string& header,
                         int bad_row,
                         const std::string& bad_line,
                         int rows = 12) {
  const std::string path = TempPath(name);
  std::ofstream f(path);
  f << header << "\n";
  for (int k = 0; k < rows; ++k) {
    if (k == bad_row)
      f << bad_line << "\n";
    else
      f << 0.01 * k << ",0.1,0.2,0.3,0.4,0.5,0.6,1,0,0,0,1,0,0,0\n";
  }
  return path;
}

const char* kHeader =
    "t,gyr1_x,gyr1_y,gyr1_z,gyr2_x,gyr2_y,gyr2_z,quat1_w,quat1_x,quat1_y,quat1_z,quat2_w,quat2_x,"
    "quat2_y,quat2_z";

// expects ReadRecordingCsv to throw an InputError whose message contains every fragment
void ExpectRejected(const std::string& path,
                    int line,
                    const std::string& column,
                    const std::string& fragment) {
  try {
    ReadRecordingCsv(path);
    FAIL() << "accepted " << path;
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.column(), column) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(RecordingTest, RejectsMissingColumn) {
  std::string header = kHeader;
  header.replace(header.find("gyr2_y"), 6, "gyr2_q");
  ExpectRejected(WriteVariant("missing.csv", header, -1, ""), 1, "gyr2_y", "missing");
}

TEST(RecordingTest, RejectsNonNumericField) {
  // header is line 1, data row 3 is line 5
  ExpectRejected(
      WriteVariant("nonnum.csv", kHeader, 3, "0.03,0.1,abc,0.3,0.4,0.5,0.6,1,0,0,0,1,0,0,0"),
      5,
      "gyr1_y",
      "not a number");
}

TEST(RecordingTest, RejectsInfinity) {
  ExpectRejected(
      WriteVariant("inf.csv", kHeader, 2, "0.02,0.1,0.2,0.3,inf,0.5,0.6,1,0,0,0,1,0,0,0"),
      4,
      "gyr2_x",
      "not finite");
}

// a row with a missing IMU value (a lost packet exported as an empty field or nan) is a lost
// sample: dropped, counted, its time a gap; a missing time is still an error
TEST(RecordingTest, DropsRowsWithAMissingImuValue) {
  const std::string path = TempPath("recording_test_lost.csv");
  {
    std::ofstream f(path);
    f << kHeader << "\n";
    for (int k = 0; k < 20; ++k) {
      f << 0.01 * k;
      for (const char* v : {"0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "1", "0", "0", "0"})
        f << "," << (k == 5 && std::string(v) == "0.2" ? "" : v);
      f << "," << (k >= 8 && k < 11 ? "nan" : "1") << ",0,0,0\n";
    }
  }
  const Recording r = ReadRecordingCsv(path);
  EXPECT_EQ(r.size(), 16u);
  EXPECT_EQ(r.dropped_rows, 4u);
  EXPECT_EQ(r.first_dropped_line, 7);  // the header is line 1, row 5 line 7
  const std::vector<TimeGap> gaps = r.TimeGaps();
  ASSERT_EQ(gaps.size(), 2u);
  EXPECT_EQ(gaps[0].missing, 1u);
  EXPECT_EQ(gaps[1].missing, 3u);
  ExpectRejected(WriteVariant("lost_t.csv", kHeader, 2, ",0.1,0.2,0.3,0.4,0.5,0.6,1,0,0,0,1,0,0,0"),
                 4,
                 "t",
                 "not a number");
  // a column empty in every row: all dropped, and the error names the column, not the count
  {
    std::ofstream f(path);
    f << kHeader << "\n";
    for (int k = 0; k < 20; ++k) f << 0.01 * k << ",0.1,0.2,,0.4,0.5,0.6,1,0,0,0,1,0,0,0\n";
  }
  ExpectRejected(path, 2, "gyr1_z", "value missing (empty or nan) in 20 rows");
}

// an optical reference whose markers were occluded: its fields may be empty or nan (the sample
// has none, all three angles NaN), a gyro's may not; reference columns with no value at all are no
// reference; an infinite reference angle is still an error
TEST(RecordingTest, ReferenceAnglesMayBeMissing) {
  Recording a = MakeRecording(50, true);
  const std::string path = TempPath("recording_test_missing_ref.csv");
  WriteRecordingCsv(a, path);
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  auto with_fields = [&](size_t row, const std::string& fe, const std::string& ps) {
    std::string& l = lines[2 + row];  // a comment and the header first
    std::vector<std::string> f;
    for (size_t p = 0, q; p <= l.size(); p = q + 1) {
      q = std::min(l.find(',', p), l.size());
      f.push_back(l.substr(p, q - p));
    }
    f[f.size() - 3] = fe, f[f.size() - 1] = ps;
    l.clear();
    for (size_t i = 0; i < f.size(); ++i) l += (i ? "," : "") + f[i];
  };
  with_fields(0, "", "");
  with_fields(7, "nan", "1.5");  // one angle missing: the sample has none
  with_fields(8, "NaN", "NA");
  auto write = [&](const std::string& name) {
    std::ofstream out(TempPath(name));
    for (const std::string& l : lines) out << l << "\n";
    return TempPath(name);
  };
  const Recording b = ReadRecordingCsv(write("missing_ref2.csv"));
  ASSERT_TRUE(b.has_reference);
  EXPECT_EQ(b.ReferenceMissing(), 3u);
  EXPECT_FALSE(b.HasReferenceAt(0));
  EXPECT_FALSE(b.HasReferenceAt(7));
  EXPECT_TRUE(std::isnan(b.ref_carrying_deg[7]) && std::isnan(b.ref_ps_deg[7]));
  EXPECT_TRUE(b.HasReferenceAt(1));
  EXPECT_EQ(b.ref_fe_deg[1], a.ref_fe_deg[1]);
  // written and read again: the same missing samples
  WriteRecordingCsv(b, path);
  EXPECT_EQ(ReadRecordingCsv(path).ReferenceMissing(), 3u);
  with_fields(9, "inf", "1");
  ExpectRejected(write("missing_ref3.csv"), 12, "fe_deg", "not finite");
  with_fields(9, "1", "1");
  for (size_t k = 0; k < 50; ++k) with_fields(k, "", "");
  EXPECT_FALSE(ReadRecordingCsv(write("missing_ref4.csv")).has_reference);
}

TEST(RecordingTest, RejectsNonIncreasingTime) {
  ExpectRejected(
      WriteVariant("time.csv", kHeader, 4, "0.01,0.1,0.2,0.3,0.4,0.5,0.6,1,0,0,0,1,0,0,0"),
      6,
      "t",
      "increase");
}

TEST(RecordingTest, RejectsQuaternionFarFromUnitNorm) {
  ExpectRejected(
      WriteVariant("quat.csv", kHeader, 6, "0.06,0.1,0.2,0.3,0.4,0.5,0.6,1,0,0,0,1.2,0,0,0"),
      8,
      "quat2_w",
      "norm");
}

TEST(RecordingTest, RejectsGyroValuesBeyondAnySensor) {
  // finite but absurd: 1e200 rad/s is a unit or column mix-up, not a measurement
  ExpectRejected(
      WriteVariant("huge.csv", kHeader, 2, "0.02,0.1,0.2,1e200,0.4,0.5,0.6,1,0,0,0,1,0,0,0"),
      4,
      "gyr1_z",
      "beyond any gyroscope");
}

TEST(RecordingTest, SkipsAUtf8ByteOrderMark) {
  const std::string plain = WriteVariant("plain.csv", kHeader, -1, "");
  const std::string bom = WriteVariant("bom.csv", std::string("\xEF\xBB\xBF") + kHeader, -1, "");
  const Recording a = ReadRecordingCsv(plain), b = ReadRecordingCsv(bom);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_EQ(a.w_S1[3], b.w_S1[3]);
}

TEST(RecordingTest, RejectsTooFewRows) {
  ExpectRejected(WriteVariant("few.csv", kHeader, -1, "", 5), 6, "", "too few samples");
}

TEST(RecordingTest, RejectsWrongFieldCountAndMissingFile) {
  ExpectRejected(WriteVariant("fields.csv", kHeader, 1, "0.01,0.1,0.2"), 3, "", "fields");
  EXPECT_THROW(ReadRecordingCsv(TempPath("recording_test_does_not_exist.csv")), InputError);
}

// sensor 2's rows paired later (its clock lags) or earlier: the rows left unpaired go
TEST(RecordingTest, PairSensor2LaterShiftsSensorTwoOnly) {
  Recording rec;
  for (int k = 0; k < 5; ++k) {
    rec.t_s.push_back(k);
    rec.w_S1.push_back(Eigen::Vector3d(k, 0, 0));
    rec.w_S2.push_back(Eigen::Vector3d(10 + k, 0, 0));
    rec.q_E1S1.push_back(Eigen::Quaterniond::Identity());
    rec.q_E2S2.push_back(Eigen::Quaterniond::Identity());
  }
  const Recording later = rec.PairSensor2Later(2);
  ASSERT_EQ(later.size(), 3u);
  EXPECT_EQ(later.t_s.front(), 0.0);
  EXPECT_EQ(later.w_S1[0].x(), 0.0);
  EXPECT_EQ(later.w_S2[0].x(), 12.0);
  const Recording earlier = rec.PairSensor2Later(-2);
  ASSERT_EQ(earlier.size(), 3u);
  EXPECT_EQ(earlier.t_s.front(), 2.0);
  EXPECT_EQ(earlier.w_S1[0].x(), 2.0);
  EXPECT_EQ(earlier.w_S2[0].x(), 10.0);
  EXPECT_THROW(rec.PairSensor2Later(4), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal
