#pragma once
// The subcommand registry of the mhgame command line. Each subcommand lives in app/cmd_*.cpp
// and registers itself with addXxxCommand(); the parser then runs the chosen one's action.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace mhgame::app {

/// What every subcommand gets: the overrides from --set (global and repeatable).
struct CommonOptions {
  std::vector<std::string> overrides;  ///< "key.path=value", applied in order
  std::string log_level = "info";
};

/// A subcommand's action returns an exit code (see cli.hpp). Throwing config::ConfigError means
/// exit code 2, any other std::exception exit code 1.
using Action = std::function<int()>;

/// Adds a `--set key.path=value` option (repeatable) that appends to opts.overrides.
void addOverrideOption(CLI::App& cmd, CommonOptions& opts);

// One function per subcommand, each in its own app/cmd_NAME.cpp.
void addSolveCommand(CLI::App& app, CommonOptions& opts, Action& action);   // cmd_solve.cpp
void addRunCommand(CLI::App& app, CommonOptions& opts, Action& action);     // cmd_run.cpp
void addBenchCommand(CLI::App& app, CommonOptions& opts, Action& action);   // cmd_bench.cpp
void addSweepCommand(CLI::App& app, CommonOptions& opts, Action& action);   // cmd_sweep.cpp
void addReportCommand(CLI::App& app, CommonOptions& opts, Action& action);  // cmd_report.cpp
void addReplayCommand(CLI::App& app, CommonOptions& opts, Action& action);  // cmd_replay.cpp
void addViewCommand(CLI::App& app, CommonOptions& opts, Action& action);    // cmd_view.cpp

}  // namespace mhgame::app
