// libFuzzer target: the recording CSV reader. Any input either reads or throws InputError;
// nothing else may escape, crash, leak or trip a sanitizer.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "common/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const elbowcal::Recording r = elbowcal::ReadRecordingCsv(in, "fuzz.csv");
    // what was read must write and read back
    std::istringstream again(elbowcal::RecordingToCsv(r));
    const elbowcal::Recording b = elbowcal::ReadRecordingCsv(again, "again.csv");
    if (b.size() != r.size()) __builtin_trap();
  } catch (const elbowcal::InputError&) {
  }
  return 0;
}
