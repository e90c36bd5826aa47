// The replan protocol of the closed loop (sim::RecedingHorizonSolver): warm starts by key, the
// retry under other options, and the sticky retry.
#include "sim/receding_solver.hpp"

#include <gtest/gtest.h>

#include <string>

namespace mhgame::sim {
namespace {

using planner::SolveStatus;

// The ego at 20 m/s, 30 m behind a leader at 15 m/s with a 1 s headway and 5 m gap: the
// following row becomes active within the horizon, so a solve needs more than one LQ solve.
planner::MultiHypothesisScene closingOnLeader(double ego_s) {
  planner::MultiHypothesisScene s;
  s.knots = 20;
  s.dt = 0.2;
  s.ego.state = {0, ego_s, 0, 20};
  s.ego.speed_weight = 1;
  s.ego.speed_target = 20;
  planner::OtherAgentSpec car;
  car.agent = "leader";
  car.car = "leader";
  car.avoids_ego = false;
  car.spec.state = {0, 30, 0, 15};
  car.spec.speed_weight = 1;
  car.spec.speed_target = 15;
  s.others = {car};
  s.ego.follow.push_back({"leader", 5.0, 1.0, {}});
  return s;
}

// First options that cannot converge (one LQ solve), retry options that can.
planner::SolverOptions starved() {
  planner::SolverOptions o;
  o.max_lq_solves = 1;
  return o;
}
planner::SolverOptions retryCp() {
  planner::SolverOptions o;
  o.stage_equilibrium = planner::StageEquilibrium::ConstraintPreserving;
  return o;
}

TEST(RecedingHorizonSolver, RetryConvergesWhereTheFirstOptionsCannot) {
  RecedingHorizonSolver rhs(starved(), 1, retryCp());
  const auto a = rhs.solve(closingOnLeader(0.0), "k");
  EXPECT_TRUE(a.retried);
  EXPECT_FALSE(a.retry_first);
  EXPECT_FALSE(a.warm);
  ASSERT_EQ(a.result.status, SolveStatus::Converged) << a.result.message;
  EXPECT_NE(a.result.message.find("retried under constraint-preserving"), std::string::npos)
      << a.result.message;
  // Not sticky: the next replan (warm, same key) tries the first options again.
  const auto b = rhs.solve(closingOnLeader(4.0), "k");
  EXPECT_TRUE(b.warm);
  EXPECT_FALSE(b.retry_first);
  EXPECT_TRUE(b.retried);
}

TEST(RecedingHorizonSolver, StickyRetrySolvesUnderTheRetryOptionsFirst) {
  RecedingHorizonSolver rhs(starved(), 1, retryCp(), /*sticky=*/true);
  const auto a = rhs.solve(closingOnLeader(0.0), "k");
  ASSERT_EQ(a.result.status, SolveStatus::Converged) << a.result.message;
  ASSERT_TRUE(a.retried);
  // Warm from a result that needed the retry: the retry's options first, and they converge.
  const auto b = rhs.solve(closingOnLeader(4.0), "k");
  EXPECT_TRUE(b.warm);
  EXPECT_TRUE(b.retry_first);
  EXPECT_FALSE(b.retried);
  ASSERT_EQ(b.result.status, SolveStatus::Converged) << b.result.message;
  EXPECT_GT(b.result.stats.lq_solves, 1);  // the first options' cap would have stopped it
  EXPECT_NE(b.result.message.find("sticky"), std::string::npos) << b.result.message;
  // A new key cannot be warm-started: the first options again (they are restored).
  const auto c = rhs.solve(closingOnLeader(8.0), "other");
  EXPECT_FALSE(c.warm);
  EXPECT_FALSE(c.retry_first);
  EXPECT_TRUE(c.retried);
  ASSERT_EQ(c.result.status, SolveStatus::Converged) << c.result.message;
}

// Sticky, with no retry options: nothing to stick to.
TEST(RecedingHorizonSolver, StickyWithoutRetryOptionsSolvesUnderTheFirstOnes) {
  RecedingHorizonSolver rhs(planner::SolverOptions{}, 1, std::nullopt, /*sticky=*/true);
  const auto a = rhs.solve(closingOnLeader(0.0), "k");
  ASSERT_EQ(a.result.status, SolveStatus::Converged) << a.result.message;
  const auto b = rhs.solve(closingOnLeader(4.0), "k");
  EXPECT_TRUE(b.warm);
  EXPECT_FALSE(b.retry_first);
  EXPECT_FALSE(b.retried);
}

}  // namespace
}  // namespace mhgame::sim
