// Road frame built from SUMO's lanes on the curved test network and the on-ramp (real SUMO).
#include <gtest/gtest.h>
#include <libsumo/libsumo.h>

#include <algorithm>
#include <cmath>

#include "sim/road_frame_sumo.hpp"
#include "sim/scene.hpp"
#include "sim/sumo_session.hpp"

namespace mhgame::sim {
namespace {

SumoOptions options(const std::string& name, int seed) {
  SumoOptions o;
  const std::string dir = std::string(MHGAME_SOURCE_DIR) + "/networks/" + name + "/";
  o.netFile = dir + name + ".net.xml";
  o.routeFiles = {dir + name + ".rou.xml"};
  o.seed = seed;
  return o;
}

TEST(RoadFrameSumo, CurvedNetworkLanesAndRoundTrip) {
  SumoSession sim(options("curved", 1));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  ASSERT_EQ(f.sections().size(), 4u);
  // Straight 200 m (less the junction cut), two quarter circles of radius 250 along the middle
  // lane; lane 0 is the reference, 3.5 m to the right of the centre line, so its arcs have radius
  // 253.5 (left turn) and 246.5 (right turn).
  const double expected = 2 * 199.86 + 0.5 * kPi * 253.5 + 0.5 * kPi * 246.5;
  EXPECT_NEAR(f.reference().length(), expected, 1.0);
  EXPECT_NEAR(f.sections()[1].lanes[0].lengthFactor, 253.5 / 250.0,
              1e-3);  // outer lane of the left arc
  EXPECT_NEAR(f.sections()[1].lanes[2].lengthFactor, 246.5 / 250.0, 1e-3);
  EXPECT_NEAR(f.sections()[2].lanes[0].lengthFactor, 246.5 / 250.0,
              1e-3);  // inner of the right arc
  EXPECT_NEAR(f.sections()[0].lanes[0].lengthFactor, 1.0, 1e-9);
  for (const RoadSection& sec : f.sections()) {
    ASSERT_EQ(sec.lanes.size(), 3u) << sec.edgeId;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(sec.lanes[i].dCenter, 3.5 * i, 0.02) << sec.edgeId;
    EXPECT_DOUBLE_EQ(sec.lanes[0].width, 3.5);
  }
  // Every lane shape point of every route lane, and points between lanes: world -> road -> world.
  double worst = 0.0;
  int n = 0;
  for (const RoadSection& sec : f.sections()) {
    for (const RoadLane& lane : sec.lanes) {
      for (const libsumo::TraCIPosition& p : libsumo::Lane::getShape(lane.id).value) {
        for (double off : {-1.75, 0.0, 0.9}) {
          // Shift sideways in world coordinates using the reference normal at the point.
          const auto pr = f.reference().toRoad({p.x, p.y});
          const Vec2 q = Vec2{p.x, p.y} + off * f.reference().normal(pr.s);
          const RoadState r = f.toRoad({q.x, q.y, 0.3, 20.0});
          const WorldState w = f.toWorld(r);
          worst = std::max(worst, norm(Vec2{w.x, w.y} - q));
          EXPECT_NEAR(wrapAngle(w.heading - 0.3), 0.0, 1e-6);
          EXPECT_NEAR(w.speed, 20.0, 1e-6);
          ++n;
        }
        // The lane's own shape point lies at its lane centre.
        EXPECT_NEAR(f.reference().toRoad({p.x, p.y}).d, lane.dCenter, 0.02) << lane.id;
      }
    }
  }
  EXPECT_GT(n, 500);
  EXPECT_LT(worst, 0.01);
  std::printf("[ measure  ] curved: %d points, worst world->road->world error %.3g m\n", n, worst);
}

TEST(RoadFrameSumo, CurvedNetworkVehiclesAreOnTheirLanes) {
  SumoSession sim(options("curved", 2));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(40.0);
  int checked = 0;
  for (const std::string& id : sim.vehicleIds()) {
    const VehicleInfo v = readVehicle(id, f);
    // Round trip of the full state (readVehicle's v_d is SUMO's lateral speed on a frame lane,
    // not the heading's: the round trip is the frame's own).
    const WorldState w = f.toWorld(f.toRoad(v.world));
    EXPECT_LT(std::hypot(w.x - v.world.x, w.y - v.world.y), 0.01) << id;
    if (v.world.speed > 1.0) {
      EXPECT_NEAR(wrapAngle(w.heading - v.world.heading), 0.0, 1e-6) << id;
    }
    if (v.laneId.empty() || v.laneId[0] == ':') continue;
    const int sec = f.sectionIndex(v.edgeId);
    ASSERT_GE(sec, 0) << v.edgeId;
    const RoadLane& lane =
        f.sections()[static_cast<std::size_t>(sec)].lanes.at(static_cast<std::size_t>(v.laneIndex));
    // SUMO drives on the lane centre (no sublane model); our d must say so, also on the arcs.
    // The centre of a 4.5 m car lies on the chord of its lane, hence the 5 cm.
    EXPECT_NEAR(v.road.d, lane.dCenter, 0.05) << id << " on " << v.laneId;
    EXPECT_NEAR(v.relativeHeading, 0.0, 0.02) << id;
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

TEST(RoadFrameSumo, VehiclesSitOnTheirLaneCentresOnEveryNetwork) {
  // Along each network's ego_route, every vehicle on a route edge (not in a junction) must have
  // d at the centre of its SUMO lane, and world -> road -> world must be exact.
  for (const std::string name : {"highway3", "onramp", "lanedrop", "curved"}) {
    SumoSession sim(options(name, 11));
    const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
    sim.stepUntil(60.0);
    int checked = 0;
    for (const std::string& id : sim.vehicleIds()) {
      const VehicleInfo v = readVehicle(id, f);
      const WorldState w = f.toWorld(v.road);
      EXPECT_LT(std::hypot(w.x - v.world.x, w.y - v.world.y), 0.01) << name << " " << id;
      const int sec = f.sectionIndex(v.edgeId);
      if (sec < 0) continue;  // junction or an edge off the ego's route
      const RoadLane& lane = f.sections()[static_cast<std::size_t>(sec)].lanes.at(
          static_cast<std::size_t>(v.laneIndex));
      EXPECT_NEAR(v.road.d, lane.dCenter, 0.05) << name << " " << id << " on " << v.laneId;
      ++checked;
    }
    EXPECT_GT(checked, 5) << name;
  }
}

TEST(RoadFrameSumo, MoveToXYOnTheArcLandsWhereCommanded) {
  SumoSession sim(options("curved", 3));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  sim.addVehicle("ego", "ego_route", "ego", "0", "base", "0");
  sim.waitForInsertion("ego", 10.0);
  libsumo::Vehicle::setSpeedMode("ego", 0);
  libsumo::Vehicle::setLaneChangeMode("ego", 0);
  const double length = libsumo::Vehicle::getLength("ego");
  // Drive along the middle of arc_left on lane 1 (d = 3.5), then drift to lane 2 (d = 7).
  const int sec = f.sectionIndex("arc_left");
  const double s0 = f.sections()[static_cast<std::size_t>(sec)].sBegin + 50.0;
  double worst = 0.0;
  for (int k = 0; k < 60; ++k) {
    const double s = s0 + 2.0 * k;
    const double d = k < 30 ? 3.5 : 3.5 + 3.5 * std::min(1.0, (k - 30) / 20.0);
    const double vd = (k >= 30 && k < 50) ? 3.5 / 20.0 / 0.1 : 0.0;
    const WorldState w = f.toWorld({s, d, 20.0, vd});
    const SumoPose sp = toSumoPose({w.x, w.y, w.heading}, length);
    libsumo::Vehicle::moveToXY("ego", "", -1, sp.x, sp.y, sp.angleDeg, 2);
    sim.step();
    const VehicleInfo v = readVehicle("ego", f);
    worst = std::max(worst, std::hypot(v.world.x - w.x, v.world.y - w.y));
    EXPECT_NEAR(v.road.s, s, 0.01);
    EXPECT_NEAR(v.road.d, d, 0.01);
    // Speed: SUMO reports it in lane-length units (its arc lanes all have the edge's length);
    // readVehicle converts with the lane's lengthFactor (1.4 % on the inner and outer lanes here).
    // Checked where the ego has driven on one lane for a step (the reading is per step).
    if ((k > 1 && k < 30) || k > 51) {
      EXPECT_NEAR(v.world.speed, w.speed, 0.002 * w.speed)
          << "step " << k << " sumo " << v.sumoSpeed;
      EXPECT_NEAR(v.road.vs, 20.0, 0.04) << "step " << k;
    }
    if (k == 10) {
      EXPECT_EQ(v.laneIndex, 1);
    }
    if (k == 59) {
      EXPECT_EQ(v.laneIndex, 2);
    }
  }
  EXPECT_LT(worst, 0.01);
}

TEST(RoadFrameSumo, OnRampRouteIsContinuous) {
  SumoSession sim(options("onramp", 1));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  ASSERT_EQ(f.sections().size(), 3u);
  const RoadSection& merge = f.sections()[1];
  const RoadSection& down = f.sections()[2];
  EXPECT_EQ(merge.edgeId, "merge");
  // d = 0 is hw_down lane 0 and its continuation, merge lane 1; the acceleration lane is at -3.5.
  EXPECT_NEAR(down.lanes[0].dCenter, 0.0, 1e-6);
  EXPECT_NEAR(merge.lanes[1].dCenter, 0.0, 1e-6);
  EXPECT_NEAR(merge.lanes[0].dCenter, -3.5, 1e-3);
  // The ramp lane ends next to the acceleration lane.
  const auto end = libsumo::Lane::getShape("ramp_0").value.back();
  EXPECT_NEAR(f.reference().toRoad({end.x, end.y}).d, -3.5, 0.1);
  // Consecutive reference points are never far apart sideways: no jump anywhere.
  const auto& pts = f.reference().points();
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double h = f.reference().heading(f.reference().vertexS(i) - 1e-6);
    const Vec2 seg = pts[i] - pts[i - 1];
    EXPECT_LT(std::abs(cross(unitFromHeading(h), seg)), 0.35 * norm(seg) + 1e-9) << i;
  }
}

TEST(RoadFrameSumo, SceneOnTheHighway) {
  SumoSession sim(options("highway3", 9));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(5.0);
  sim.addVehicle("ego", "ego_route", "ego", "1", "base", "0");
  sim.waitForInsertion("ego", 60.0);
  sim.stepUntil(sim.time() + 10.0);  // SUMO drives the ego for a while
  SceneSelection cfg;
  cfg.rangeAhead = 150.0;
  cfg.rangeBehind = 80.0;
  const Scene sc = extractScene("ego", f, cfg);
  EXPECT_EQ(sc.ego.id, "ego");
  EXPECT_NEAR(sc.egoLaneCenterD, 3.5 * sc.ego.laneIndex, 1e-6);
  // Brute force with SUMO's own lane indices (independent of the d-based relative lane).
  std::vector<std::pair<double, std::string>> expected;
  for (const std::string& id : sim.vehicleIds()) {
    if (id == "ego") continue;
    const VehicleInfo v = readVehicle(id, f);
    const double ds = v.road.s - sc.ego.road.s;
    if (std::abs(v.laneIndex - sc.ego.laneIndex) <= 1 && ds <= 150.0 && ds >= -80.0) {
      expected.push_back({std::abs(ds), id});
    }
  }
  std::sort(expected.begin(), expected.end());
  ASSERT_GE(expected.size(), 2u) << "too few cars around the ego for a meaningful check";
  ASSERT_EQ(sc.cars.size(), std::min<std::size_t>(3, expected.size()));
  for (std::size_t i = 0; i < sc.cars.size(); ++i) {
    EXPECT_EQ(sc.cars[i].info.id, expected[i].second);
    EXPECT_EQ(sc.cars[i].relativeLane, sc.cars[i].info.laneIndex - sc.ego.laneIndex);
  }
}

TEST(RoadFrameSumo, OnRampSceneSeesTheHighwayAsTheAdjacentLane) {
  // The ego is commanded along the end of the ramp and the acceleration lane (d = -3.5); highway
  // cars beside it must come out one lane to its left, whatever edge they are on (hw_up, merge,
  // hw_down), and cars on the merge edge at their lane index.
  SumoSession sim(options("onramp", 4));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(60.0);
  sim.addVehicle("ego", "ego_route", "ego", "0", "base", "max");
  sim.waitForInsertion("ego", 30.0);
  sim.takeControl("ego");
  const double length = libsumo::Vehicle::getLength("ego");
  const RoadSection& merge = f.sections()[1];
  SceneSelection cfg;
  cfg.maxCars = 10;
  cfg.rangeAhead = 60.0;
  cfg.rangeBehind = 60.0;
  int leftNeighbours = 0, onMerge = 0, steps = 0;
  for (double s = merge.sBegin - 40.0; s < merge.sEnd - 10.0; s += 2.5) {
    const WorldState w = f.toWorld({s, -3.5, 25.0, 0.0});
    sim.moveTo("ego", {w.x, w.y, w.heading}, length, 25.0);
    sim.step();
    ++steps;
    const Scene sc = extractScene("ego", f, cfg);
    ASSERT_TRUE(sc.ego.laneId == "ramp_0" || sc.ego.laneId == "merge_0" ||
                sc.ego.laneId.rfind(":or_merge_start", 0) == 0)
        << sc.ego.laneId;
    EXPECT_NEAR(sc.ego.road.d, -3.5, 0.01);
    EXPECT_NEAR(sc.egoLaneCenterD, -3.5, 0.15);
    for (const SceneCar& c : sc.cars) {
      if (c.info.laneId == "merge_1" || c.info.laneId == "hw_up_0" ||
          c.info.laneId == "hw_down_0") {
        EXPECT_EQ(c.relativeLane, 1) << c.info.id << " on " << c.info.laneId << " ds " << c.ds;
        ++leftNeighbours;
      }
      if (c.info.edgeId == "merge") {
        EXPECT_EQ(c.relativeLane, c.info.laneIndex) << c.info.id;
        ++onMerge;
      }
    }
  }
  std::printf(
      "[ measure  ] onramp: %d steps, %d left-neighbour observations, %d on the merge edge\n",
      steps, leftNeighbours, onMerge);
  EXPECT_GT(leftNeighbours, 20);
  EXPECT_GT(onMerge, 10);
}

TEST(RoadFrameSumo, LeaderGapAgreesWithTheRoadFrame) {
  // On the straight highway exactly. On the curved network the gap from getLeader is metres
  // along the follower's lane while the road-frame gap is arc length of the reference (lane 0):
  // they differ by the ratio of the radii, up to 253.5 / 246.5 = 1.028 for lane 2 of the left arc.
  for (const auto& [name, relTol] :
       {std::pair{std::string("highway3"), 0.0}, std::pair{std::string("curved"), 0.035}}) {
    SumoSession sim(options(name, 10));
    const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
    sim.stepUntil(name == "curved" ? 50.0 : 10.0);
    int withLeader = 0;
    for (const std::string& id : sim.vehicleIds()) {
      VehicleInfo v = readVehicle(id, f);
      readLeader(v, 300.0);
      if (v.leaderId.empty()) continue;
      const VehicleInfo l = readVehicle(v.leaderId, f);
      if (l.laneId != v.laneId) continue;  // across a junction
      ++withLeader;
      const double gapS = l.road.s - v.road.s - 0.5 * (l.length + v.length);
      EXPECT_NEAR(v.leaderGap, gapS, 0.01 + relTol * gapS) << name << " " << id << " " << v.laneId;
      EXPECT_DOUBLE_EQ(v.leaderSpeed, l.world.speed);
    }
    EXPECT_GE(withLeader, name == "curved" ? 3 : 10) << name;
  }
}

// A road-frame speed is a world speed: along the on-ramp route (the ramp's polyline kinks by
// about 6 degrees twice), a point moving along s at a lane centre moves as fast in the world
// (finite differences of toWorld, within 2 %). The normals used to turn within 2 m of a kink: at
// the ramp lane's d = -3.4 the ego's world speed then dipped by 9 % for 0.2 s at each kink, and
// SUMO reported an emergency braking of 14 m/s^2 it did not make.
TEST(RoadFrameSumo, RoadSpeedIsWorldSpeedAtLaneCentresThroughKinks) {
  SumoSession sim(options("onramp", 1));
  const RoadFrame f = roadFrameFromSumo(routeEdges("ego_route"));
  const ReferenceLine& ref = f.reference();
  const double ramp_d = f.sections()[0].lanes[0].dCenter;
  ASSERT_LT(ramp_d, -3.0);
  const double h = 0.05;
  for (const double d : {ramp_d, -3.5, 0.0, 3.5}) {
    double worst = 0.0, at = 0.0;
    for (double s = 1.0; s + h < ref.length() - 1.0; s += 0.25) {
      const double scale = norm(ref.toWorld(s + h, d) - ref.toWorld(s, d)) / h;
      if (std::abs(scale - 1.0) > worst) {
        worst = std::abs(scale - 1.0);
        at = s;
      }
    }
    EXPECT_LT(worst, 0.02) << "d = " << d << ": world / road speed off by " << worst
                           << " at s = " << at;
  }
}

}  // namespace
}  // namespace mhgame::sim
