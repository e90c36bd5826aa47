#include "app/cli.hpp"

#include <CLI/CLI.hpp>
#include <iostream>

#include "common/version.hpp"

namespace mhgame::app {

int runCli(int argc, char** argv) {
  CLI::App app{"mhgame: multi-hypothesis game-theoretic motion planning in closed loop with SUMO"};
  app.set_version_flag("--version", versionLine());
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  return kExitOk;
}

}  // namespace mhgame::app
