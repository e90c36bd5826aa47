// The replan protocol of the closed loop (sim::RecedingHorizonSolver): warm starts by key, the
// retry under other options, the sticky retry, the choice by fewest LQ solves and the race of
// the two solves in two threads.
#include "sim/receding_solver.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "sim/scenario_config.hpp"
#include "sim/scene_io.hpp"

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

// A capped solve that is not an equilibrium but satisfies every constraint (starved: one LQ
// solve, from the guess that keeps the following row) is the next replan's warm start under the
// same key; under another key the replan starts cold.
TEST(RecedingHorizonSolver, AFeasiblePlanThatIsNotAnEquilibriumWarmStartsTheNextReplan) {
  RecedingHorizonSolver rhs(starved(), 1);
  const auto a = rhs.solve(closingOnLeader(0.0), "k");
  ASSERT_NE(a.result.status, SolveStatus::Converged);
  ASSERT_TRUE(a.result.verdict.primal_feasible) << a.result.verdict.max_violation;
  const auto b = rhs.solve(closingOnLeader(4.0), "k");
  EXPECT_TRUE(b.warm);
  const auto c = rhs.solve(closingOnLeader(8.0), "other");
  EXPECT_FALSE(c.warm);
}

// A replan whose result satisfies neither the equilibrium conditions nor the constraints (the
// ego at p_lat = 0 without lateral speed, bound to p_lat >= 1: under explicit Euler knot 1
// follows from x0 alone, so no control keeps the bound there) leaves nothing to warm-start
// from: the next replan of the same key starts cold.
TEST(RecedingHorizonSolver, AReplanWithoutAFeasiblePlanLeavesTheNextOneCold) {
  planner::MultiHypothesisScene s = closingOnLeader(0.0);
  s.ego.bounds.push_back({planner::Component::kPLat, 1.0, std::numeric_limits<double>::infinity()});
  RecedingHorizonSolver rhs(planner::SolverOptions{}, 1);
  const auto first = rhs.solve(closingOnLeader(0.0), "k");  // converges: a warm start
  ASSERT_EQ(first.result.status, SolveStatus::Converged) << first.result.message;
  const auto a = rhs.solve(s, "k");
  EXPECT_TRUE(a.warm);
  ASSERT_NE(a.result.status, SolveStatus::Converged);
  ASSERT_FALSE(a.result.verdict.primal_feasible);
  const auto b = rhs.solve(s, "k");
  EXPECT_FALSE(b.warm);
}

// The scene of the test above, whose bound no control keeps at knot 1, and a protocol with the
// elastic retry: only the elastic game can plan it.
planner::MultiHypothesisScene onlyElastic() {
  planner::MultiHypothesisScene s = closingOnLeader(0.0);
  s.ego.bounds.push_back({planner::Component::kPLat, 1.0, std::numeric_limits<double>::infinity()});
  return s;
}
ReplanProtocol elasticProtocol() {
  ReplanProtocol protocol;
  protocol.elastic_weight = 1e4;
  return protocol;
}

// A replan that only the elastic retry can plan (the bound above, softened) warm-starts the
// elastic game of the next replan of its key: that replan solves the elastic game only, and
// comes to the same least-violation plan as the cold retry (the scene is the same). Under
// another key the next replan starts cold again: the hard solve, then the elastic retry.
TEST(RecedingHorizonSolver, AnElasticPlanWarmStartsTheNextReplansElasticGame) {
  const planner::MultiHypothesisScene s = onlyElastic();
  RecedingHorizonSolver rhs(elasticProtocol());
  const auto a = rhs.solve(s, "k");
  ASSERT_TRUE(a.elastic) << a.result.message;
  EXPECT_FALSE(a.elastic_warm);
  ASSERT_EQ(a.result.status, SolveStatus::Converged) << a.result.message;
  const auto b = rhs.solve(s, "k");
  EXPECT_TRUE(b.warm);
  EXPECT_TRUE(b.elastic_warm);
  ASSERT_TRUE(b.elastic) << b.result.message;
  ASSERT_EQ(b.result.status, SolveStatus::Converged) << b.result.message;
  EXPECT_LT(b.result.stats.lq_solves, a.result.stats.lq_solves);  // no hard solve this time
  ASSERT_EQ(b.result.xs.size(), a.result.xs.size());
  for (size_t t = 0; t < a.result.xs.size(); ++t)
    EXPECT_LT((b.result.xs[t] - a.result.xs[t]).cwiseAbs().maxCoeff(), 1e-4) << "knot " << t;
  const auto c = rhs.solve(s, "other");
  EXPECT_FALSE(c.warm);
  EXPECT_FALSE(c.elastic_warm);
  EXPECT_TRUE(c.elastic) << c.result.message;
}

// A warm-started elastic plan the caller's check rejects gets the hard solves (cold) and, as they
// fail here, the elastic retry: a usable plan, with the rejected solve's LQ solves counted. Any
// other attempt is left as it is.
TEST(RecedingHorizonSolver, ARejectedWarmElasticPlanGetsTheHardSolves) {
  const planner::MultiHypothesisScene s = onlyElastic();
  RecedingHorizonSolver rhs(elasticProtocol());
  auto a = rhs.solve(s, "k");
  ASSERT_TRUE(a.elastic) << a.result.message;
  EXPECT_FALSE(rhs.retryHard(s, a));  // not a warm elastic plan
  auto b = rhs.solve(s, "k");
  ASSERT_TRUE(b.elastic_warm) << b.result.message;
  const auto lq_warm = b.result.stats.lq_solves;
  ASSERT_TRUE(rhs.retryHard(s, b)) << b.result.message;
  EXPECT_FALSE(b.elastic_warm);
  EXPECT_FALSE(b.warm);  // the hard game had no warm start
  EXPECT_TRUE(b.elastic) << b.result.message;
  EXPECT_GT(b.result.stats.lq_solves, lq_warm);
  EXPECT_NE(b.result.message.find("its plan not taken"), std::string::npos) << b.result.message;
}

// The worker thread of the race: runs each task started, wait() returns after it (so its
// writes are visible), rethrows what it threw, and the worker takes the next task after that.
TEST(SolveWorker, RunsEachTaskAndRethrowsWhatItThrew) {
  SolveWorker w;
  int sum = 0;
  for (int i = 1; i <= 50; ++i) {
    w.start([&sum, i] { sum += i; });
    w.wait();
  }
  EXPECT_EQ(sum, 1275);
  w.start([] { throw std::runtime_error("task failed"); });
  EXPECT_THROW(w.wait(), std::runtime_error);
  bool ran = false;
  w.start([&ran] { ran = true; });
  EXPECT_NO_THROW(w.wait());
  EXPECT_TRUE(ran);
}

// 17 consecutive replans of highway seed 3 (4 players; recorded at c2635fe with
// episode.record_scenes), in which nash and constraint-preserving each need fewer LQ solves
// than the other on some scenes, and nash fails on others.
std::vector<std::pair<std::string, planner::MultiHypothesisScene>> recordedScenes() {
  std::ifstream in(std::string(MHGAME_SOURCE_DIR) + "/tests/sim/data/highway-seed3-scenes.jsonl");
  std::vector<std::pair<std::string, planner::MultiHypothesisScene>> out;
  std::string line;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    out.emplace_back(j.at("key").get<std::string>(), sceneFromJson(j.at("scene")));
  }
  return out;
}

// The closed loop's first and retry options (planner section defaults).
ReplanProtocol closedLoopProtocol(RetryChoice choice, int threads) {
  ReplanProtocol p;
  p.first = closedLoopSolverDefaults();
  p.retry = p.first;
  p.retry->stage_equilibrium = planner::StageEquilibrium::ConstraintPreserving;
  p.retry->max_lq_solves = 150;
  p.choice = choice;
  p.threads = threads;
  return p;
}

// Fewest LQ solves, against an oracle that solves every scene under both options with fresh
// solvers from the same warm start and applies the rule: the taken result is the converged one
// with fewer LQ solves (the first on a tie), bit for bit.
TEST(RecedingHorizonSolver, FewestLqSolvesTakesTheConvergedSolveWithFewerLqSolves) {
  const auto scenes = recordedScenes();
  ASSERT_EQ(scenes.size(), 17u);
  const ReplanProtocol proto = closedLoopProtocol(RetryChoice::kFewestLqSolves, 1);
  RecedingHorizonSolver rhs(proto);
  std::optional<planner::SolveResult> last;
  std::string last_key;
  int took_first = 0, took_second_both_converged = 0, took_second_first_failed = 0;
  for (const auto& [key, scene] : scenes) {
    const auto game = planner::buildGame(scene);
    planner::WarmStart warm;
    if (last && last_key == key) warm = {&*last, proto.shift};
    planner::GameSolver s1(game.problem, proto.first), s2(game.problem, *proto.retry);
    const planner::SolveResult r1 = s1.solve(game.problem, warm);
    const planner::SolveResult r2 = s2.solve(game.problem, warm);
    const bool ok1 = r1.status == SolveStatus::Converged, ok2 = r2.status == SolveStatus::Converged;
    const bool second = ok2 ? !ok1 || r2.stats.lq_solves < r1.stats.lq_solves : !ok1;
    const planner::SolveResult& want = second ? r2 : r1;

    const auto a = rhs.solve(scene, key);
    ASSERT_FALSE(a.threw) << a.result.message;
    EXPECT_EQ(a.retried, second);
    EXPECT_EQ(a.result.status, want.status);
    EXPECT_EQ(a.result.stats.lq_solves, want.stats.lq_solves);
    EXPECT_EQ(a.other_lq_solves,
              second ? r1.stats.lq_solves
                     : (ok1 ? std::min(r2.stats.lq_solves, r1.stats.lq_solves - 1) : 0));
    ASSERT_EQ(a.result.xs.size(), want.xs.size());
    for (size_t t = 0; t < want.xs.size(); ++t) EXPECT_EQ(a.result.xs[t], want.xs[t]) << t;
    took_first += second ? 0 : 1;
    took_second_both_converged += second && ok1 ? 1 : 0;
    took_second_first_failed += second && !ok1 ? 1 : 0;
    if (want.status == SolveStatus::Converged) {
      last = want;
      last_key = key;
    } else {
      last.reset();
    }
  }
  // The scenes exercise every branch of the rule.
  EXPECT_GT(took_first, 0);
  EXPECT_GT(took_second_both_converged, 0);
  EXPECT_GT(took_second_first_failed, 0);
}

// Two threads give the results of one, for both choices: statuses, trajectories, statistics,
// flags and messages; only the LQ solves of the result not taken may differ.
TEST(RecedingHorizonSolver, TwoThreadsGiveTheResultsOfOne) {
  const auto scenes = recordedScenes();
  for (RetryChoice choice : {RetryChoice::kOnFailure, RetryChoice::kFewestLqSolves}) {
    RecedingHorizonSolver one(closedLoopProtocol(choice, 1)), two(closedLoopProtocol(choice, 2));
    int retried = 0;
    for (const auto& [key, scene] : scenes) {
      const auto a = one.solve(scene, key);
      const auto b = two.solve(scene, key);
      EXPECT_EQ(a.result.status, b.result.status);
      EXPECT_EQ(a.result.message, b.result.message);
      EXPECT_EQ(a.retried, b.retried);
      EXPECT_EQ(a.warm, b.warm);
      EXPECT_EQ(a.result.stats.lq_solves, b.result.stats.lq_solves);
      EXPECT_EQ(a.result.stats.outer_iterations, b.result.stats.outer_iterations);
      ASSERT_EQ(a.result.xs.size(), b.result.xs.size());
      for (size_t t = 0; t < a.result.xs.size(); ++t) EXPECT_EQ(a.result.xs[t], b.result.xs[t]);
      for (size_t c = 0; c < a.result.multipliers.size(); ++c)
        EXPECT_EQ(a.result.multipliers[c], b.result.multipliers[c]);
      retried += a.retried ? 1 : 0;
    }
    EXPECT_GT(retried, 0);
  }
}

}  // namespace
}  // namespace mhgame::sim
