// The fallback policy after a failed solve (sim/fallback_policy.hpp), without SUMO: when the
// previous plan is kept and what the braking plan that replaces it looks like.
#include "sim/fallback_policy.hpp"
#include "tests/sim/road_fixtures.hpp"

#include <gtest/gtest.h>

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

TEST(PlanSource, HasTheTextOfThePlanColumns) {
  EXPECT_STREQ(toString(PlanSource::Equilibrium), "equilibrium");
  EXPECT_STREQ(toString(PlanSource::Feasible), "feasible");
  EXPECT_STREQ(toString(PlanSource::Previous), "previous");
  EXPECT_STREQ(toString(PlanSource::Brake), "brake");
  EXPECT_STREQ(toString(PlanSource::None), "");
}

}  // namespace
}  // namespace mhgame::sim
