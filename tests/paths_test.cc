// The data files the programs find at run time (common/paths.h): ELBOWCAL_DATA_DIR first, then
// the install's share/elbowcal beside the executable, then the source tree.
#include "common/paths.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>

#include "tests/test_paths.h"

namespace elbowcal {
namespace {

TEST(PathsTest, TheDataDirectoryComesFirstThenTheSourceTree) {
  namespace fs = std::filesystem;
  ::unsetenv("ELBOWCAL_DATA_DIR");
  const std::string model = FindDataFile("models/arm.xml");  // (a test binary is not installed)
  EXPECT_TRUE(fs::exists(model)) << model;
  EXPECT_TRUE(fs::equivalent(model, fs::path(ELBOWCAL_SOURCE_DIR) / "models" / "arm.xml"));
  const fs::path dir = TempPath("data");
  fs::create_directories(dir / "models");
  std::ofstream(dir / "models" / "arm.xml") << "<mujoco/>\n";
  ::setenv("ELBOWCAL_DATA_DIR", dir.c_str(), 1);
  EXPECT_TRUE(fs::equivalent(FindDataFile("models/arm.xml"), dir / "models" / "arm.xml"));
  // a file that is nowhere: the source tree's path, for the caller's error to name
  const std::string none = FindDataFile("models/none.xml");
  EXPECT_FALSE(fs::exists(none));
  EXPECT_NE(none.find("models/none.xml"), std::string::npos);
  ::unsetenv("ELBOWCAL_DATA_DIR");
}

}  // namespace
}  // namespace elbowcal
