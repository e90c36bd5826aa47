#pragma once

namespace mhgame::app {

/// Exit codes of the mhgame command line.
enum ExitCode : int { kExitOk = 0, kExitFailure = 1, kExitUsage = 2 };

/// Parses the command line and runs the chosen subcommand. Never throws.
int runCli(int argc, char** argv);

}  // namespace mhgame::app
