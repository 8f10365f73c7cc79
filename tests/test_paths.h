// Temporary paths of this test process's own: two test runs at once (ctest -j, a second checkout)
// do not share them, and the process removes them when it exits.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace elbowcal {

// the prefix of this process's temporary paths: temp_directory_path()/elbowcal_<pid>_
inline std::string TempPrefix() { return "elbowcal_" + std::to_string(::getpid()) + "_"; }

// Removes every path with this process's prefix when the test binary exits (one instance per
// binary: an inline variable), whatever the tests left (a failed one's files included).
struct TempPathCleanup {
  ~TempPathCleanup() {
    std::error_code ec;
    const std::string prefix = TempPrefix();
    for (const auto& entry :
         std::filesystem::directory_iterator(std::filesystem::temp_directory_path(ec), ec)) {
      if (entry.path().filename().string().rfind(prefix, 0) == 0)
        std::filesystem::remove_all(entry.path(), ec);
    }
  }
};
inline TempPathCleanup temp_path_cleanup;

// temp_directory_path()/elbowcal_<pid>_<name> (the name last: its extension may tell the format)
inline std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (TempPrefix() + name)).string();
}

}  // namespace elbowcal
