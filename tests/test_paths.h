// Temporary paths of this test process's own: two test runs at once (ctest -j, a second checkout)
// do not share them.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace elbowcal {

// temp_directory_path()/elbowcal_<pid>_<name> (the name last: its extension may tell the format)
inline std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("elbowcal_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

}  // namespace elbowcal
