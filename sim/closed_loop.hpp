#pragma once
// The closed loop (`mhgame run`): SUMO steps headless; every replan period the ego's scene is
// extracted, hypotheses generated, the game solved in receding horizon (warm-started from the
// previous solution shifted in time, with its working set), and between replans the ego follows
// its plan at the SUMO step rate through moveToXY. A failed or non-converged solve keeps the
// previous plan while it is collision-free against the cars around the ego (constant-velocity
// check, every car within 300 m) and does not cut in front of a car closer than that car's
// braking gap (planCutsInFront), else falls back to braking in lane (brakingFallback); every
// fallback is counted.
//
// Outputs in the run folder: steps.csv (every step), summary.json (metrics, end reason, seed,
// effective config, versions), snapshots.csv (cars around the ego at key moments, for the plot),
// fcd.xml and collisions.xml (SUMO's own, for sumo-gui), config.yaml.
#include <array>
#include <atomic>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/metrics.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

/// The ego's plan in road coordinates: knots every dt from t0, ZOH double integrator per axis.
struct EgoPlan {
  double t0 = 0;
  double dt = 0.2;
  std::vector<std::array<double, 4>> x;  ///< [d, s, v_d, v_s] at each knot (s absolute)
  std::vector<std::array<double, 2>> u;  ///< [a_d, a_s] per stage
  std::string source;                    ///< solve, previous, brake

  bool empty() const { return x.empty(); }
  /// Time of the last knot (t0 if empty).
  double endTime() const { return x.empty() ? t0 : t0 + dt * static_cast<double>(x.size() - 1); }
  /// Does the plan still reach `window` seconds past t (a fallback may keep it only then)?
  bool covers(double t, double window) const { return !x.empty() && endTime() >= t + window; }
  /// State at time t (constant acceleration within a stage; constant velocity past the end).
  std::array<double, 4> at(double t) const;
  /// Control applied at time t (zero past the end).
  std::array<double, 2> controlAt(double t) const;
};

/// A braking plan in lane: decelerate at `decel` to a stop, lateral PD to `lane_d`.
EgoPlan brakingPlan(double t0, const std::array<double, 4>& x0, double lane_d, double dt, int knots,
                    double decel);

/// Deceleration of the braking fallback: `least` (planner.fallback_min_decel), or more if the ego
/// would not stop `min_gap` behind a leader `gap` ahead at `v_leader` that itself brakes at
/// `max_decel` from now on: v^2 / (2 (gap - min_gap + v_leader^2 / (2 max_decel))), at most
/// `max_decel` (also when the gap is already below min_gap). No leader: an infinite gap.
double fallbackDeceleration(double v_ego, double gap, double v_leader, double min_gap, double least,
                            double max_decel);

/// The braking fallback: the lane it keeps (its centre's lateral offset) and its deceleration.
struct BrakingFallback {
  double lane_d = 0;
  double decel = 0;
};

/// Lane: the lane nearest the ego's centre, unless its follower (corridorGaps over `window`
/// seconds) would be closer than `pc.follow_min_gap_m` behind after `window` seconds at present
/// speeds; then, of the lanes the ego's body overlaps (two while it straddles a line), the one
/// where that follower is farthest behind. Steering into the nearest lane alone once finished a
/// lane change in front of a car closing at 8 m/s (lanedrop seed 4). Deceleration: the most that
/// stopping behind that lane's leader (a car cutting in counts) or before the end of an ending lane
/// (a standing leader) requires, from fallbackDeceleration with `pc.follow_min_gap_m` and the limit
/// -`pc.a_long_min`; at least `pc.fallback_min_decel`.
BrakingFallback brakingFallback(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                const RoadFrame& frame, const PlannerSection& pc, double window);

/// Does the plan, over `window` seconds from `t_now`, put the ego in front of a car it is not
/// in front of now, closer than that car needs not to brake (laneChangeRearGap, Krauss)? The
/// cars move at their present speed along their present lateral offset (their own lateral
/// motion is theirs to answer for); "in front of" means ahead with the bodies overlapping
/// sideways. A kept plan (a failed solve's fallback) that merges in front of a faster car made
/// SUMO brake that car at its emergency 9 m/s^2 (onramp seed 4).
bool planCutsInFront(const EgoPlan& plan, double t_now, double window, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& cars, const PlannerSection& pc);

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
