// Politeness apart from beliefs (hypotheses.politeness*) and yield hypotheses for the car the
// ego moves in front of (hypotheses.yield_hypotheses), in the planner scene and in its solved
// game.
#include <gtest/gtest.h>

#include <algorithm>

#include "sim/hypotheses.hpp"
#include "sim/receding_solver.hpp"
#include "tests/sim/road_fixtures.hpp"

namespace mhgame::sim {
namespace {

using testing::carAt;
using testing::egoAt;
using testing::threeLanes;

class PolitenessTest : public ::testing::Test {
 protected:
  const RoadFrame frame = threeLanes(2000.0);
  const double d0 = frame.sections()[0].lanes[0].dCenter;
  const double d1 = frame.sections()[0].lanes[1].dCenter;
  ScenarioConfig cfg;

  VehicleInfo ego() const { return egoAt(d0, cfg); }
  // A car `ds` m from the ego (centre to centre) in lane 1 at speed vs.
  SceneCar car(const std::string& id, double ds, double vs) const {
    return carAt(id, ego(), ds, d1, vs, 4.5, 1.8);
  }
  const HypothesisInfo* agent(const PlannerScene& ps, const std::string& car,
                              HypothesisKind kind) const {
    for (const auto& h : ps.agents)
      if (h.car == car && h.kind == kind) return &h;
    return nullptr;
  }
};

double odds(double p) {
  return p / (1.0 - p);
}

TEST_F(PolitenessTest, TheWeightIsPolitenessTimesTheClassFactorTimesTheOdds) {
  cfg.hypotheses.lane_change_prior = 0.2;
  cfg.hypotheses.politeness = 2.0;
  cfg.hypotheses.politeness_lane_change = 0.5;
  const PlannerScene ps = buildPlannerScene(ego(), {car("c", 30, 24)}, frame, cfg, 500.0, d0);
  const HypothesisInfo* keep = agent(ps, "c", HypothesisKind::Keep);
  const HypothesisInfo* right = agent(ps, "c", HypothesisKind::Right);
  ASSERT_TRUE(keep && right);
  EXPECT_DOUBLE_EQ(keep->weight, 2.0 * odds(0.8));
  EXPECT_DOUBLE_EQ(right->weight, 2.0 * 0.5 * odds(0.1));  // 0.2 split over right and left
  // The game's weights are the same numbers.
  const auto ko = std::find_if(ps.scene.others.begin(), ps.scene.others.end(),
                               [](const auto& o) { return o.agent == "c:keep"; });
  ASSERT_NE(ko, ps.scene.others.end());
  EXPECT_DOUBLE_EQ(ko->politenessWeight(), 2.0 * odds(0.8));
  // The ignore variant keeps its fixed weight whatever the politeness.
  cfg.planner.variant = Variant::kIgnore;
  const PlannerScene pi = buildPlannerScene(ego(), {car("c", 30, 24)}, frame, cfg, 500.0, d0);
  EXPECT_DOUBLE_EQ(agent(pi, "c", HypothesisKind::Keep)->weight, odds(0.01));
}

TEST_F(PolitenessTest, TheCarTheEgoMovesInFrontOfMayYield) {
  cfg.hypotheses.yield_hypotheses = true;
  cfg.hypotheses.yield_prior = 0.3;
  cfg.hypotheses.politeness_yield = 4.0;
  // Moving to lane 1 (target d1): the nearest car behind in lane 1 is the one that may yield;
  // the one further behind and the one ahead are not.
  const std::vector<SceneCar> cars = {car("behind", -15, 26), car("far", -40, 26),
                                      car("ahead", 25, 24)};
  const PlannerScene ps = buildPlannerScene(ego(), cars, frame, cfg, 500.0, d1);
  const double p_keep = 1.0 - cfg.hypotheses.lane_change_prior;
  const HypothesisInfo* y = agent(ps, "behind", HypothesisKind::Yield);
  const HypothesisInfo* k = agent(ps, "behind", HypothesisKind::Keep);
  ASSERT_TRUE(y && k);
  EXPECT_DOUBLE_EQ(y->p, p_keep * 0.3);
  EXPECT_DOUBLE_EQ(k->p, p_keep * 0.7);
  EXPECT_DOUBLE_EQ(y->weight, 4.0 * odds(p_keep * 0.3));
  EXPECT_EQ(agent(ps, "far", HypothesisKind::Yield), nullptr);
  EXPECT_EQ(agent(ps, "ahead", HypothesisKind::Yield), nullptr);
  // The yielding replica owns its constraint with the ego, its cover stretched forward by a
  // time headway at its speed (26 m/s x 1 s + 2 m beyond its front circle); the ego keeps clear
  // of the one that does not yield (whose cover planner.rear_gap_in_game stretches, the test
  // below).
  const auto& others = ps.scene.others;
  const auto find = [&](const std::string& name) {
    return std::find_if(others.begin(), others.end(),
                        [&](const auto& o) { return o.agent == name; });
  };
  const auto yo = find("behind:yield"), ko = find("behind:keep");
  ASSERT_NE(yo, others.end());
  ASSERT_NE(ko, others.end());
  EXPECT_TRUE(yo->avoids_ego);
  EXPECT_TRUE(yo->spec.follow.empty());
  const auto front = [](const auto& o) {
    return *std::max_element(o.spec.circle_offsets.begin(), o.spec.circle_offsets.end());
  };
  const auto own = find("far:keep");  // the same body's own cover (not a target follower)
  ASSERT_NE(own, others.end());
  EXPECT_NEAR(front(*yo) - front(*own),
              cfg.planner.follow_headway_s * 26.0 + cfg.planner.follow_min_gap_m, 1e-9);
  for (std::size_t i = 1; i < yo->spec.circle_offsets.size(); ++i)  // no gap in the cover
    EXPECT_LE(std::abs(yo->spec.circle_offsets[i] - yo->spec.circle_offsets[i - 1]),
              2.0 * yo->spec.circle_radius);
  const auto& avoid = ps.scene.ego.avoid;
  EXPECT_EQ(std::count(avoid.begin(), avoid.end(), "behind:yield"), 0);
  EXPECT_EQ(std::count(avoid.begin(), avoid.end(), "behind:keep"), 1);
  // In its own lane already, the ego moves in front of no one.
  const PlannerScene same = buildPlannerScene(ego(), cars, frame, cfg, 500.0, d0);
  EXPECT_EQ(agent(same, "behind", HypothesisKind::Yield), nullptr);
  // Off by default: the scene is as it was.
  ScenarioConfig off;
  const PlannerScene po = buildPlannerScene(ego(), cars, frame, off, 500.0, d1);
  EXPECT_EQ(agent(po, "behind", HypothesisKind::Yield), nullptr);
  EXPECT_DOUBLE_EQ(agent(po, "behind", HypothesisKind::Keep)->p, p_keep);
}

// planner.rear_gap_in_game: the ego-owned replica of the car it moves in front of has its cover
// stretched forward by the gap a Krauss follower needs not to brake (by hand: 2.5 + 1 x 26 +
// (26^2 - 24^2) / 9 = 39.61 m for a car at 26 m/s behind the ego at 24 m/s), but never by more
// than the present bumper gap. In the game and in the response (predict-then-plan) scene.
TEST_F(PolitenessTest, TheEgoKeepsTheNewFollowersGapInTheGame) {
  auto front = [](const std::vector<double>& o) { return *std::max_element(o.begin(), o.end()); };
  auto replica = [](const PlannerScene& ps, const std::string& agent) {
    const auto it = std::find_if(ps.scene.others.begin(), ps.scene.others.end(),
                                 [&](const auto& o) { return o.agent == agent; });
    EXPECT_NE(it, ps.scene.others.end()) << agent;
    return it->spec;
  };
  const double need = 2.5 + 26.0 + (26.0 * 26.0 - 24.0 * 24.0) / 9.0;
  for (const Variant v : {Variant::kGame, Variant::kPredictThenPlan}) {
    cfg.planner.variant = v;
    const std::string keep = v == Variant::kGame ? "c:keep" : "c:cv";
    // Not a lane change (target d0): the car's own cover, the reference.
    const auto own =
        replica(buildPlannerScene(ego(), {car("c", -60, 26)}, frame, cfg, 500, d0), keep);
    // 60 m back (bumper gap 55.5 m): stretched by the whole need.
    const auto far =
        replica(buildPlannerScene(ego(), {car("c", -60, 26)}, frame, cfg, 500, d1), keep);
    EXPECT_NEAR(front(far.circle_offsets) - front(own.circle_offsets), need, 1e-9);
    EXPECT_EQ(far.circle_radius, own.circle_radius);
    // 40 m back (bumper gap 35.5 m): by the present gap only.
    const auto near =
        replica(buildPlannerScene(ego(), {car("c", -40, 26)}, frame, cfg, 500, d1), keep);
    EXPECT_NEAR(front(near.circle_offsets) - front(own.circle_offsets), 35.5, 1e-9);
    // Off: the own cover.
    cfg.planner.rear_gap_in_game = false;
    const auto off =
        replica(buildPlannerScene(ego(), {car("c", -60, 26)}, frame, cfg, 500, d1), keep);
    EXPECT_EQ(off.circle_offsets, own.circle_offsets);
    cfg.planner.rear_gap_in_game = true;
  }
}

// The mechanism, in one solved game: a car 14 m behind in the lane the ego moves into, at
// 22 m/s (the ego: 24). The ego moving in ahead of it within its headway makes its yielding
// replica brake (0.59 m/s^2 against an ego of politeness 0); an ego of politeness 20 takes the
// lane so that it need not (below 1e-3 m/s^2).
TEST_F(PolitenessTest, AMorePoliteEgoMakesTheYieldingReplicaBrakeLess) {
  cfg.hypotheses.yield_hypotheses = true;
  cfg.planner.elastic_weight = 0;  // the hard game: agent i's controls are 2i, 2i + 1
  auto yieldBraking = [&](double politeness) {
    ScenarioConfig c = cfg;
    c.hypotheses.politeness_yield = politeness;
    const PlannerScene ps = buildPlannerScene(ego(), {car("behind", -14, 22)}, frame, c, 500.0, d1);
    RecedingHorizonSolver solver(replanProtocol(c.planner));
    const auto a = solver.solve(ps.scene, ps.key);
    EXPECT_EQ(a.result.status, planner::SolveStatus::Converged)
        << planner::to_string(a.result.status) << ": " << a.result.message;
    std::size_t i = 0;
    while (i < ps.agents.size() && ps.agents[i].kind != HypothesisKind::Yield) ++i;
    EXPECT_LT(i, ps.agents.size());
    const auto block = static_cast<planner::Index>(2 * (i + 1));  // agent i+1's controls
    double hardest = 0;
    for (const auto& u : a.result.us) hardest = std::max(hardest, -u(block + 1));  // a_long
    return hardest;
  };
  const double rude = yieldBraking(0.0), polite = yieldBraking(20.0);
  EXPECT_GT(rude, 0.3) << "the yielding replica should brake for the ego's cut-in";
  EXPECT_LT(polite, 0.1 * rude) << "rude " << rude << ", polite " << polite;
}

}  // namespace
}  // namespace mhgame::sim
