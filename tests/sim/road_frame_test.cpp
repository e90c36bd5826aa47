// Road-frame geometry without SUMO: analytic straight lines and sampled arcs, route building.
#include "sim/road_frame.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "sim/geometry.hpp"
#include "sim/hypotheses.hpp"

namespace mhgame::sim {
namespace {

std::vector<Vec2> arc(Vec2 centre, double r, double a0, double a1, int n) {
  std::vector<Vec2> p;
  for (int i = 0; i <= n; ++i) {
    const double a = a0 + (a1 - a0) * i / n;
    p.push_back({centre.x + r * std::cos(a), centre.y + r * std::sin(a)});
  }
  return p;
}

double distanceToPolyline(Vec2 p, const std::vector<Vec2>& pts) {
  double best = 1e300;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const Vec2 ab = pts[i] - pts[i - 1];
    const double t = std::clamp(dot(p - pts[i - 1], ab) / dot(ab, ab), 0.0, 1.0);
    best = std::min(best, norm(p - (pts[i - 1] + t * ab)));
  }
  return best;
}

TEST(ReferenceLine, StraightLineIsCartesianWithLeftPositive) {
  ReferenceLine ref({{10, 5}, {110, 5}});
  EXPECT_DOUBLE_EQ(ref.length(), 100.0);
  const auto pr = ref.toRoad({30, 7});
  EXPECT_NEAR(pr.s, 20.0, 1e-12);
  EXPECT_NEAR(pr.d, 2.0, 1e-12);  // +y is left of a line heading east
  const auto pr2 = ref.toRoad({30, 2});
  EXPECT_NEAR(pr2.d, -3.0, 1e-12);
  const Vec2 w = ref.toWorld(20.0, -3.0);
  EXPECT_NEAR(w.x, 30.0, 1e-12);
  EXPECT_NEAR(w.y, 2.0, 1e-12);
  EXPECT_NEAR(ref.heading(50.0), 0.0, 1e-12);
  // Beyond both ends the line is extended straight.
  EXPECT_NEAR(ref.toRoad({0, 6}).s, -10.0, 1e-12);
  EXPECT_NEAR(ref.toRoad({120, 6}).s, 110.0, 1e-12);
}

TEST(ReferenceLine, RejectsDegenerateInput) {
  EXPECT_THROW(ReferenceLine({{0, 0}}), std::invalid_argument);
  EXPECT_THROW(ReferenceLine({{0, 0}, {0, 0}}), std::invalid_argument);
  EXPECT_THROW(ReferenceLine({{0, 0}, {10, 0}, {0, 0}}), std::invalid_argument);
}

TEST(ReferenceLine, RoundTripOnSampledArcsBothDirections) {
  std::mt19937 rng(3);
  for (int dir : {+1, -1}) {
    // Left turn (CCW) or right turn (CW), radius 120 m, 100 degrees in 4-degree samples.
    const double a0 = dir > 0 ? -kPi / 2 : kPi / 2;
    const double a1 = a0 + dir * 100.0 * kPi / 180.0;
    const std::vector<Vec2> pts = arc({0, dir * 120.0}, 120.0, a0, a1, 25);
    ReferenceLine ref(pts);
    std::uniform_real_distribution<double> us(0.0, ref.length());
    std::uniform_real_distribution<double> ud(-8.0, 8.0);
    for (int k = 0; k < 2000; ++k) {
      const double s = us(rng);
      const double d = ud(rng);
      const Vec2 w = ref.toWorld(s, d);
      const auto pr = ref.toRoad(w);
      ASSERT_NEAR(pr.s, s, 1e-7) << "dir " << dir << " s " << s << " d " << d;
      ASSERT_NEAR(pr.d, d, 1e-7);
      const Vec2 w2 = ref.toWorld(pr.s, pr.d);
      ASSERT_LT(norm(w2 - w), 1e-7);
      // |d| is the distance to the polyline up to the tiny vertex effect (4-degree turns).
      ASSERT_NEAR(std::abs(d), distanceToPolyline(w, pts), 1e-3 * std::abs(d) + 1e-9);
    }
    // Sign: on a left turn the centre of the circle is on the left (d > 0), and vice versa.
    const auto c = ref.toRoad({0.0, dir * 120.0 * 0.9});
    EXPECT_GT(c.d * dir, 0.0);
  }
}

TEST(RoadFrame, VelocitiesOnStraightAndArc) {
  RoadFrame straight = RoadFrame::fromEdges({{"e", {{"e_0", 3.5, {{0, 0}, {100, 0}}}}}});
  const RoadState r = straight.toRoad({10, 1, 0.1, 20.0});
  EXPECT_NEAR(r.s, 10.0, 1e-12);
  EXPECT_NEAR(r.d, 1.0, 1e-12);
  EXPECT_NEAR(r.vs, 20.0 * std::cos(0.1), 1e-12);
  EXPECT_NEAR(r.vd, 20.0 * std::sin(0.1), 1e-12);

  // Left arc of radius 200 sampled every 1 degree. A car on the circle of radius 200 - d moving
  // tangentially at v has ds/dt = v * 200 / (200 - d) and dd/dt = 0.
  const double R = 200.0;
  RoadFrame curved =
      RoadFrame::fromEdges({{"a", {{"a_0", 3.5, arc({0, R}, R, -kPi / 2, 0.0, 90)}}}});
  for (double d : {-5.0, 0.0, 5.0}) {
    const double ang = -kPi / 2 + 0.6;
    const Vec2 p{(R - d) * std::cos(ang), R + (R - d) * std::sin(ang)};
    const double heading = ang + kPi / 2;
    const RoadState rs = curved.toRoad({p.x, p.y, heading, 25.0});
    EXPECT_NEAR(rs.d, d, 0.02);
    EXPECT_NEAR(rs.vs, 25.0 * R / (R - d), 25.0 * 2e-3) << d;
    // The true circle crosses the 1-degree chords (sagitta 7.6 mm per 3.5 m): d changes along a
    // chord, at up to about 0.11 m/s at 25 m/s. SUMO's cars drive on the polyline itself.
    EXPECT_NEAR(rs.vd, 0.0, 0.12);
    const WorldState back = curved.toWorld(rs);
    EXPECT_NEAR(back.x, p.x, 1e-7);
    EXPECT_NEAR(back.y, p.y, 1e-7);
    EXPECT_NEAR(wrapAngle(back.heading - heading), 0.0, 1e-9);
    EXPECT_NEAR(back.speed, 25.0, 1e-9);
    EXPECT_NEAR(curved.relativeHeading({p.x, p.y, heading, 25.0}), 0.0, 0.01);
  }
  // Standing still: heading falls back to the reference heading.
  const WorldState still = curved.toWorld({100.0, 0.0, 0.0, 0.0});
  EXPECT_EQ(still.speed, 0.0);
  EXPECT_NEAR(still.heading, curved.reference().heading(100.0), 1e-12);
  // Almost still with a tiny lateral velocity: the car keeps (nearly) the road's heading rather
  // than turning across the road (at vs = 0 the velocity alone points sideways).
  const WorldState creeping = curved.toWorld({100.0, 0.0, 0.0, -1e-4});
  EXPECT_NEAR(wrapAngle(creeping.heading - curved.reference().heading(100.0)), 0.0, 1e-3);
  EXPECT_NEAR(creeping.speed, 1e-4, 1e-6);
}

TEST(RoadFrame, LaneDropKeepsReferenceOnTheContinuingLanes) {
  // Like networks/lanedrop: 3 lanes at y = -8.75, -5.25, -1.75, then 2 lanes at -5.25, -1.75,
  // with an 8 m junction between.
  auto lane = [](const std::string& id, double y, double x0, double x1) {
    return LaneGeometry{id, 3.5, {{x0, y}, {x1, y}}};
  };
  EdgeGeometry e3{"ld3",
                  {lane("ld3_0", -8.75, 0, 1496), lane("ld3_1", -5.25, 0, 1496),
                   lane("ld3_2", -1.75, 0, 1496)}};
  EdgeGeometry e2{"ld2", {lane("ld2_0", -5.25, 1504, 3000), lane("ld2_1", -1.75, 1504, 3000)}};
  RoadFrame f = RoadFrame::fromEdges({e3, e2});
  ASSERT_EQ(f.sections().size(), 2u);
  EXPECT_NEAR(f.reference().length(), 3000.0, 1e-9);
  const RoadSection& s3 = f.sections()[0];
  const RoadSection& s2 = f.sections()[1];
  EXPECT_NEAR(s3.sBegin, 0.0, 1e-9);
  EXPECT_NEAR(s3.sEnd, 1496.0, 1e-9);
  EXPECT_NEAR(s2.sBegin, 1504.0, 1e-9);
  EXPECT_NEAR(s3.lanes[0].dCenter, -3.5, 1e-9);
  EXPECT_NEAR(s3.lanes[1].dCenter, 0.0, 1e-9);
  EXPECT_NEAR(s3.lanes[2].dCenter, 3.5, 1e-9);
  EXPECT_NEAR(s2.lanes[0].dCenter, 0.0, 1e-9);
  EXPECT_NEAR(s2.lanes[1].dCenter, 3.5, 1e-9);
  EXPECT_NEAR(s3.dRightEdge(), -5.25, 1e-9);
  EXPECT_NEAR(s2.dRightEdge(), -1.75, 1e-9);
  EXPECT_NEAR(s2.dLeftEdge(), 5.25, 1e-9);
  EXPECT_EQ(f.sectionAt(100.0).edgeId, "ld3");
  EXPECT_EQ(f.sectionAt(1500.0).edgeId, "ld2");  // junction gap: the following section
  EXPECT_EQ(f.sectionAt(5000.0).edgeId, "ld2");
  EXPECT_EQ(f.sectionIndex("ld2"), 1);
  EXPECT_EQ(f.sectionIndex("nope"), -1);
  EXPECT_EQ(s3.nearestLane(-3.0).index, 0);
  EXPECT_EQ(s3.nearestLane(1.0).index, 1);

  // The lane at d = -3.5 ends with its edge at s = 1496; the line to the continuing lane is at
  // d = -1.75, which the ego must be left of (+1). Out of reach, or on a continuing lane: none.
  const auto end = laneEndAhead(f, 1300.0, -3.4, 300.0);
  ASSERT_TRUE(end.has_value());
  EXPECT_NEAR(end->s_end, 1496.0, 1e-9);
  EXPECT_NEAR(end->line, -1.75, 1e-9);
  EXPECT_EQ(end->side, 1.0);
  EXPECT_FALSE(laneEndAhead(f, 1000.0, -3.4, 300.0).has_value());
  EXPECT_FALSE(laneEndAhead(f, 1300.0, 0.2, 300.0).has_value());
  EXPECT_FALSE(laneEndAhead(f, 1300.0, 3.5, 300.0).has_value());
  // Mirrored (the left lane ends): the line is the continuing lane's left edge, side -1.
  EdgeGeometry m3{
      "m3",
      {lane("m3_0", -5.25, 0, 1496), lane("m3_1", -1.75, 0, 1496), lane("m3_2", 1.75, 0, 1496)}};
  EdgeGeometry m2{"m2", {lane("m2_0", -5.25, 1504, 3000), lane("m2_1", -1.75, 1504, 3000)}};
  const RoadFrame fm = RoadFrame::fromEdges({m3, m2});
  const auto endm = laneEndAhead(fm, 1400.0, 7.0, 300.0);
  ASSERT_TRUE(endm.has_value());
  EXPECT_NEAR(endm->line, 5.25, 1e-9);
  EXPECT_EQ(endm->side, -1.0);
}

// A lane's speed limit is SUMO's, scaled like its positions to road-frame metres (SUMO gives
// every lane of an edge the edge's length); a lane without one has none.
TEST(RoadFrame, LaneSpeedLimitIsInRoadMetresAndInfiniteWithoutOne) {
  // Two straight lanes 3.5 m apart, 400 m of shape; SUMO says 380 m long for both.
  EdgeGeometry e{"e",
                 {{"e_0", 3.5, {{0, 0}, {400, 0}}, 380.0, 25.0},
                  {"e_1", 3.5, {{0, 3.5}, {400, 3.5}}, 380.0, 0.0}}};
  const RoadFrame f = RoadFrame::fromEdges({e});
  const auto& lanes = f.sections()[0].lanes;
  ASSERT_EQ(lanes.size(), 2u);
  EXPECT_NEAR(lanes[0].lengthFactor, 400.0 / 380.0, 1e-12);
  EXPECT_NEAR(lanes[0].speedLimit, 25.0 * 400.0 / 380.0, 1e-9);
  EXPECT_TRUE(std::isinf(lanes[1].speedLimit));
}

// A vehicle at road-frame (s, d) driving at vs along the road, of the given length.
VehicleInfo vehicleAt(const std::string& id, double s, double d, double vs, double length = 4.5) {
  VehicleInfo v;
  v.id = id;
  v.road.s = s;
  v.road.d = d;
  v.road.vs = vs;
  v.length = length;
  return v;
}

// A straight road along +x, 1000 m, two 3.5 m lanes (e_0 at y = 0, e_1 at y = 3.5) with speed
// limit `limit` (m/s).
RoadFrame straightTwoLanes(double limit) {
  EdgeGeometry e{"e",
                 {{"e_0", 3.5, {{0, 0}, {1000, 0}}, 1000.0, limit},
                  {"e_1", 3.5, {{0, 3.5}, {1000, 3.5}}, 1000.0, limit}}};
  return RoadFrame::fromEdges({e});
}

// The lane choice wants the same speed as the planner: a leader driving at the lane's limit,
// below ego.desired_speed, does not block the ego when it respects the limit, and does when it
// does not (then the free left lane is faster by the desired speed's margin).
TEST(RoadFrame, LeaderAtTheSpeedLimitIsNotPassedWhenTheEgoKeepsTheLimit) {
  const RoadFrame f = straightTwoLanes(25.0);
  const double d0 = f.sections()[0].lanes[0].dCenter, d1 = f.sections()[0].lanes[1].dCenter;
  const VehicleInfo ego = vehicleAt("ego", 100.0, d0, 25.0);
  const std::vector<VehicleInfo> all = {vehicleAt("leader", 140.0, d0, 25.0)};
  ScenarioConfig cfg;
  cfg.ego.desired_speed = 30.0;
  cfg.ego.respect_speed_limit = true;
  EXPECT_NEAR(chooseEgoLane(ego, all, f, cfg, std::nan("")), d0, 1e-9);
  cfg.ego.respect_speed_limit = false;
  EXPECT_NEAR(chooseEgoLane(ego, all, f, cfg, std::nan("")), d1, 1e-9);
}

// The rear gap of the lane choice against Krauss's safe speed (the oracle): at the returned gap
// the follower's safe speed behind the ego equals its own speed; the floor holds where the
// formula asks for less.
TEST(RoadFrame, LaneChangeRearGapIsWhereTheFollowersKraussSafeSpeedEqualsItsSpeed) {
  PlannerSection pc;  // tau 1 s, b 4.5 m/s^2, standstill 2.5 m, floor 10 m
  auto vsafe = [&](double v_leader, double gap) {
    const double tb = pc.lane_change_rear_headway_s * pc.lane_change_rear_decel_mps2;
    return -tb + std::sqrt(tb * tb + v_leader * v_leader +
                           2.0 * pc.lane_change_rear_decel_mps2 *
                               (gap - pc.lane_change_rear_standstill_m));
  };
  for (const auto& [vf, ve] : std::vector<std::pair<double, double>>{
           {25.17, 26.8}, {27.0, 25.0}, {33.0, 28.0}, {20.0, 20.0}}) {
    const double g = laneChangeRearGap(vf, ve, pc);
    ASSERT_GT(g, pc.lane_change_rear_gap_min_m);
    EXPECT_NEAR(vsafe(ve, g), vf, 1e-9) << vf << " behind " << ve;
    EXPECT_LT(vsafe(ve, g - 1.0), vf);  // any closer and it brakes
  }
  // A slow follower far below the ego's speed needs less than the floor.
  EXPECT_DOUBLE_EQ(laneChangeRearGap(10.0, 30.0, pc), pc.lane_change_rear_gap_min_m);
}

// Blocked by a slower leader, the ego passes on the left only with the new follower's gap: at
// 27 m/s in front of a car at 25 m/s that is 2.5 + 25 + (25^2 - 27^2) / 9 = 15.94 m. 12 m (the
// old fixed 10 m let it in, and SUMO braked that car at 9 m/s^2) keeps it in its lane.
TEST(RoadFrame, EgoPassesOnlyWithTheGapTheNewFollowerNeeds) {
  const RoadFrame f = straightTwoLanes(40.0);
  const double d0 = f.sections()[0].lanes[0].dCenter, d1 = f.sections()[0].lanes[1].dCenter;
  // Length 0: bumper gaps = centre distances.
  VehicleInfo ego = vehicleAt("ego", 300.0, d0, 27.0, 0.0);
  ScenarioConfig cfg;
  cfg.ego.desired_speed = 30.0;
  const VehicleInfo leader = vehicleAt("leader", 330.0, d0, 20.0, 0.0);
  EXPECT_NEAR(chooseEgoLane(ego, {leader}, f, cfg, std::nan("")), d1, 1e-9);  // empty lane
  EXPECT_NEAR(
      chooseEgoLane(ego, {leader, vehicleAt("f", 288.0, d1, 25.0, 0.0)}, f, cfg, std::nan("")), d0,
      1e-9);
  EXPECT_NEAR(
      chooseEgoLane(ego, {leader, vehicleAt("f", 283.0, d1, 25.0, 0.0)}, f, cfg, std::nan("")), d1,
      1e-9);
  // The same 12 m behind a car much slower than the ego is room enough (the 10 m floor).
  EXPECT_NEAR(
      chooseEgoLane(ego, {leader, vehicleAt("f", 288.0, d1, 15.0, 0.0)}, f, cfg, std::nan("")), d1,
      1e-9);
}

// The politeness scales the new follower's reaction-time headway in the lane choice's rear gap
// (hypotheses.politeness_lane_choice). The same scene as above: a follower at 25 m/s behind an
// ego at 27 m/s needs 2.5 + s x 25 + (25^2 - 27^2) / 9 m, with the 10 m floor: 10 at
// politeness 0, 15.94 at 1, 40.94 at 2.
TEST(RoadFrame, PolitenessSizesTheGapTheLaneChoiceLeavesTheNewFollower) {
  const RoadFrame f = straightTwoLanes(40.0);
  const double d0 = f.sections()[0].lanes[0].dCenter, d1 = f.sections()[0].lanes[1].dCenter;
  const VehicleInfo ego = vehicleAt("ego", 300.0, d0, 27.0, 0.0);
  const VehicleInfo leader = vehicleAt("leader", 330.0, d0, 20.0, 0.0);
  auto lane = [&](double politeness, double gap, bool in_lane_choice = true) {
    ScenarioConfig cfg;
    cfg.ego.desired_speed = 30.0;
    cfg.hypotheses.politeness = politeness;
    cfg.hypotheses.politeness_lane_choice = in_lane_choice;
    return chooseEgoLane(ego, {leader, vehicleAt("f", 300.0 - gap, d1, 25.0, 0.0)}, f, cfg,
                         std::nan(""));
  };
  EXPECT_NEAR(lane(0.0, 10.5), d1, 1e-9);  // 10.5 >= 10
  EXPECT_NEAR(lane(0.0, 9.5), d0, 1e-9);   // the floor holds
  EXPECT_NEAR(lane(1.0, 10.5), d0, 1e-9);  // < 15.94
  EXPECT_NEAR(lane(1.0, 16.5), d1, 1e-9);
  EXPECT_NEAR(lane(2.0, 16.5), d0, 1e-9);  // < 40.94
  EXPECT_NEAR(lane(2.0, 41.5), d1, 1e-9);
  EXPECT_NEAR(lane(2.0, 40.5), d0, 1e-9);
  EXPECT_NEAR(lane(0.0, 10.5, false), d0, 1e-9);  // off: the gap of politeness 1
  EXPECT_NEAR(lane(2.0, 16.5, false), d1, 1e-9);
}

// The speed target ahead: a 20 m/s edge up to x = 500 m, then a 33 m/s one whose left lane
// allows only 25 m/s; the ego wants 28 m/s. At s = 401 m, 20 m/s and 0.2 s knots, knot t is at
// 401 + 4 t: past 500 m from knot 25 on. A margin of 2 s (40 m) moves a higher limit's step
// later, to the first knot 40 m past it (t = 35), and a lower one's earlier (t = 15 when
// driving the other way, 40 m before it).
TEST(RoadFrame, SpeedTargetStepsToTheLimitsWhereThePresentSpeedTakesTheEgo) {
  EdgeGeometry a{"a",
                 {{"a_0", 3.5, {{0, 0}, {500, 0}}, 500.0, 20.0},
                  {"a_1", 3.5, {{0, 3.5}, {500, 3.5}}, 500.0, 20.0}}};
  EdgeGeometry b{"b",
                 {{"b_0", 3.5, {{500, 0}, {1000, 0}}, 500.0, 33.0},
                  {"b_1", 3.5, {{500, 3.5}, {1000, 3.5}}, 500.0, 25.0}}};
  const RoadFrame f = RoadFrame::fromEdges({a, b});
  ASSERT_NEAR(f.sections()[1].sBegin, 500.0, 1e-9);
  const double d0 = f.sections()[0].lanes[0].dCenter, d1 = f.sections()[0].lanes[1].dCenter;
  ScenarioConfig cfg;
  cfg.ego.desired_speed = 28.0;
  cfg.ego.speed_limit_margin_s = 0.0;
  using Steps = std::vector<planner::AgentSpec::SpeedStep>;
  auto expect = [](const EgoSpeedPlan& got, double target, const Steps& want) {
    EXPECT_EQ(got.target, target);
    ASSERT_EQ(got.steps.size(), want.size());
    for (size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(got.steps[k].from_stage, want[k].from_stage);
      EXPECT_EQ(got.steps[k].target, want[k].target);
    }
  };
  expect(egoSpeedPlan(cfg, f, 401.0, d0, 20.0, 30, 0.2), 20.0, {{25, 28.0}});
  expect(egoSpeedPlan(cfg, f, 401.0, d1, 20.0, 30, 0.2), 20.0, {{25, 25.0}});
  expect(egoSpeedPlan(cfg, f, 401.0, d0, 20.0, 25, 0.2), 20.0, {});  // beyond the horizon
  expect(egoSpeedPlan(cfg, f, 600.0, d0, 20.0, 30, 0.2), 28.0, {});  // one limit
  cfg.ego.speed_limit_margin_s = 2.0;
  expect(egoSpeedPlan(cfg, f, 401.0, d0, 20.0, 40, 0.2), 20.0, {{35, 28.0}});
  expect(egoSpeedPlan(cfg, f, 530.0, d0, 20.0, 30, 0.2), 20.0, {{3, 28.0}});  // 30 m past
  // The other way: 28 m/s on b (reversed) before the 20 m/s of a.
  EdgeGeometry br{"br", {{"br_0", 3.5, {{1000, 0}, {500, 0}}, 500.0, 33.0}}};
  EdgeGeometry ar{"ar", {{"ar_0", 3.5, {{500, 0}, {0, 0}}, 500.0, 20.0}}};
  const RoadFrame fr = RoadFrame::fromEdges({br, ar});
  expect(egoSpeedPlan(cfg, fr, 401.0, 0.0, 20.0, 30, 0.2), 28.0, {{15, 20.0}});
  cfg.ego.anticipate_speed_limits = false;
  expect(egoSpeedPlan(cfg, f, 401.0, d0, 20.0, 30, 0.2), 20.0, {});
  expect(egoSpeedPlan(cfg, f, 530.0, d0, 20.0, 30, 0.2), 28.0, {});  // its lane's
  cfg.ego.anticipate_speed_limits = true;
  cfg.ego.respect_speed_limit = false;
  expect(egoSpeedPlan(cfg, f, 401.0, d0, 20.0, 30, 0.2), 28.0, {});
}

TEST(RoadFrame, RampIsOffsetSoThatTheReferenceIsContinuous) {
  // Like networks/onramp: a ramp lane ends at the start of the acceleration lane merge_0, which has
  // no successor; the route continues on down_0, the continuation of merge_1.
  EdgeGeometry ramp{"ramp", {{"ramp_0", 3.5, {{300, -80}, {500, -38}, {650, -16}, {798.5, -8.8}}}}};
  EdgeGeometry merge{"merge",
                     {{"merge_0", 3.5, {{801.5, -8.75}, {1096, -8.75}}},
                      {"merge_1", 3.5, {{801.5, -5.25}, {1096, -5.25}}},
                      {"merge_2", 3.5, {{801.5, -1.75}, {1096, -1.75}}}}};
  EdgeGeometry down{"down",
                    {{"down_0", 3.5, {{1104, -5.25}, {2500, -5.25}}},
                     {"down_1", 3.5, {{1104, -1.75}, {2500, -1.75}}}}};
  RoadFrame f = RoadFrame::fromEdges({ramp, merge, down});
  EXPECT_NEAR(f.sections()[2].lanes[0].dCenter, 0.0, 1e-9);
  EXPECT_NEAR(f.sections()[1].lanes[1].dCenter, 0.0, 1e-9);
  EXPECT_NEAR(f.sections()[1].lanes[0].dCenter, -3.5, 1e-9);
  // The ramp is shifted left to meet merge_1: its lane ends at d = -3.5 (the acceleration lane)
  // and lies at about -3.5 along its length.
  // The offset is measured across the ramp's last segment, which meets the highway at 2.8
  // degrees, so it comes out at 3.40 m; the remaining 0.1 m is bridged in the junction gap.
  EXPECT_NEAR(f.reference().toRoad({798.5, -8.8}).d, -3.5, 0.15);
  EXPECT_NEAR(f.reference().toRoad({300, -80}).d, -3.5, 0.15);
  EXPECT_NEAR(f.sections()[0].lanes[0].dCenter, -3.5, 0.15);
  EXPECT_NEAR(f.sections()[0].sBegin, 0.0, 1e-9);
  // Continuous: the reference point at the start of merge is 3.5 m left of merge_0's start.
  const Vec2 p = f.reference().toWorld(f.sections()[1].sBegin, 0.0);
  EXPECT_NEAR(p.x, 801.5, 1e-6);
  EXPECT_NEAR(p.y, -5.25, 1e-6);
  EXPECT_NEAR(f.reference().heading(f.sections()[0].sEnd - 0.5),
              f.reference().heading(f.sections()[1].sBegin + 0.5), 0.06);
}

TEST(SumoPose, NavigationAnglesAndFrontBumper) {
  EXPECT_NEAR(navigationDegFromHeading(0.0), 90.0, 1e-12);        // east
  EXPECT_NEAR(navigationDegFromHeading(kPi / 2), 0.0, 1e-12);     // north
  EXPECT_NEAR(navigationDegFromHeading(kPi), 270.0, 1e-12);       // west
  EXPECT_NEAR(navigationDegFromHeading(-kPi / 2), 180.0, 1e-12);  // south
  EXPECT_NEAR(headingFromNavigationDeg(45.0), kPi / 4, 1e-12);    // north-east
  EXPECT_NEAR(headingFromNavigationDeg(350.0), kPi / 2 + 10.0 * kPi / 180.0, 1e-12);
  const SumoPose f = toSumoPose({10.0, 20.0, kPi / 2}, 4.0);  // heading north
  EXPECT_NEAR(f.x, 10.0, 1e-12);
  EXPECT_NEAR(f.y, 22.0, 1e-12);
  EXPECT_NEAR(f.angleDeg, 0.0, 1e-12);
  const Pose c = fromSumoPose({3.0, 4.0, 90.0}, 5.0);  // front bumper at (3, 4), heading east
  EXPECT_NEAR(c.x, 0.5, 1e-12);
  EXPECT_NEAR(c.y, 4.0, 1e-12);
  EXPECT_NEAR(c.heading, 0.0, 1e-12);
  for (double h = -3.0; h < 3.1; h += 0.5) {
    const Pose p = fromSumoPose(toSumoPose({1.0, -2.0, h}, 4.5), 4.5);
    EXPECT_NEAR(p.x, 1.0, 1e-12);
    EXPECT_NEAR(p.y, -2.0, 1e-12);
    EXPECT_NEAR(wrapAngle(p.heading - h), 0.0, 1e-12);
  }
}

TEST(SumoPose, TurnTowardIsRateLimitedTheShortWayRound) {
  EXPECT_NEAR(turnToward(0.0, 0.3, 0.5), 0.3, 1e-15);    // within the limit: the target
  EXPECT_NEAR(turnToward(0.0, 0.3, 0.1), 0.1, 1e-15);    // clipped, counter-clockwise
  EXPECT_NEAR(turnToward(0.0, -0.3, 0.1), -0.1, 1e-15);  // clipped, clockwise
  EXPECT_NEAR(turnToward(0.2, 1.0, 0.0), 0.2, 1e-15);    // no motion, no turn
  // Across +-pi: from 3.0 to -3.0 is +0.283 rad counter-clockwise, not -6 rad.
  EXPECT_NEAR(turnToward(3.0, -3.0, 0.1), 3.1, 1e-12);
  EXPECT_NEAR(turnToward(3.0, -3.0, 1.0), -3.0, 1e-12);
  EXPECT_NEAR(turnToward(-3.0, 3.0, 0.1), -3.1, 1e-12);
}

TEST(SumoPose, ClampHeadingAroundKeepsTheBodyNearTheRoad) {
  EXPECT_NEAR(clampHeadingAround(0.2, 0.0, 0.3), 0.2, 1e-15);    // within: unchanged
  EXPECT_NEAR(clampHeadingAround(1.4, 0.0, 0.3), 0.3, 1e-15);    // across the road: the limit
  EXPECT_NEAR(clampHeadingAround(-1.4, 0.0, 0.3), -0.3, 1e-15);  // the other side
  EXPECT_NEAR(clampHeadingAround(2.0, 1.5, 0.3), 1.8, 1e-15);    // around a road heading
  // Across +-pi: 3.0 around -3.0 is 0.283 rad clockwise of it, beyond 0.1: -3.0 - 0.1 wraps.
  EXPECT_NEAR(clampHeadingAround(3.0, -3.0, 0.1), wrapAngle(-3.1), 1e-12);
  EXPECT_NEAR(clampHeadingAround(3.0, -3.0, 0.5), 3.0, 1e-12);
}

// The front bumper of a 5 m body turned by the angle is the margin beside the body's axis.
TEST(SumoPose, MaxBodyAngleKeepsTheFrontBumperWithinTheMargin) {
  for (const double margin : {0.05, 0.15, 1.0}) {
    const double a = maxBodyAngle(5.0, margin);
    EXPECT_NEAR(2.5 * std::sin(a), margin, 1e-12) << margin;
  }
  EXPECT_NEAR(maxBodyAngle(5.0, 0.15), 3.4397 * M_PI / 180.0, 1e-5);  // asin(0.06)
  EXPECT_NEAR(maxBodyAngle(2.0, 5.0), M_PI / 2, 1e-12);  // a margin beyond half the length
  EXPECT_EQ(maxBodyAngle(5.0, 0.0), 0.0);                // no margin: always along the road
}

}  // namespace
}  // namespace mhgame::sim
