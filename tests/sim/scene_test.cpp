// Scene selection on plain structs (no SUMO).
#include "sim/scene.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace mhgame::sim {
namespace {

VehicleInfo car(const std::string& id, double s, double d, double length = 4.5) {
  VehicleInfo v;
  v.id = id;
  v.road.s = s;
  v.road.d = d;
  v.length = length;
  return v;
}

std::vector<std::string> ids(const std::vector<SceneCar>& cs) {
  std::vector<std::string> out;
  for (const SceneCar& c : cs) out.push_back(c.info.id);
  return out;
}

TEST(Scene, RelativeLane) {
  EXPECT_EQ(relativeLane(0.2, 0.0, 3.5), 0);
  EXPECT_EQ(relativeLane(3.4, 0.0, 3.5), 1);
  EXPECT_EQ(relativeLane(-3.6, 0.0, 3.5), -1);
  EXPECT_EQ(relativeLane(7.0, 0.0, 3.5), 2);
  EXPECT_EQ(relativeLane(5.0, 3.5, 3.5), 0);
}

TEST(Scene, SelectsNearestWithinRangeAndAdjacentLanes) {
  const VehicleInfo ego = car("ego", 100.0, 0.1);
  const std::vector<VehicleInfo> others = {
      car("ahead_same", 120.0, 0.0),    // ds +20
      car("behind_left", 90.0, 3.5),    // ds -10
      car("ahead_right", 105.0, -3.4),  // ds +5
      car("two_left", 102.0, 7.0),      // two lanes away: excluded
      car("far_ahead", 250.0, 0.0),     // beyond 100 m: excluded
      car("far_behind", 40.0, 0.0),     // beyond 50 m behind: excluded
      car("ego", 100.0, 0.1),           // the ego itself: skipped
      car("edge_ahead", 200.0, 0.0),    // exactly at the range: included
  };
  SceneSelection cfg;  // 100 ahead, 50 behind, K = 3, +-1 lane
  auto sel = selectCars(ego, others, 0.0, 3.5, cfg);
  EXPECT_EQ(ids(sel), (std::vector<std::string>{"ahead_right", "behind_left", "ahead_same"}));
  EXPECT_EQ(sel[0].relativeLane, -1);
  EXPECT_EQ(sel[1].relativeLane, 1);
  EXPECT_EQ(sel[2].relativeLane, 0);
  EXPECT_DOUBLE_EQ(sel[1].ds, -10.0);
  EXPECT_DOUBLE_EQ(sel[2].gap, 20.0 - 4.5);
  EXPECT_DOUBLE_EQ(sel[0].gap, 5.0 - 4.5);

  cfg.maxCars = 10;
  sel = selectCars(ego, others, 0.0, 3.5, cfg);
  EXPECT_EQ(ids(sel),
            (std::vector<std::string>{"ahead_right", "behind_left", "ahead_same", "edge_ahead"}));
  cfg.maxLaneOffset = 2;
  sel = selectCars(ego, others, 0.0, 3.5, cfg);
  EXPECT_EQ(ids(sel).at(0), "two_left");
  cfg = SceneSelection{};
  cfg.maxCars = 0;
  EXPECT_TRUE(selectCars(ego, others, 0.0, 3.5, cfg).empty());
}

// Oracle: the rule by hand. Three cars nearer beside the ego (all within 10 m) and one
// stopped 50 m ahead in its lane: K = 3 keeps the car ahead in place of the farthest beside;
// a car behind in the ego's lane gets no such place.
TEST(Scene, TheCarAheadInTheEgosLaneIsAlwaysSelected) {
  const VehicleInfo ego = car("ego", 100.0, 0.0);
  const std::vector<VehicleInfo> others = {
      car("left_a", 104.0, 3.5), car("left_b", 92.0, 3.5), car("right_c", 109.0, -3.5),
      car("stopped_ahead", 150.0, 0.0), car("behind_same", 70.0, 0.0)};
  SceneSelection cfg;  // K = 3
  EXPECT_EQ(ids(selectCars(ego, others, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"left_a", "left_b", "stopped_ahead"}));
  cfg.maxCars = 1;
  EXPECT_EQ(ids(selectCars(ego, others, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"stopped_ahead"}));
  const std::vector<VehicleInfo> no_leader = {car("left_a", 104.0, 3.5), car("left_b", 92.0, 3.5),
                                              car("right_c", 109.0, -3.5),
                                              car("behind_same", 70.0, 0.0)};
  cfg.maxCars = 3;
  EXPECT_EQ(ids(selectCars(ego, no_leader, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"left_a", "left_b", "right_c"}));
}

// Oracle: the rule by hand. The ego moves to the left lane (targetLane +1): the car behind in
// that lane, 30 m back, is kept with the leader in place of the farther car beside; with room
// for two only the leader and it. A car behind in the right lane gets no such place, and
// without a lane change the nearest are kept as before.
TEST(Scene, TheCarBehindInTheTargetLaneIsKeptInALaneChange) {
  const VehicleInfo ego = car("ego", 100.0, 0.0);
  const std::vector<VehicleInfo> others = {
      car("left_a", 104.0, 3.5), car("right_b", 92.0, -3.5),    car("right_c", 109.0, -3.5),
      car("ahead", 130.0, 0.0),  car("left_behind", 70.0, 3.5), car("right_behind", 75.0, -3.5)};
  SceneSelection cfg;  // K = 3
  EXPECT_EQ(ids(selectCars(ego, others, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"left_a", "right_b", "ahead"}));
  cfg.targetLane = +1;
  EXPECT_EQ(ids(selectCars(ego, others, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"left_a", "ahead", "left_behind"}));
  cfg.maxCars = 2;
  EXPECT_EQ(ids(selectCars(ego, others, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"ahead", "left_behind"}));
  cfg.maxCars = 3;
  cfg.targetLane = -1;  // the right lane's nearest car behind (right_b) is among the nearest
  EXPECT_EQ(ids(selectCars(ego, others, 0.0, 3.5, cfg)),
            (std::vector<std::string>{"left_a", "right_b", "ahead"}));
}

TEST(Scene, TiesAreOrderedById) {
  const VehicleInfo ego = car("ego", 0.0, 0.0);
  SceneSelection cfg;
  cfg.maxCars = 2;
  auto sel = selectCars(ego, {car("b", 10.0, 3.5), car("c", -10.0, 0.0), car("a", 10.0, -3.5)}, 0.0,
                        3.5, cfg);
  EXPECT_EQ(ids(sel), (std::vector<std::string>{"a", "b"}));
}

// The braking fallback's neighbours: bodies in the lane band now or within the window at their
// lateral speed. Ego lane centre 0, width 3.5 (band -1.75..1.75), cars 1.8 m wide.
TEST(Scene, CorridorGapsIncludeCarsMovingIntoTheLane) {
  const VehicleInfo ego = car("ego", 100.0, 0.0);
  VehicleInfo cutting = car("cutting", 120.0, -3.5);  // right lane, moving left at 0.8 m/s
  cutting.road.vd = 0.8;
  cutting.road.vs = 20.0;
  // Its left side reaches -3.5 + 0.9 + 0.8 t > -1.75 after t = 1.06 s.
  EXPECT_EQ(corridorGaps(ego, {cutting}, 0.0, 3.5, 1.0).leaderId, "");
  const LaneGaps l = corridorGaps(ego, {cutting}, 0.0, 3.5, 1.2);
  EXPECT_EQ(l.leaderId, "cutting");
  EXPECT_DOUBLE_EQ(l.gapAhead, 20.0 - 4.5);
  EXPECT_DOUBLE_EQ(l.leaderSpeed, 20.0);
  cutting.road.vd = -0.8;  // moving away
  EXPECT_EQ(corridorGaps(ego, {cutting}, 0.0, 3.5, 3.0).leaderId, "");
  // A car straddling the line counts, one centred in the next lane does not, a nearer one in
  // the lane wins; behind the ego's centre: the follower.
  std::vector<VehicleInfo> cars = {car("straddling", 140.0, 2.5), car("left", 110.0, 3.5),
                                   car("behind", 95.0, 0.0), car("left_behind", 90.0, -3.5)};
  cars[2].road.vs = 31.0;
  cars[2].acceleration = -5.5;
  LaneGaps g = corridorGaps(ego, cars, 0.0, 3.5, 0.0);
  EXPECT_EQ(g.leaderId, "straddling");
  EXPECT_EQ(g.followerId, "behind");
  EXPECT_DOUBLE_EQ(g.gapBehind, 5.0 - 4.5);
  EXPECT_DOUBLE_EQ(g.followerSpeed, 31.0);
  EXPECT_DOUBLE_EQ(g.followerAccel, -5.5);
  cars.push_back(car("in_lane", 130.0, 0.4));
  EXPECT_EQ(corridorGaps(ego, cars, 0.0, 3.5, 0.0).leaderId, "in_lane");
  g = corridorGaps(ego, {car("left", 110.0, 3.5)}, 0.0, 3.5, 0.0);
  EXPECT_EQ(g.gapAhead, std::numeric_limits<double>::infinity());
  EXPECT_EQ(g.gapBehind, std::numeric_limits<double>::infinity());
}

TEST(Scene, TruckLengthEntersTheGap) {
  const VehicleInfo ego = car("ego", 0.0, 0.0);
  auto sel = selectCars(ego, {car("truck", 20.0, 0.0, 12.0)}, 0.0, 3.5, SceneSelection{});
  ASSERT_EQ(sel.size(), 1u);
  EXPECT_DOUBLE_EQ(sel[0].gap, 20.0 - 0.5 * (12.0 + 4.5));
}

TEST(Scene, LaneGapsUseAllVehiclesInTheEgoLane) {
  VehicleInfo ego = car("ego", 100.0, 0.0);
  std::vector<VehicleInfo> others = {car("far_ahead", 160.0, 0.2), car("near_ahead", 130.0, -0.3),
                                     car("left_ahead", 105.0, 3.5), car("behind", 80.0, 0.0),
                                     car("far_behind", 20.0, 0.0)};
  others[1].road.vs = 22.0;
  others[3].road.vs = 27.0;
  const LaneGaps g = laneGaps(ego, others, 0.0, 3.5);
  EXPECT_EQ(g.leaderId, "near_ahead");
  EXPECT_DOUBLE_EQ(g.gapAhead, 30.0 - 4.5);
  EXPECT_DOUBLE_EQ(g.leaderSpeed, 22.0);
  EXPECT_EQ(g.followerId, "behind");
  EXPECT_DOUBLE_EQ(g.gapBehind, 20.0 - 4.5);
  EXPECT_DOUBLE_EQ(g.followerSpeed, 27.0);
  const LaneGaps none = laneGaps(ego, {car("left", 110.0, 3.5)}, 0.0, 3.5);
  EXPECT_TRUE(none.leaderId.empty());
  EXPECT_EQ(none.gapAhead, std::numeric_limits<double>::infinity());
}

TEST(Scene, RoadLaneNumber) {
  EXPECT_EQ(roadLaneNumber(0.3, 3.5), 0);
  EXPECT_EQ(roadLaneNumber(3.2, 3.5), 1);
  EXPECT_EQ(roadLaneNumber(-3.5, 3.5), -1);
  EXPECT_EQ(roadLaneNumber(1.76, 3.5), 1);
}

TEST(Scene, OverlappingVehiclesFromWorldPoses) {
  VehicleInfo ego = car("ego", 0, 0);
  ego.world = {100.0, 50.0, 0.5, 20.0};
  auto at = [](const std::string& id, double x, double y, double h) {
    VehicleInfo v = car(id, 0, 0);
    v.world = {x, y, h, 20.0};
    return v;
  };
  const Vec2 f = unitFromHeading(0.5), l = leftNormal(f);
  const Vec2 side = Vec2{100.0, 50.0} + 1.6 * l;      // 0.2 m lateral overlap
  const Vec2 sideFree = Vec2{100.0, 50.0} + 2.0 * l;  // 0.2 m apart
  const Vec2 behind = Vec2{100.0, 50.0} - 4.4 * f;    // 0.1 m longitudinal overlap
  const std::vector<VehicleInfo> others = {
      at("side", side.x, side.y, 0.5), at("side_free", sideFree.x, sideFree.y, 0.5),
      at("behind", behind.x, behind.y, 0.5), at("far", 300.0, 50.0, 0.5), ego};
  EXPECT_EQ(overlappingVehicles(ego, others), (std::vector<std::string>{"side", "behind"}));
}

}  // namespace
}  // namespace mhgame::sim
