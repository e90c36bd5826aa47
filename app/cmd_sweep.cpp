// `mhgame sweep SWEEP.yaml`: batch experiments, locally (N worker processes) or as a Slurm job
// array, into DIR/results.sqlite. `--merge` folds Slurm shard databases (the merge job's step).
#include <iostream>
#include <memory>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "experiments/sweep_config.hpp"
#include "experiments/sweep_runner.hpp"
#include "experiments/sweep_slurm.hpp"
#include "sim/scenario_config.hpp"

namespace mhgame::app {

namespace {

struct SweepArgs {
  std::string file;
  std::string out;
  int jobs = 0;
  bool resume = false;
  bool retry_failed = false;
  std::string backend = "local";
  bool dry_run = false;
  int shards = 0;
  std::string shard;  // "I/K"
  std::string db;
  bool wait = false;
  bool merge = false;
  std::string progress = "auto";
};

int runSweep(const SweepArgs& a, const CommonOptions& opts) {
  if (a.file.empty())
    throw config::ConfigError("(command line)", "", "mhgame sweep needs a SWEEP.yaml file");
  const sim::SweepSpec spec = sim::loadSweep(a.file, opts.overrides);
  // With the real runner as the worker, dry-parse its config for every parameter set and
  // variant: an unknown key or a bad value fails here, before any run starts.
  if (spec.command.empty()) {
    sim::checkRunConfigs(spec, [](const std::string& base, const std::vector<std::string>& ov) {
      (void)sim::loadScenario(base, ov);
    });
  }
  const std::string out = a.out.empty() ? "results/" + spec.name : a.out;

  if (a.merge) {
    const std::size_t n = sim::mergeShards(out, std::cout);
    const std::size_t expected = sim::expandRuns(spec).size();
    if (n != expected) {
      std::cerr << "mhgame sweep --merge: warning: " << n << " runs merged, the sweep has "
                << expected << "\n";
    }
    return kExitOk;
  }
  if (a.backend == "slurm") {
    sim::SlurmSubmitOptions so;
    so.out_dir = out;
    so.overrides = opts.overrides;
    so.shards = a.shards;
    so.resume = a.resume;
    so.wait = a.wait;
    const sim::SlurmPlan plan = sim::planSlurm(spec, so);
    if (a.dry_run) {
      std::cout << "# " << plan.array_path << "\n"
                << plan.array_script << "\n# " << plan.merge_path << "\n"
                << plan.merge_script << "\n# submission:\n"
                << "sbatch --parsable " << plan.array_path << "   # -> ARRAY_ID\n"
                << "sbatch --parsable --dependency=afterok:ARRAY_ID --kill-on-invalid-dep=yes "
                << plan.merge_path << "\n";
      return kExitOk;
    }
    sim::submitSlurm(plan, so, std::cout);
    return kExitOk;
  }

  sim::LocalRunOptions lo;
  lo.out_dir = out;
  lo.db_path = a.db;
  lo.jobs = a.jobs;
  lo.resume = a.resume;
  lo.retry_failed = a.retry_failed;
  lo.progress = a.progress == "bar" ? 1 : a.progress == "plain" ? 0 : -1;
  if (!a.shard.empty()) {
    const auto slash = a.shard.find('/');
    try {
      if (slash == std::string::npos) throw std::invalid_argument("no slash");
      lo.shard_index = std::stoi(a.shard.substr(0, slash));
      lo.shard_count = std::stoi(a.shard.substr(slash + 1));
    } catch (const std::exception&) {
      throw config::ConfigError("--shard " + a.shard, "", "expected --shard I/K, e.g. 0/4");
    }
    if (lo.shard_count < 1 || lo.shard_index < 0 || lo.shard_index >= lo.shard_count)
      throw config::ConfigError("--shard " + a.shard, "", "expected 0 <= I < K");
  }
  if (a.dry_run) {
    const auto runs = sim::expandRuns(spec);
    const std::string self = sim::selfExecutable();
    std::size_t n = 0;
    for (const auto& r : runs) {
      if (static_cast<int>(r.index % static_cast<std::size_t>(lo.shard_count)) != lo.shard_index)
        continue;
      ++n;
      std::string line;
      for (const auto& w : sim::workerArgv(spec, r, out + "/runs/" + r.dir_name, self))
        line += (line.empty() ? "" : " ") + sim::shellQuote(w);
      std::cout << line << "\n";
    }
    std::cout << "# " << n << " runs\n";
    return kExitOk;
  }
  const sim::SweepOutcome o = sim::runLocal(spec, lo, std::cerr);
  if (o.interrupted) return 130;
  return kExitOk;
}

}  // namespace

void addSweepCommand(CLI::App& app, CommonOptions& opts, Action& action) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Run a batch experiment: a grid of config values x seeds x planner variants, results in "
      "DIR/results.sqlite");
  cmd->footer(
      "Every run is `mhgame run BASE --seed N --set KEY=VALUE ... --set planner.variant=V "
      "--out DIR/runs/NAME` in its own process. A run that crashes or times out is recorded "
      "(status, end reason, log tail) and the sweep goes on; the exit code is 0 once every run "
      "has a row, 1 on an orchestration fault (database, disk), 2 on a bad sweep file, 130 when "
      "interrupted (finished runs are kept: continue with --resume). See "
      "docs/batch-experiments.md.");
  cmd->add_option("SWEEP", args->file, "The sweep file (YAML)");
  cmd->add_option("--out", args->out, "Output folder (default results/NAME)");
  cmd->add_option("--jobs,-j", args->jobs, "Worker processes (default: the sweep's jobs)")
      ->check(CLI::Range(1, 1024));
  cmd->add_flag("--resume", args->resume,
                "Skip runs already stored with the same config (finished or failed)");
  cmd->add_flag("--retry-failed", args->retry_failed,
                "With --resume: run failed and timed-out runs again");
  cmd->add_option("--backend", args->backend, "Where to run: local or slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  cmd->add_flag("--dry-run", args->dry_run,
                "Print the worker commands (local) or the Slurm scripts, run nothing");
  cmd->add_option("--shards", args->shards,
                  "Slurm array tasks (default slurm.shards, or min(runs, 64))")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--shard", args->shard, "Run only shard I of K (runs with index % K == I)")
      ->type_name("I/K");
  cmd->add_option("--db", args->db, "Results database (default DIR/results.sqlite)");
  cmd->add_flag("--wait", args->wait, "Slurm: wait until the merge job has finished");
  cmd->add_flag("--merge", args->merge,
                "Fold DIR/shards/*.sqlite into DIR/results.sqlite (the Slurm merge step)");
  cmd->add_option("--progress", args->progress, "Progress display: auto, bar or plain")
      ->check(CLI::IsMember({"auto", "bar", "plain"}));
  addOverrideOption(*cmd, opts);
  cmd->callback(
      [args, &opts, &action]() { action = [args, &opts]() { return runSweep(*args, opts); }; });
}

}  // namespace mhgame::app
