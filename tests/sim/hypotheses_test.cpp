// The planner scene built from the extracted SUMO scene (sim/hypotheses.hpp): who owns which
// constraint with the ego, checked on solved plans with the exact rectangle test.
#include "sim/hypotheses.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <utility>

#include "planner/solver.hpp"
#include "sim/collision.hpp"
#include "sim/receding_solver.hpp"
#include "tests/sim/road_fixtures.hpp"

namespace mhgame::sim {
namespace {

using testing::carAt;
using testing::egoAt;
using testing::threeLanes;

// Every test: the ego on the 3-lane edge, in lane 0 (d0) or moving to lane 1 (d1).
class PlannerSceneTest : public ::testing::Test {
 protected:
  const RoadFrame frame = threeLanes(2000.0);
  const double d0 = frame.sections()[0].lanes[0].dCenter;
  const double d1 = frame.sections()[0].lanes[1].dCenter;
  ScenarioConfig cfg;
};

// planner.response_plans: the ego's best response to the cars' constant-velocity predictions is
// the predict-then-plan scene of the same cars. The ego wants the next lane, where a car 12 m
// behind closes at 8 m/s; the response keeps the ego's box out of that car's path (straight-line
// motion at 32 m/s, worked out here) at every knot, and is in the target lane by the end.
TEST_F(PlannerSceneTest, TheResponseLetsAFastCarInTheTargetLanePassBeforeMovingIn) {
  const VehicleInfo ego = egoAt(d0, cfg);
  const SceneCar fast = carAt("fast", ego, -12.0, d1, 32.0, 4.5, 1.8);
  cfg.planner.variant = Variant::kPredictThenPlan;
  const PlannerScene ps = buildPlannerScene(ego, {fast}, frame, cfg, ego.road.s, d1);
  RecedingHorizonSolver solver(replanProtocol(cfg.planner));
  const planner::SolveResult r = solver.solve(ps.scene, ps.key).result;
  ASSERT_TRUE(r.status == planner::SolveStatus::Converged || r.verdict.primal_feasible)
      << r.message;
  bool beside = false;  // the car passes within the horizon
  for (size_t k = 0; k < r.xs.size(); ++k) {
    const double t = cfg.planner.knot_dt * static_cast<double>(k);
    const double ds = r.xs[k](1) - (-12.0 + 32.0 * t);  // p_long from the ego's start
    const double dd = std::abs(r.xs[k](0) - d1);
    beside = beside || std::abs(ds) < 4.5;
    EXPECT_FALSE(std::abs(ds) < 4.5 && dd < 1.8) << "knot " << k << ": ds " << ds << " dd " << dd;
  }
  EXPECT_TRUE(beside);
  EXPECT_GT(r.xs.back()(0), 0.5 * (d0 + d1));  // past the line by the end
}

// Like onramp seed 23 (2026-12-18): the ego in the right lane wants the middle lane, where a
// 12 m x 2.5 m truck drives beside it (its centre 3.65 m ahead, bumper gap -4.6 m). The truck
// was taken as the ego's leader there and got a following constraint instead of circles: the
// ego's plan then moved sideways into the truck's side. Now it keeps circles (the ego owns
// them, the truck being ahead), and the solved plan keeps the rectangles apart at every knot
// (the same plan under the following constraint alone overlapped the truck at knots 11-16).
// A truck 10 m ahead of the ego's front is its leader, with the following constraint.
TEST_F(PlannerSceneTest, ACarAlongsideInTheTargetLaneIsAvoidedNotFollowed) {
  const VehicleInfo ego = egoAt(d0, cfg);
  const SceneCar truck = carAt("truck", ego, 3.65, d1, 24.8, 12.0, 2.5);
  ASSERT_LT(truck.gap, 0.0);
  const PlannerScene ps = buildPlannerScene(ego, {truck}, frame, cfg, ego.road.s, d1);
  EXPECT_TRUE(ps.scene.ego.follow.empty());
  EXPECT_NE(std::find(ps.scene.ego.avoid.begin(), ps.scene.ego.avoid.end(), "truck:keep"),
            ps.scene.ego.avoid.end());

  // The plan with the truck's keep-lane replica (its lane-change replicas, each owning its
  // constraint with the ego, leave the game unsolved within the closed loop's caps), solved as
  // a closed-loop replan is (the configured caps and retry).
  planner::MultiHypothesisScene keep = ps.scene;
  keep.others.erase(std::remove_if(keep.others.begin(), keep.others.end(),
                                   [](const auto& o) { return o.agent != "truck:keep"; }),
                    keep.others.end());
  ASSERT_EQ(keep.others.size(), 1u);
  RecedingHorizonSolver solver(cfg.planner.solver, 1, retryOptions(cfg.planner));
  const planner::SolveResult r = solver.solve(keep, "truck:keep-;").result;
  ASSERT_EQ(r.status, planner::SolveStatus::Converged) << r.message;
  const auto g = planner::buildGame(keep);
  const auto it = std::find(g.agent_names.begin(), g.agent_names.end(), "truck:keep");
  ASSERT_NE(it, g.agent_names.end());
  const auto k = static_cast<planner::Index>(it - g.agent_names.begin());
  const planner::Index xo = g.problem.dynamics.state_offset(k);
  // Road frame = world frame on this straight edge up to a shift: p_lat = d, p_long = s - s0.
  for (size_t t = 0; t < r.xs.size(); ++t) {
    const auto& x = r.xs[t];
    const OrientedBox e{{x(1), x(0), 0.0}, ego.length, ego.width};
    const OrientedBox c{{x(xo + 1), x(xo), 0.0}, 12.0, 2.5};
    EXPECT_FALSE(overlaps(e, c)) << "knot " << t << ": ego at d = " << x(0)
                                 << ", truck at d = " << x(xo);
  }

  const SceneCar ahead = carAt("truck", ego, 18.25, d1, 24.8, 12.0, 2.5);  // 10 m gap
  const PlannerScene pa = buildPlannerScene(ego, {ahead}, frame, cfg, ego.road.s, d1);
  ASSERT_EQ(pa.scene.ego.follow.size(), 1u);
  EXPECT_EQ(pa.scene.ego.follow[0].leader, "truck:keep");
}

// A queue: the ego stopped 1 m behind a stopped leader, well inside its following gap (2 m at
// standstill). The relaxed gap may not grow faster than the leader moves: before, it grew at
// planner.follow_recovery_mps and asked the ego to reverse, so no plan met it (on-ramp seed 19
// at prior 0.99, 2026-12-24: replan after replan without a plan in a stopped queue). The plan is
// an equilibrium that neither reverses nor closes in (the oracle: the bumper gap and the speed
// read off the solved trajectory).
TEST_F(PlannerSceneTest, BehindAStoppedLeaderInsideTheGapTheEgoStaysStopped) {
  VehicleInfo ego = egoAt(d0, cfg);
  ego.road.vs = 0.0;
  const double ds = 1.0 + 0.5 * (4.5 + ego.length);  // 1 m bumper gap to a 4.5 m car
  SceneCar leader = carAt("leader", ego, ds, d0, 0.0, 4.5, 1.8);
  leader.relativeLane = 0;
  cfg.planner.variant = Variant::kPredictThenPlan;  // the ego and the leader's keep-lane replica
  const PlannerScene ps = buildPlannerScene(ego, {leader}, frame, cfg, ego.road.s, d0);
  ASSERT_EQ(ps.scene.ego.follow.size(), 1u);
  RecedingHorizonSolver solver(cfg.planner.solver, 1, retryOptions(cfg.planner));
  const planner::SolveResult r = solver.solve(ps.scene, ps.key).result;
  ASSERT_EQ(r.status, planner::SolveStatus::Converged) << r.message;
  const auto g = planner::buildGame(ps.scene);
  const planner::Index xo = g.problem.dynamics.state_offset(1);
  for (size_t t = 0; t < r.xs.size(); ++t) {
    const auto& x = r.xs[t];
    EXPECT_GE(x(3), -1e-6) << "knot " << t << ": reverses";
    const double gap = x(xo + 1) - x(1) - 0.5 * (4.5 + ego.length);
    EXPECT_GE(gap, 1.0 - 0.5 - 1e-6) << "knot " << t;  // at most the first knot's 0.5 m
    if (static_cast<double>(t) * cfg.planner.knot_dt >= 0.5) {
      EXPECT_GE(gap, 1.0 - 1e-6) << "knot " << t;
    }
  }
}

// Gap between the hulls of two agents' circles (capsules along p_long: the segment between the
// end circles' centres, swept by the radius), agent blocks [p_lat, p_long, ...] of x.
double hullGap(const planner::Vector& x, planner::Index xa, const planner::AgentSpec& a,
               planner::Index xb, const planner::AgentSpec& b) {
  const auto [a_lo, a_hi] = std::minmax_element(a.circle_offsets.begin(), a.circle_offsets.end());
  const auto [b_lo, b_hi] = std::minmax_element(b.circle_offsets.begin(), b.circle_offsets.end());
  const double sa = x(xa + 1), sb = x(xb + 1);
  const double along =
      std::max({0.0, (sb + *b_lo) - (sa + *a_hi), (sa + *a_lo) - (sb + *b_hi)});  // 0: overlap
  return std::hypot(x(xa) - x(xb), along) - a.circle_radius - b.circle_radius;
}

// A truck alongside in the next lane, 3 m away sideways: its circles and the ego's overlap
// (radii 2.10 + 1.32 m) though the rectangles are 0.85 m apart. The game relaxes that overlap at
// the first knot and requires the full radii again from planner.collision_recovery_s (2 s, knot
// 11) on. Until 2026-12-18 the truck's radius was also shrunk to the present clearance, so the
// plan never had to recover it, and replan after replan the ego could close in by the 0.1 m the
// shrink left each time (onramp seed 4 merged into a passing car that way). Oracle: the hull
// gap with the truck's radius from a scene where it is far away, on the solved plan.
TEST_F(PlannerSceneTest, OverlappingCirclesAtTheStartRecoverTheirFullRadiiInTheRecoveryTime) {
  cfg.hypotheses.lane_change_prior = 0.001;
  const VehicleInfo ego = egoAt(d0 + 0.5, cfg);
  const SceneCar far = carAt("truck", ego, 60.0, d1, 24.0, 12.0, 2.5);
  const double full = buildPlannerScene(ego, {far}, frame, cfg, ego.road.s, d0)
                          .scene.others.at(0)
                          .spec.circle_radius;
  const SceneCar truck = carAt("truck", ego, 2.0, d1, 24.0, 12.0, 2.5);
  PlannerScene ps = buildPlannerScene(ego, {truck}, frame, cfg, ego.road.s, d0);
  planner::MultiHypothesisScene& sc = ps.scene;
  ASSERT_EQ(sc.others.at(0).agent, "truck:keep");
  EXPECT_EQ(sc.others[0].spec.circle_radius, full);
  sc.others.resize(1);  // the keep-lane replica, which the ego avoids (it is ahead)
  planner::AgentSpec truck_full = sc.others[0].spec;
  truck_full.circle_radius = full;
  const auto g = planner::buildGame(sc);
  const planner::Index xt = g.problem.dynamics.state_offset(1);
  ASSERT_LT(hullGap(g.problem.x0, 0, sc.ego, xt, truck_full), 0.0);  // overlapping now
  RecedingHorizonSolver solver(cfg.planner.solver, 1, retryOptions(cfg.planner));
  const planner::SolveResult r = solver.solve(sc, "truck:keep-;").result;
  ASSERT_EQ(r.status, planner::SolveStatus::Converged) << r.message;
  const auto k_full =
      static_cast<size_t>(1 + std::lround(cfg.planner.collision_recovery_s / sc.dt));  // knot 11
  for (size_t t = k_full; t < r.xs.size(); ++t)
    EXPECT_GE(hullGap(r.xs[t], 0, sc.ego, xt, truck_full), -1e-6) << "knot " << t;
}

// Ownership under planner.responsibility: traffic_rules. The car changing lanes yields: with a
// car in another lane (here passing from behind, like onramp seed 4 on 2026-12-18, where the
// ego merged into a car that owned the constraint and so was assumed to make room), the ego owns
// the constraint with its keep-lane replica. A car behind in the ego's own lane owns it (it
// must keep its distance); a car ahead in the ego's lane is its leader (following constraint).
TEST_F(PlannerSceneTest, TheEgoOwnsItsConstraintsWithCarsInOtherLanesAndAhead) {
  const VehicleInfo ego = egoAt(d0, cfg);
  auto owner = [&](const SceneCar& car, double target_d) {
    const PlannerScene ps = buildPlannerScene(ego, {car}, frame, cfg, ego.road.s, target_d);
    EXPECT_EQ(ps.scene.others.at(0).agent, "car:keep");
    const bool ego_avoids = std::find(ps.scene.ego.avoid.begin(), ps.scene.ego.avoid.end(),
                                      "car:keep") != ps.scene.ego.avoid.end();
    const bool follows = !ps.scene.ego.follow.empty();
    EXPECT_NE(ego_avoids || follows, ps.scene.others.at(0).avoids_ego);  // exactly one owner
    return follows ? "follow" : ego_avoids ? "ego" : "car";
  };
  SceneCar passing = carAt("car", ego, -3.0, d1, 27.7, 4.5, 1.8);  // relative lane +1
  EXPECT_STREQ(owner(passing, d1), "ego");
  EXPECT_STREQ(owner(passing, d0), "ego");
  SceneCar behind = carAt("car", ego, -8.0, d0, 27.7, 4.5, 1.8);
  behind.relativeLane = 0;
  EXPECT_STREQ(owner(behind, d0), "car");
  SceneCar leader = carAt("car", ego, 20.0, d0, 20.0, 4.5, 1.8);
  leader.relativeLane = 0;
  EXPECT_STREQ(owner(leader, d0), "follow");
  cfg.planner.responsibility = Responsibility::kReplicas;  // the paper's rule: the car's
  EXPECT_STREQ(owner(passing, d1), "car");
}

// A car on an edge off the ego's route (like a highway car while the ego is still on the
// on-ramp, onramp seed 9 on 2026-12-18): its keep-lane replica used the nearest lane of the
// ego's section, the ramp's lane 5 m away, and so was planned to swerve into the ego. It holds
// its lateral offset, has no lane-change replicas, and, behind the ego, owns its constraint.
TEST_F(PlannerSceneTest, ACarOffTheRouteKeepsItsLateralOffset) {
  const VehicleInfo ego = egoAt(d0, cfg);
  SceneCar car = carAt("car", ego, -16.0, d0 + 5.1, 24.4, 4.5, 1.8);
  car.info.edgeId = "hw_up";
  const PlannerScene ps = buildPlannerScene(ego, {car}, frame, cfg, ego.road.s, d0);
  ASSERT_EQ(ps.scene.others.size(), 1u);
  EXPECT_EQ(ps.scene.others[0].agent, "car:keep");
  EXPECT_EQ(ps.scene.others[0].spec.lane_center, d0 + 5.1);
  EXPECT_TRUE(ps.scene.others[0].avoids_ego);
  car.info.edgeId = "e";  // on the route: the nearest lane's centre and both lane changes
  const PlannerScene pr = buildPlannerScene(ego, {car}, frame, cfg, ego.road.s, d0);
  ASSERT_EQ(pr.scene.others.size(), 3u);
  EXPECT_EQ(pr.scene.others[0].spec.lane_center, frame.sections()[0].lanes[1].dCenter);
  EXPECT_FALSE(pr.scene.others[0].avoids_ego);
}

// hypotheses.braking_lookahead_s: the keep-lane replica of the ego's leader, when it brakes
// harder than 1 m/s^2, tracks the speed it reaches by braking that long at its present
// deceleration (not below 0); otherwise, for other cars, and with the default 0, the present
// speed.
TEST_F(PlannerSceneTest, ABrakingCarsKeepLaneReplicaTracksTheSpeedItBrakesTo) {
  const VehicleInfo ego = egoAt(d0, cfg);
  SceneCar car = carAt("car", ego, 30.0, d0, 22.0, 4.5, 1.8);
  car.relativeLane = 0;
  car.info.acceleration = -3.0;
  auto keep_target = [&](const ScenarioConfig& c) {
    const PlannerScene ps = buildPlannerScene(ego, {car}, frame, c, ego.road.s, d0);
    for (const auto& o : ps.scene.others)
      if (o.agent == "car:keep") return o.spec.speed_target;
    ADD_FAILURE() << "no keep-lane replica";
    return -1.0;
  };
  EXPECT_DOUBLE_EQ(keep_target(cfg), 22.0);  // default 0 s: the present speed
  ScenarioConfig c2 = cfg;
  c2.hypotheses.braking_lookahead_s = 2.0;
  EXPECT_DOUBLE_EQ(keep_target(c2), 16.0);
  c2.hypotheses.braking_lookahead_s = 10.0;
  EXPECT_DOUBLE_EQ(keep_target(c2), 0.0);  // not below a standstill
  car.info.acceleration = 1.5;
  EXPECT_DOUBLE_EQ(keep_target(c2), 22.0);  // accelerating: the present speed
  car.info.acceleration = -0.5;
  EXPECT_DOUBLE_EQ(keep_target(c2), 22.0);  // dawdling, not braking
  car.info.acceleration = -3.0;
  car.info.road.d = d1;  // beside the ego, in the next lane: not its leader
  car.relativeLane = 1;
  c2.hypotheses.braking_lookahead_s = 2.0;
  EXPECT_DOUBLE_EQ(keep_target(c2), 22.0);
}

// An on-ramp's acceleration lane (lane 0 of edge "a", ending at x = 600 m) beside a 2-lane road:
// a car in the middle lane gets no lane-change replica into it once the lane ends within the
// distance the car covers over the horizon (6 s at 25 m/s: 150 m); the left lane change then
// has the whole lane-change prior. Like onramp seed 4 (2026-12-19), where two such replicas
// had to reach the ramp lane's centre across the path of the ego merging out of it.
TEST_F(PlannerSceneTest, NoLaneChangeIntoALaneThatEndsWithinTheHorizon) {
  auto lane = [](const std::string& id, double y, double x0, double x1) {
    return LaneGeometry{id, 3.5, {{x0, y}, {x1, y}}};
  };
  const RoadFrame ramp = RoadFrame::fromEdges(
      {{"a", {lane("a_0", -8.75, 0, 600), lane("a_1", -5.25, 0, 600), lane("a_2", -1.75, 0, 600)}},
       {"b", {lane("b_0", -5.25, 600, 2000), lane("b_1", -1.75, 600, 2000)}}});
  ASSERT_EQ(ramp.sections()[0].lanes.size(), 3u);
  const double r0 = ramp.sections()[0].lanes[0].dCenter, r1 = ramp.sections()[0].lanes[1].dCenter;
  auto kinds = [&](double s_car) {
    VehicleInfo ego = egoAt(r0, cfg);
    ego.road.s = s_car + 20.0;
    SceneCar car = carAt("car", ego, -20.0, r1, 25.0, 4.5, 1.8);
    car.info.edgeId = "a";
    const PlannerScene ps = buildPlannerScene(ego, {car}, ramp, cfg, ego.road.s, r1);
    std::vector<std::string> out;
    for (const auto& h : ps.agents) out.push_back(toString(h.kind) + ("@" + std::to_string(h.p)));
    return out;
  };
  const double prior = cfg.hypotheses.lane_change_prior;
  // 450 + 150 = 600: the lane ends within reach; at 200 m it does not.
  const std::vector<std::string> near_end = kinds(460.0);
  ASSERT_EQ(near_end.size(), 2u);
  EXPECT_EQ(near_end[0], "keep@" + std::to_string(1.0 - prior));
  EXPECT_EQ(near_end[1], "left@" + std::to_string(prior));
  const std::vector<std::string> early = kinds(200.0);
  ASSERT_EQ(early.size(), 3u);
  EXPECT_EQ(early[1], "right@" + std::to_string(prior / 2));
  EXPECT_EQ(early[2], "left@" + std::to_string(prior / 2));
}

// hypotheses.speed_hypotheses: keep-lane splits into the car's present speed, its desired speed
// (lane limit x speed factor) and its leader's speed, each the present speed when unknown; the
// agent names and steps.csv carry the kinds' fixed text.
TEST_F(PlannerSceneTest, SpeedHypothesesSplitKeepLaneIntoCurrentLimitAndLeaderSpeeds) {
  const VehicleInfo ego = egoAt(d0, cfg);
  SceneCar car = carAt("car", ego, 30.0, d0, 22.0, 4.5, 1.8);
  car.info.desiredSpeed = 30.5;
  car.info.leaderSpeed = 18.0;
  ScenarioConfig c2 = cfg;
  c2.hypotheses.speed_hypotheses = true;
  using K = HypothesisKind;
  using Speeds = std::vector<std::pair<HypothesisKind, double>>;
  EXPECT_EQ(keepLaneSpeeds(car.info, false, c2),
            (Speeds{{K::KeepAtCurrent, 22.0}, {K::KeepAtLimit, 30.5}, {K::KeepAtLeader, 18.0}}));
  car.info.desiredSpeed = 0.0;                                      // unknown
  car.info.leaderSpeed = std::numeric_limits<double>::quiet_NaN();  // no leader
  EXPECT_EQ(keepLaneSpeeds(car.info, false, c2),
            (Speeds{{K::KeepAtCurrent, 22.0}, {K::KeepAtLimit, 22.0}, {K::KeepAtLeader, 22.0}}));
  EXPECT_EQ(keepLaneSpeeds(car.info, false, cfg), (Speeds{{K::Keep, 22.0}}));
  EXPECT_STREQ(toString(K::Keep), "keep");
  EXPECT_STREQ(toString(K::KeepAtCurrent), "keep@current");
  EXPECT_STREQ(toString(K::KeepAtLimit), "keep@limit");
  EXPECT_STREQ(toString(K::KeepAtLeader), "keep@leader");
  EXPECT_STREQ(toString(K::Left), "left");
  EXPECT_STREQ(toString(K::Right), "right");
  EXPECT_STREQ(toString(K::Cv), "cv");
}

}  // namespace
}  // namespace mhgame::sim
