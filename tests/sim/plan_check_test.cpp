// The closed loop's choice of plan after a replan and the independent check of a feasible plan
// (sim/plan_check.hpp), without SUMO: hand-built solve results whose geometry the tests work out.
#include "sim/plan_check.hpp"
#include "tests/sim/road_fixtures.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mhgame::sim {
namespace {

using testing::threeLanes;
using testing::vehicle;

constexpr double kDt = 0.2;       // PlannerSection's knot_dt
constexpr int kKnots = 30;        // 6 s, its horizon
constexpr double kOrigin = 1000;  // the scene's s_origin

// A two-player game's solution: the ego at 20 m/s in lane 1 (d = 0) from p_long 0, and one
// replica of car "a" at 10 m/s from p_long `s_a`, in the lane to the left (d = 3.5), moving
// right at `vd_a` m/s until it reaches d = 0 (0: it keeps its lane).
planner::SolveResult twoAgents(double s_a, double vd_a) {
  planner::SolveResult r;
  r.status = planner::SolveStatus::MaxIterations;
  r.verdict.primal_feasible = true;
  for (int k = 0; k <= kKnots; ++k) {
    const double t = kDt * k;
    const double d_a = std::max(0.0, 3.5 - vd_a * t);
    planner::Vector x(8);
    x << 0.0, 20.0 * t, 0.0, 20.0, d_a, s_a + 10.0 * t, d_a > 0.0 ? -vd_a : 0.0, 10.0;
    r.xs.push_back(x);
    if (k < kKnots) r.us.push_back(planner::Vector::Zero(4));
  }
  return r;
}

const std::vector<HypothesisInfo> kAgents{{"a", HypothesisKind::Left, 0.5, 1.0, 0.0, 10.0}};

EgoPlan egoPlan(const planner::SolveResult& r) {
  return egoPlanFromResult(r, 10.0, kDt, kOrigin, PlanSource::Feasible);
}

TEST(PlanCheck, TheCommittedWindowIsOnePeriodAndTheBrakingDistanceAtTheSpeedThen) {
  const EgoPlan p = egoPlan(twoAgents(20.0, 0.0));
  EXPECT_EQ(p.x.size(), 31u);
  EXPECT_DOUBLE_EQ(p.x[5][1], kOrigin + 20.0);  // p_long + s_origin
  // 0.2 s at 20 m/s (4 m) + 20^2 / (2 x 6) = 37.33 m, covered at 1.87 s: the knot at 2.0 s.
  EXPECT_NEAR(committedWindow(p, 0.2, 6.0), 2.0, 1e-9);
  // Braking at 0.5 m/s^2 would take 404 m: more than the plan (120 m), so all of it.
  EXPECT_NEAR(committedWindow(p, 0.2, 0.5), 6.0, 1e-9);
}

TEST(PlanCheck, APlanCrossingAReplicasPathIsRejectedAndOneClearOfItAccepted) {
  const std::vector<AgentBody> bodies{{4.5, 1.8}};
  // Cutting in at 2 m/s from 20 m ahead: at 1.6 s the replica is at d = 0.3, 4 m ahead of the
  // ego's centre (boxes 4.5 m long, 1.8 m wide): they overlap within the 2 s window.
  const planner::SolveResult cut_in = twoAgents(20.0, 2.0);
  EXPECT_FALSE(clearOfReplicas(egoPlan(cut_in), 2.0, cut_in.xs, kOrigin, bodies, 4.5, 1.8));
  // Before 1.6 s they do not (at 1.4 s: 6 m apart along the road).
  EXPECT_TRUE(clearOfReplicas(egoPlan(cut_in), 1.4, cut_in.xs, kOrigin, bodies, 4.5, 1.8));
  // Keeping its lane, 3.5 m to the side: clear over the whole plan.
  const planner::SolveResult keep = twoAgents(20.0, 0.0);
  EXPECT_TRUE(clearOfReplicas(egoPlan(keep), 6.0, keep.xs, kOrigin, bodies, 4.5, 1.8));
  // From 40 m ahead the cut-in meets the ego only after 3.55 s: past the committed window.
  const planner::SolveResult late = twoAgents(40.0, 2.0);
  EXPECT_TRUE(clearOfReplicas(egoPlan(late), 2.0, late.xs, kOrigin, bodies, 4.5, 1.8));
  EXPECT_FALSE(clearOfReplicas(egoPlan(late), 4.0, late.xs, kOrigin, bodies, 4.5, 1.8));
  // A longer body (a 12 m truck) reaches the ego earlier: at 1.2 s it is 8 m ahead, within
  // (12 + 4.5) / 2, at d = 1.1; at 1.0 s it is 10 m ahead.
  EXPECT_FALSE(clearOfReplicas(egoPlan(cut_in), 1.2, cut_in.xs, kOrigin, {{12.0, 1.8}}, 4.5, 1.8));
  EXPECT_TRUE(clearOfReplicas(egoPlan(cut_in), 1.0, cut_in.xs, kOrigin, {{12.0, 1.8}}, 4.5, 1.8));
}

TEST(PlanCheck, ANonFiniteValueOrAMissingBodyIsRejected) {
  const std::vector<AgentBody> bodies{{4.5, 1.8}};
  planner::SolveResult keep = twoAgents(20.0, 0.0);
  keep.xs[20](5) = std::numeric_limits<double>::quiet_NaN();  // past the window, still rejected
  EXPECT_FALSE(
      clearOfReplicas(egoPlan(twoAgents(20.0, 0.0)), 2.0, keep.xs, kOrigin, bodies, 4.5, 1.8));
  const planner::SolveResult ok = twoAgents(20.0, 0.0);
  EXPECT_FALSE(clearOfReplicas(egoPlan(ok), 2.0, ok.xs, kOrigin,
                               agentBodies(kAgents, {vehicle("b", 1020, 3.5, 10)}), 4.5, 1.8));
  // Fewer state entries than the bodies need.
  EXPECT_FALSE(
      clearOfReplicas(egoPlan(ok), 2.0, ok.xs, kOrigin, {{4.5, 1.8}, {4.5, 1.8}}, 4.5, 1.8));
  PlannerSection pc;
  planner::SolveResult inf_u = twoAgents(20.0, 0.0);
  inf_u.us[3](1) = std::numeric_limits<double>::infinity();
  const VehicleInfo ego = vehicle("ego", kOrigin, 0.0, 20.0);
  const std::vector<VehicleInfo> all{vehicle("a", kOrigin + 20, 3.5, 10)};
  EXPECT_TRUE(feasiblePlanIsClear(egoPlan(ok), ok, kAgents, kOrigin, ego, all, pc));
  EXPECT_FALSE(feasiblePlanIsClear(egoPlan(inf_u), inf_u, kAgents, kOrigin, ego, all, pc));
}

class ChoosePlanTest : public ::testing::Test {
 protected:
  const RoadFrame frame = threeLanes();
  PlannerSection pc;  // replan 0.2 s, a_long_min -6, horizon 6 s, knot_dt 0.2
  const double t = 10.0;
  const VehicleInfo ego = vehicle("ego", kOrigin, 0.0, 20.0);
  // Car "a" as SUMO has it: 20 m ahead in the left lane at 10 m/s, keeping it.
  const std::vector<VehicleInfo> all{vehicle("a", kOrigin + 20.0, 3.5, 10.0)};
  // The previous plan: cruising at 20 m/s in lane 1 since 1 s ago, clear of car "a".
  EgoPlan previous() const {
    EgoPlan p;
    p.t0 = t - 1.0;
    p.source = PlanSource::Equilibrium;
    for (int k = 0; k <= kKnots; ++k) p.x.push_back({0.0, kOrigin - 20.0 + 20.0 * kDt * k, 0, 20});
    for (int k = 0; k < kKnots; ++k) p.u.push_back({0.0, 0.0});
    return p;
  }
  EgoPlan choose(const planner::SolveResult& r, EgoPlan prev) const {
    return choosePlan(r, kAgents, kOrigin, std::move(prev), t, ego, all, frame, pc);
  }
};

TEST_F(ChoosePlanTest, AnEquilibriumComesFirst) {
  planner::SolveResult r = twoAgents(20.0, 2.0);  // even one the check would reject
  r.status = planner::SolveStatus::Converged;
  const EgoPlan p = choose(r, previous());
  EXPECT_EQ(p.source, PlanSource::Equilibrium);
  EXPECT_EQ(p.t0, t);
  ASSERT_EQ(p.x.size(), r.xs.size());
  EXPECT_DOUBLE_EQ(p.x[10][1], kOrigin + 40.0);
}

// planner.check_equilibria: an equilibrium into a real car (car "b" stands 30 m ahead in the
// ego's lane, where the plan at 20 m/s is at 1.3 s, within the committed 2 s) is not followed;
// the previous plan is not clear of it either, so the ego brakes. Without the check it is
// followed. 60 m ahead (the bumpers meet at 2.8 s) it is beyond the window.
TEST_F(ChoosePlanTest, AnEquilibriumIntoARealCarIsNotFollowed) {
  planner::SolveResult r = twoAgents(20.0, 0.0);
  r.status = planner::SolveStatus::Converged;
  std::vector<VehicleInfo> with_b = all;
  with_b.push_back(vehicle("b", kOrigin + 30.0, 0.0, 0.0));
  auto source = [&] {
    return choosePlan(r, kAgents, kOrigin, previous(), t, ego, with_b, frame, pc).source;
  };
  EXPECT_EQ(source(), PlanSource::Brake);
  pc.check_equilibria = false;
  EXPECT_EQ(source(), PlanSource::Equilibrium);
  pc.check_equilibria = true;
  with_b.back().road.s = kOrigin + 60.0;
  EXPECT_EQ(source(), PlanSource::Equilibrium);
}

TEST_F(ChoosePlanTest, AnAcceptedFeasiblePlanComesBeforeThePreviousOne) {
  const planner::SolveResult r = twoAgents(20.0, 0.0);
  const EgoPlan p = choose(r, previous());
  EXPECT_EQ(p.source, PlanSource::Feasible);
  EXPECT_EQ(p.t0, t);
  EXPECT_EQ(p.x.size(), r.xs.size());
  EXPECT_DOUBLE_EQ(p.x.back()[1], kOrigin + 120.0);
}

TEST_F(ChoosePlanTest, WithFeasiblePlansOffOnlyAnEquilibriumIsFollowed) {
  // planner.take_feasible_plans: false, for studies that compare the two protocols.
  pc.take_feasible_plans = false;
  const planner::SolveResult r = twoAgents(20.0, 0.0);  // accepted when the switch is on
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Previous);
  EXPECT_EQ(choose(r, EgoPlan{}).source, PlanSource::Brake);
}

TEST_F(ChoosePlanTest, ARejectedOrInfeasiblePlanLeavesThePreviousPlanElseBraking) {
  // Feasible, but crossing the cut-in replica's path: the previous plan (clear of car "a" as
  // SUMO has it, keeping its lane).
  const planner::SolveResult cut_in = twoAgents(20.0, 2.0);
  EgoPlan p = choose(cut_in, previous());
  EXPECT_EQ(p.source, PlanSource::Previous);
  EXPECT_EQ(p.x, previous().x);
  // Clear of the replica, but not primal feasible.
  planner::SolveResult infeasible = twoAgents(20.0, 0.0);
  infeasible.verdict.primal_feasible = false;
  EXPECT_EQ(choose(infeasible, previous()).source, PlanSource::Previous);
  // Without a previous plan: braking in lane.
  p = choose(cut_in, EgoPlan{});
  EXPECT_EQ(p.source, PlanSource::Brake);
  EXPECT_EQ(p.t0, t);
  EXPECT_LT(p.x.back()[3], 20.0);
  EXPECT_EQ(choose(infeasible, EgoPlan{}).source, PlanSource::Brake);
}

// An elastic plan that breaks a soft row by more than 1 cm is followed only while it breaks them
// by at most planner.elastic_max_added_violation_m more than its start forces.
TEST_F(ChoosePlanTest, AnElasticPlanIsFollowedOnlyWhileItAddsLittleToTheViolationItsStartForces) {
  planner::SolveResult r = twoAgents(20.0, 0.0);  // the check accepts it
  r.status = planner::SolveStatus::Converged;
  r.verdict.soft_violation = 0.005;  // within 1 cm: an equilibrium
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Equilibrium);
  r.verdict.soft_violation = 0.5;  // 0.5 m, none of it forced: planned, not followed
  r.verdict.soft_violation_start = 0.0;
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Previous);
  r.verdict.soft_violation_start = 0.45;  // all but 5 cm forced by the start: followed
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Feasible);
  pc.elastic_max_added_violation_m = 0.01;  // the bound is the setting's
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Previous);
  pc.elastic_max_added_violation_m = 1e6;  // no bound
  r.verdict.soft_violation_start = 0.0;
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Feasible);
  // Per knot: only the committed part counts (knots 0-10, 2 s at 20 m/s and 6 m/s^2).
  pc.elastic_max_added_violation_m = 0.1;
  r.verdict.soft_violation_knots.assign(r.xs.size(), 0.0);
  r.verdict.soft_violation_knots[11] = 0.5;  // beyond it: solved again before the ego is there
  EXPECT_NEAR(committedSoftViolation(r, egoPlan(r), pc), 0.0, 1e-12);
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Feasible);
  r.verdict.soft_violation_knots[10] = 0.5;  // within it
  EXPECT_NEAR(committedSoftViolation(r, egoPlan(r), pc), 0.5, 1e-12);
  EXPECT_EQ(choose(r, previous()).source, PlanSource::Previous);
}

// A response plan (the ego's best response to the cars' constant-velocity predictions) is taken
// as such when its solve converged or returned a feasible iterate and the check of a feasible
// plan accepts it: the predictions' paths, the real cars, the rear-gap rule.
TEST_F(ChoosePlanTest, AResponsePlanIsTakenWhenTheCheckOfAFeasiblePlanAcceptsIt) {
  planner::SolveResult r = twoAgents(20.0, 0.0);  // clear of car "a" keeping its lane
  r.status = planner::SolveStatus::Converged;
  EgoPlan p = responsePlan(r, kAgents, kOrigin, t, ego, all, pc);
  EXPECT_EQ(p.source, PlanSource::Response);
  EXPECT_EQ(p.t0, t);
  EXPECT_DOUBLE_EQ(p.x[10][1], kOrigin + 40.0);
  r.status = planner::SolveStatus::MaxIterations;  // a feasible iterate will do
  EXPECT_EQ(responsePlan(r, kAgents, kOrigin, t, ego, all, pc).source, PlanSource::Response);
  r.verdict.primal_feasible = false;  // neither: none
  EXPECT_TRUE(responsePlan(r, kAgents, kOrigin, t, ego, all, pc).empty());
  // Converged, but into car "b" standing 30 m ahead (reached at 1.3 s of the committed 2 s).
  r.status = planner::SolveStatus::Converged;
  std::vector<VehicleInfo> with_b = all;
  with_b.push_back(vehicle("b", kOrigin + 30.0, 0.0, 0.0));
  EXPECT_TRUE(responsePlan(r, kAgents, kOrigin, t, ego, with_b, pc).empty());
  // Converged, but across the path the solve predicted for car "a" (moving right at 2 m/s).
  planner::SolveResult cut_in = twoAgents(20.0, 2.0);
  cut_in.status = planner::SolveStatus::Converged;
  EXPECT_TRUE(responsePlan(cut_in, kAgents, kOrigin, t, ego, all, pc).empty());
  // An elastic response that breaks its soft rows by 0.5 m none of which its start forces.
  r.verdict.soft_violation = 0.5;
  r.verdict.soft_violation_start = 0.0;
  EXPECT_TRUE(responsePlan(r, kAgents, kOrigin, t, ego, all, pc).empty());
}

// A judgement says why the check rejects a plan, with the car and the first knot found: the
// geometry of the tests above.
TEST_F(ChoosePlanTest, ARejectedPlanSaysWhichCarAndWhen) {
  auto why = [](auto&&... a) { return judgeSolverPlan(a...).rejection; };
  // An equilibrium into car "b" standing 30 m ahead: the ego's box grown by 0.2 m reaches it
  // when 20 t >= 30 - (2.25 + 0.2) - 2.25 = 25.3 m, first at the knot of 1.4 s.
  planner::SolveResult r = twoAgents(20.0, 0.0);
  r.status = planner::SolveStatus::Converged;
  std::vector<VehicleInfo> with_b = all;
  with_b.push_back(vehicle("b", kOrigin + 30.0, 0.0, 0.0));
  EXPECT_EQ(why(r, kAgents, kOrigin, t, ego, with_b, pc), "within 0.2 m of car b at +1.4 s");
  EXPECT_EQ(why(r, kAgents, kOrigin, t, ego, all, pc), "");  // accepted
  // A feasible plan across the cut-in replica's path: first overlap at 1.6 s.
  const planner::SolveResult cut_in = twoAgents(20.0, 2.0);
  EXPECT_EQ(why(cut_in, kAgents, kOrigin, t, ego, all, pc),
            "crosses the predicted path of car a at +1.6 s");
  // An elastic plan breaking its soft rows by 0.5 m, none of it forced by its start.
  r.verdict.soft_violation = 0.5;
  r.verdict.soft_violation_start = 0.0;
  EXPECT_EQ(why(r, kAgents, kOrigin, t, ego, all, pc),
            "adds 0.50 m to the violation its start forces");
  // Nothing to check: neither converged nor feasible.
  planner::SolveResult none = twoAgents(20.0, 2.0);
  none.verdict.primal_feasible = false;
  EXPECT_EQ(why(none, kAgents, kOrigin, t, ego, all, pc), "");
  // A response is judged as a feasible plan even when it converged: across the path it
  // predicted for car "a", and taken when clear of it.
  planner::SolveResult response = twoAgents(20.0, 2.0);
  response.status = planner::SolveStatus::Converged;
  PlanJudgement j = judgeResponsePlan(response, kAgents, kOrigin, t, ego, all, pc);
  EXPECT_TRUE(j.plan.empty());
  EXPECT_EQ(j.rejection, "crosses the predicted path of car a at +1.6 s");
  j = judgeResponsePlan(twoAgents(20.0, 0.0), kAgents, kOrigin, t, ego, all, pc);
  EXPECT_EQ(j.plan.source, PlanSource::Response);
  EXPECT_EQ(j.rejection, "");
}

TEST_F(ChoosePlanTest, AFeasiblePlanIntoARealCarTheSceneDoesNotModelIsRejected) {
  // Car "b" stands 30 m ahead in the ego's lane, not in the game: the plan at 20 m/s reaches it
  // at 1.3 s (bumpers 4.5 m apart), within the committed 2 s; so does the previous plan.
  std::vector<VehicleInfo> with_b = all;
  with_b.push_back(vehicle("b", kOrigin + 30.0, 0.0, 0.0));
  const planner::SolveResult r = twoAgents(20.0, 0.0);
  EXPECT_FALSE(feasiblePlanIsClear(egoPlan(r), r, kAgents, kOrigin, ego, with_b, pc));
  EXPECT_EQ(choosePlan(r, kAgents, kOrigin, previous(), t, ego, with_b, frame, pc).source,
            PlanSource::Brake);
  // 300 m ahead it does not count.
  with_b.back().road.s = kOrigin + 300.0;
  EXPECT_TRUE(feasiblePlanIsClear(egoPlan(r), r, kAgents, kOrigin, ego, with_b, pc));
}

}  // namespace
}  // namespace mhgame::sim
