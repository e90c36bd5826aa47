#pragma once
// The closed loop (`mhgame run`): SUMO steps headless; every replan period the ego's scene is
// extracted, hypotheses generated (sim/hypotheses.hpp), the game solved in receding horizon
// (sim/receding_solver.hpp: warm-started from the previous solution shifted in time, with its
// working set), and between replans the ego follows its plan (sim/ego_plan.hpp) at the SUMO
// step rate through moveToXY. The ego takes the solve's equilibrium; a solve that does not
// converge gives its best feasible plan if the independent check accepts it (sim/plan_check.hpp);
// otherwise the fallback policy (sim/fallback_policy.hpp) keeps the previous plan while it is
// safe, else brakes in lane. Every plan's source is counted.
//
// The episode loop (closed_loop.cpp) starts SUMO, inserts the ego, and each step replans when
// due, commands the ego, steps SUMO, reads the cars back and detects collisions; what it sees
// goes to the episode recorder (sim/episode_recorder.hpp), which writes the run folder:
// steps.csv (every step), replans.csv (every replan), snapshots.csv (cars around the ego at key
// moments, for the plot), scenes.jsonl (with episode.record_scenes) and summary.json (metrics,
// end reason, seed, effective config, versions). SUMO writes fcd.xml and collisions.xml (its
// own, for sumo-gui) and sumo.log; `mhgame run` adds config.yaml.
#include <atomic>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/ego_plan.hpp"
#include "sim/fallback_policy.hpp"
#include "sim/metrics.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

struct EpisodeResult {
  std::string end_reason;  ///< completed, collision, ego_left, route_end, interrupted, ...
  std::string message;     ///< detail for errors
  int exit_code = 0;       ///< 0 ok, 1 run-time fault
  nlohmann::json summary;  ///< what summary.json holds
  /// Every replan's latency (ms), by the game's number of players (the ego and its replicas).
  std::map<int, std::vector<double>> latency_ms_by_players;
};

/// Runs one episode and writes its outputs into `out_dir`. Never throws for run-time faults
/// (SUMO errors, vehicles vanishing, the ego not inserted, SIGINT via `interrupted`): they end the
/// episode with an end reason and flushed outputs. Throws SimError(kInput) for bad inputs found
/// before the simulation starts (missing network, route not on the network).
EpisodeResult runEpisode(const ScenarioConfig& cfg, int seed, const std::string& out_dir,
                         const std::atomic<bool>* interrupted = nullptr);

}  // namespace mhgame::sim
