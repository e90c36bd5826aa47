// The fallback policy after a failed solve (sim/fallback_policy.hpp), without SUMO: when the
// previous plan is kept and what the braking plan that replaces it looks like.
#include "sim/fallback_policy.hpp"
#include "sim/plan_check.hpp"
#include "tests/sim/road_fixtures.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace mhgame::sim {
namespace {

using testing::threeLanes;
using testing::vehicle;

// A converged solve's plan from (s0, d) at constant speed v: knots every 0.2 s for `seconds`.
EgoPlan cruise(double t0, double s0, double d, double v, double seconds) {
  EgoPlan p;
  p.t0 = t0;
  p.source = PlanSource::Equilibrium;
  const int n = static_cast<int>(std::lround(seconds / p.dt));
  for (int k = 0; k <= n; ++k) p.x.push_back({d, s0 + v * p.dt * k, 0.0, v});
  for (int k = 0; k < n; ++k) p.u.push_back({0.0, 0.0});
  return p;
}

class FallbackPlanTest : public ::testing::Test {
 protected:
  const RoadFrame frame = threeLanes();
  const double d1 = frame.sections()[0].lanes[1].dCenter;
  PlannerSection pc;  // horizon 6 s (window 3 s), knot_dt 0.2, fallback_min_decel 0.5
  const VehicleInfo ego = vehicle("ego", 1000.0, d1, 25.0);
  const double t = 10.0;
};

TEST_F(FallbackPlanTest, AClearPreviousPlanIsKeptAsItIs) {
  const EgoPlan previous = cruise(t - 1.0, 975.0, d1, 25.0, 6.0);
  const EgoPlan p = fallbackPlan(previous, t, ego, {}, frame, pc);
  EXPECT_EQ(p.source, PlanSource::Previous);
  EXPECT_EQ(p.t0, previous.t0);
  EXPECT_EQ(p.x, previous.x);
  EXPECT_EQ(p.u, previous.u);
  // A car well ahead in another lane does not matter either.
  EXPECT_EQ(
      fallbackPlan(previous, t, ego, {vehicle("a", 1030.0, d1 + 3.5, 25.0)}, frame, pc).source,
      PlanSource::Previous);
}

TEST_F(FallbackPlanTest, APlanEndingWithinTheWindowOrABrakingPlanIsNotKept) {
  // It ends 2.8 s after t: short of the window (half the 6 s horizon).
  const EgoPlan short_plan = cruise(t - 1.0, 975.0, d1, 25.0, 3.8);
  EXPECT_EQ(fallbackPlan(short_plan, t, ego, {}, frame, pc).source, PlanSource::Brake);
  EgoPlan braking = cruise(t - 1.0, 975.0, d1, 25.0, 6.0);
  braking.source = PlanSource::Brake;
  EXPECT_EQ(fallbackPlan(braking, t, ego, {}, frame, pc).source, PlanSource::Brake);
  EXPECT_EQ(fallbackPlan(EgoPlan{}, t, ego, {}, frame, pc).source, PlanSource::Brake);
}

TEST_F(FallbackPlanTest, APlanIntoAStandingCarIsReplacedByBrakingInLane) {
  const EgoPlan previous = cruise(t - 1.0, 975.0, d1, 25.0, 6.0);
  const VehicleInfo standing = vehicle("a", 1060.0, d1, 0.0);  // reached within 3 s at 25 m/s
  const EgoPlan p = fallbackPlan(previous, t, ego, {standing}, frame, pc);
  ASSERT_EQ(p.source, PlanSource::Brake);
  EXPECT_EQ(p.t0, t);
  EXPECT_EQ(p.dt, pc.knot_dt);
  ASSERT_EQ(p.x.size(), 31u);  // 6 s at 0.2 s, from the ego's present state
  EXPECT_EQ(p.x[0], (std::array<double, 4>{d1, 1000.0, 0.0, 25.0}));
  // Stopping 2 m (follow_min_gap_m) behind the car 55.5 m bumper to bumper ahead from 25 m/s:
  // 25^2 / (2 (55.5 - 2)) m/s^2, within the 6 m/s^2 limit.
  const double gap = 60.0 - 0.5 * (ego.length + standing.length);
  EXPECT_NEAR(-p.u[0][1], 25.0 * 25.0 / (2.0 * (gap - pc.follow_min_gap_m)), 1e-12);
  EXPECT_EQ(p.u[0][0], 0.0);  // already on the lane's centre
  // With nothing ahead it eases off at the least deceleration.
  const EgoPlan free = fallbackPlan(EgoPlan{}, t, ego, {}, frame, pc);
  EXPECT_EQ(-free.u[0][1], pc.fallback_min_decel);
}

TEST_F(FallbackPlanTest, OnlyCarsWithin300MetresAreChecked) {
  const EgoPlan previous = cruise(t - 1.0, 975.0, d1, 25.0, 6.0);
  // A car D metres behind that reaches the ego's planned spot at 2 s, a knot within the window.
  auto closing = [&](double D) { return vehicle("a", 1000.0 - D, d1, 25.0 + D / 2.0); };
  EXPECT_EQ(fallbackPlan(previous, t, ego, {closing(299.0)}, frame, pc).source, PlanSource::Brake);
  EXPECT_EQ(fallbackPlan(previous, t, ego, {closing(301.0)}, frame, pc).source,
            PlanSource::Previous);
}

// A braking car is predicted braking until it stops: a leader 10 m ahead at the ego's 25 m/s
// (bumper gap 5.5 m, 5.3 m beyond the ego's 0.2 m margin) braking at 4 m/s^2 is 2 tau^2 closer
// at tau: clear at the knot of 1.6 s (5.12 m), not at 1.8 s (6.48 m); at its speed, never.
TEST_F(FallbackPlanTest, ABrakingLeaderIsPredictedBrakingUntilItStops) {
  const EgoPlan plan = cruise(t, 1000.0, d1, 25.0, 6.0);
  VehicleInfo leader = vehicle("a", 1010.0, d1, 25.0);
  EXPECT_TRUE(planIsClear(plan, t, 3.0, ego, {leader}, 0.2));
  leader.acceleration = -4.0;
  EXPECT_NEAR(carAlong(leader, 1.0), 1010.0 + 25.0 - 2.0, 1e-12);
  EXPECT_NEAR(carAlong(leader, 10.0), 1010.0 + 25.0 * 25.0 / 8.0, 1e-12);  // stopped at 6.25 s
  EXPECT_FALSE(planIsClear(plan, t, 1.8, ego, {leader}, 0.2));
  EXPECT_TRUE(planIsClear(plan, t, 1.4, ego, {leader}, 0.2));
  leader.acceleration = 2.0;  // an accelerating car is predicted at its speed
  EXPECT_NEAR(carAlong(leader, 1.0), 1035.0, 1e-12);
}

TEST_F(FallbackPlanTest, AKeptPlanMayNotCutInFrontOfAFasterCarUnlessThatCheckIsOff) {
  // The plan moves one lane right at once; a car 20 m behind in that lane at 26 m/s is then
  // followed closer than it needs not to brake, but the boxes never overlap within 3 s.
  const EgoPlan previous = cruise(t - 1.0, 975.0, d1 - 3.5, 25.0, 6.0);
  const VehicleInfo fast = vehicle("a", 980.0, d1 - 3.5, 26.0);
  ASSERT_TRUE(planIsClear(previous, t, 3.0, ego, {fast}, 0.2));
  EXPECT_EQ(fallbackPlan(previous, t, ego, {fast}, frame, pc).source, PlanSource::Brake);
  pc.kept_plan_rear_gap = false;
  EXPECT_EQ(fallbackPlan(previous, t, ego, {fast}, frame, pc).source, PlanSource::Previous);
}

// The checked braking fallback (checkedBrakingPlan) on the straight three-lane road: lanes at
// d = -3.5, 0 and 3.5 (lines at -1.75 and 1.75), every car 4.5 m x 1.8 m.
class CheckedBrakingTest : public ::testing::Test {
 protected:
  const RoadFrame frame = threeLanes();
  PlannerSection pc;  // a_lat_max 2, a_long_min -6, horizon 6 s at 0.2 s, min gap 2 m
  const double t = 10.0;
  // Straddling the line at 1.75: centre at d = 1.2, body [0.3, 2.1], moving left at 0.8 m/s.
  VehicleInfo straddling() const {
    VehicleInfo e = vehicle("ego", 1000.0, 1.2, 25.0);
    e.road.vd = 0.8;
    return e;
  }
};

// Do two road-aligned boxes (centres (s, d), sizes L x W) overlap? The test's own oracle.
bool boxesOverlap(double s1, double d1, double l1, double w1, double s2, double d2, double l2,
                  double w2) {
  return std::abs(s1 - s2) < 0.5 * (l1 + l2) && std::abs(d1 - d2) < 0.5 * (w1 + w2);
}

// The plan's lateral motion, knot to knot: the acceleration within the bound and the velocity
// changing by what it says (no sideways jump), from the ego's own lateral velocity.
void expectLateralWithin(const EgoPlan& p, double a_lat_max, double vd0) {
  ASSERT_FALSE(p.x.empty());
  EXPECT_EQ(p.x[0][2], vd0);
  for (size_t k = 0; k < p.u.size(); ++k) {
    // Braking along the heading scales the lateral speed with the longitudinal one; the
    // steering on top of that stays within the bound.
    const double vs0 = p.x[k][3], vs1 = p.x[k + 1][3];
    const double braked = vs0 > 0.0 ? p.x[k][2] * vs1 / vs0 : 0.0;
    EXPECT_LE(std::abs(p.x[k + 1][2] - braked), a_lat_max * p.dt + 1e-9) << "stage " << k;
    EXPECT_NEAR(p.x[k + 1][2] - p.x[k][2], p.u[k][0] * p.dt, 1e-12) << "stage " << k;
    EXPECT_NEAR(p.x[k + 1][0] - p.x[k][0], 0.5 * (p.x[k][2] + p.x[k + 1][2]) * p.dt, 1e-12);
  }
}

TEST_F(CheckedBrakingTest, AStraddlingEgoWithAClearTargetLaneFinishesItsLaneChange) {
  const VehicleInfo ego = straddling();
  const EgoPlan p = fallbackPlan(EgoPlan{}, t, ego, {}, frame, pc);
  ASSERT_EQ(p.source, PlanSource::Brake);
  EXPECT_NE(p.note.find("finishing the lane change"), std::string::npos) << p.note;
  EXPECT_EQ(p.x[0], (std::array<double, 4>{1.2, 1000.0, 0.8, 25.0}));
  // It moves on to the left lane's centre, without overshooting it by more than 5 cm.
  EXPECT_NEAR(p.x.back()[0], 3.5, 0.1);
  for (const auto& x : p.x) EXPECT_LT(x[0], 3.55);
  expectLateralWithin(p, pc.a_lat_max, 0.8);
  // Nothing ahead: it eases off at the least deceleration.
  EXPECT_DOUBLE_EQ(-p.u[0][1], pc.fallback_min_decel);
}

TEST_F(CheckedBrakingTest, WithACarAlongsideInTheTargetLaneItReturnsToTheLaneItLeft) {
  const VehicleInfo ego = straddling();
  // Alongside in the left lane, at the ego's speed: 0.5 m from the ego's side now.
  const VehicleInfo beside = vehicle("b", 1001.0, 3.5, 25.0);
  const EgoPlan p = fallbackPlan(EgoPlan{}, t, ego, {beside}, frame, pc);
  ASSERT_EQ(p.source, PlanSource::Brake);
  EXPECT_NE(p.note.find("back to the lane it left"), std::string::npos) << p.note;
  EXPECT_NEAR(p.x.back()[0], 0.0, 0.1);
  expectLateralWithin(p, pc.a_lat_max, 0.8);
  // Its lateral velocity turns around at the bound: it is still moving left for 0.4 s.
  EXPECT_GT(p.x[1][2], 0.0);
  // The oracle: the ego's box never overlaps that car's (moving on at 25 m/s) over the whole
  // plan, sampled every 0.05 s.
  for (double tau = 0; tau <= 6.0 + 1e-9; tau += 0.05) {
    const auto x = p.at(t + tau);
    EXPECT_FALSE(boxesOverlap(x[1], x[0], 4.5, 1.8, 1001.0 + 25.0 * tau, 3.5, 4.5, 1.8))
        << "at " << tau << " s";
  }
  // Finishing the lane change would have met the car: the check rejected it.
  const EgoPlan on = brakingPlan(t, {1.2, 1000.0, 0.8, 25.0}, 3.5, pc.knot_dt, 30,
                                 pc.fallback_min_decel, pc.a_lat_max);
  EXPECT_FALSE(committedPartIsClear(on, ego, {beside}, pc));
}

// On-ramp seed 40's last replans: in a queue at 2 m/s, moving left at 1.9 m/s across the line
// at 1.75, the car ahead in the lane it leaves (centre d = 0.3, 1.3 m from bumper to bumper,
// braking from 0.4 m/s), the target lane's cars 70 m back at 27 m/s (finishing the lane change
// cuts in front of them). The fallback must stop the ego behind the car ahead: the oracle moves
// that car braking at 2 m/s^2 to a stop and looks for an overlap every 0.01 s.
TEST_F(CheckedBrakingTest, MovingSidewaysInAQueueItStillStopsBehindTheCarAhead) {
  VehicleInfo ego = vehicle("ego", 1000.0, 1.0, 2.07);
  ego.road.vd = 1.87;
  VehicleInfo ahead = vehicle("a", 1005.8, 0.3, 0.4);
  ahead.acceleration = -2.0;
  const VehicleInfo fast = vehicle("f", 930.0, 3.5, 27.0);
  const EgoPlan p = fallbackPlan(EgoPlan{}, t, ego, {ahead, fast}, frame, pc);
  ASSERT_EQ(p.source, PlanSource::Brake);
  EXPECT_EQ(p.x.back()[3], 0.0) << p.note;
  EXPECT_EQ(p.x.back()[2], 0.0) << p.note;
  for (double tau = 0; tau <= 6.0 + 1e-9; tau += 0.01) {
    const auto x = p.at(t + tau);
    const double t_stop = 0.2;  // 0.4 m/s at 2 m/s^2
    const double tt = std::min(tau, t_stop);
    const double s_a = 1005.8 + 0.4 * tt - tt * tt;
    EXPECT_FALSE(boxesOverlap(x[1], x[0], 4.5, 1.8, s_a, 0.3, 4.5, 1.8))
        << "at " << tau << " s: " << p.note;
  }
  // Braking along the heading: it stops in the distance braking straight from 2.07 m/s takes.
  const EgoPlan hard = brakingPlan(t, {1.0, 1000.0, 1.87, 2.07}, 0.0, 0.2, 30, 6.0, 2.0);
  const EgoPlan straight = brakingPlan(t, {1.0, 1000.0, 0.0, 2.07}, 0.0, 0.2, 30, 6.0, 2.0);
  EXPECT_DOUBLE_EQ(hard.x.back()[1], straight.x.back()[1]);
  EXPECT_LT(hard.x.back()[1] - 1000.0, 2.07 * 0.2 + 2.07 * 2.07 / 12.0);
}

TEST_F(CheckedBrakingTest, NotChangingLanesItBrakesInTheLaneNearestItsCentre) {
  VehicleInfo ego = straddling();
  ego.road.vd = 0.05;  // below kLaneChangeSpeed: no lane change under way; the nearest lane is 0
  const auto cands = brakingCandidates(ego, {}, frame, pc, 3.0);
  ASSERT_FALSE(cands.empty());
  EXPECT_EQ(cands.front().kind, BrakingCandidate::Kind::InLane);
  EXPECT_EQ(cands.front().lane_d, 0.0);
  const EgoPlan p = fallbackPlan(EgoPlan{}, t, ego, {}, frame, pc);
  EXPECT_NE(p.note.find("in lane"), std::string::npos) << p.note;
  EXPECT_NEAR(p.x.back()[0], 0.0, 0.1);
  // Candidates: per lane the lane's own deceleration, halfway to the hardest, the hardest.
  EXPECT_EQ(cands.size(), 6u);  // two lanes overlapped, nothing ahead: 0.5, 3.25, 6
  EXPECT_EQ(cands[1].decel, 0.5 * (pc.fallback_min_decel - pc.a_long_min));
  EXPECT_EQ(cands[2].decel, -pc.a_long_min);
}

// Lateral acceleration bound over many starts (lateral offsets and speeds, longitudinal speeds,
// decelerations, bounds): never above the bound, and a car that was not sliding sideways does not
// start to (so once stopped it has no lateral speed).
TEST(BrakingPlan, KeepsTheLateralAccelerationBoundFromAnyStart) {
  int n = 0;
  for (double a_lat : {0.5, 2.0})
    for (double d0 : {-2.0, 0.3, 1.75})
      for (double vd0 : {-2.0, -0.5, 0.0, 1.0, 3.0})
        for (double vs0 : {0.0, 1.0, 8.0, 30.0})
          for (double decel : {0.5, 6.0}) {
            SCOPED_TRACE(::testing::Message()
                         << a_lat << " " << d0 << " " << vd0 << " " << vs0 << " " << decel);
            const EgoPlan p = brakingPlan(0.0, {d0, 0.0, vd0, vs0}, 0.0, 0.2, 30, decel, a_lat);
            expectLateralWithin(p, a_lat, vd0);
            // A start that does not slide (lateral speed within 0.3 times the longitudinal)
            // never does; one that does (moving sideways at a standstill, say) only slows its
            // lateral motion.
            const bool rolling = std::abs(vd0) <= 0.3 * vs0;
            for (size_t k = 0; k < p.u.size(); ++k) {
              const auto& x = p.x[k + 1];
              EXPECT_GE(x[3], 0.0);
              EXPECT_LE(x[3], p.x[k][3] + 1e-12);    // it never speeds up
              EXPECT_GE(p.u[k][1], -decel - 1e-12);  // nor brakes harder than asked
              const double vd_max =
                  rolling ? 0.3 * x[3] : std::max(std::abs(p.x[k][2]), 0.3 * x[3]);
              EXPECT_LE(std::abs(x[2]), vd_max + 1e-12) << "knot " << k + 1;
            }
            if (rolling && p.x.back()[3] == 0.0) {
              EXPECT_EQ(p.x.back()[2], 0.0);
            }
            ++n;
          }
  EXPECT_EQ(n, 240);
}

// A leader 40 m ahead (centres) at 20 m/s that brakes at 6 m/s^2 to a stop from now on: the
// oracle integrates both cars every 0.01 s; the ego at 25 m/s must stop behind it, the bumpers
// at least follow_min_gap_m apart, and stay behind it all the way.
TEST_F(CheckedBrakingTest, ALeaderBrakingAheadGivesAPlanThatStopsBehindIt) {
  const VehicleInfo ego = vehicle("ego", 1000.0, 0.0, 25.0);
  const VehicleInfo leader = vehicle("l", 1040.0, 0.0, 20.0);
  const EgoPlan p = fallbackPlan(EgoPlan{}, t, ego, {leader}, frame, pc);
  ASSERT_EQ(p.source, PlanSource::Brake);
  EXPECT_NE(p.note.find("in lane"), std::string::npos) << p.note;
  EXPECT_EQ(p.x.back()[3], 0.0);  // stopped within the 6 s horizon
  double s_l = 1040.0, v_l = 20.0, min_gap = 1e9;
  for (double tau = 0; tau <= 6.0 + 1e-9; tau += 0.01) {
    const double gap = s_l - p.at(t + tau)[1] - 4.5;
    min_gap = std::min(min_gap, gap);
    const double dv = std::min(v_l, 6.0 * 0.01);
    s_l += (v_l - 0.5 * dv) * 0.01;
    v_l -= dv;
  }
  EXPECT_GE(min_gap, pc.follow_min_gap_m - 0.05);
  // It stops where the leader does, less the gap: not much farther back (it does not brake
  // harder than that needs).
  const double stop_l = 1040.0 + 20.0 * 20.0 / 12.0;
  EXPECT_NEAR(p.x.back()[1], stop_l - 4.5 - pc.follow_min_gap_m, 0.05);
  EXPECT_LE(-p.u[0][1], -pc.a_long_min);
}

TEST_F(CheckedBrakingTest, WhenNoCandidatePassesItBrakesHardestInLaneAndSaysSo) {
  const VehicleInfo ego = vehicle("ego", 1000.0, 0.0, 20.0);
  // A car 6 m behind (centres) closing at 15 m/s: every braking plan meets it.
  const VehicleInfo closing = vehicle("c", 994.0, 0.0, 35.0);
  const EgoPlan p = fallbackPlan(EgoPlan{}, t, ego, {closing}, frame, pc);
  ASSERT_EQ(p.source, PlanSource::Brake);
  EXPECT_NE(p.note.find("no braking plan passed the check"), std::string::npos) << p.note;
  EXPECT_EQ(p.u[0][1], pc.a_long_min);
  EXPECT_EQ(p.x.back()[0], 0.0);
}

TEST(PlanSource, HasTheTextOfThePlanColumns) {
  EXPECT_STREQ(toString(PlanSource::Equilibrium), "equilibrium");
  EXPECT_STREQ(toString(PlanSource::Feasible), "feasible");
  EXPECT_STREQ(toString(PlanSource::Previous), "previous");
  EXPECT_STREQ(toString(PlanSource::Brake), "brake");
  EXPECT_STREQ(toString(PlanSource::None), "");
}

}  // namespace
}  // namespace mhgame::sim
