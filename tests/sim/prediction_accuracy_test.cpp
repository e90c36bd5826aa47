// Hypothesis accuracy (sim/prediction_accuracy.hpp) on made-up trajectories whose errors and
// scores are worked out by hand.
#include "sim/prediction_accuracy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

namespace mhgame::sim {
namespace {

constexpr double kLane = 3.5;
// Cars on edge "off" are off the route's lanes.
std::optional<int> laneOf(const VehicleInfo& v) {
  if (v.edgeId == "off") return std::nullopt;
  return static_cast<int>(std::lround(v.road.d / kLane));
}

// Straight-line prediction: s = s0 + v t, d = d0 + w t at t = k dt, k = 1..n.
ReplicaPrediction line(HypothesisKind kind, double p, double s0, double v, double d0, double w,
                       int n, double dt) {
  ReplicaPrediction r{kind, p, {}};
  for (int k = 1; k <= n; ++k) r.sd.push_back({s0 + v * k * dt, d0 + w * k * dt});
  return r;
}

TEST(PredictionAccuracy, ErrorsOfTheMostProbableAndTheBestHypothesis) {
  // The car keeps its lane; the keep replica (p 0.3) is exact, the left one (p 0.7) drifts to
  // 3.5 m over the 3 knots: errors 3.5/3, 7/3, 3.5, mean 7/3.
  const auto keep = line(HypothesisKind::Keep, 0.3, 0, 20, 0, 0, 3, 1.0);
  const auto left = line(HypothesisKind::Left, 0.7, 0, 20, 0, 3.5 / 3, 3, 1.0);
  const PredictionOutcome o = evaluatePrediction({keep, left}, keep.sd, false);
  EXPECT_EQ(o.hypotheses, 2);
  EXPECT_DOUBLE_EQ(o.p_lane_change, 0.7);
  EXPECT_NEAR(o.ade_most_probable, 7.0 / 3.0, 1e-12);  // the left replica is the most probable
  EXPECT_NEAR(o.fde_most_probable, 3.5, 1e-12);
  EXPECT_NEAR(o.ade_best, 0.0, 1e-12);
  EXPECT_NEAR(o.fde_best, 0.0, 1e-12);
  EXPECT_NEAR(o.brier, 0.49, 1e-12);
  EXPECT_NEAR(o.log_likelihood, std::log(0.3), 1e-12);
  // Observed lane change: y = 1.
  const PredictionOutcome c = evaluatePrediction({keep, left}, left.sd, true);
  EXPECT_NEAR(c.brier, 0.09, 1e-12);
  EXPECT_NEAR(c.log_likelihood, std::log(0.7), 1e-12);
  // P = 0 against a lane change: the log-likelihood is finite (P clipped at 1e-6).
  const auto keep1 = line(HypothesisKind::Keep, 1.0, 0, 20, 0, 0, 3, 1.0);
  EXPECT_NEAR(evaluatePrediction({keep1}, left.sd, true).log_likelihood, std::log(1e-6), 1e-9);
}

// Two cars in a game (agents 1 and 2 of the joint state: d, s - s_origin, v_d, v_s each):
// car a has keep and left replicas, car b a constant-velocity prediction (the baseline's: not
// a hypothesis). Car a then drives exactly as its left replica.
TEST(PredictionAccuracy, TheTrackerComparesEachReplicaWithWhatTheCarDidOverTheHorizon) {
  const double dt = 0.2, s_origin = 100.0, step = 0.1;
  const int knots = 30;  // a 6 s game horizon; 15 knots are within 3 s
  std::vector<planner::Vector> xs(knots + 1, planner::Vector::Zero(16));
  const auto left_d = [](double t) { return std::min(3.5, 3.5 * t / 4.0); };
  for (int k = 0; k <= knots; ++k) {
    const double t = k * dt;
    xs[k].segment<4>(4) << 0.0, 10.0 + 20.0 * t, 0.0, 20.0;          // a: keep
    xs[k].segment<4>(8) << left_d(t), 10.0 + 20.0 * t, 0.875, 20.0;  // a: left
    xs[k].segment<4>(12) << 3.5, 50.0 + 25.0 * t, 0.0, 25.0;         // b: cv
  }
  std::vector<HypothesisInfo> agents = {{"a", HypothesisKind::Keep, 0.8, 0, 0, 20},
                                        {"a", HypothesisKind::Left, 0.2, 0, 3.5, 20},
                                        {"b", HypothesisKind::Cv, 0.0, 0, 3.5, 25}};
  auto car = [&](const std::string& id, double t) {
    VehicleInfo v;
    v.id = id;
    v.road.s = s_origin + 10.0 + 20.0 * t;
    v.road.d = left_d(t);
    return v;
  };
  PredictionTracker tracker(laneOf, step);
  const double t0 = 50.0;
  tracker.predict(t0, dt, 3.0, s_origin, agents, xs, {car("a", 0.0), car("b", 0.0)});
  EXPECT_EQ(tracker.open(), 1u);  // car b's cv prediction is not tracked
  std::vector<PredictionOutcome> got;
  for (int n = 1; n <= 35; ++n) {
    const double t = n * step;
    const auto done = tracker.observe(t0 + t, {car("a", t)});
    if (!done.empty()) {
      EXPECT_NEAR(t, 3.0, 1e-9) << "complete only at the horizon";
      got.insert(got.end(), done.begin(), done.end());
    }
  }
  ASSERT_EQ(got.size(), 1u);
  const PredictionOutcome& o = got[0];
  EXPECT_EQ(o.car, "a");
  EXPECT_DOUBLE_EQ(o.t, t0);
  EXPECT_EQ(o.hypotheses, 2);
  EXPECT_TRUE(o.lane_changed);  // d = 2.625 at 3 s: lane 1 (round(2.625 / 3.5))
  EXPECT_NEAR(o.ade_best, 0.0, 1e-9);
  EXPECT_NEAR(o.fde_best, 0.0, 1e-9);
  // The keep replica is the most probable: its lateral errors 3.5 t / 4 at t = 0.2 .. 3.0.
  double sum = 0;
  for (int k = 1; k <= 15; ++k) sum += 3.5 * (k * dt) / 4.0;
  EXPECT_NEAR(o.ade_most_probable, sum / 15, 1e-9);
  EXPECT_NEAR(o.fde_most_probable, 3.5 * 3.0 / 4.0, 1e-9);
  EXPECT_NEAR(o.brier, 0.64, 1e-12);
  EXPECT_EQ(tracker.open(), 0u);
}

TEST(PredictionAccuracy, ACarThatLeavesBeforeTheHorizonGivesNoOutcome) {
  std::vector<planner::Vector> xs(16, planner::Vector::Zero(8));
  PredictionTracker tracker(laneOf, 0.1);
  VehicleInfo a;
  a.id = "a";
  tracker.predict(0.0, 0.2, 3.0, 0.0, {{"a", HypothesisKind::Keep, 1.0, 0, 0, 0}}, xs, {a});
  EXPECT_EQ(tracker.observe(0.1, {a}).size(), 0u);
  EXPECT_EQ(tracker.observe(0.2, {}).size(), 0u);  // gone
  EXPECT_EQ(tracker.open(), 0u);
}

// A car off the route's lanes is not tracked (its lane number would be the frame's geometry),
// and one that leaves them before the horizon ends gives no outcome.
TEST(PredictionAccuracy, OnlyCarsOnTheRoutesLanesCount) {
  std::vector<planner::Vector> xs(16, planner::Vector::Zero(12));
  VehicleInfo a, b;
  a.id = "a";
  b.id = "b";
  b.edgeId = "off";
  PredictionTracker tracker(laneOf, 0.1);
  tracker.predict(
      0.0, 0.2, 3.0, 0.0,
      {{"a", HypothesisKind::Keep, 1.0, 0, 0, 0}, {"b", HypothesisKind::Keep, 1.0, 0, 0, 0}}, xs,
      {a, b});
  EXPECT_EQ(tracker.open(), 1u);  // a only
  VehicleInfo gone = a;
  gone.edgeId = "off";
  std::size_t outcomes = 0;
  for (int n = 1; n <= 30; ++n) outcomes += tracker.observe(0.1 * n, {n < 30 ? a : gone}).size();
  EXPECT_EQ(outcomes, 0u);
  EXPECT_EQ(tracker.open(), 0u);
}

TEST(PredictionAccuracy, TheSummaryAveragesAndBinsTheLaneChangeProbability) {
  PredictionSummary s;
  PredictionOutcome a, b;
  a.p_lane_change = 0.05;
  a.ade_best = 1.0;
  a.brier = 0.0025;
  b.p_lane_change = 1.0;  // the last bin is closed
  b.lane_changed = true;
  b.ade_best = 3.0;
  addOutcome(s, a);
  addOutcome(s, b);
  const PredictionSummary f = finalized(s);
  EXPECT_EQ(f.outcomes, 2);
  EXPECT_EQ(f.lane_changes, 1);
  EXPECT_DOUBLE_EQ(f.ade_best, 2.0);
  EXPECT_DOUBLE_EQ(f.brier, 0.00125);
  EXPECT_EQ(f.bin_count[0], 1);
  EXPECT_EQ(f.bin_count[9], 1);
  EXPECT_EQ(f.bin_changed[9], 1);
  EXPECT_DOUBLE_EQ(f.bin_p_sum[0], 0.05);
}

}  // namespace
}  // namespace mhgame::sim
