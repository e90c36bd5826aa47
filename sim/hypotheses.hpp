#pragma once
// From the extracted SUMO scene to the planner's multi-hypothesis scene, in road coordinates:
// p_lat = d (m, positive left), p_long = s - s_origin (m along the ego's route).
//
// - The ego: its comfort weights, desired speed, a lane-centre cost toward its target lane (the
//   tactical lane choice below), speed / acceleration bounds and road edges.
// - Every selected car: a keep-lane replica and one lane-change replica per adjacent lane that
//   exists (terminal lateral equality at that lane's centre); with speed hypotheses, keep-lane
//   is split into current speed / lane limit x speed factor / leader's speed. The lane-change
//   prior is split evenly over the lanes that exist; keep-lane gets the rest. A car on an edge
//   off the ego's route has no lanes in the frame: keep-lane only, at its present offset.
// - Variants: `ignore` and `cautious` set every politeness weight to the odds of 0.01 and 0.99;
//   `predict_then_plan` turns every car into one constant-velocity agent (zero control as an
//   equality) whose avoidance the ego owns.
// - Collision geometry: each car's rectangle covered by circles (sim/collision.hpp) plus the
//   safety margin; who owns the ego-replica constraints follows `planner.responsibility`
//   (traffic rules: the ego yields to cars ahead of it and to cars in other lanes of the route;
//   its leader, ahead of its front bumper in the target lane, gets a following constraint).
#include <array>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "planner/multi_hypothesis.hpp"
#include "sim/road_frame.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

/// What a car's replica in the game stands for: keeping its lane (at its speed, or with speed
/// hypotheses at its current speed, the lane limit x its speed factor, its leader's speed), a
/// change to the lane on its left or right, or (predict_then_plan) a constant-velocity
/// prediction. Yield: the car the ego moves in front of, keeping its lane and a time headway
/// behind the ego (hypotheses.yield_hypotheses).
enum class HypothesisKind {
  Keep,
  KeepAtCurrent,
  KeepAtLimit,
  KeepAtLeader,
  Left,
  Right,
  Cv,
  Yield
};

/// The kind's text, in agent names ("car:kind"), the scene key and steps.csv's hypotheses: keep,
/// keep@current, keep@limit, keep@leader, left, right, cv, yield (yield@current, yield@limit,
/// yield@leader with speed hypotheses in agent names).
const char* toString(HypothesisKind kind);

/// The classes of a car's hypotheses that beliefs are about (sim/beliefs.hpp): keep its lane
/// (keep, keep@..., yield), change to the left, change to the right.
enum class BeliefClass { Keep = 0, Left = 1, Right = 2 };

/// The class of a replica's kind (keep, keep@..., yield: keep lane).
BeliefClass beliefClass(HypothesisKind kind);

/// A car's belief: a probability per class (0 for a class it does not have).
struct CarBelief {
  std::array<double, 3> p{1.0, 0.0, 0.0};
  double operator[](BeliefClass c) const { return p[static_cast<std::size_t>(c)]; }
};

/// What one agent of the planner scene stands for (agent i+1 of the game).
struct HypothesisInfo {
  std::string car;  ///< SUMO vehicle id
  HypothesisKind kind = HypothesisKind::Keep;
  double p = 0;       ///< probability (0 for a constant-velocity prediction)
  double weight = 0;  ///< politeness weight in the ego's cost
  double target_d = 0;
  double speed = 0;  ///< hypothesised desired speed
};

struct PlannerScene {
  planner::MultiHypothesisScene scene;
  std::vector<HypothesisInfo> agents;  ///< one per non-ego agent, in game order
  std::string key;  ///< agents and constraint ownership: same key, same problem shape
  double s_origin = 0;
};

/// The bumper gap behind the ego that a new follower at speed v_follower needs in order not to
/// brake when the ego (at v_ego) enters its lane in front of it, for Krauss car-following (SUMO's
/// default model): its safe speed behind a leader at v_ego with gap g beyond its standstill gap
/// g0, -tau b + sqrt((tau b)^2 + v_ego^2 + 2 b (g - g0)), is at least v_follower iff
/// g >= g0 + tau v_follower + (v_follower^2 - v_ego^2) / (2 b). The planner's collision rows
/// keep only the cars' circles apart, so without this a cut-in 10 m in front of a car at 27 m/s
/// made SUMO brake it at its emergency 9 m/s^2. Never below planner.lane_change_rear_gap_min_m.
/// `headway_scale` multiplies the reaction-time term tau v_follower (the lane choice's
/// politeness): below 1 the follower brakes to its safe speed, above 1 it keeps a margin.
double laneChangeRearGap(double v_follower, double v_ego, const PlannerSection& pc,
                         double headway_scale = 1.0);

/// The bumper gap in which a follower at v_follower, reacting at once and braking at
/// planner.lane_change_rear_decel_mps2, still stops short of (or matches the speed of) the ego at
/// v_ego: g0 + max(0, v_follower^2 - v_ego^2) / (2 b), no floor. laneChangeRearGap less its
/// reaction-time headway: what an ego already in the car's path must leave to go on into it.
/// g0 (planner.lane_change_rear_standstill_m) at most `gap_now`, the bumper gap the follower
/// has now: one stopped 2.1 m behind in a queue does not hold the ego off its lane's centre.
double rearStoppingGap(double v_follower, double v_ego, const PlannerSection& pc,
                       double gap_now = std::numeric_limits<double>::infinity());

/// The lane centre (d) the ego should drive toward: the route's need first (a lane that ends
/// within `lookahead` m must be left for the nearest lane that continues; ego.target_lane near
/// the route's end), else the current target if still sensible, else a faster adjacent lane
/// when the current one is blocked by a slower leader (and, with planner.keep_right, a free right
/// lane); a lane is taken only with laneChangeRearGap behind the ego in it, whose headway term
/// is scaled by hypotheses.politeness when hypotheses.politeness_lane_choice is set.
/// `current_target_d` is the previous choice (NaN at the start). `all` are every other vehicle's
/// states.
double chooseEgoLane(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                     const RoadFrame& frame, const ScenarioConfig& cfg, double current_target_d);

/// The speed the ego wants on `lane`: ego.desired_speed, capped at the lane's limit with
/// ego.respect_speed_limit. The lane choice, the planner's speed target and the time-loss
/// metric (its free-flow speed) all use it.
double egoSpeedTarget(const ScenarioConfig& cfg, const RoadLane& lane);

/// The lowest egoSpeedTarget of the lanes nearest to d on the route sections over [s_lo, s_hi].
double egoSpeedTargetNear(const ScenarioConfig& cfg, const RoadFrame& frame, double s_lo,
                          double s_hi, double d);

/// The ego's speed target along the planning horizon: from knot 0 `target`, then `steps`.
struct EgoSpeedPlan {
  double target = 0;
  std::vector<planner::AgentSpec::SpeedStep> steps;
};
/// With ego.respect_speed_limit and ego.anticipate_speed_limits, knot t gets the lowest limit
/// (egoSpeedTargetNear) within v * ego.speed_limit_margin_s of s + v t dt, where the ego's
/// present speed v takes it: it slows down before a lower limit and speeds up only once past a
/// higher one. Otherwise the present lane's target over the whole horizon (no steps).
EgoSpeedPlan egoSpeedPlan(const ScenarioConfig& cfg, const RoadFrame& frame, double s, double d,
                          double v, int knots, double dt);

/// The end of the lane at (s, d) within `ahead` m, if it ends there while a neighbouring lane
/// continues: where it ends (road-frame s) and the line (d) between it and the nearest
/// continuing lane, with the side of that line the continuing lane is on (+1 left, -1 right).
struct LaneEndAhead {
  double s_end = 0;
  double line = 0;
  double side = 1;
};
std::optional<LaneEndAhead> laneEndAhead(const RoadFrame& frame, double s, double d, double ahead);

/// The lane-change replicas of a car on the route: left and right for the adjacent lanes at its
/// position that go on over the distance it covers in `horizon_s` at its present speed (no
/// replica into a lane that ends in front of it).
std::vector<std::pair<HypothesisKind, const RoadLane*>> laneChangeTargets(const RoadFrame& frame,
                                                                          const VehicleInfo& v,
                                                                          double horizon_s);

/// The keep-lane replicas of a car and their desired speeds: keep at its speed, or with
/// hypotheses.speed_hypotheses keep@current (its speed), keep@limit (its desired speed, else its
/// speed) and keep@leader (its leader's speed, else its speed). The ego's leader (`is_leader`)
/// braking harder than 1 m/s^2, with hypotheses.braking_lookahead_s > 0, is predicted at the
/// speed it reaches after that look-ahead (at least 0) instead of its speed.
std::vector<std::pair<HypothesisKind, double>> keepLaneSpeeds(const VehicleInfo& v, bool is_leader,
                                                              const ScenarioConfig& cfg);

/// Builds the planner scene for one replan: the ego, then every car's agents (a prediction under
/// predict_then_plan, else its keep-lane then its lane-change replicas) in the order of `cars`.
/// With `beliefs` (hypotheses.belief: bayes), a car that has one and a lane-change target takes
/// its keep-lane and lane-change probabilities from it instead of the prior.
PlannerScene buildPlannerScene(const VehicleInfo& ego, const std::vector<SceneCar>& cars,
                               const RoadFrame& frame, const ScenarioConfig& cfg, double s_origin,
                               double ego_target_d,
                               const std::map<std::string, CarBelief>* beliefs = nullptr);

/// The belief classes of a car now: keep, and left / right for its lane-change targets
/// (laneChangeTargets; none for a car on an edge off the ego's route).
std::vector<BeliefClass> beliefClasses(const RoadFrame& frame, const VehicleInfo& v,
                                       double horizon_s);

}  // namespace mhgame::sim
