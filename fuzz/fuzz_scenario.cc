// libFuzzer target: the scenario and sweep loaders. Any input either loads or throws ConfigError
// or InputError; nothing else may escape, crash, leak, hang or trip a sanitizer.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include "runner/sweep.h"
#include "sim/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // the loaders read files: one per process, written for every input and removed after it
  static const std::string path = "/tmp/elbowcal_fuzz_" + std::to_string(::getpid()) + ".yaml";
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    elbowcal::LoadScenario(path);
  } catch (const elbowcal::ConfigError&) {
  } catch (const elbowcal::InputError&) {
  }
  try {
    const elbowcal::Sweep s = elbowcal::LoadSweep(path);
    (void)s.Fingerprint();
  } catch (const elbowcal::ConfigError&) {
  } catch (const elbowcal::InputError&) {
  }
  std::remove(path.c_str());
  return 0;
}
