// Closed-loop episodes with real SUMO (headless), run through the `mhgame run` binary as a user
// would: behaviour on scripted situations, determinism, and the errors of bad inputs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sim/closed_loop.hpp"
#include "tests/app/run_binary.hpp"

namespace mhgame::sim {
namespace {

using mhgame::testing::readFile;
using mhgame::testing::runMhgame;
using mhgame::testing::ScopedTempDir;

std::string scenario(const std::string& name) {
  return std::string(MHGAME_TEST_DATA_DIR) + "/sim/scenarios/" + name + ".yaml";
}

struct EpisodeRun {
  int code;
  std::string err;
  std::shared_ptr<ScopedTempDir> tmp;  // removed with the last copy unless the test failed
  std::string dir;
  nlohmann::json summary;
  std::vector<std::vector<std::string>> steps;  // rows of steps.csv, header first
  double col(size_t row, const std::string& name) const {
    const auto& h = steps.front();
    for (size_t i = 0; i < h.size(); ++i)
      if (h[i] == name) return steps[row][i].empty() ? std::nan("") : std::stod(steps[row][i]);
    ADD_FAILURE() << "no column " << name;
    return std::nan("");
  }
};

// Runs `mhgame run CONFIG` and reads its summary and steps.
EpisodeRun runConfig(const std::string& config, const std::string& tag,
                     const std::string& extra = "") {
  EpisodeRun r;
  r.tmp = std::make_shared<ScopedTempDir>(tag);
  r.dir = r.tmp->path();
  auto res = runMhgame("run " + config + " --no-plot --out " + r.dir + " " + extra);
  r.code = res.code;
  r.err = res.err + res.out;
  std::ifstream s(r.dir + "/summary.json");
  if (s) r.summary = nlohmann::json::parse(s, nullptr, false);
  std::stringstream csv(readFile(r.dir + "/steps.csv"));
  std::string line;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    r.steps.push_back(cells);
  }
  return r;
}

EpisodeRun runScenario(const std::string& name, const std::string& extra = "") {
  return runConfig(scenario(name), name, extra);
}

double metric(const EpisodeRun& r, const char* key) {
  const auto& m = r.summary["metrics"][key];
  return m.is_number() ? m.get<double>() : std::nan("");
}

// A fallback keeps the previous plan only while that plan still reaches the checked window:
// a 6 s plan made at t = 10 s covers a 3 s window until t = 13 s, not after.
TEST(EgoPlan, CoversAWindowOnlyUntilItsEnd) {
  const EgoPlan p = brakingPlan(10.0, {0.0, 100.0, 0.0, 20.0}, 0.0, 0.2, 30, 3.0);
  ASSERT_EQ(p.x.size(), 31u);
  EXPECT_NEAR(p.endTime(), 16.0, 1e-12);
  EXPECT_TRUE(p.covers(10.0, 3.0));
  EXPECT_TRUE(p.covers(12.9, 3.0));
  EXPECT_FALSE(p.covers(13.1, 3.0));
  EXPECT_FALSE(p.covers(20.0, 3.0));
  EXPECT_FALSE(EgoPlan{}.covers(0.0, 0.0));
}

// The braking fallback does not slide sideways: its lateral speed stays within 0.3 times the
// longitudinal one, so it is zero once the car has stopped (a lateral speed at a standstill
// once turned the commanded heading across the road).
TEST(EgoPlan, BrakingPlanStopsItsLateralMotionWithTheCar) {
  const EgoPlan p = brakingPlan(0.0, {1.0, 0.0, 0.5, 2.0}, 0.0, 0.2, 30, 3.0);
  for (const auto& x : p.x) EXPECT_LE(std::abs(x[2]), 0.3 * x[3] + 1e-12);
  EXPECT_EQ(p.x.back()[3], 0.0);
  EXPECT_EQ(p.x.back()[2], 0.0);
}

// The fallback's leader on a lane drop like networks/lanedrop (3 lanes until s = 1496, then the
// right one ends): the end of the ego's ending lane is a standing leader; on a continuing lane
// with nothing ahead the ego only eases off; a car moving into its lane within the window counts.
TEST(EgoPlan, BrakingFallbackStopsBeforeALaneEndAndForACutInAndKeepsAClearLane) {
  auto lane = [](const std::string& id, double y, double x0, double x1) {
    return LaneGeometry{id, 3.5, {{x0, y}, {x1, y}}};
  };
  const RoadFrame frame = RoadFrame::fromEdges(
      {{"ld3",
        {lane("ld3_0", -8.75, 0, 1496), lane("ld3_1", -5.25, 0, 1496),
         lane("ld3_2", -1.75, 0, 1496)}},
       {"ld2", {lane("ld2_0", -5.25, 1504, 3000), lane("ld2_1", -1.75, 1504, 3000)}}});
  PlannerSection pc;  // a_long_min -6, follow_min_gap_m 2, fallback_min_decel 0.5, horizon 6 s
  VehicleInfo ego;
  ego.id = "ego";
  ego.road = {1300.0, -3.5, 25.0, 0.0};  // on the ending lane, 196 m before its end
  const double a_end = brakingFallback(ego, {ego}, frame, pc, 3.0).decel;
  // Kinematics: it stops min_gap before the lane's end.
  EXPECT_NEAR(25.0 * 25.0 / (2.0 * a_end), 1496.0 - 1300.0 - 0.5 * ego.length - 2.0, 1e-9);
  EXPECT_GT(a_end, pc.fallback_min_decel);
  ego.road.d = 0.0;  // on a continuing lane, nothing ahead
  EXPECT_EQ(brakingFallback(ego, {ego}, frame, pc, 3.0).decel, pc.fallback_min_decel);
  VehicleInfo cutter;
  cutter.id = "cutter";
  cutter.road = {1340.0, 3.5, 20.0, -1.0};  // the lane to the left, moving right at 1 m/s
  EXPECT_EQ(brakingFallback(ego, {ego, cutter}, frame, pc, 3.0).decel,
            fallbackDeceleration(25.0, 40.0 - 4.5, 20.0, 2.0, 0.5, 6.0));
  EXPECT_EQ(brakingFallback(ego, {ego, cutter}, frame, pc, 0.5).decel, 0.5);  // not yet
  // Straddling the line at d = 1.75 (lanes at d = 0 and 3.5), slow, in a lane change to the
  // left: it keeps to the nearest lane, unless a car there closes in from behind.
  ego.road = {1400.0, 1.9, 5.0, 0.8};
  EXPECT_EQ(brakingFallback(ego, {ego}, frame, pc, 3.0).lane_d, 3.5);
  VehicleInfo follower;
  follower.id = "follower";
  follower.road = {1394.0, 3.5, 13.0, 0.0};  // 1.5 m behind, 8 m/s faster
  const BrakingFallback back = brakingFallback(ego, {ego, follower}, frame, pc, 3.0);
  EXPECT_EQ(back.lane_d, 0.0);
  EXPECT_EQ(back.decel, pc.fallback_min_decel);
  follower.road.vs = 4.0;  // slower than the ego: the lane change goes on
  EXPECT_EQ(brakingFallback(ego, {ego, follower}, frame, pc, 3.0).lane_d, 3.5);
}

// Kinematic oracle: with the leader braking at b from v_l and the ego at a from v, the ego
// stops min_gap behind the leader's stopping point when v^2 / (2 a) = gap - min_gap + v_l^2 /
// (2 b).
TEST(EgoPlan, FallbackBrakesAsHardAsABrakingLeaderRequires) {
  const double b = 6.0, least = 3.0, min_gap = 2.0;
  EXPECT_EQ(
      fallbackDeceleration(25.0, std::numeric_limits<double>::infinity(), 0.0, min_gap, least, b),
      least);  // no leader
  EXPECT_EQ(fallbackDeceleration(20.0, 200.0, 20.0, min_gap, least, b), least);
  const double v = 21.3, gap = 40.0, v_l = 11.4;
  const double a = fallbackDeceleration(v, gap, v_l, min_gap, least, b);
  EXPECT_NEAR(v * v / (2.0 * a), gap - min_gap + v_l * v_l / (2.0 * b), 1e-9);
  EXPECT_GT(a, least);
  EXPECT_EQ(fallbackDeceleration(v, 22.0, v_l, min_gap, least, b), b);  // capped
  EXPECT_EQ(fallbackDeceleration(v, 1.0, v_l, min_gap, least, b), b);   // inside min_gap
}

// A kept plan must not cut in front of a car closer than Krauss's gap. The plan merges from
// d = -3.5 to d = 0 over 3 s at 25 m/s; a car in the target lane at 27.5 m/s closes in at
// 2.5 m/s. The bodies (1.8 m wide) come within 0.2 m sideways from tau = 1.4 s; the worst knot is
// the last one of the window. At tau = 3 the bumper gap is D - 7.5 - 4.5 for a start D behind
// (centres), and the car needs 2.5 + 1.0 * 27.5 + (27.5^2 - 25^2) / (2 * 4.5) = 44.58 m: D
// >= 56.58.
TEST(EgoPlan, AKeptPlanMayNotCutInFrontOfACarCloserThanItsBrakingGap) {
  EgoPlan plan;
  plan.t0 = 10.0;
  plan.dt = 0.2;
  const double vd = 3.5 / 3.0;
  for (int k = 0; k <= 30; ++k) {
    const double tau = 0.2 * k;
    plan.x.push_back(
        {std::min(0.0, -3.5 + vd * tau), 100.0 + 25.0 * tau, tau < 3.0 ? vd : 0.0, 25.0});
    if (k < 30) plan.u.push_back({0.0, 0.0});
  }
  PlannerSection pc;  // headway 1 s, decel 4.5, standstill 2.5, at least 10 m
  VehicleInfo ego;
  ego.id = "ego";
  ego.road = {100.0, -3.5, 25.0, vd};
  auto car = [](double s, double d, double vs, double vd_car) {
    VehicleInfo c;
    c.id = "car";
    c.road = {s, d, vs, vd_car};
    return c;
  };
  EXPECT_FALSE(planCutsInFront(plan, 10.0, 3.0, ego, {ego, car(100.0 - 57.0, 0.0, 27.5, 0)}, pc));
  EXPECT_TRUE(planCutsInFront(plan, 10.0, 3.0, ego, {ego, car(100.0 - 56.0, 0.0, 27.5, 0)}, pc));
  // Over a 2 s window the worst knot is tau = 2 (D >= 54.08).
  EXPECT_FALSE(planCutsInFront(plan, 10.0, 2.0, ego, {ego, car(100.0 - 56.0, 0.0, 27.5, 0)}, pc));
  EXPECT_TRUE(planCutsInFront(plan, 10.0, 2.0, ego, {ego, car(100.0 - 54.0, 0.0, 27.5, 0)}, pc));
  // Before the bodies come within the 0.2 m side margin (tau < 1.29 s) the gap does not count.
  EXPECT_FALSE(planCutsInFront(plan, 10.0, 1.2, ego, {ego, car(100.0 - 20.0, 0.0, 27.5, 0)}, pc));
  EXPECT_TRUE(planCutsInFront(plan, 10.0, 1.4, ego, {ego, car(100.0 - 20.0, 0.0, 27.5, 0)}, pc));
  // A car already behind the ego in its lane is a follower the plan did not cut in front of.
  EXPECT_FALSE(planCutsInFront(plan, 10.0, 3.0, ego, {ego, car(100.0 - 8.0, -3.5, 27.5, 0)}, pc));
  // A car behind that moves into the ego's path itself: its lateral motion is its own.
  EgoPlan straight = brakingPlan(10.0, {-3.5, 100.0, 0.0, 25.0}, -3.5, 0.2, 30, 0.0);
  EXPECT_FALSE(
      planCutsInFront(straight, 10.0, 3.0, ego, {ego, car(100.0 - 15.0, 0.0, 27.5, -1.2)}, pc));
  // A car ahead is not a follower, whatever its gap.
  EXPECT_FALSE(planCutsInFront(plan, 10.0, 3.0, ego, {ego, car(100.0 + 10.0, 0.0, 25.0, 0)}, pc));
}

// An ego part-way in the next lane (centre 1.2 m from that lane's: the bodies overlap sideways)
// with a car behind in that lane already has the ego in its path; going on toward that lane's
// centre (by more than 1 cm) needs the gap in which the car, reacting at once, stops behind the
// ego at b = 4.5: 2.5 + (v_car^2 - v_ego^2) / 9 (rearStoppingGap). Standing, or going back,
// needs nothing. "In its path" has a 0.2 m side margin.
TEST(EgoPlan, GoingFurtherIntoACarsPathNeedsTheGapItStopsIn) {
  PlannerSection pc;
  auto sideways = [](double v, double vd) {  // v along, vd sideways for 1 s, then straight
    EgoPlan p;
    p.t0 = 10.0;
    p.dt = 0.2;
    for (int k = 0; k <= 10; ++k) {
      const double tau = 0.2 * k;
      p.x.push_back({-1.2 + vd * std::min(tau, 1.0), 100.0 + v * tau, tau < 1.0 ? vd : 0.0, v});
      if (k < 10) p.u.push_back({0.0, 0.0});
    }
    return p;
  };
  VehicleInfo ego;
  ego.id = "ego";
  VehicleInfo c;
  c.id = "car";
  // Near a standstill (0.5 m/s), a car at 15 m/s: it needs 2.5 + (225 - 0.25) / 9 = 27.47 m.
  // 30 m behind (centres) it has 22.6 m at the first knot that goes deeper.
  ego.road = {100.0, -1.2, 0.5, 0.0};
  c.road = {70.0, 0.0, 15.0, 0.0};
  EXPECT_TRUE(planCutsInFront(sideways(0.5, 0.4), 10.0, 1.0, ego, {ego, c}, pc));
  EXPECT_FALSE(planCutsInFront(sideways(0.5, 0.0), 10.0, 1.0, ego, {ego, c}, pc));
  EXPECT_FALSE(planCutsInFront(sideways(0.5, -0.4), 10.0, 1.0, ego, {ego, c}, pc));
  EXPECT_FALSE(planCutsInFront(sideways(0.5, 0.005), 10.0, 1.0, ego, {ego, c}, pc));  // < 1 cm
  EXPECT_TRUE(planCutsInFront(sideways(0.5, 0.02), 10.0, 1.0, ego, {ego, c}, pc));
  {
    // Beside its path, 0.15 m from its body: 0.1 m closer, still 0.05 m off it, is in its path
    // within the 0.2 m side margin (a turned body's corner or SUMO's placement covers that).
    auto closer = sideways(0.5, 0.1);
    for (auto& x : closer.x) x[0] -= 0.75;  // from d = -1.95
    VehicleInfo beside = ego;
    beside.road.d = -1.95;
    EXPECT_TRUE(planCutsInFront(closer, 10.0, 1.0, beside, {beside, c}, pc));
    for (auto& x : closer.x) x[0] -= 0.25;  // from d = -2.2, ending 0.3 m off its body
    beside.road.d = -2.2;
    EXPECT_FALSE(planCutsInFront(closer, 10.0, 1.0, beside, {beside, c}, pc));
  }
  // The tightest knot is the window's end, 81 - s_car: 28 m at s = 53, 27 m at s = 54.
  c.road.s = 53.0;
  EXPECT_FALSE(planCutsInFront(sideways(0.5, 0.4), 10.0, 1.0, ego, {ego, c}, pc));
  c.road.s = 54.0;
  EXPECT_TRUE(planCutsInFront(sideways(0.5, 0.4), 10.0, 1.0, ego, {ego, c}, pc));
  // At 25 m/s, a car at 26 m/s 15 m behind (bumper gaps 10.5 -> 9.5 m over the window): it
  // stops behind in 2.5 + (676 - 625) / 9 = 8.17 m, so finishing the lane change is allowed; a
  // car not yet in the ego's path needs laneChangeRearGap, 2.5 + 26 + 5.67 = 34.17 m, once the
  // plan reaches it.
  ego.road = {100.0, -1.2, 25.0, 0.0};
  c.road = {85.0, 0.0, 26.0, 0.0};
  EXPECT_FALSE(planCutsInFront(sideways(25.0, 0.4), 10.0, 1.0, ego, {ego, c}, pc));
  c.road.d = 0.9;  // the bodies 0.3 m apart sideways now, within 0.2 m of each other from 0.25 s
  EXPECT_TRUE(planCutsInFront(sideways(25.0, 0.4), 10.0, 1.0, ego, {ego, c}, pc));
  {
    // In a queue: the ego stands 0.1 m left of its lane's centre with its follower stopped
    // 2.1 m behind (bumpers), less than the standstill gap 2.5; centring in front of it needs
    // only the gap it has. Were it closing in at 3 m/s: 2.1 + 9 / 9 = 3.1 m.
    EgoPlan centre;
    centre.t0 = 10.0;
    centre.dt = 0.2;
    for (int k = 0; k <= 10; ++k) {
      centre.x.push_back({0.1 - 0.01 * k, 100.0, -0.05, 0.0});
      if (k < 10) centre.u.push_back({0.0, 0.0});
    }
    VehicleInfo queued = ego;
    queued.road = {100.0, 0.1, 0.0, -0.05};
    c.road = {100.0 - 4.5 - 2.1, 0.0, 0.0, 0.0};
    EXPECT_FALSE(planCutsInFront(centre, 10.0, 1.0, queued, {queued, c}, pc));
    c.road.vs = 3.0;
    EXPECT_TRUE(planCutsInFront(centre, 10.0, 1.0, queued, {queued, c}, pc));
  }
}

TEST(ClosedLoop, FreeRoadHoldsLaneAndDesiredSpeed) {
  const EpisodeRun r = runScenario("free-road");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.summary["end_reason"], "completed");
  ASSERT_GT(r.steps.size(), 100u);
  const double lane_d = r.col(1, "d");
  for (size_t i = r.steps.size() / 2; i < r.steps.size(); ++i) {
    EXPECT_NEAR(r.col(i, "v_s"), 30.0, 0.02 * 30.0) << "row " << i;
    EXPECT_NEAR(r.col(i, "d"), lane_d, 0.2) << "row " << i;
  }
  EXPECT_EQ(metric(r, "lane_changes"), 0);
  EXPECT_EQ(metric(r, "collisions"), 0);
}

TEST(ClosedLoop, SlowLeaderIsPassedInTheFreeLane) {
  const EpisodeRun r = runScenario("slow-leader");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(metric(r, "collisions"), 0);
  EXPECT_GE(metric(r, "lane_changes"), 1);
  // The slow car drives at 15 m/s from s = 160 at t = 0: by the end the ego is ahead of it.
  const size_t last = r.steps.size() - 1;
  const double t = r.col(last, "t");
  EXPECT_GT(r.col(last, "s"), 160.0 + 15.0 * t + 10.0);
}

// A scripted cut-in (tests/sim/scenarios/cut-in.yaml): the cutter drives at 22 m/s in the right
// lane, 35 m ahead of the ego at 28 m/s, and starts its lane change into the ego's lane at
// t = 4 s. With a high lane-change prior the ego anticipates it: at t = 4 s it is already slower
// and further from the cutter's lane (higher d) than with a low prior, and it moves on into the
// left lane and passes without braking or a fallback, on equilibria alone. With the low prior
// the game expects no cut-in: its equilibria keep the lane until the closed loop's check sees
// the cutter moving in (planner.check_equilibria); then the ego follows its best response to the
// cutter's constant-velocity prediction (planner.response_plans), which moves it left later than
// the high prior's ego (it is past d = 4 m about 2 s later). Neither collides. (Until
// 2026-12-24 the test also compared the minimum gaps; with the low prior the ego then passed the
// cutter too, and min_gap_m counts a car beside the ego as a negative gap. Before response
// plans the low prior's ego braked in the fallback.)
TEST(ClosedLoop, HighLaneChangePriorYieldsEarlierToACutIn) {
  const EpisodeRun low = runScenario("cut-in", "--set hypotheses.lane_change_prior=0.01");
  const EpisodeRun high = runScenario("cut-in", "--set hypotheses.lane_change_prior=0.9");
  ASSERT_EQ(low.code, 0) << low.err;
  ASSERT_EQ(high.code, 0) << high.err;
  auto at = [](const EpisodeRun& r, double t, const std::string& column) {
    for (size_t i = 1; i < r.steps.size(); ++i)
      if (std::abs(r.col(i, "t") - t) < 1e-6) return r.col(i, column);
    ADD_FAILURE() << "no step at t=" << t;
    return std::nan("");
  };
  constexpr double kCutIn = 4.0;  // the scenario's change_lane event
  EXPECT_LT(at(high, kCutIn, "v_s"), at(low, kCutIn, "v_s"));
  EXPECT_GT(at(high, kCutIn, "d"), at(low, kCutIn, "d"));
  auto slowest = [](const EpisodeRun& r) {
    double v = r.col(1, "v_s");
    for (size_t i = 1; i < r.steps.size(); ++i) v = std::min(v, r.col(i, "v_s"));
    return v;
  };
  auto leftmost = [](const EpisodeRun& r) {
    double d = r.col(1, "d");
    for (size_t i = 1; i < r.steps.size(); ++i) d = std::max(d, r.col(i, "d"));
    return d;
  };
  auto first_left_of = [](const EpisodeRun& r, double d) {
    for (size_t i = 1; i < r.steps.size(); ++i)
      if (r.col(i, "d") > d) return r.col(i, "t");
    return std::numeric_limits<double>::infinity();
  };
  const double v0 = high.col(1, "v_s");
  EXPECT_GT(slowest(high), v0 - 1.0);
  EXPECT_GT(leftmost(high), 5.25);  // past the line to the left lane (centre 7 m)
  EXPECT_EQ(metric(high, "fallbacks"), 0);
  EXPECT_EQ(metric(high, "plans_response"), 0);
  EXPECT_GT(metric(low, "plans_response"), 0);
  EXPECT_EQ(metric(low, "fallbacks"), 0);
  EXPECT_LT(first_left_of(high, 4.0) + 1.0, first_left_of(low, 4.0));
  EXPECT_EQ(metric(high, "collisions"), 0);
  EXPECT_EQ(metric(low, "collisions"), 0);
}

// replans.csv: one row per replan, consistent with the summary's counts; the ego follows a
// new solution exactly when the solve converged.
TEST(ClosedLoop, ReplansCsvHasOneRowPerReplanConsistentWithTheSummary) {
  const EpisodeRun r = runScenario("cut-in");
  ASSERT_EQ(r.code, 0) << r.err;
  std::stringstream csv(readFile(r.dir + "/replans.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line,
            "t,status,plan,players,warm,outer_iterations,lq_solves,active_constraints,"
            "kkt_residual,latency_ms,elastic,soft_violation,message");
  std::map<std::string, int> statuses;
  std::map<std::string, int> by_players, plans;
  int rows = 0, fallbacks = 0, with_replicas = 0;
  double last_t = -1;
  while (std::getline(csv, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) c.push_back(cell);
    ASSERT_GE(c.size(), 10u) << line;
    ++rows;
    ++statuses[c[1]];
    EXPECT_GT(std::stod(c[0]), last_t);
    last_t = std::stod(c[0]);
    // An equilibrium is a converged solve's plan (a converged solve's plan can also be rejected
    // by the check: planner.check_equilibria); a response plan is the ego's best response to
    // the cars' constant-velocity predictions; previous and brake are the fallbacks.
    if (c[2] == "equilibrium") {
      EXPECT_EQ(c[1], "Converged") << line;
    }
    EXPECT_TRUE(c[2] == "equilibrium" || c[2] == "feasible" || c[2] == "response" ||
                c[2] == "previous" || c[2] == "brake")
        << line;
    ++plans[c[2]];
    if (c[2] == "previous" || c[2] == "brake") ++fallbacks;
    EXPECT_GE(std::stoi(c[3]), 1) << line;  // the ego (and a replica per hypothesis)
    if (std::stoi(c[3]) >= 2) ++with_replicas;
    ++by_players[c[3]];
    EXPECT_GE(std::stoi(c[6]), 1) << line;  // LQ solves
    EXPECT_GE(std::stod(c[9]), 0.0) << line;
  }
  // The latency percentiles per game size count the same replans.
  const auto& lat = r.summary["metrics"]["replan_latency_by_players"];
  ASSERT_TRUE(lat.is_object());
  std::map<std::string, int> lat_counts;
  for (const auto& [k, v] : lat.items()) {
    lat_counts[k] = v.at("replans").get<int>();
    EXPECT_LE(v.at("p50_ms").get<double>(), v.at("p95_ms").get<double>()) << k;
    EXPECT_LE(v.at("p95_ms").get<double>(), v.at("max_ms").get<double>()) << k;
  }
  EXPECT_EQ(lat_counts, by_players);
  EXPECT_GT(with_replicas, rows / 2);  // the cutter is modelled until the ego leaves it behind
  EXPECT_EQ(rows, metric(r, "replans"));
  EXPECT_EQ(fallbacks, metric(r, "fallbacks"));
  for (const char* p : {"equilibrium", "feasible", "response", "previous", "brake"})
    EXPECT_EQ(plans[p], metric(r, (std::string("plans_") + p).c_str())) << p;
  std::map<std::string, int> expected;
  for (const auto& [k, v] : r.summary["solver_status_counts"].items()) expected[k] = v.get<int>();
  EXPECT_EQ(statuses, expected);
}

// The scenes a run records, re-solved by `mhgame bench scenes` with the same config, give
// every replan's status and LQ-solve count of the run's replans.csv (same replan protocol).
// Without the solves that only the closed loop can run, after its check rejected a plan (the
// check needs the traffic): here the check of equilibria and the elastic game are off.
TEST(ClosedLoop, RecordedScenesResolveToTheRunsSolverResults) {
  const std::string same = " --set planner.check_equilibria=false --set planner.elastic_weight=0";
  const EpisodeRun r = runScenario("cut-in", "--set episode.record_scenes=true" + same);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string csv_out = r.dir + "/bench-scenes.csv";
  const auto b = runMhgame("bench scenes " + r.dir + "/scenes.jsonl --config " +
                           scenario("cut-in") + same + " --out " + csv_out);
  ASSERT_EQ(b.code, 0) << b.err << b.out;
  EXPECT_NE(b.out.find("| scenes |"), std::string::npos) << b.out;
  auto rows = [](const std::string& text, size_t status_col, size_t lq_col) {
    std::vector<std::pair<std::string, std::string>> v;
    std::stringstream ss(text);
    std::string line;
    std::getline(ss, line);  // header
    while (std::getline(ss, line)) {
      std::vector<std::string> c;
      std::stringstream ls(line);
      std::string cell;
      while (std::getline(ls, cell, ',')) c.push_back(cell);
      v.push_back({c.at(status_col), c.at(lq_col)});
    }
    return v;
  };
  const auto run = rows(readFile(r.dir + "/replans.csv"), 1, 6);
  const auto bench = rows(readFile(csv_out), 1, 4);
  ASSERT_EQ(run.size(), static_cast<size_t>(metric(r, "replans")));
  EXPECT_EQ(bench, run);
  // A solver setting changes the results: the comparison can fail.
  const auto c =
      runMhgame("bench scenes " + r.dir + "/scenes.jsonl --config " + scenario("cut-in") + same +
                " --set planner.max_lq_solves=3 --out " + csv_out);
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(rows(readFile(csv_out), 1, 4), run);
  // A scene file that is not one: exit code 2 naming the line.
  const std::string bad = r.dir + "/bad.jsonl";
  std::ofstream(bad) << "{\"t\": 1}\n";
  const auto d = runMhgame("bench scenes " + bad);
  EXPECT_EQ(d.code, 2);
  EXPECT_NE((d.err + d.out).find("line 1"), std::string::npos) << d.err << d.out;
}

// A recorded replan of highway seed 12 (t = 50.1 s), cut down to two players: the ego in the
// middle lane, and the merge hypothesis (p = 0.1) of a car 6.4 m ahead in the left lane, which
// must end in the ego's lane and avoid it. `mhgame bench scenes` on it with the overrides `set`:
// the cells of its one CSV row (t, status, warm, outer_iterations, lq_solves, solve_ms, elastic,
// usable, soft_violation). With
// the closest-pair collision rows it was recorded with (planner.collision_hull=false): the
// tests below are about the stage concepts and the retry on this scene.
std::vector<std::string> solveMergeBesideEgo(const std::string& set) {
  const ScopedTempDir tmp("merge-beside-ego");
  const std::string out = tmp.path() + "/bench.csv";
  const auto r =
      runMhgame("bench scenes " + std::string(MHGAME_SOURCE_DIR) +
                "/tests/sim/data/merge-beside-ego.jsonl --set planner.collision_hull=false" + set +
                " --out " + out);
  EXPECT_EQ(r.code, 0) << r.err << r.out;
  std::stringstream csv(readFile(out));
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  std::vector<std::string> c;
  std::stringstream ls(row);
  for (std::string cell; std::getline(ls, cell, ',');) c.push_back(cell);
  return c;
}

// Under the `nash` stage concept the SQP iterates do not settle (the LQ-solve cap); under
// `constraint_preserving`, where the ego's stage deviations keep the replica's collision rows
// satisfied, the solve converges.
TEST(ClosedLoop, CarBesideTheEgoWithAMergeHypothesisConvergesUnderConstraintPreserving) {
  const auto cp = solveMergeBesideEgo(" --set planner.stage_equilibrium=constraint_preserving");
  ASSERT_EQ(cp.size(), 9u);
  EXPECT_EQ(cp[0], "50.1");
  EXPECT_EQ(cp[1], "Converged");
}

// planner.retry_stage_equilibrium: the same scene under `nash`, retried under
// `constraint_preserving` when the first solve does not converge. The retry's result is the
// replan's, and its LQ solves count both solves (the first one stops at its cap of 400); the
// retry has a cap of its own (planner.retry_max_lq_solves). The first solve adds every violated
// row in its primal-dual updates (planner.primal_dual_adds=all), the rule under which it runs
// into the cap; with the default rule it ends DualInfeasible after 352 LQ solves. The choice
// is planner.retry_choice=on_failure (the second solve only when the first fails); the
// default, fewest_lq_solves, is checked at the end.
TEST(ClosedLoop, AFailedSolveRetriedUnderTheOtherConceptConvergesAndCountsBothSolves) {
  // (Without the elastic retry, which would take over from the capped solves.)
  const std::string rule =
      " --set planner.primal_dual_adds=all --set planner.retry_choice=on_failure"
      " --set planner.elastic_weight=0";
  const std::string first =
      rule + " --set planner.max_lq_solves=400 --set planner.retry_max_lq_solves=0";
  const auto plain = solveMergeBesideEgo(first + " --set planner.retry_stage_equilibrium=none");
  ASSERT_EQ(plain.size(), 9u);
  EXPECT_EQ(plain[1], "MaxIterations");
  EXPECT_EQ(plain[4], "400");
  const auto retried =
      solveMergeBesideEgo(first + " --set planner.retry_stage_equilibrium=constraint_preserving");
  ASSERT_EQ(retried.size(), 9u);
  EXPECT_EQ(retried[1], "Converged");
  EXPECT_GT(std::stoi(retried[4]), 400);
  // planner.retry_max_lq_solves caps the retry on its own: the converged retry above needs more
  // than 10 LQ solves, so with a cap of 10 it stops at 400 + 10.
  const auto capped = solveMergeBesideEgo(
      rule +
      " --set planner.max_lq_solves=400 --set planner.retry_stage_equilibrium=other"
      " --set planner.retry_max_lq_solves=10");
  ASSERT_EQ(capped.size(), 9u);
  EXPECT_EQ(capped[1], "MaxIterations");
  EXPECT_EQ(capped[4], "410");
  // The closed loop's caps (configs/sumo/highway.yaml), on_failure: nash stops at its cap of
  // 50 and the retry under the other concept converges; the LQ solves count both.
  const auto on_failure = solveMergeBesideEgo(" --set planner.retry_choice=on_failure");
  ASSERT_EQ(on_failure.size(), 9u);
  EXPECT_EQ(on_failure[1], "Converged");
  EXPECT_GT(std::stoi(on_failure[4]), 50);
  EXPECT_LE(std::stoi(on_failure[4]), 200);
  // The default choice, fewest_lq_solves (two threads): the same converged result, whose LQ
  // solves are the second solve's alone (nash's 50 are counted apart).
  const auto dflt = solveMergeBesideEgo("");
  ASSERT_EQ(dflt.size(), 9u);
  EXPECT_EQ(dflt[1], "Converged");
  EXPECT_EQ(std::stoi(dflt[4]), std::stoi(on_failure[4]) - 50);
  // Retrying under the concept the solve already uses is no retry.
  const auto same = solveMergeBesideEgo(first + " --set planner.retry_stage_equilibrium=nash");
  ASSERT_EQ(same.size(), 9u);
  auto but_time = [](std::vector<std::string> v) {
    v.erase(v.begin() + 5);  // solve_ms
    return v;
  };
  EXPECT_EQ(but_time(same), but_time(plain));
}

// A solve that stops at its cap with a plan that satisfies every constraint gives the ego that
// plan once the independent check accepts it (sim/plan_check.hpp): on the on-ramp with seed 10
// and lane_change_prior 0.99 the solves on the ramp stop at their LQ-solve cap from 14 s after
// the ego's start, and most leave such a plan. Every replan's plan source is counted once.
TEST(ClosedLoop, AFeasiblePlanOfASolveThatDidNotConvergeIsTakenAndCounted) {
  const EpisodeRun r =
      runConfig(std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/onramp.yaml", "onramp-feasible",
                "--seed 10 --set hypotheses.lane_change_prior=0.99 --set episode.duration_s=16");
  ASSERT_EQ(r.code, 0) << r.err;
  std::stringstream csv(readFile(r.dir + "/replans.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  std::map<std::string, int> plans;
  int rows = 0, streak = 0, longest = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) c.push_back(cell);
    ASSERT_GE(c.size(), 3u) << line;
    ++rows;
    ++plans[c[2]];
    if (c[2] == "feasible") {
      EXPECT_NE(c[1], "Converged") << line;
    }
    const bool no_plan = c[2] == "previous" || c[2] == "brake";
    streak = no_plan ? streak + 1 : 0;
    longest = std::max(longest, streak);
  }
  EXPECT_GE(plans["feasible"], 1) << "the case no longer has a feasible, non-converged plan";
  EXPECT_EQ(rows, metric(r, "replans"));
  int sum = 0;
  for (const char* p : {"equilibrium", "feasible", "response", "previous", "brake"}) {
    EXPECT_EQ(plans[p], metric(r, (std::string("plans_") + p).c_str())) << p;
    sum += plans[p];
  }
  EXPECT_EQ(sum, rows);
  EXPECT_EQ(plans["previous"] + plans["brake"], metric(r, "fallbacks"));
  EXPECT_DOUBLE_EQ(metric(r, "no_plan_share"),
                   static_cast<double>(plans["previous"] + plans["brake"]) / rows);
  EXPECT_EQ(longest, metric(r, "no_plan_longest_streak"));
}

TEST(ClosedLoop, OnRampMergesBeforeTheRampEnds) {
  const EpisodeRun r = runScenario("onramp");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(metric(r, "collisions"), 0);
  EXPECT_NE(r.summary["end_reason"], "ego_left");
  // The acceleration lane (centre y = -8.75) ends at x = 1100: by then the ego is on a highway
  // lane (centres y = -5.25 and -1.75, so y > -7).
  bool passed_end = false;
  for (size_t i = 1; i < r.steps.size(); ++i) {
    if (r.col(i, "x") > 1095.0) {
      passed_end = true;
      EXPECT_GT(r.col(i, "y"), -7.0) << "still in the acceleration lane at x=" << r.col(i, "x");
      break;
    }
  }
  EXPECT_TRUE(passed_end);
  // On the ramp (edge ramp, 504 m, the ego departs at 250 m) the ego keeps the ramp's
  // 22.22 m/s limit (ego.respect_speed_limit); it used to reach its desired 28 m/s there.
  // Its speed target steps up to 28 m/s at the knots it reaches 2 s (at its present speed)
  // past the ramp's end (ego.anticipate_speed_limits, ego.speed_limit_margin_s); its speed
  // cost (weights 1 and 1: a 1 s time constant) starts the speed-up early by e^-2 / 2 of the
  // 5.78 m/s step (0.39 m/s).
  double v_ramp = 0.0;
  for (size_t i = 1; i < r.steps.size(); ++i)
    if (r.col(i, "s") < 500.0) v_ramp = std::max(v_ramp, r.col(i, "v_s"));
  EXPECT_LE(v_ramp, 22.22 + 0.5 * std::exp(-2.0) * (28.0 - 22.22) + 0.05);
  EXPECT_GT(v_ramp, 21.0);  // it does drive at the limit, not below it
  // So it does not jump to its 3 m/s^2 acceleration bound where the ramp ends: the jerk
  // across the ramp's end (from the recorded speeds) stays below 10 m/s^3. Reading only the
  // present lane's limit, it jumped within one 0.1 s step (30 m/s^3).
  double jerk = 0.0;
  for (size_t i = 3; i < r.steps.size(); ++i) {
    if (r.col(i, "s") < 450.0 || r.col(i, "s") > 650.0) continue;
    auto accel = [&](size_t k) {
      return (r.col(k, "v_s") - r.col(k - 1, "v_s")) / (r.col(k, "t") - r.col(k - 1, "t"));
    };
    jerk = std::max(jerk, std::abs(accel(i) - accel(i - 1)) / (r.col(i, "t") - r.col(i - 1, "t")));
  }
  EXPECT_LT(jerk, 10.0);
  // Time loss is against the speed the ego may drive: 22.22 m/s on the ramp (s < 504, the
  // ramp edge's length), its desired 28 m/s after it (33.33 m/s limits). Recomputed here from
  // steps.csv and the network's limits; the 3 m junction at 27.78 m/s is within the tolerance.
  double loss = 0.0;
  for (size_t i = 2; i < r.steps.size(); ++i) {
    const double v_free = r.col(i - 1, "s") < 504.0 ? 22.22 : 28.0;
    loss += (r.col(i, "t") - r.col(i - 1, "t")) - (r.col(i, "s") - r.col(i - 1, "s")) / v_free;
  }
  EXPECT_NEAR(metric(r, "time_loss_s"), loss, 0.05);
  // The ego's recorded velocity is its motion: over each step, the distance it moved along the
  // road is the mean of its speeds at both ends (constant acceleration between steps). SUMO's
  // getSpeed, which the ego's state used to be read from, is capped at the ramp's 22.22 m/s
  // limit and misreads the junction (it was off by up to 1.4 m/s here).
  for (size_t i = 2; i < r.steps.size(); ++i) {
    const double dt = r.col(i, "t") - r.col(i - 1, "t");
    const double moved = (r.col(i, "s") - r.col(i - 1, "s")) / dt;
    ASSERT_NEAR(moved, 0.5 * (r.col(i, "v_s") + r.col(i - 1, "v_s")), 0.01)
        << "at t=" << r.col(i, "t") << " (SUMO reads " << r.col(i, "sumo_speed") << ")";
  }
}

// A slow merge: the ego at 4 m/s on the acceleration lane (which, with the highway, runs due east
// from x = 800 on: SUMO angle 90 degrees) moves sideways at up to 0.6 m/s while it rolls at
// 1-2 m/s. Its velocity is then 20-35 degrees off the road, and SUMO turned the body with it (33
// degrees before any limit, 16.7 at 8847503). The body now stays so nearly aligned with the road
// that its front bumper (where SUMO places a turned body laterally) is at most half the
// planner's safety margin (0.3 m) beside the body's axis.
TEST(ClosedLoop, ASlowMergeKeepsTheBodyWithinItsAngleToTheRoad) {
  const EpisodeRun r =
      runScenario("onramp",
                  "--set ego.desired_speed=4 --set ego.depart_pos=480 --set ego.depart_speed=4 "
                  "--set episode.duration_s=60");
  ASSERT_EQ(r.code, 0) << r.err;
  double worst = 0.0, worst_velocity = 0.0;
  for (size_t i = 1; i < r.steps.size(); ++i) {
    if (r.col(i, "x") < 800.0 || r.col(i, "x") > 1300.0) continue;
    worst = std::max(worst, std::abs(r.col(i, "heading_deg") - 90.0));
    if (r.col(i, "v_s") > 0.5)
      worst_velocity = std::max(
          worst_velocity, std::atan2(std::abs(r.col(i, "v_d")), r.col(i, "v_s")) * 180.0 / M_PI);
  }
  EXPECT_GT(worst_velocity, 20.0);       // the case arises
  const double half_length = 0.5 * 4.5;  // the ego's default length
  EXPECT_LE(half_length * std::sin(worst * M_PI / 180.0), 0.15 + 1e-6) << worst << " degrees";
}

// A lane drop (networks/lanedrop: the right lane ends at s = 1496): the ego, starting in the
// ending lane, is on a continuing lane (d > -1.75) before it gets there, without a collision.
// Seed 3 with the cautious variant is the case that once stayed in the lane until SUMO stopped
// it at the lane's end.
TEST(ClosedLoop, LaneDropIsLeftBeforeTheLaneEnds) {
  const EpisodeRun r =
      runConfig(std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/lanedrop.yaml", "lanedrop",
                "--seed 3 --set planner.variant=cautious --set "
                "episode.duration_s=25");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.summary["end_reason"], "completed");
  EXPECT_EQ(metric(r, "collisions"), 0);
  bool started_in_ending_lane = false, reached_end = false;
  for (size_t i = 1; i < r.steps.size(); ++i) {
    const double s = r.col(i, "s"), d = r.col(i, "d");
    if (d < -1.75) started_in_ending_lane = true;
    if (s >= 1490.0) {
      reached_end = true;
      EXPECT_GT(d, -1.75) << "still in the ending lane at s = " << s;
      break;
    }
  }
  EXPECT_TRUE(started_in_ending_lane);
  EXPECT_TRUE(reached_end);
}

// Lanedrop seed 4 (game): the leader brakes hard for the lane drop while the solves are
// Infeasible for 4 s. The braking fallback at a fixed 3 m/s^2 rear-ended it at t = 64.1 s, and
// once stopped the ego slid off the road sideways. Now it stops behind the leader and drives on.
// The lane choice's gap behind is set back to the fixed 10 m of before 2026-12-19: with the
// new follower's Krauss gap (the default) the ego no longer gets into the failing solves here.
// Without the elastic retry, which gives these replans a plan (the next test). Recorded with
// SUMO's one-lane-per-car model (before the sublane model became the default): its traffic.
const char* kLanedrop4Failing =
    "--seed 4 --set episode.duration_s=26 --set planner.lane_change_rear_headway_s=0 --set "
    "planner.lane_change_rear_standstill_m=0 --set planner.lane_change_rear_decel_mps2=20 "
    "--set sumo.lateral_resolution=0";
TEST(ClosedLoop, BrakingFallbackStopsBehindALeaderBrakingForALaneDrop) {
  const EpisodeRun r =
      runConfig(std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/lanedrop.yaml", "lanedrop-4",
                std::string(kLanedrop4Failing) + " --set planner.elastic_weight=0");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.summary["end_reason"], "completed");
  EXPECT_EQ(metric(r, "collisions"), 0);
  EXPECT_GT(metric(r, "fallbacks_braking"), 0) << "the case no longer exercises the fallback";
  for (size_t i = 1; i < r.steps.size(); ++i)
    EXPECT_GT(r.col(i, "d"), -9.0) << "off the road at t = " << r.col(i, "t");
}

// The same case with the elastic retry (the default): the replans whose hard solves fail get
// the elastic game's plan (the retry's, or the warm-started elastic game's of the replan after
// one), and none brakes in the fallback; the episode ends as before.
TEST(ClosedLoop, TheElasticRetryGivesTheFailingLaneDropReplansAPlan) {
  const EpisodeRun r = runConfig(std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/lanedrop.yaml",
                                 "lanedrop-4-elastic", kLanedrop4Failing);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.summary["end_reason"], "completed");
  EXPECT_EQ(metric(r, "collisions"), 0);
  EXPECT_GT(metric(r, "elastic_retries_taken"), 0);
  EXPECT_EQ(metric(r, "fallbacks_braking"), 0);
  std::stringstream csv(readFile(r.dir + "/replans.csv"));
  std::string line;
  std::getline(csv, line);
  int elastic_rows = 0;
  while (std::getline(csv, line))
    if (line.find("elastic retry after") != std::string::npos ||
        line.find("warm from the last elastic plan") != std::string::npos)
      ++elastic_rows;
  EXPECT_EQ(elastic_rows, static_cast<int>(metric(r, "elastic_retries_taken")));
}

TEST(ClosedLoop, ForcedOverlapIsDetectedByOurCheck) {
  const EpisodeRun r = runScenario("overlap");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GE(metric(r, "collisions_ours"), 1);
  EXPECT_EQ(r.summary["end_reason"], "collision");
  // The car was moved sideways onto the ego from the next lane while the ego kept its own: a
  // cut-in, neither a rear-end in the ego's lane nor the ego's fault.
  EXPECT_EQ(metric(r, "collisions_cut_in"), 1);
  EXPECT_EQ(metric(r, "collisions_ego_at_fault"), 0);
  EXPECT_EQ(metric(r, "collisions_rear_ended"), 0);
}

TEST(ClosedLoop, SameSeedSameStepsDifferentSeedDifferentTraffic) {
  const std::string args = "--set episode.duration_s=6 --set ego.depart_time=20";
  const ScopedTempDir ta("da"), tb("db"), tc("dc");
  const std::string &da = ta.path(), &db = tb.path(), &dc = tc.path();
  const std::string base =
      "run " + std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml --no-plot ";
  ASSERT_EQ(runMhgame(base + "--seed 5 --out " + da + " " + args).code, 0);
  ASSERT_EQ(runMhgame(base + "--seed 5 --out " + db + " " + args).code, 0);
  ASSERT_EQ(runMhgame(base + "--seed 6 --out " + dc + " " + args).code, 0);
  const std::string sa = readFile(da + "/steps.csv"), sb = readFile(db + "/steps.csv"),
                    sc = readFile(dc + "/steps.csv");
  ASSERT_FALSE(sa.empty());
  EXPECT_EQ(sa, sb);
  EXPECT_NE(sa, sc);
}

TEST(ClosedLoop, MissingNetworkIsAnInputError) {
  const ScopedTempDir tmp("x");
  auto r = runMhgame("run " + scenario("free-road") + " --no-plot --out " + tmp.path() +
                     " --set sumo.network=/nonexistent/net.xml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/nonexistent/net.xml"), std::string::npos) << r.err;
}

TEST(ClosedLoop, EgoRouteNotOnTheNetworkIsAnInputError) {
  const ScopedTempDir tmp("x");
  auto r = runMhgame("run " + scenario("free-road") + " --no-plot --out " + tmp.path() +
                     " --set ego.route=[nowhere]");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
}

TEST(ClosedLoop, UnknownConfigKeyIsAConfigError) {
  auto r = runMhgame("run " + scenario("free-road") + " --no-plot --set planner.horizon=3");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("did you mean 'horizon_s'"), std::string::npos) << r.err;
}

TEST(ClosedLoop, EgoNeverInsertedEndsWithARecordedReason) {
  // A blocker parked on the ego's depart position: SUMO keeps the ego pending.
  const EpisodeRun r = runScenario(
      "free-road",
      "--set episode.insert_timeout_s=3 --set ego.depart_time=2 "
      "--set 'episode.vehicles=[{id: blocker, route: [hw], depart_lane: \"1\", depart_pos: 100, "
      "depart_time: 0, depart_speed: 0, max_speed: 0.01}]'");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.summary["end_reason"], "sumo_error") << r.summary.dump();
  EXPECT_NE(r.summary.value("message", "").find("ego"), std::string::npos) << r.summary.dump();
}

// SIGINT and SIGTERM on `mhgame run`: tests/app/run_command_test.cpp (StopSignal).

}  // namespace
}  // namespace mhgame::sim

namespace mhgame::sim {
namespace {

// SUMO driving the ego with the one-lane model: its lane change moves it 3.5 m sideways in one
// 0.1 s step while SUMO's lateral speed reads 0. The metrics see the step: a lateral velocity
// of 3.5 / 0.1 m/s for one step, so a lateral acceleration of at least 35 / 0.1 m/s^2 / 2.
TEST(ClosedLoop, ALaneChangeOfTheOneLaneModelShowsInTheSumoDrivenEgosLateralAcceleration) {
  const EpisodeRun r =
      runConfig(std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml", "sumo-one-lane",
                "--seed 11 --set episode.duration_s=20 --set "
                "planner.variant=sumo --set sumo.lateral_resolution=0");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_GE(metric(r, "lane_changes"), 1) << "the case no longer has SUMO change lanes";
  EXPECT_GT(metric(r, "accel_lat_max"), 150.0);
  EXPECT_GT(metric(r, "jerk_lat_rms"), 10.0);
}

}  // namespace
}  // namespace mhgame::sim
