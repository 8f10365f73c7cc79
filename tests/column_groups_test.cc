// The recording CSVs' column groups: one set of rules for every reader and the writer.
#include "common/internal/column_groups.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/formats.h"
#include "common/recording.h"
#include "tests/test_errors.h"
#include "tests/test_paths.h"

namespace elbowcal {
namespace {

// The column rules are one for elbowcal's CSV and a generic one (common/internal/column_groups.h):
// the same header breaks the same rule with the same message, a generic file's columns named as
// it has them; only the gyros are optional in a generic file (its rates then come from the
// quaternions)
TEST(ColumnGroupsTest, TheColumnRulesAreOneForBothFormats) {
  const std::string row = "0,0,0,0,0,0,0,1,0,0,0,1,0,0,0\n0.01,0,0,0,0,0,0,1,0,0,0,1,0,0,0\n";
  const std::string base = "t,gyr1_x,gyr1_y,gyr1_z,gyr2_x,gyr2_y,gyr2_z,";
  struct Case {
    std::string header, column, why;
  };
  const Case cases[] = {
      {base + "quat1_w,quat1_x,quat1_y,quat1_z,quat2_w,quat2_x,quat2_y,q",
       "quat2_z",
       "the quaternion columns come as a set of 8"},
      {"t,gyr1_x,gyr1_y,g,gyr2_x,gyr2_y,gyr2_z,quat1_w,quat1_x,quat1_y,quat1_z,quat2_w,quat2_x,"
       "quat2_y,quat2_z",
       "gyr1_z",
       "the gyro columns of sensor 1 come as a set of 3"},
      {base + "a,b,c,d,e,f,g,h", "quat1_w", "to compute the orientations by fusion"},
  };
  for (const Case& c : cases) {
    const std::string path = TempPath("formats_test_rules.csv");
    std::ofstream(path) << c.header << "\n" << row;
    const std::string own = ErrorOf([&] { ReadRecordingCsv(path); });
    ImportOptions generic;
    const std::string other = ErrorOf([&] { ReadGenericCsv(path, generic); });
    EXPECT_NE(own.find("column '" + c.column + "'"), std::string::npos) << own;
    EXPECT_NE(own.find(c.why), std::string::npos) << own;
    EXPECT_EQ(own, other);
    std::filesystem::remove(path);
  }
  // a generic file's own names in the message
  const std::string path = TempPath("formats_test_rules_mapped.csv");
  std::ofstream(path) << "time,a,b,c,d,e,f,w1,x1,y1,z1,w2,x2,y2\n" << row;
  ImportOptions mapped;
  mapped.columns = {{"t", "time"},
                    {"gyr1_x", "a"},
                    {"gyr1_y", "b"},
                    {"gyr1_z", "c"},
                    {"gyr2_x", "d"},
                    {"gyr2_y", "e"},
                    {"gyr2_z", "f"},
                    {"quat1_w", "w1"},
                    {"quat1_x", "x1"},
                    {"quat1_y", "y1"},
                    {"quat1_z", "z1"},
                    {"quat2_w", "w2"},
                    {"quat2_x", "x2"},
                    {"quat2_y", "y2"}};
  const std::string e = ErrorOf([&] { ReadGenericCsv(path, mapped); });
  EXPECT_NE(e.find("column 'quat2_z': required column is missing (y2 is present"),
            std::string::npos)
      << e;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace elbowcal
