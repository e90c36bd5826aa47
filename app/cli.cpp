// The mhgame command line: global options, subcommands, exit codes, error reporting.
#include "app/cli.hpp"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "app/command.hpp"
#include "common/config.hpp"
#include "common/logging.hpp"
#include "common/version.hpp"

namespace mhgame::app {

void addOverrideOption(CLI::App& cmd, CommonOptions& opts) {
  cmd.add_option("--set", opts.overrides,
                 "Override a config key, key.path=value (repeatable; validated like the file)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false)
      ->take_all();
}

int runCli(int argc, char** argv) {
  CLI::App app{"mhgame: multi-hypothesis game-theoretic motion planning in closed loop with SUMO"};
  app.set_version_flag("--version", versionLine());
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success; 1 run-time failure (solver, SUMO, I/O); 2 usage or configuration "
      "error.\nRun `mhgame COMMAND --help` for a command's options.");
  CommonOptions opts;
  app.add_option("--log-level", opts.log_level, "Logging verbosity")
      ->check(CLI::IsMember(logLevelNames()))
      ->default_str("info");

  Action action;
  addSolveCommand(app, opts, action);
  addRunCommand(app, opts, action);
  addSweepCommand(app, opts, action);
  addBenchCommand(app, opts, action);
  addReportCommand(app, opts, action);
  addReplayCommand(app, opts, action);
  addViewCommand(app, opts, action);

  // An unknown command word gets a clear message (CLI11 would only say a subcommand is needed).
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--log-level") {
      ++i;
      continue;
    }
    if (arg.empty() || arg[0] == '-') continue;
    std::string names;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) {
      names += (names.empty() ? "" : ", ") + sub->get_name();
      known = known || sub->get_name() == arg;
    }
    if (!known) {
      std::cerr << "mhgame: unknown command '" << arg << "' (commands: " << names
                << "); see mhgame --help\n";
      return kExitUsage;
    }
    break;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints help, version or the usage error
    return code == 0 ? kExitOk : kExitUsage;
  }
  setLogLevel(opts.log_level);
  if (!action) {
    std::cerr << "mhgame: no action for this command\n";
    return kExitUsage;
  }
  try {
    return action();
  } catch (const config::ConfigError& e) {
    std::cerr << "mhgame: configuration error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "mhgame: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace mhgame::app
