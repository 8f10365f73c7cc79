// libFuzzer target: the readers of other tools' files (OpenSim .sto, an Xsens pair, a RepoIMU
// pair, a generic CSV with a column map). The first byte picks the reader and its options; the
// rest is the file, or two files split at the first NUL byte. Any input either reads or throws
// InputError; what was read must pass the checks every reader ends with (CheckRecording) and
// write and read back as elbowcal's CSV.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/formats.h"
#include "common/recording.h"

namespace {

std::string WriteInput(const std::string& name, const std::string& content) {
  const std::string path = "/tmp/elbowcal_fuzz_formats." + std::to_string(getpid()) + "." + name;
  std::ofstream(path, std::ios::binary) << content;
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace elbowcal;
  if (size < 1) return 0;
  const uint8_t pick = data[0];
  const std::string rest(reinterpret_cast<const char*>(data + 1), size - 1);
  const size_t nul = rest.find('\0');
  const std::string first = rest.substr(0, nul);
  const std::string second = nul == std::string::npos ? first : rest.substr(nul + 1);
  const std::string path1 = WriteInput("1", first), path2 = WriteInput("2", second);

  ImportOptions options;
  options.drop_glitches = pick & 0x10;
  options.quat_order = pick & 0x20 ? QuatOrder::kXyzw : QuatOrder::kWxyz;
  options.frame = pick & 0x40 ? EarthFrame::kNed : EarthFrame::kEnu;
  options.gyro_unit = pick & 0x80 ? GyroUnit::kDegPerS : GyroUnit::kRadPerS;
  std::vector<std::string> paths = {path1};
  FileFormat format = FileFormat::kElbowcal;
  switch (pick % 4) {
    case 0:
      format = FileFormat::kSto;
      options.frame = EarthFrame::kYup;
      break;
    case 1:
      format = FileFormat::kXsens;
      paths.push_back(path2);
      break;
    case 2:
      format = FileFormat::kRepoImu;
      paths.push_back(path2);
      break;
    default:
      // a column map as a user's: time in ms under another name, one gyro column renamed
      format = FileFormat::kGeneric;
      options.columns = {{"t", "time"}, {"gyr1_x", "gx1"}};
      options.time_scale = 1e-3;
      break;
  }
  Recording r;
  bool read = true;
  try {
    r = ReadRecordingAs(format, paths, options);
  } catch (const InputError&) {
    read = false;
  }
  std::remove(path1.c_str());
  std::remove(path2.c_str());
  if (!read) return 0;
  try {
    Recording again = r;
    CheckRecording(again, "read");  // a reader let through what it must not
    std::istringstream csv(RecordingToCsv(r));
    if (ReadRecordingCsv(csv, "again.csv").size() != r.size()) __builtin_trap();
  } catch (...) {
    __builtin_trap();
  }
  return 0;
}
