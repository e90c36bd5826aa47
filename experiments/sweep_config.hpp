#pragma once
// Batch experiments: the sweep file (`mhgame sweep SWEEP.yaml`), its validation and its
// expansion into runs. A sweep names a base scenario, a grid and/or a list of points over config
// keys, a seed range and the planner variants; every run is one `mhgame run BASE --seed N
// --set key=value ... --set planner.variant=V --out DIR` of a worker process.
//
//   name: politeness-smoke            # the sweep id (default: the file's stem)
//   base: ../sumo/highway.yaml        # relative to the sweep file
//   scenarios:                        # or several base scenarios by name (not with base:):
//     highway: ../sumo/highway.yaml   #   every parameter set runs on each, the run's parameter
//     onramp: ../sumo/onramp.yaml     #   `scenario` (first) names it
//   grid:                             # cartesian product over config keys
//     hypotheses.lane_change_prior: [0.1, 0.9]
//   points:                           # or explicit parameter sets (combined with the grid)
//     - {hypotheses.lane_change_prior: 0.3, planner.politeness: 2}
//   seeds: {first: 1, count: 2}       # or {first: 1, last: 20}
//   variants: [game, ignore]
//   set: [sim.duration_s=60]          # fixed overrides of every run
//   timeout_s: 600                    # per run
//   jobs: 2                           # worker processes (--jobs wins)
//   command: [tests/experiments/fake_worker.sh]  # optional worker instead of this mhgame binary
//   slurm: {shards: 4, time: "01:00:00", partition: "", sbatch_args: []}
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/config.hpp"

namespace mhgame::sim {

/// The planner variants a sweep compares (`--set planner.variant=NAME` of each run).
const std::vector<std::string>& plannerVariants();

/// One grid axis: a config key and its values (kept as the YAML text, e.g. "0.01").
struct GridAxis {
  std::string key;
  std::vector<std::string> values;
};
/// One named base scenario of `scenarios:`.
struct ScenarioEntry {
  std::string name;
  std::string file;  ///< as written
  std::string path;  ///< absolute (filled by loadSweep)
};
/// The parameter naming a run's scenario in a sweep with `scenarios:` (run keys, results.sqlite
/// column p_scenario, `mhgame report --by scenario`).
inline const char* const kScenarioParam = "scenario";

/// One explicit parameter set.
struct GridPoint {
  std::vector<std::pair<std::string, std::string>> values;
};
struct SeedRange {
  std::int64_t first = 1;
  std::optional<std::int64_t> count;
  std::optional<std::int64_t> last;
};
struct SlurmOptions {
  int shards = 0;  ///< array tasks; 0: one per run, at most 64
  std::string time = "02:00:00";
  std::string partition;
  int cpus_per_task = 1;
  std::string mem;  ///< e.g. "2G"; empty: the cluster's default
  std::vector<std::string> sbatch_args;
};

struct SweepSpec {
  std::string name;
  std::string base;                      ///< as written; empty with `scenarios`
  std::vector<ScenarioEntry> scenarios;  ///< several bases by name, in the file's order
  std::vector<GridAxis> grid;
  std::vector<GridPoint> points;
  SeedRange seeds;
  std::vector<std::string> variants{"game"};
  std::vector<std::string> set;
  double timeout_s = 1800;
  int jobs = 1;
  std::vector<std::string> command;  ///< empty: this mhgame binary, `run`
  SlurmOptions slurm;

  // Filled by loadSweep (not part of the file).
  std::string file;       ///< absolute path of the sweep file
  std::string base_path;  ///< absolute path of the base scenario (the first of `scenarios`)
  std::map<std::string, std::string> key_locations;  ///< grid/point key -> "file:line:col"
  std::vector<std::string> run_args;                 ///< extra worker arguments after `run`
};

template <class V>
void describe(V& v, SeedRange& s) {
  v("first", s.first);
  v("count", s.count, config::Range<std::int64_t>{0, 100000000});
  v("last", s.last);
}
template <class V>
void describe(V& v, SlurmOptions& s) {
  v("shards", s.shards, config::Range<int>{0, 100000});
  v("time", s.time);
  v("partition", s.partition);
  v("cpus_per_task", s.cpus_per_task, config::Range<int>{1, 1024});
  v("mem", s.mem);
  v("sbatch_args", s.sbatch_args);
}
/// The grid map: its keys are read from the document first (see loadSweep).
struct GridMap {
  std::vector<GridAxis>* axes;
};
template <class V>
void describe(V& v, GridMap& g) {
  for (auto& axis : *g.axes) v(axis.key.c_str(), axis.values, config::Need::kRequired);
}
/// The scenarios map: its names are read from the document first (see loadSweep).
struct ScenarioMap {
  std::vector<ScenarioEntry>* entries;
};
template <class V>
void describe(V& v, ScenarioMap& m) {
  for (auto& e : *m.entries) v(e.name.c_str(), e.file, config::NoCheck{}, config::Need::kRequired);
}
template <class V>
void describe(V& v, GridPoint& p) {
  for (auto& [key, value] : p.values)
    v(key.c_str(), value, config::NoCheck{}, config::Need::kRequired);
}

/// One run of a sweep.
struct RunSpec {
  std::size_t index = 0;  ///< position in the sweep's deterministic order
  std::string variant;
  std::int64_t seed = 0;
  /// grid/point values, key order; first `scenario` with `scenarios:`
  std::vector<std::pair<std::string, std::string>> params;
  std::string base_path;    ///< the scenario file this run starts from (absolute)
  std::string run_key;      ///< unique within the sweep: "variant=game;seed=3;key=value"
  std::string dir_name;     ///< file-system-safe name of its output folder
  std::string config_hash;  ///< hash of the base file's text and every override
  /// The overrides given to the worker (sweep `set`, params, planner.variant), in order.
  std::vector<std::string> overrides;
};

/// Checks that a grid key exists for the base scenario; throws config::ConfigError otherwise.
/// Receives the base path and the overrides of one run. The default (checkKeysInBase) applies
/// the overrides to the base YAML and requires every key to be present there already.
using KeyCheck =
    std::function<void(const std::string& base_path, const std::vector<std::string>& keys)>;
void checkKeysInBase(const std::string& base_path, const std::vector<std::string>& keys);

/// Dry-parses the base scenario with one run's overrides (sweep `set`, parameters,
/// planner.variant); throws config::ConfigError for an unknown key or a bad value.
using RunConfigCheck =
    std::function<void(const std::string& base_path, const std::vector<std::string>& overrides)>;
/// Calls `check` for every scenario, parameter set and variant (not per seed) before any run; an
/// error is re-thrown located at the grid key in the sweep file when it names one.
void checkRunConfigs(const SweepSpec& spec, const RunConfigCheck& check);

/// Loads and validates a sweep file (with `--set` overrides of the sweep file itself). Every
/// problem is a config::ConfigError naming file:line:col: unknown keys, empty grid, empty seed
/// range, unknown variant, grid keys unknown to the base scenario (through `check`, for each of
/// `scenarios`), both or neither of `base` and `scenarios`, a scenario file that does not
/// exist, a scenario name that is not [A-Za-z0-9_.-]+, a grid key named `scenario`.
SweepSpec loadSweep(const std::string& path, const std::vector<std::string>& overrides = {},
                    const KeyCheck& check = checkKeysInBase);
/// The same from YAML text; `origin` is the file name used in messages and to resolve `base`.
SweepSpec parseSweep(const std::string& text, const std::string& origin,
                     const std::vector<std::string>& overrides = {},
                     const KeyCheck& check = checkKeysInBase);

/// Every run of the sweep, in a deterministic order: scenario, parameter set, variant, seed.
/// Throws std::runtime_error if the base file cannot be read (for the config hash).
std::vector<RunSpec> expandRuns(const SweepSpec& spec);

/// 64-bit FNV-1a of `text`, as 16 hex digits.
std::string fnv1aHex(const std::string& text);
/// The worker's argument list for one run (command, then `run BASE --seed N --set ... --out`).
std::vector<std::string> workerArgv(const SweepSpec& spec, const RunSpec& run,
                                    const std::string& run_dir, const std::string& self_exe);
/// This process's executable (readlink /proc/self/exe).
std::string selfExecutable();

}  // namespace mhgame::sim
