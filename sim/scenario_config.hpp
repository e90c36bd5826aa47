#pragma once
// The closed-loop scenario (`mhgame run CONFIG`): which SUMO network and traffic, the ego's route
// and desired speed, the receding-horizon planner, the scene and hypothesis generator, metrics.
// Read with the project's config framework (common/config.hpp); every key has a default except
// the network and the ego's route.
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "sim/traffic_mix.hpp"

#include "planner/types.hpp"
#include "sim/receding_solver.hpp"
#include "sim/solver_section.hpp"

namespace mhgame::sim {

struct SumoSection {
  std::string network;              ///< .net.xml, relative paths from the config file's folder
  std::vector<std::string> routes;  ///< .rou.xml files with the background traffic
  double step_length = 0.1;         ///< s
  int seed = 1;                     ///< traffic seed (`--seed` overrides)
  bool fcd_output = true;           ///< write fcd.xml for replay in sumo-gui
  bool collision_output = true;     ///< write collisions.xml
  /// SUMO's sublane model (`--lateral-resolution`, m): a car occupies every sublane its body
  /// covers, so traffic sees an ego that straddles two lanes, and background lane changes take
  /// time (SL2015, at most the type's maxSpeedLat). 0: SUMO's default, one lane per car and lane
  /// changes in one step. Allowed: 0 or [0.1, 5].
  double lateral_resolution = 0.8;
  /// Drivers of the background traffic (sim/traffic_mix.hpp): standard (the route file's
  /// types), cooperative, uncooperative or varied.
  TrafficMix traffic_mix = TrafficMix::kStandard;
  std::vector<std::string> extra_args;
};

struct EgoSection {
  std::vector<std::string> route;  ///< edge ids in driving order
  std::string depart_lane = "0";   ///< SUMO departLane
  double depart_pos = 50;          ///< m along the first edge
  double depart_time = 10;         ///< s: background traffic fills the road first
  double depart_speed = 25;        ///< m/s
  double desired_speed = 28;       ///< m/s
  double length = 4.5;             ///< m
  double width = 1.8;              ///< m
  std::optional<int> target_lane;  ///< lane index the route needs at its end (e.g. merge, exit)
  /// The planner's speed target is min(desired_speed, the speed limit of the lane the ego is
  /// on); false: desired_speed everywhere.
  bool respect_speed_limit = true;
  /// With respect_speed_limit: the speed target of each planning knot is the lowest limit within
  /// speed_limit_margin_s (at the present speed) of where the ego's present speed takes it by
  /// then: it slows down before a lower limit, speeds up after a higher one. false: the
  /// present lane's limit over the whole horizon.
  bool anticipate_speed_limits = true;
  /// The planner's speed cost eases the speed from one target to the next over about
  /// sqrt(accel_long_weight / speed_weight) s on either side of a step (1 s by default): with
  /// 2 s it is within e^-2 / 2 = 7 % of the step of the new limit when it reaches it (0: half;
  /// measured on the on-ramp: 22.51 m/s at the end of the 22.22 m/s ramp).
  double speed_limit_margin_s = 2.0;
};

/// A background car the scenario inserts itself (for scripted situations).
struct ScriptedVehicle {
  std::string id;
  std::vector<std::string> route;
  std::string type = "DEFAULT_VEHTYPE";
  std::string depart_lane = "0";
  double depart_pos = 100;
  double depart_time = 0;
  double depart_speed = 20;
  std::optional<double> max_speed;  ///< caps its speed (setMaxSpeed)
};

/// A scripted action: at `time`, `vehicle` changes to `lane` (a cut-in), or is moved next to the
/// ego (`overlap_ego`, for testing collision detection).
struct ScriptedEvent {
  double time = 0;
  std::string vehicle;
  std::string action = "change_lane";  ///< change_lane | overlap_ego
  int lane = 0;
  double duration = 3;  ///< s, for change_lane
};

struct EpisodeSection {
  double duration_s = 60;  ///< ego driving time after its insertion
  bool stop_on_collision = true;
  double insert_timeout_s = 20;  ///< the ego must be inserted within this time
  /// Write every replan's planner scene to scenes.jsonl (for `mhgame bench scenes`).
  bool record_scenes = false;
  /// Record what the episode's page shows (view.jsonl: the road, every car near the ego at every
  /// step, every replan's plan, hypotheses and binding constraints) and write episode.html.
  bool view = true;
  std::vector<ScriptedVehicle> vehicles;
  std::vector<ScriptedEvent> events;
};

enum class Variant { kGame, kIgnore, kCautious, kPredictThenPlan, kSumo };
enum class RetryConcept { kNone, kOther, kNash, kConstraintPreserving };
enum class Responsibility { kTrafficRules, kReplicas };

inline planner::SolverOptions closedLoopSolverDefaults() {
  planner::SolverOptions s;
  s.max_outer_iterations = 20;
  // A first solve that has not converged after 50 LQ solves is retried under the other stage
  // concept (PlannerSection::retry_stage_equilibrium) with 150 more: on highway seeds 1-20,
  // 251 fallbacks in 6000 replans at 4.3x real time (170 at 6.2x with planner.follow_guess),
  // against 791 at 2.0x with one solve of at most 400 (docs/benchmarks.md, closed-loop bench).
  s.max_lq_solves = 50;
  s.tol_step = s.tol_feasibility = s.tol_complementarity = 1e-4;  // the key `tolerance`
  s.bisect_singular_batches = true;
  s.max_phase1_exclusions = 24;
  // Gauss-Newton model of the collision constraints: on the scenes of 17 recorded runs
  // (`mhgame bench scenes`) 286 instead of 378 of 3660 solves fail, with 21 % fewer LQ solves.
  s.constraint_curvature = false;
  return s;
}

struct PlannerSection {
  Variant variant = Variant::kGame;
  double horizon_s = 6;
  double knot_dt = 0.2;
  double replan_period_s = 0.2;
  /// Solver settings (keys planner.stage_equilibrium, max_outer_iterations, max_lq_solves,
  /// tolerance, time_budget_s, ...), with caps suited to replanning at 5 Hz and singular
  /// phase-1 batches halved (planner.bisect_singular_batches).
  planner::SolverOptions solver = closedLoopSolverDefaults();
  /// A replan whose solve does not converge is solved again under this stage concept (from
  /// the same start) before a fallback; kOther: the concept the first solve did not use;
  /// kNone: no second solve.
  RetryConcept retry_stage_equilibrium = RetryConcept::kOther;
  /// LQ-solve cap of the retried solve; 0: the same as planner.max_lq_solves.
  int retry_max_lq_solves = 150;
  /// After a replan that converged only under the retry's concept, the next replan warm-started
  /// from it is solved under that concept first (then under the first one if it fails). Off by
  /// default: over highway seeds 1-20 and lanedrop and onramp seeds 1-5 it needs 30 % fewer LQ
  /// solves but has 14 % more fallbacks (README, the retry protocol re-measured).
  bool retry_sticky = false;
  /// Which result a replan takes when there is a second solve (sim/receding_solver.hpp):
  /// on_failure (the second solve's only if the first does not converge) or fewest_lq_solves
  /// (both solve; the converged one with fewer LQ solves, the first on a tie). On highway
  /// seeds 1-20 with two threads, fewest_lq_solves takes the replan p95 from 53 to 20 ms (7
  /// players: 51 to 12 ms) with 85 fallbacks against 98; over 120 episodes of the three
  /// networks 849 against 824 (docs/benchmarks.md, closed-loop bench).
  RetryChoice retry_choice = RetryChoice::kFewestLqSolves;
  /// 2: the second solve runs alongside the first in another thread, and each stops the other
  /// once its result cannot be taken; the results are those of 1, which solves one after
  /// the other (more throughput when every core runs an episode of a sweep).
  int solver_threads = 2;
  /// Ego costs: u' diag(accel_lat_weight, accel_long_weight) u + speed_weight (v - v*)^2 +
  /// lane_weight (d - centre of the nearest or target lane)^2.
  double accel_lat_weight = 4;
  double accel_long_weight = 1;
  double speed_weight = 1;
  double lane_weight = 0.5;
  double v_min = 0;
  double v_max = 40;
  double a_long_min = -6;
  double a_long_max = 3;
  double a_lat_max = 2;
  double follow_headway_s = 1.0;  ///< time headway kept behind the leader in the target lane
  double follow_min_gap_m = 2.0;  ///< bumper gap at standstill
  /// Gap acceptance behind the ego when it chooses to pass or to return right: the new follower
  /// must not have to brake (sim/hypotheses.hpp laneChangeRearGap). The follower's assumed
  /// car-following: Krauss (SUMO's default) with this reaction time, deceleration and
  /// standstill gap; the required gap is never below lane_change_rear_gap_min_m.
  double lane_change_rear_headway_s = 1.0;
  double lane_change_rear_decel_mps2 = 4.5;
  double lane_change_rear_standstill_m = 2.5;
  double lane_change_rear_gap_min_m = 10.0;
  /// The ego keeps that gap in the game too: its constraint with a replica of the car it moves
  /// in front of (the nearest behind it in its target lane, while it is not in that lane) that
  /// the ego owns is against the car's cover stretched forward by laneChangeRearGap at the two
  /// present speeds. The plan checks reject a plan that cuts in front of a car closer than
  /// that (planCutsInFront), and without the rows the game planned such cuts (lane drop seed
  /// 38 at prior 0.01: 8 replans in a row without a plan). false: only the car's own cover.
  bool rear_gap_in_game = true;
  /// A failed solve keeps the previous plan only if the plan does not cut in front of a car
  /// closer than laneChangeRearGap (sim/fallback_policy.hpp planCutsInFront); else it brakes in
  /// lane.
  bool kept_plan_rear_gap = true;
  /// When the ego is closer than the headway gap (a cut-in, a merge), the gap it must keep is
  /// relaxed to the present one and must grow back at this rate (m per s of the horizon).
  double follow_recovery_mps = 2.0;
  /// A replan that cannot be warm-started starts from a rollout in which the ego brakes as
  /// little as keeps its following gap (the cars coasting); false: everyone coasts.
  bool follow_guess = true;
  /// ... and in which every lane-change replica already meets its terminal lateral position
  /// (planner::MultiHypothesisScene::lane_change_guess); false (default): their lateral
  /// accelerations are zero in it. Off by default: docs/closed-loop.md, "Cold-start guess".
  bool lane_change_guess = false;
  /// Cars avoid the hull of each other's circles (a capsule) rather than the closest pair of
  /// circles (planner::MultiHypothesisScene::collision_hull). Highway seeds 1-20: 85 fallbacks
  /// against 195 with the closest pair (2026-12-15); the closest pair's row switches circle
  /// pairs as cars pass each other, and steps that keep it were cut by the line search.
  bool collision_hull = true;
  /// Least deceleration of the braking fallback (m/s^2); it brakes harder when stopping behind
  /// the leader in its lane (or the end of an ending lane) requires it.
  double fallback_min_decel = 0.5;
  /// A solve that did not converge but returned a feasible plan that the independent check
  /// accepts (sim/plan_check.hpp) is followed before the previous plan or braking; false: only
  /// equilibria are followed (for studies that compare the two).
  bool take_feasible_plans = true;
  /// An equilibrium is followed only if its committed part is clear of every real car within
  /// 300 m (sim::committedPartIsClearOfCars: a feasible plan's check of the real cars, without
  /// the rear-gap rule); false: as the paper's closed loop would, every equilibrium is followed.
  /// In the game a replica owns its collision row with the ego, so an equilibrium can plan the
  /// ego into a car's space that the car's replica is to leave (lanedrop seed 4 at prior 0.99: a
  /// merge into a car 4.5 m ahead).
  bool check_equilibria = true;
  /// A replan whose game gives no plan that the checks accept solves the ego's best response to
  /// the cars' constant-velocity predictions (the predict-then-plan scene: the ego owns every
  /// collision row, so no replica yields to it) and takes that plan when the check of a feasible
  /// plan accepts it (PlanSource::Response), before the previous plan or braking; false: the
  /// previous plan or braking. Only the game variants (not predict_then_plan, not sumo).
  bool response_plans = true;
  double road_edge_margin = 0.2;  ///< m kept between the ego's side and the road edge
  /// An ending lane (lane drop, acceleration lane): the ego's centre must be this far past the
  /// line to the continuing lane when it reaches the lane's end, and the bound opens before the
  /// end by one lane width per lane_end_funnel_s of travel at the present speed.
  double lane_end_margin = 0.5;
  double lane_end_funnel_s = 3.0;
  double safety_margin = 0.3;  ///< m added to the collision circles' radii
  /// s over which a collision constraint violated at the start (circles overlapping, e.g. a
  /// car alongside while the ego straddles a lane line) must recover; 0: required at once
  double collision_recovery_s = 2.0;
  /// Elastic retry (docs/closed-loop.md, "Elastic retry"): > 0 solves a replan whose solves
  /// give neither an equilibrium nor a plan satisfying every constraint once more with the rows
  /// a start state can violate (collisions, following gaps, lane ends, road edges) softened,
  /// penalised by this weight times the squared violation (per m^2 and knot), for the plan of
  /// least violation; 0: no retry. Onramp seed 10 at prior 0.99 and lanedrop seed 4: every
  /// replan the hard rows made Infeasible got an elastic plan (docs/closed-loop.md).
  double elastic_weight = 1e4;
  /// An elastic plan that breaks a soft row (by more than 1 cm) is followed only if, over the
  /// part of it the ego is committed to (sim::committedSoftViolation), it breaks them by at most
  /// this much (m) more than its start forces (verdict.soft_violation_start): a plan that breaks
  /// its following gap or a lane end soon, where it could keep them, is not one to follow; later
  /// violations are solved again first. With planner.lane_change_guess, the lane-drop stress
  /// case followed plans that broke rows by 1-2.6 m into a collision (docs/closed-loop.md).
  double elastic_max_added_violation_m = 0.1;
  int circles_per_car = 2;    ///< at least this many circles per vehicle
  double circle_slack = 0.6;  ///< and enough that radius <= (1 + slack) * width / 2
  bool keep_right = false;    ///< return to a free right lane after passing
  /// Who owns a collision constraint between the ego and a keep-lane replica: traffic_rules (the
  /// car behind: the ego for cars ahead of it, the replica for cars behind; lane-change replicas
  /// always own theirs) or replicas (every replica, as in the paper).
  Responsibility responsibility = Responsibility::kTrafficRules;
};

/// The solver options of a retried solve (planner.retry_stage_equilibrium and
/// planner.retry_max_lq_solves on top of the first solve's), if any: none when the retry's
/// concept is the first solve's (it would repeat the same iterates from the same start).
inline std::optional<planner::SolverOptions> retryOptions(const PlannerSection& p) {
  planner::SolverOptions o = p.solver;
  switch (p.retry_stage_equilibrium) {
    case RetryConcept::kOther:
      o.stage_equilibrium = p.solver.stage_equilibrium == planner::StageEquilibrium::Nash
                                ? planner::StageEquilibrium::ConstraintPreserving
                                : planner::StageEquilibrium::Nash;
      break;
    case RetryConcept::kNash:
      o.stage_equilibrium = planner::StageEquilibrium::Nash;
      break;
    case RetryConcept::kConstraintPreserving:
      o.stage_equilibrium = planner::StageEquilibrium::ConstraintPreserving;
      break;
    case RetryConcept::kNone:
      return std::nullopt;
  }
  if (o.stage_equilibrium == p.solver.stage_equilibrium) return std::nullopt;
  if (p.retry_max_lq_solves > 0) o.max_lq_solves = p.retry_max_lq_solves;
  return o;
}

/// The replan protocol of the closed loop: the first solve's options, the retry's, the warm
/// start's shift (replan period over knot dt), the choice between the two results, threads.
inline ReplanProtocol replanProtocol(const PlannerSection& p) {
  ReplanProtocol r;
  r.first = p.solver;
  r.retry = retryOptions(p);
  r.shift = static_cast<planner::Index>(std::lround(p.replan_period_s / p.knot_dt));
  r.sticky = p.retry_sticky;
  r.choice = p.retry_choice;
  r.threads = p.solver_threads;
  r.elastic_weight = p.elastic_weight;
  return r;
}

struct SceneSection {
  double range_ahead_m = 100;
  double range_behind_m = 50;
  int max_cars = 3;
  int max_lane_offset = 1;
};

enum class BeliefMode { kFixed, kBayes };

struct HypothesesSection {
  double lane_change_prior = 0.1;  ///< total probability of a lane change, split over the lanes
  bool speed_hypotheses = false;   ///< keep-lane split into current / limit / leader speed
  /// The ego's leader braking harder than 1 m/s^2: its keep-lane replica tracks the speed it
  /// reaches by braking this long at its present deceleration (0, the default: its present
  /// speed). At 2 s, seeds 1-40 of the three networks had no collision (2 with 0) but 1181
  /// fallbacks against 849 (README, closed loop: a braking leader), so it is off by default.
  double braking_lookahead_s = 0.0;
  std::vector<double> speed_priors{0.5, 0.3, 0.2};  ///< shares of the keep-lane probability
  /// The responsibility the ego takes for the others apart from what it believes: the weight
  /// of a replica's running cost in the ego's is politeness x (its class's factor) x p/(1-p),
  /// the class keep lane (keep, keep@...), lane change (left, right) or yield
  /// (docs/closed-loop.md). 1 everywhere: the paper's p/(1-p). The ignore and cautious variants
  /// keep their fixed weights.
  double politeness = 1.0;
  double politeness_keep = 1.0;
  double politeness_lane_change = 1.0;
  double politeness_yield = 1.0;
  /// The politeness also sizes the gap the lane choice leaves behind the ego when it chooses to
  /// pass or to return right (MOBIL's politeness, for gap acceptance): the new follower's
  /// reaction-time headway in laneChangeRearGap is scaled by `politeness` (1: a Krauss follower
  /// need not brake; 0: only the gap to match the ego's speed at its deceleration; 2: twice
  /// the headway). false: the lane choice ignores the politeness. Merges the road forces, the
  /// plan checks and the kept plan's rear-gap rule are not affected.
  bool politeness_lane_choice = true;
  /// Yield hypotheses for the car the ego moves in front of (the nearest car behind it in its
  /// target lane while that is not the lane it is in: a lane change or a merge): each of its
  /// keep-lane replicas is split into one that does not yield (the ego keeps clear of it, as
  /// without this) with 1 - yield_prior of its probability and one that yields (kind `yield`:
  /// it keeps a time headway behind the ego, so it brakes for the ego's cut-in and that braking
  /// costs the ego through its weight) with yield_prior.
  bool yield_hypotheses = false;
  double yield_prior = 0.5;
  /// fixed: every replan takes the priors; bayes: each car's keep / left / right probabilities
  /// are updated at every replan from its motion since the last solver plan (sim/beliefs.hpp):
  /// Gaussian likelihoods of its position (belief_noise_m on s and d) and lateral speed
  /// (belief_noise_mps) under its replicas' predictions, no class below belief_floor.
  BeliefMode belief = BeliefMode::kFixed;
  double belief_noise_m = 0.5;
  double belief_noise_mps = 0.3;
  double belief_floor = 0.01;
  double control_lat_weight = 4;
  double control_long_weight = 1;
  double speed_weight = 1;
  double lane_weight = 1;
};

struct MetricsSection {
  double headway_threshold_s = 1.0;
  double hard_brake_decel_mps2 = 4.0;  ///< follower braking harder than this counts as hard
};

struct ScenarioConfig {
  std::string name = "scenario";
  std::string description;
  std::string base_dir;  ///< folder of the config file (not a key): relative paths start here
  SumoSection sumo;
  EgoSection ego;
  EpisodeSection episode;
  PlannerSection planner;
  SceneSection scene;
  HypothesesSection hypotheses;
  MetricsSection metrics;

  /// A path of the config resolved against base_dir (absolute paths unchanged).
  std::string resolve(const std::string& path) const;
};

/// Loads and validates a scenario with `--set` overrides. Throws config::ConfigError.
ScenarioConfig loadScenario(const std::string& path, const std::vector<std::string>& overrides);
/// The effective config as YAML.
std::string scenarioToYaml(const ScenarioConfig& c);
const char* variantName(Variant v);

}  // namespace mhgame::sim
