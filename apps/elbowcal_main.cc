// elbowcal: the command-line front end. A thin layer: parse flags, call the libraries, report.
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "apps/commands.h"

int main(int argc, char** argv) {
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
