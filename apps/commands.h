// The subcommands of the elbowcal CLI. Each returns the process exit code; user-input problems
// are reported as one line on stderr with a non-zero code, never half-written output files.
#pragma once

#include <CLI/CLI.hpp>

namespace elbowcal {

void RegisterCommands(CLI::App& app);
int RunSelectedCommand(CLI::App& app);

}  // namespace elbowcal
