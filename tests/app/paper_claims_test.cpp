// The paper's claims (Laine et al. 2021, section IV), checked on our solutions of its three
// examples (configs/paper/*.yaml). These tests state what our solver finds; where a claim of the
// paper does not hold for our re-implementation, the test states the finding and docs/paper.md
// says so with the figures.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "app/solve_job.hpp"

namespace mhgame::app {
namespace {

using planner::Index;
using planner::SolveStatus;

std::string paper(const std::string& name) {
  return std::string(MHGAME_SOURCE_DIR) + "/configs/paper/" + name;
}

SolveJob solvePaper(const std::string& file, std::vector<std::string> overrides) {
  return runSolve(loadScene(paper(file), overrides));
}

Index agentIndex(const SolveJob& j, const std::string& name) {
  for (size_t a = 0; a < j.game.agent_names.size(); ++a)
    if (j.game.agent_names[a] == name) return static_cast<Index>(a);
  ADD_FAILURE() << "no agent " << name;
  return 0;
}

double state(const SolveJob& j, const std::string& agent, size_t t, int k) {
  return j.result.xs[t](j.game.problem.dynamics.state_offset(agentIndex(j, agent)) + k);
}

double minSpeed(const SolveJob& j, const std::string& agent) {
  double v = 1e300;
  for (size_t t = 0; t < j.result.xs.size(); ++t) v = std::min(v, state(j, agent, t, 3));
  return v;
}

// A player's own cost along the solution (running + terminal).
double playerCost(const SolveJob& j, Index player) {
  const auto& p = j.game.problem;
  const auto& c = p.players[static_cast<size_t>(player)].cost;
  double v = 0;
  for (Index t = 0; t < p.horizon; ++t)
    v += c.stage_value(t, p.horizon, j.result.xs[static_cast<size_t>(t)],
                       j.result.us[static_cast<size_t>(t)]);
  return v + c.terminal_value(j.result.xs.back(), planner::Vector::Zero(p.dynamics.control_dim()));
}

// Smallest centre distance minus the required distance over every collision pair and knot.
double worstCollisionMargin(const SolveJob& j) {
  double worst = 1e300;
  const auto& p = j.game.problem;
  for (const auto& c : j.game.collisions) {
    const auto& f = *p.constraints[static_cast<size_t>(c.constraint)].function;
    for (Index t = 1; t <= p.horizon; ++t)
      worst = std::min(worst, f.value(j.result.xs[static_cast<size_t>(t)],
                                      planner::Vector::Zero(p.dynamics.control_dim())));
  }
  return worst;
}

void expectHonest(const SolveJob& j, const std::string& what) {
  const auto& s = j.result.stats;
  if (j.result.status == SolveStatus::Converged) {
    EXPECT_LE(s.kkt_residual, 1e-6) << what;
    EXPECT_LE(s.feasibility, 1e-6) << what;
    EXPECT_LE(s.dual_violation, 1e-6) << what;
  } else {
    // Not converged: some condition must really fail.
    EXPECT_TRUE(s.kkt_residual > 1e-6 || s.dual_violation > 0 || s.feasibility > 1e-6 ||
                j.result.status == SolveStatus::NumericalFailure ||
                j.result.status == SolveStatus::Infeasible)
        << what << " status " << planner::to_string(j.result.status);
  }
}

class PaperConcepts : public ::testing::TestWithParam<std::string> {};

TEST_P(PaperConcepts, EveryCaseEndsWithAnHonestStatus) {
  const std::string concept_name = "solver.stage_equilibrium=" + GetParam();
  for (const char* p : {"0.01", "0.5", "0.99"})
    expectHonest(solvePaper("passing.yaml", {concept_name, std::string("p.lane_change=") + p}),
                 std::string("A p=") + p);
  for (const char* p : {"0.01", "0.66", "0.99"})
    expectHonest(solvePaper("lane-change.yaml", {concept_name, std::string("p.fast=") + p}),
                 std::string("B p=") + p);
  for (auto [p1, p2] : {std::pair{"0.99", "0.01"}, {"0.01", "0.99"}, {"0.99", "0.99"}})
    expectHonest(
        solvePaper("double-lane-change.yaml", {concept_name, std::string("p.red_fast=") + p1,
                                               std::string("p.green_lane_change=") + p2}),
        std::string("C ") + p1 + "," + p2);
}

INSTANTIATE_TEST_SUITE_P(Concepts, PaperConcepts,
                         ::testing::Values("nash", "constraint_preserving"));

// Example A: the higher the lane-change probability, the more the ego slows down. Our finding:
// monotone over the five values; p = 0.75 ends DualInfeasible under nash (its returned point still
// fits the trend), the others converge.
TEST(PaperA, EgoMinimumSpeedFallsAsPRises) {
  double previous = 1e300;
  for (const char* p : {"0.01", "0.25", "0.5", "0.75", "0.99"}) {
    const SolveJob j = solvePaper("passing.yaml", {std::string("p.lane_change=") + p});
    const double v = minSpeed(j, "ego");
    EXPECT_LT(v, previous) << "p=" << p;
    previous = v;
    if (j.result.status == SolveStatus::Converged) {
      EXPECT_GE(worstCollisionMargin(j), -1e-6) << "p=" << p;
    } else {
      EXPECT_STREQ(p, "0.75") << "p=" << p << " " << planner::to_string(j.result.status);
    }
  }
}

TEST(PaperA, LowProbabilityEgoKeepsItsSpeed) {
  const SolveJob j = solvePaper("passing.yaml", {"p.lane_change=0.01"});
  ASSERT_EQ(j.result.status, SolveStatus::Converged) << j.result.message;
  for (size_t t = 0; t < j.result.xs.size(); ++t)
    EXPECT_NEAR(state(j, "ego", t, 3), 2.05, 0.05 * 2.05) << "knot " << t;
}

TEST(PaperA, HighProbabilityReplicaCostMatchesItsSoloCost) {
  const SolveJob j = solvePaper("passing.yaml", {"p.lane_change=0.99"});
  ASSERT_EQ(j.result.status, SolveStatus::Converged) << j.result.message;
  const double in_game = playerCost(j, agentIndex(j, "red_lane_change"));
  // The same replica alone on the road: its own cost, bounds and terminal lane, no ego.
  auto scene = toScene(loadScene(paper("passing.yaml"), {"p.lane_change=0.99"}));
  planner::MultiHypothesisScene solo = scene;
  solo.ego = scene.others[1].spec;  // red_lane_change as the only agent
  solo.ego.avoid.clear();
  solo.others.clear();
  auto game = planner::buildGame(solo);
  planner::GameSolver solver(game.problem);
  const auto res = solver.solve(game.problem);
  ASSERT_EQ(res.status, SolveStatus::Converged) << res.message;
  SolveJob alone{{}, game, res};
  const double solo_cost = playerCost(alone, 0);
  EXPECT_NEAR(in_game, solo_cost, 0.05 * solo_cost)
      << "in game " << in_game << " alone " << solo_cost;
}

TEST(PaperA, StayReplicaIsTheSameForEveryP) {
  const SolveJob ref = solvePaper("passing.yaml", {"p.lane_change=0.01"});
  for (const char* p : {"0.5", "0.99"}) {
    const SolveJob j = solvePaper("passing.yaml", {std::string("p.lane_change=") + p});
    for (size_t t = 0; t < j.result.xs.size(); ++t)
      for (int k = 0; k < 4; ++k)
        EXPECT_NEAR(state(j, "red_stay", t, k), state(ref, "red_stay", t, k), 1e-6)
            << "p=" << p << " knot " << t << " component " << k;
  }
}

// Example B under the authors' concept: the ego's final longitudinal position rises with p, and
// the interpolation is not linear in p (p = 2/3 near the midpoint, p = 0.5 below it). Our
// finding: this holds on the returned points, but only p = 0.01 and 0.99 converge under
// constraint_preserving (0.5 DualInfeasible, 2/3 NoProgress); docs/paper.md reports it.
TEST(PaperB, FinalPositionInterpolatesNonLinearlyUnderConstraintPreserving) {
  std::map<std::string, double> final_long;
  for (const char* p : {"0.01", "0.5", "0.6667", "0.99"}) {
    const SolveJob j =
        solvePaper("lane-change.yaml",
                   {"solver.stage_equilibrium=constraint_preserving", std::string("p.fast=") + p});
    final_long[p] = state(j, "ego", j.result.xs.size() - 1, 1);
  }
  EXPECT_LT(final_long["0.01"], final_long["0.5"]);
  EXPECT_LT(final_long["0.5"], final_long["0.6667"]);
  EXPECT_LT(final_long["0.6667"], final_long["0.99"]);
  const double mid = 0.5 * (final_long["0.01"] + final_long["0.99"]);
  const double range = final_long["0.99"] - final_long["0.01"];
  EXPECT_LE(std::abs(final_long["0.6667"] - mid), 0.15 * range);
  EXPECT_LT(final_long["0.5"], mid);
}

// Example C: every collision constraint holds. The paper's "compromise" at (0.99, 0.99) does not
// appear in our solutions: the green car's collision constraint is never active, so the ego's
// mean speed at (0.99, 0.99) equals its value at (0.99, 0.01) (docs/paper.md, "Example C"). If
// this test starts failing, the compromise may have appeared: update docs/paper.md.
TEST(PaperC, CollisionsHoldAndTheCompromiseDoesNotAppear) {
  std::map<std::string, double> mean_speed;
  for (auto [p1, p2] : {std::pair{"0.99", "0.01"}, {"0.01", "0.99"}, {"0.99", "0.99"}}) {
    const SolveJob j =
        solvePaper("double-lane-change.yaml",
                   {std::string("p.red_fast=") + p1, std::string("p.green_lane_change=") + p2});
    ASSERT_EQ(j.result.status, SolveStatus::Converged) << p1 << "," << p2;
    EXPECT_GE(worstCollisionMargin(j), -1e-6);
    double v = 0;
    for (size_t t = 0; t < j.result.xs.size(); ++t) v += state(j, "ego", t, 3);
    mean_speed[std::string(p1) + "," + p2] = v / static_cast<double>(j.result.xs.size());
    for (const auto& c : j.game.collisions) {
      if (j.game.agent_names[static_cast<size_t>(c.owner)] == "green") {
        EXPECT_LE(j.result.multipliers[static_cast<size_t>(c.constraint)].maxCoeff(), 1e-9);
      }
    }
  }
  EXPECT_NEAR(mean_speed["0.99,0.99"], mean_speed["0.99,0.01"], 1e-6);
}

// The variant of C found by scripts/paper-c-search (configs/paper/double-lane-change-
// compromise.yaml: the authors' concept, the green car closer ahead, a higher longitudinal
// weight for the ego): there the paper's words hold on our solutions.
TEST(PaperC, TheCompromiseAppearsInTheSearchedVariant) {
  std::map<std::string, double> mean_speed;
  for (auto [p1, p2] : {std::pair{"0.99", "0.01"}, {"0.01", "0.99"}, {"0.99", "0.99"}}) {
    const std::string what = std::string(p1) + "," + p2;
    const SolveJob j =
        solvePaper("double-lane-change-compromise.yaml",
                   {std::string("p.red_fast=") + p1, std::string("p.green_lane_change=") + p2});
    ASSERT_EQ(j.result.status, SolveStatus::Converged) << what;
    expectHonest(j, what);
    EXPECT_GE(worstCollisionMargin(j), -1e-6) << what;
    EXPECT_GE(minSpeed(j, "ego"), 0.0) << what << ": the ego never drives backwards";
    double v = 0;
    for (size_t t = 0; t < j.result.xs.size(); ++t) v += state(j, "ego", t, 3);
    mean_speed[what] = v / static_cast<double>(j.result.xs.size());
    if (what == "0.99,0.99") {
      double green_mu = 0;
      for (const auto& c : j.game.collisions)
        if (j.game.agent_names[static_cast<size_t>(c.owner)] == "green")
          green_mu = std::max(green_mu,
                              j.result.multipliers[static_cast<size_t>(c.constraint)].maxCoeff());
      EXPECT_GT(green_mu, 1e-6) << "the green car's collision constraint is active";
    }
  }
  const double lo = std::min(mean_speed["0.99,0.01"], mean_speed["0.01,0.99"]);
  const double hi = std::max(mean_speed["0.99,0.01"], mean_speed["0.01,0.99"]);
  EXPECT_GT(mean_speed["0.99,0.99"], lo + 1e-6);
  EXPECT_LT(mean_speed["0.99,0.99"], hi - 1e-6);
}

}  // namespace
}  // namespace mhgame::app
