#pragma once
// How well the hypotheses predicted the cars (issue "hypothesis accuracy, measured"): at a
// replan whose plan the ego takes from the solver, each car's replicas' predicted trajectories
// (their positions at the game's knots) are kept; over the next `horizon_s` the car's real
// positions at the same times are collected; then, per car and replan:
// - the displacement errors (ADE: mean over the knots, FDE: at the last) of the most probable
//   hypothesis and of the best one (least ADE), in the road frame's (s, d), metres;
// - the lane-change hypothesis' probability P (the sum over the car's lane-change replicas)
//   against whether the car changed lanes (its lane number at the end differs from the one at
//   the replan): Brier score (P - y)^2 and log-likelihood y ln P + (1 - y) ln(1 - P), with P
//   clipped to [1e-6, 1 - 1e-6].
// Replicas are compared at the knots within the horizon (all of them with a shorter game
// horizon). Only cars on the route's lanes count; a car that leaves SUMO or the route's lanes
// before the horizon ends gives no outcome. Plain
// structs and no SUMO: unit-tested on made-up trajectories.
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "planner/types.hpp"
#include "sim/hypotheses.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

/// One replica's prediction: its kind, probability and (s, d) at knots 1..K after the replan.
struct ReplicaPrediction {
  HypothesisKind kind = HypothesisKind::Keep;
  double p = 0;
  std::vector<std::array<double, 2>> sd;  ///< (s, d) at t0 + k dt, k = 1..K
};

/// The outcome for one car at one replan.
struct PredictionOutcome {
  double t = 0;  ///< the replan's time
  std::string car;
  int hypotheses = 0;
  double p_lane_change = 0;  ///< sum of p over the lane-change replicas
  bool lane_changed = false;
  double ade_most_probable = 0, fde_most_probable = 0;
  double ade_best = 0, fde_best = 0;
  double brier = 0, log_likelihood = 0;
};

/// Means over an episode's outcomes, and the counts of a reliability diagram of P.
struct PredictionSummary {
  int outcomes = 0;
  int lane_changes = 0;  ///< outcomes in which the car changed lanes
  double ade_most_probable = 0, fde_most_probable = 0, ade_best = 0, fde_best = 0;
  double brier = 0, log_likelihood = 0;
  static constexpr int kBins = 10;  ///< P in [b/10, (b+1)/10), the last bin closed
  std::array<int, kBins> bin_count{};
  std::array<int, kBins> bin_changed{};
  std::array<double, kBins> bin_p_sum{};
};

class PredictionTracker {
 public:
  /// lane_of(car): the road-frame lane number of a car on one of the route's lanes (roadLaneNumber
  /// with the lane width there), nullopt off them (an edge off the route, a junction's internal
  /// lane): such a car at the replan is not tracked, and one there at the end gives no outcome
  /// (its "lane change" would be the frame's geometry, not a change of lanes). `step` is the
  /// simulation's step: an observation is taken at the step within step / 2 of a knot's time.
  using LaneOf = std::function<std::optional<int>(const VehicleInfo& car)>;
  PredictionTracker(LaneOf lane_of, double step);

  /// A replan at t0 whose plan the ego takes: `agents` (game order, agent i+1) and their joint
  /// trajectory `xs` (state block of agent i+1: d, s - s_origin, v_d, v_s), knots dt apart.
  /// Keeps, for every car of a keep-lane or lane-change replica (constant-velocity predictions
  /// are the baseline's, not hypotheses: skipped), the knots within horizon_s. `cars` are the
  /// cars' present states (for the lane number at t0). Every replan gives its own outcome per
  /// car (a car's outcomes overlap in time, one per replan, as in trajectory-prediction
  /// benchmarks).
  void predict(double t0, double dt, double horizon_s, double s_origin,
               const std::vector<HypothesisInfo>& agents, const std::vector<planner::Vector>& xs,
               const std::vector<VehicleInfo>& cars);
  /// The cars' states at time t (after a step): records the knots due, and returns the
  /// outcomes completed now.
  std::vector<PredictionOutcome> observe(double t, const std::vector<VehicleInfo>& all);
  /// Open predictions (not complete yet).
  std::size_t open() const { return open_.size(); }

 private:
  struct Open {
    double t0 = 0, dt = 0;
    std::string car;
    int lane0 = 0;
    std::vector<ReplicaPrediction> replicas;
    std::vector<std::array<double, 2>> observed;  ///< at knots 1..size()
  };
  PredictionOutcome evaluate(const Open& o) const;
  LaneOf lane_of_;
  double step_;
  std::vector<Open> open_;
};

/// The outcome of one car's prediction from its replicas and its observed positions (same knots;
/// `lane_changed` given). Public for tests.
PredictionOutcome evaluatePrediction(const std::vector<ReplicaPrediction>& replicas,
                                     const std::vector<std::array<double, 2>>& observed,
                                     bool lane_changed);

/// Accumulates outcomes into an episode's summary.
void addOutcome(PredictionSummary& s, const PredictionOutcome& o);
/// Turns the sums of addOutcome into means (call once, at the end).
PredictionSummary finalized(PredictionSummary s);

}  // namespace mhgame::sim
