// `mhgame run CONFIG [--seed N] [--set k=v] [--out DIR]`: one closed-loop SUMO episode.
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "common/config.hpp"
#include "common/version.hpp"
#include "sim/closed_loop.hpp"
#include "sim/scenario_config.hpp"
#include "sim/sim_error.hpp"
#include "view/episode_page.hpp"

namespace mhgame::app {

namespace {

// Signal handling needs process-wide flags (a signal handler can reach nothing else); they are
// only ever set by the handler and read by the episode loop and this command.
std::atomic<bool> g_interrupted{false};
std::atomic<int> g_signal{0};
extern "C" void onStopSignal(int sig) {
  g_signal.store(sig);
  g_interrupted.store(true);
}

// SIGINT and SIGTERM (a sweep's timeout, a batch scheduler) both end the episode at the next
// step with its outputs flushed; the previous handlers come back when the run ends.
class StopSignals {
 public:
  StopSignals() {
    g_interrupted.store(false);
    g_signal.store(0);
    int_ = std::signal(SIGINT, onStopSignal);
    term_ = std::signal(SIGTERM, onStopSignal);
  }
  ~StopSignals() {
    std::signal(SIGINT, int_);
    std::signal(SIGTERM, term_);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  /// The shell's exit code of a run ended by a signal: 128 + its number (130, 143).
  static int exitCode() { return 128 + (g_signal.load() ? g_signal.load() : SIGINT); }

 private:
  void (*int_)(int) = SIG_DFL;
  void (*term_)(int) = SIG_DFL;
};

struct RunArgs {
  std::string config;
  std::string out = "out/run";
  int seed = -1;
  bool no_plot = false;
};

// What a run writes into its folder. A folder used before keeps none of an earlier run's
// outputs: a run killed early must not leave the old summary.json beside the new config.yaml.
const char* const kRunOutputs[] = {
    "config.yaml",    "summary.json", "steps.csv",  "replans.csv",    "snapshots.csv",
    "collisions.csv", "scenes.jsonl", "fcd.xml",    "collisions.xml", "sumo.log",
    "plot.png",       "plot.log",     "view.jsonl", "episode.html"};

void prepareOutputFolder(const std::string& out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw std::runtime_error("cannot create the output folder " + out +
                             (ec ? ": " + ec.message() : ": a file of that name exists"));
  for (const char* name : kRunOutputs) {
    const fs::path p = fs::path(out) / name;
    if (!fs::exists(fs::symlink_status(p))) continue;
    if (fs::is_directory(fs::symlink_status(p)))
      throw config::ConfigError("--out " + out, "",
                                p.string() + " is a directory where the run writes a file");
    fs::remove(p, ec);
    if (ec)
      throw std::runtime_error("cannot remove the earlier " + p.string() + ": " + ec.message());
  }
}

int runRunCommand(const RunArgs& a, const CommonOptions& opts) {
  sim::ScenarioConfig cfg = sim::loadScenario(a.config, opts.overrides);
  const int seed = a.seed >= 0 ? a.seed : cfg.sumo.seed;
  cfg.sumo.seed = seed;
  prepareOutputFolder(a.out);
  {
    std::ofstream f(a.out + "/config.yaml");
    f << "# effective config (after --set overrides), written by mhgame run\n"
      << sim::scenarioToYaml(cfg);
    f.close();
    if (!f) throw std::runtime_error("cannot write " + a.out + "/config.yaml");
  }
  sim::EpisodeResult r;
  try {
    StopSignals signals;
    r = sim::runEpisode(cfg, seed, a.out, &g_interrupted);
  } catch (const sim::SimError& e) {
    std::cerr << "mhgame run: "
              << (e.kind() == sim::SimError::Kind::kInput ? "input error: " : "error: ") << e.what()
              << "\n";
    return e.exitCode();
  }
  const auto& m = r.summary["metrics"];
  std::cout << cfg.name << " seed " << seed << " [" << sim::variantName(cfg.planner.variant)
            << "]: " << r.end_reason << (r.message.empty() ? "" : " (" + r.message + ")")
            << "\n  collisions " << m.value("collisions", 0) << ", min gap "
            << m.value("min_gap_m", nlohmann::json()).dump() << " m, mean speed "
            << m.value("mean_speed_mps", nlohmann::json()).dump() << " m/s, replans "
            << m.value("replans", 0) << ", fallbacks " << m.value("fallbacks", 0)
            << ", latency p95 " << m.value("replan_latency_p95_ms", nlohmann::json()).dump()
            << " ms\n";
  if (!a.no_plot) {
    const char* py_env = std::getenv("MHGAME_PYTHON");
    const std::string python = py_env ? py_env : "/usr/bin/python3";
    const std::string cmd = python + " '" + sourceDir() + "/scripts/plot_run.py' '" + a.out +
                            "' >'" + a.out + "/plot.log' 2>&1";
    if (std::system(cmd.c_str()) != 0)
      spdlog::warn("plot not made; see {}/plot.log (the data files are complete)", a.out);
  }
  bool page = false;
  if (cfg.episode.view) {
    try {
      view::writeEpisodePage(a.out);
      page = true;
    } catch (const view::ViewError& e) {
      spdlog::warn("episode.html not made: {} (the data files are complete)", e.what());
    }
  }
  std::cout << "outputs in " << a.out << "/ (steps.csv, replans.csv, summary.json, "
            << (page ? "episode.html, " : "") << "plot.png; docs/closed-loop.md lists them)\n";
  if (r.end_reason == "interrupted") return StopSignals::exitCode();
  return r.exit_code;
}

}  // namespace

void addRunCommand(CLI::App& app, CommonOptions& opts, Action& action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd =
      app.add_subcommand("run", "Run one closed-loop SUMO episode with the game planner");
  cmd->add_option("config", args->config, "Scenario config (YAML), e.g. configs/sumo/highway.yaml")
      ->required();
  cmd->add_option("--seed", args->seed, "Traffic seed (default: sumo.seed of the config)")
      ->check(CLI::Range(0, 2147483647));
  cmd->add_option("--out", args->out, "Output folder")->default_str("out/run");
  cmd->add_flag("--no-plot", args->no_plot, "Skip plot.png");
  addOverrideOption(*cmd, opts);
  cmd->callback(
      [args, &opts, &action] { action = [args, &opts] { return runRunCommand(*args, opts); }; });
}

}  // namespace mhgame::app
