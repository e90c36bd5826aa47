// `mhgame solve CONFIG [--set k=v] [--out DIR] [--compare-p NAME=V1,V2,...]`: one open-loop
// multi-hypothesis game solve (or one per probability value), with its files and plot.
#include <spdlog/spdlog.h>

#include <iostream>
#include <sstream>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "app/solve_job.hpp"
#include "common/config.hpp"

namespace mhgame::app {

namespace {

struct SolveArgs {
  std::string config;
  std::string out = "out/solve";
  std::string compare;
  bool strict = false;
};

// "NAME=V1,V2,V3" -> (NAME, {"V1","V2","V3"}); throws ConfigError on a malformed value.
std::pair<std::string, std::vector<std::string>> parseCompare(const std::string& spec) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= spec.size())
    throw config::ConfigError("--compare-p " + spec, "",
                              "expected NAME=V1,V2,... (for example lane_change=0.01,0.5,0.99)");
  std::vector<std::string> values;
  std::stringstream ss(spec.substr(eq + 1));
  std::string v;
  while (std::getline(ss, v, ','))
    if (!v.empty()) values.push_back(v);
  if (values.empty()) throw config::ConfigError("--compare-p " + spec, "", "no values after '='");
  return {spec.substr(0, eq), values};
}

void printSummary(const SolveJob& job, const std::string& label) {
  const auto& s = job.result.stats;
  std::cout << (label.empty() ? "" : label + ": ") << planner::to_string(job.result.status)
            << "  kkt " << s.kkt_residual << "  outer " << s.outer_iterations << "  lq "
            << s.lq_solves << "  active " << s.active_constraints << "  time " << s.time_total * 1e3
            << " ms" << (job.result.message.empty() ? "" : "  (" + job.result.message + ")")
            << "\n";
}

int runSolveCommand(const SolveArgs& a, const CommonOptions& opts) {
  const SolveScene base = loadScene(a.config, opts.overrides);
  bool all_converged = true;
  if (a.compare.empty()) {
    SolveJob job = runSolve(base);
    writeSolveOutputs(job, a.out);
    plotTrajectories({a.out + "/trajectory.csv"}, base, a.out + "/plot.png",
                     base.name + ": " + planner::to_string(job.result.status));
    printSummary(job, base.name);
    all_converged = job.result.status == planner::SolveStatus::Converged;
  } else {
    auto [name, values] = parseCompare(a.compare);
    if (!base.p.count(name)) {
      std::string names;
      for (const auto& kv : base.p) names += (names.empty() ? "" : ", ") + kv.first;
      throw config::ConfigError("--compare-p " + a.compare, "p." + name,
                                "not a probability of this scene (p: " + names + ")");
    }
    // Every value is checked before the first solve: a bad third value must not cost two.
    std::vector<SolveScene> scenes;
    for (const auto& v : values) {
      std::vector<std::string> ov = opts.overrides;
      ov.push_back("p." + name + "=" + v);
      try {
        scenes.push_back(loadScene(a.config, ov));
      } catch (const config::ConfigError& e) {
        throw config::ConfigError("--compare-p " + a.compare, "p." + name,
                                  "value '" + v + "': " + e.detail());
      }
    }
    std::vector<std::string> runs;
    for (size_t k = 0; k < values.size(); ++k) {
      const std::string& v = values[k];
      SolveJob job = runSolve(scenes[k]);
      const std::string dir = a.out + "/p_" + name + "-" + v;
      writeSolveOutputs(job, dir);
      runs.push_back("p=" + v + "@" + dir + "/trajectory.csv");
      printSummary(job, "p." + name + "=" + v);
      all_converged = all_converged && job.result.status == planner::SolveStatus::Converged;
    }
    plotTrajectories(runs, base, a.out + "/plot.png", base.name + ": p." + name + " compared");
  }
  std::cout << "outputs in " << a.out << "/\n";
  return (a.strict && !all_converged) ? kExitFailure : kExitOk;
}

}  // namespace

void addSolveCommand(CLI::App& app, CommonOptions& opts, Action& action) {
  auto args = std::make_shared<SolveArgs>();
  CLI::App* cmd = app.add_subcommand(
      "solve", "Solve one multi-hypothesis game (open loop) from a scene config and plot it");
  cmd->add_option("config", args->config, "Scene config (YAML), e.g. configs/paper/passing.yaml")
      ->required();
  cmd->add_option("--out", args->out, "Output folder")->default_str("out/solve");
  cmd->add_option("--compare-p", args->compare,
                  "Solve once per value of one probability and overlay the results: NAME=V1,V2");
  cmd->add_flag("--strict", args->strict, "Exit with code 1 unless every solve converged");
  addOverrideOption(*cmd, opts);
  cmd->callback(
      [args, &opts, &action] { action = [args, &opts] { return runSolveCommand(*args, opts); }; });
}

}  // namespace mhgame::app
