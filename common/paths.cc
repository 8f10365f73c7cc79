#include "common/paths.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#ifndef ELBOWCAL_SOURCE_DIR
#define ELBOWCAL_SOURCE_DIR "."
#endif

namespace elbowcal {

std::string FindDataFile(const std::string& relative) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* dir = std::getenv("ELBOWCAL_DATA_DIR"))
    candidates.push_back(fs::path(dir) / relative);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / ".." / "share" / "elbowcal" / relative);
  candidates.push_back(fs::path(ELBOWCAL_SOURCE_DIR) / relative);
  for (const fs::path& p : candidates)
    if (fs::exists(p, ec)) return p.lexically_normal().string();
  return candidates.back().string();
}

}  // namespace elbowcal
