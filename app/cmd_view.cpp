// `mhgame view RUN_DIR [--out FILE]`: the episode's page (episode.html) of an existing run.
#include <iostream>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "view/episode_page.hpp"

namespace mhgame::app {

namespace {

struct ViewArgs {
  std::string run_dir;
  std::string out;
};

int runView(const ViewArgs& a) {
  try {
    std::cout << "wrote " << view::writeEpisodePage(a.run_dir, a.out) << "\n";
  } catch (const view::ViewError& e) {
    std::cerr << "mhgame view: " << e.what() << "\n";
    return kExitUsage;
  }
  return kExitOk;
}

}  // namespace

void addViewCommand(CLI::App& app, CommonOptions& /*opts*/, Action& action) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Write the episode's page (episode.html: road, cars, hypotheses, plans, statuses; one "
      "self-contained file) for a run folder of `mhgame run`");
  cmd->add_option("run_dir", args->run_dir, "Run folder (with view.jsonl)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", args->out, "Output file (default: RUN_DIR/episode.html)");
  cmd->callback([args, &action] { action = [args] { return runView(*args); }; });
}

}  // namespace mhgame::app
