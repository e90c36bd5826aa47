#pragma once
// The Slurm backend of `mhgame sweep`: an `sbatch --array` job whose task i runs shard i of the
// runs (`mhgame sweep SWEEP --shard i/K --db OUT/shards/shard-i.sqlite`) and a merge job
// (`--dependency=afterok:ARRAY`) that folds the shards into OUT/results.sqlite
// (`mhgame sweep SWEEP --merge --out OUT`).
#include <ostream>
#include <string>
#include <vector>

#include "experiments/sweep_config.hpp"

namespace mhgame::sim {

struct SlurmSubmitOptions {
  std::string out_dir;                 ///< absolute or relative; made absolute in the scripts
  std::string self_exe;                ///< the mhgame binary the tasks run (default: this one)
  std::vector<std::string> overrides;  ///< --set of the sweep file, passed on to every task
  int shards = 0;                      ///< 0: the sweep's slurm.shards, else min(runs, 64)
  bool resume = false;                 ///< keep shard databases of an earlier submission
  bool wait = false;                   ///< block until the merge job has finished
  std::string sbatch = "sbatch";       ///< the sbatch program
};

struct SlurmPlan {
  int shards = 0;
  std::size_t runs = 0;
  std::string out_dir;  ///< absolute
  std::string array_path, merge_path;
  std::string array_script, merge_script;
};

/// Shell single-quoting.
std::string shellQuote(const std::string& s);

/// The two job scripts (nothing is written).
SlurmPlan planSlurm(const SweepSpec& spec, const SlurmSubmitOptions& opts);

/// Writes the scripts (OUT/slurm/array.sbatch, merge.sbatch), submits both and returns the
/// job ids (array, merge). Throws std::runtime_error if sbatch fails (its output in the message).
std::vector<std::string> submitSlurm(const SlurmPlan& plan, const SlurmSubmitOptions& opts,
                                     std::ostream& log);

/// Folds OUT/shards/shard-*.sqlite into OUT/results.sqlite (one transaction per shard).
/// Returns the number of runs copied.
std::size_t mergeShards(const std::string& out_dir, std::ostream& log);

}  // namespace mhgame::sim
