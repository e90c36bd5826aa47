// The braking the ego's lane changes impose on others (sim/imposed_braking.hpp), on made-up
// cars whose decelerations and time losses are computed by hand.
#include "sim/imposed_braking.hpp"

#include <gtest/gtest.h>

namespace mhgame::sim {
namespace {

// Lanes of 3.5 m, lane k centred at d = 3.5 k.
std::optional<int> laneOf(const VehicleInfo& v) {
  return static_cast<int>(std::lround(v.road.d / 3.5));
}

VehicleInfo car(const std::string& id, double s, int lane, double speed, double accel = 0.0) {
  VehicleInfo v;
  v.id = id;
  v.road.s = s;
  v.road.d = 3.5 * lane;
  v.world.speed = speed;
  v.acceleration = accel;
  return v;
}

// The ego at 20 m/s from s = 100, in lane 1 until t = 1 s, then in lane 2.
int egoLaneAt(double t) {
  return t < 1.0 ? 1 : 2;
}
VehicleInfo egoAt(double t) {
  return car("ego", 100 + 20 * t, egoLaneAt(t), 20);
}

TEST(ImposedBraking, FollowsTheNewAndTheOldFollowerForTheWindow) {
  ImposedBrakingTracker tr(laneOf, 5.0, 4.0);
  const double dt = 0.5;
  // The ego in lane 1 until t = 1, then lane 2. "new" is behind it in lane 2, "old" behind it in
  // lane 1, "ahead" in front in lane 2 and "far" further behind in lane 2 (not the nearest).
  for (int k = 0; k <= 16; ++k) {
    const double t = k * dt;
    // "new" brakes at 3 m/s^2 from t = 1 to 2 (speed 20 -> 17), at 5 m/s^2 at t = 7 (after the
    // window: not counted), and keeps 17 m/s in between.
    const double a_new = (t > 1.0 && t <= 2.0) ? -3.0 : (t == 7.0 ? -5.0 : 0.0);
    const double v_new = t <= 1.0 ? 20.0 : t <= 2.0 ? 20.0 - 3.0 * (t - 1.0) : 17.0;
    std::vector<VehicleInfo> all = {car("new", 90 + 20 * t, 2, v_new, a_new),
                                    car("far", 60 + 20 * t, 2, 20),
                                    car("ahead", 130 + 20 * t, 2, 20)};
    // "old" brakes at 4.5 m/s^2 once, at t = 2, and leaves the simulation after t = 3.
    if (t <= 3.0) all.push_back(car("old", 85 + 20 * t, 1, 20, t == 2.0 ? -4.5 : 0.0));
    tr.observe(t, egoAt(t), egoLaneAt(t), all);
  }
  ASSERT_EQ(tr.events().size(), 2u);
  const ImposedEvent& n = tr.events()[0];
  const ImposedEvent& o = tr.events()[1];
  EXPECT_EQ(n.car, "new");
  EXPECT_TRUE(n.new_follower);
  EXPECT_DOUBLE_EQ(n.t0, 1.0);
  EXPECT_DOUBLE_EQ(n.v0, 20.0);
  EXPECT_DOUBLE_EQ(n.decel, 3.0);
  // Speeds after t0 at steps of 0.5 s up to t = 6: 18.5, 17, 17, 17 ... (10 steps).
  // Loss = 0.5 * ((1 - 18.5/20) + 9 * (1 - 17/20)) = 0.5 * (0.075 + 1.35).
  EXPECT_NEAR(n.time_loss, 0.5 * (0.075 + 9 * 0.15), 1e-12);
  EXPECT_DOUBLE_EQ(n.t_last, 6.0);
  EXPECT_DOUBLE_EQ(n.decel_led, 3.0);  // the ego, in lane 2 from t = 1, is right ahead of it
  EXPECT_EQ(o.car, "old");
  EXPECT_FALSE(o.new_follower);
  EXPECT_DOUBLE_EQ(o.decel, 4.5);
  EXPECT_DOUBLE_EQ(o.t_last, 3.0);  // gone after t = 3
  const ImposedSummary s = tr.summary();
  EXPECT_EQ(s.events, 2);
  EXPECT_EQ(s.new_events, 1);
  EXPECT_EQ(s.old_events, 1);
  EXPECT_DOUBLE_EQ(s.decel_new_max, 3.0);
  EXPECT_DOUBLE_EQ(s.decel_old_max, 4.5);
  EXPECT_DOUBLE_EQ(s.decel_mean, 3.75);
  EXPECT_DOUBLE_EQ(s.hard_share, 0.5);  // 4.5 > b_safe = 4
}

// MOBIL's imposed braking is the follower's with the ego as its leader: braking for a car that
// comes in between them, or for one beside its path ahead, is the follower's own business.
TEST(ImposedBraking, BrakingWithTheEgoAheadIsKeptApart) {
  ImposedBrakingTracker tr(laneOf, 5.0, 4.0);
  const double dt = 0.5;
  for (int k = 0; k <= 12; ++k) {
    const double t = k * dt;
    // "f" brakes at 2 m/s^2 at t = 1.5 with the ego just ahead of it; from t = 2.5 "cut" sits
    // between them (straddling, 1.2 m off its lane centre: its body still overlaps f's path),
    // and f brakes at 5 m/s^2 at t = 3 for it.
    const double a_f = t == 1.5 ? -2.0 : t == 3.0 ? -5.0 : 0.0;
    std::vector<VehicleInfo> all = {car("f", 85 + 20 * t, 2, 20, a_f)};
    if (t >= 2.5) {
      VehicleInfo cut = car("cut", 92 + 20 * t, 2, 20);
      cut.road.d -= 1.2;
      all.push_back(cut);
    }
    tr.observe(t, egoAt(t), egoLaneAt(t), all);
  }
  ASSERT_EQ(tr.events().size(), 1u);  // no car behind in lane 1
  EXPECT_DOUBLE_EQ(tr.events()[0].decel, 5.0);
  EXPECT_DOUBLE_EQ(tr.events()[0].decel_led, 2.0);
  EXPECT_DOUBLE_EQ(tr.summary().decel_new_max, 5.0);
  EXPECT_DOUBLE_EQ(tr.summary().decel_led_new_max, 2.0);

  // A car beside f's path ahead (one lane over, bodies apart sideways) does not hide the ego.
  ImposedBrakingTracker beside(laneOf, 5.0, 4.0);
  for (int k = 0; k <= 4; ++k) {
    const double t = k * dt;
    beside.observe(
        t, egoAt(t), egoLaneAt(t),
        {car("f", 85 + 20 * t, 2, 20, t == 1.5 ? -3.0 : 0.0), car("next", 92 + 20 * t, 3, 20)});
  }
  ASSERT_EQ(beside.events().size(), 1u);
  EXPECT_DOUBLE_EQ(beside.events()[0].decel_led, 3.0);
}

TEST(ImposedBraking, NoLaneChangeNoEvent) {
  ImposedBrakingTracker tr(laneOf);
  for (int k = 0; k < 20; ++k)
    tr.observe(0.1 * k, car("ego", 100, 1, 20), 1, {car("behind", 80, 1, 20, -6.0)});
  EXPECT_EQ(tr.summary().events, 0);
  EXPECT_DOUBLE_EQ(tr.summary().hard_share, 0.0);
}

}  // namespace
}  // namespace mhgame::sim
