// The planner scene built from the extracted SUMO scene (sim/hypotheses.hpp): who owns which
// constraint with the ego, checked on solved plans with the exact rectangle test.
#include "sim/hypotheses.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "planner/solver.hpp"
#include "sim/collision.hpp"
#include "sim/receding_solver.hpp"

namespace mhgame::sim {
namespace {

// A straight 3-lane edge, lanes 3.5 m apart (lane 0 rightmost), 2 km long.
RoadFrame threeLanes() {
  auto lane = [](const std::string& id, double y) {
    return LaneGeometry{id, 3.5, {{0, y}, {2000, y}}};
  };
  return RoadFrame::fromEdges(
      {{"e", {lane("e_0", -8.75), lane("e_1", -5.25), lane("e_2", -1.75)}}});
}

SceneCar carAt(const std::string& id, const VehicleInfo& ego, double ds, double d, double vs,
               double length, double width) {
  SceneCar c;
  c.info.id = id;
  c.info.road = {ego.road.s + ds, d, vs, 0.0};
  c.info.length = length;
  c.info.width = width;
  c.info.speedFactor = 1.0;
  c.info.desiredSpeed = vs;
  c.ds = ds;
  c.gap = std::abs(ds) - 0.5 * (length + ego.length);
  c.relativeLane = 1;
  return c;
}

// Like onramp seed 23 (2026-12-18): the ego in the right lane wants the middle lane, where a
// 12 m x 2.5 m truck drives beside it (its centre 3.65 m ahead, bumper gap -4.6 m). The truck
// was taken as the ego's leader there and got a following constraint instead of circles: the
// ego's plan then moved sideways into the truck's side. Now it keeps circles (the ego owns
// them, the truck being ahead), and the solved plan keeps the rectangles apart at every knot
// (the same plan under the following constraint alone overlapped the truck at knots 11-16).
// A truck 10 m ahead of the ego's front is its leader, with the following constraint.
TEST(PlannerScene, ACarAlongsideInTheTargetLaneIsAvoidedNotFollowed) {
  const RoadFrame frame = threeLanes();
  const double d0 = frame.sections()[0].lanes[0].dCenter;
  const double d1 = frame.sections()[0].lanes[1].dCenter;
  ScenarioConfig cfg;
  VehicleInfo ego;
  ego.id = "ego";
  ego.road = {500.0, d0, 24.0, 0.0};
  ego.length = cfg.ego.length;
  ego.width = cfg.ego.width;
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
  RecedingHorizonSolver solver(toSolverOptions(cfg.planner.solver), 1, retryOptions(cfg.planner));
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

}  // namespace
}  // namespace mhgame::sim
