// elbowcal: the command-line front end. A thin layer: parse flags, call the libraries, report.
#include <fmt/core.h>
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "apps/commands.h"
#include "common/recording.h"

int main(int argc, char** argv) {
  // The heading smoother allocates and frees a few MB per run on long recordings; glibc's
  // defaults return that memory to the system after each run (its trim threshold follows the
  // largest freed block) and the next run faults it in again. Kept instead: a 10-minute
  // recording at 100 Hz took 0.68 s, 0.14 s of it in the kernel (19,400 page faults); 0.59 s
  // with 0.08 s (12,900). No effect on the results.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // an interrupted write leaves no temporary behind
  elbowcal::RemoveTemporariesOnSignal();
  CLI::App app{"elbowcal: IMU-based elbow angle calibration testbed (Laidig, Mueller, Seel 2017)"};
  app.require_subcommand(1);
  elbowcal::RegisterCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // a bad flag or file: one line and status 2, like every other input error
    std::cerr << "elbowcal: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  return elbowcal::RunSelectedCommand(app);
}
