#pragma once
// Replay cases and their golden records (`mhgame replay DIR`, see tests/replay/README.md).
//
// A case is a `NAME.case.yaml` file in the replay folder: a scenario config, a traffic seed, a
// planner variant, `--set`-style overrides, a short duration and the checkpoint times. Its golden
// record is `NAME.golden.json` (end reason, metrics, solver status counts, checkpoints, the
// SHA-256 of the ego's canonical trajectory, the effective config) plus `NAME.trajectory.csv` (the
// canonical trajectory itself, see replay/replay_trajectory.hpp), which locates the first step
// where a new run diverges.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "replay/replay_trajectory.hpp"
#include "sim/scenario_config.hpp"

namespace mhgame::sim {

/// Tolerances of `mhgame replay --tolerance` (which ignores the hash). A metric passes if
/// |now - golden| <= abs + rel * |golden|, or <= metrics[name] if the metric is listed there;
/// collision counts default to 0 (an exact match).
struct ReplayTolerance {
  double rel = 0.10;
  double abs = 0.5;
  double position_m = 1.0;  ///< checkpoints: s and d
  double speed_mps = 0.5;   ///< checkpoints: v_s and v_d
  std::map<std::string, double> metrics;
};

struct ReplayCase {
  std::string name;  ///< not a key: the file name without ".case.yaml"
  std::string description;
  std::string scenario;  ///< scenario config, relative to the case file's folder
  int seed = 1;
  std::string variant;                ///< "" keeps the scenario's planner.variant
  std::optional<double> duration_s;   ///< episode.duration_s (keep replay cases short)
  std::vector<std::string> set;       ///< extra overrides, key.path=value, applied last
  std::vector<double> checkpoints_s;  ///< seconds after the ego's insertion; default 1/4..4/4
  ReplayTolerance tolerance;

  std::string file;  ///< not a key: the case file
  std::string dir;   ///< not a key: its folder
};

inline constexpr const char* kCaseSuffix = ".case.yaml";
inline constexpr int kGoldenFormat = 1;

/// Loads one case file. Throws config::ConfigError (file:line:col).
ReplayCase loadReplayCase(const std::string& path);
/// The case files of a replay folder, sorted by name. Throws config::ConfigError if the folder
/// does not exist or holds no `*.case.yaml`.
std::vector<std::string> listReplayCases(const std::string& dir);

/// Every override replay applies to the case's scenario, in order: sumo.fcd_output=false (output
/// only), planner.variant, episode.duration_s, then the case's own `set` list.
std::vector<std::string> replayOverrides(const ReplayCase& c);
/// The scenario path resolved against the case's folder.
std::string replayScenarioPath(const ReplayCase& c);

/// Loads the case's effective scenario and checks that it is deterministic: throws
/// config::ConfigError naming the case and the key if planner.time_budget_s > 0 (a wall-clock
/// solver budget) or sumo.extra_args asks SUMO for a random seed.
ScenarioConfig loadReplayScenario(const ReplayCase& c);

/// The checkpoint times of a case (its list, or a quarter, half, three quarters and all of the
/// scenario's duration).
std::vector<double> checkpointTimes(const ReplayCase& c, const ScenarioConfig& cfg);

/// The golden record of a run: `summary` is the run's summary.json, `rows` its trajectory.
nlohmann::json makeGoldenRecord(const ReplayCase& c, const ScenarioConfig& cfg,
                                const nlohmann::json& summary,
                                const std::vector<TrajectoryRow>& rows);

/// Metrics that depend on wall-clock time (replan latencies) and are never recorded.
bool isWallClockMetric(const std::string& name);

enum class ReplayMode { kHash, kTolerance };

/// The outcome of comparing a run with its golden record.
struct ReplayComparison {
  bool pass = true;
  bool hash_match = true;
  std::optional<std::size_t> divergence;  ///< first differing step (0-based row of steps.csv)
  std::vector<std::string> failures;      ///< why it fails, one line each (may span lines)
  std::vector<std::string> notes;         ///< differences that do not fail it in this mode
};

/// Compares a new golden record (and trajectory) with the stored one. In kHash mode the
/// trajectory hash, end reason, metrics and solver status counts must be identical; in kTolerance
/// mode the end reason must be identical and the checkpoints and metrics within `tol`.
ReplayComparison compareWithGolden(const nlohmann::json& golden,
                                   const std::vector<TrajectoryRow>& golden_rows,
                                   const nlohmann::json& now,
                                   const std::vector<TrajectoryRow>& now_rows, ReplayMode mode,
                                   const ReplayTolerance& tol);

/// Paths of a case's golden files.
std::string goldenJsonPath(const ReplayCase& c);
std::string goldenTrajectoryPath(const ReplayCase& c);

}  // namespace mhgame::sim
