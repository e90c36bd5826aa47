// SUMO's sublane model (--lateral-resolution) with an ego moved by moveToXY: the facts the
// co-simulation relies on, each checked against geometry (oriented boxes, commanded positions),
// not against SUMO's own reports. Real SUMO through libsumo, one simulation at a time.
//
// The network is networks/lanedrop: lanes 3.5 m wide at y = -8.75 (lane 0, which ends at
// x = 1496), -5.25 (lane 1) and -1.75 (lane 2); the line between lanes 1 and 2 is y = -3.5.
#include <gtest/gtest.h>
#include <libsumo/libsumo.h>

#include <cmath>
#include <string>

#include "sim/collision.hpp"
#include "sim/road_frame_sumo.hpp"
#include "sim/scene.hpp"
#include "sim/sumo_session.hpp"

namespace mhgame::sim {
namespace {

constexpr double kEgoLength = 4.5;
constexpr double kEgoWidth = 1.8;

SumoOptions lanedrop(double lateral_resolution) {
  SumoOptions o;
  o.netFile = std::string(MHGAME_SOURCE_DIR) + "/networks/lanedrop/lanedrop.net.xml";
  o.routeFiles = {std::string(MHGAME_SOURCE_DIR) + "/tests/sim/data/sublane-lanedrop.rou.xml"};
  o.seed = 1;
  o.lateralResolution = lateral_resolution;
  return o;
}

OrientedBox boxOf(const VehicleInfo& v) {
  return {{v.world.x, v.world.y, v.world.heading}, v.length, v.width};
}
OrientedBox egoBox(double x, double y) {
  return {{x, y, 0.0}, kEgoLength, kEgoWidth};
}

// The ego drives along +x at `speed` with its centre at lateral y (moveTo every step).
struct CommandedEgo {
  SumoSession& sim;
  double x = 0.0, y = 0.0, speed = 0.0;
  void start(double depart_pos, int lane, double speed_) {
    speed = speed_;
    sim.addVehicle("ego", "r", "ego", std::to_string(lane), std::to_string(depart_pos),
                   std::to_string(speed));
    sim.waitForInsertion("ego", 1.0);
    sim.takeControl("ego");
    x = libsumo::Vehicle::getPosition("ego").x - 0.5 * kEgoLength;
    y = libsumo::Vehicle::getPosition("ego").y;
  }
  void step() {
    x += speed * sim.stepLength();
    sim.moveTo("ego", {x, y, 0.0}, kEgoLength, speed);
    sim.step();
  }
};

TEST(Sublane, SumoReportsTheCommandedLateralOffsetOfTheEgo) {
  for (const double res : {0.0, 0.8}) {
    SumoSession sim(lanedrop(res));
    const RoadFrame frame = roadFrameFromSumo(routeEdges("r"));
    CommandedEgo ego{sim};
    ego.start(300, 1, 20.0);
    for (const double y : {-5.25, -4.6, -3.9, -3.3, -2.2}) {
      ego.y = y;
      for (int k = 0; k < 5; ++k) ego.step();
      const VehicleInfo v = readVehicle("ego", frame);
      EXPECT_NEAR(v.world.y, y, 1e-6) << "resolution " << res;
      // SUMO's own lateral offset: from the centre of the lane the ego's centre is in.
      const double lane_centre = v.laneIndex == 2 ? -1.75 : v.laneIndex == 1 ? -5.25 : -8.75;
      EXPECT_EQ(v.laneIndex, y > -3.5 ? 2 : 1) << "y " << y;
      EXPECT_NEAR(libsumo::Vehicle::getLateralLanePosition("ego"), y - lane_centre, 1e-6)
          << "y " << y << ", resolution " << res;
    }
  }
}

// SUMO keeps every car aligned with its lane: a body turned by theta is placed, for its lane
// position and for the other cars' view of it, at the lateral offset of its front bumper (the
// point moveToXY is given), (L / 2) sin(theta) beside its centre. The commanded body angle must
// stay small (sim::maxBodyAngle) or SUMO's cars see the ego where it is not.
TEST(Sublane, SumoPlacesATurnedBodyAtItsFrontBumpersOffset) {
  for (const double res : {0.0, 0.8}) {
    SumoSession sim(lanedrop(res));
    CommandedEgo ego{sim};
    ego.start(300, 1, 5.0);
    ego.y = -5.25;  // lane 1's centre
    for (const double theta : {0.0, 0.1, 0.2, -0.2}) {
      for (int k = 0; k < 3; ++k) {
        ego.x += ego.speed * sim.stepLength();
        sim.moveTo("ego", {ego.x, ego.y, theta}, kEgoLength, ego.speed);
        sim.step();
      }
      EXPECT_NEAR(libsumo::Vehicle::getLateralLanePosition("ego"),
                  0.5 * kEgoLength * std::sin(theta), 1e-6)
          << "theta " << theta << ", resolution " << res;
    }
  }
}

// The collision mechanism seen in every study before the sublane model: the ego straddles the
// line between lanes 1 and 2 with its centre just in lane 2 (0.9 m of its body in lane 1). A
// truck in lane 0, beside it at the same speed, must leave its lane before it ends. Without the
// sublane model SUMO sees the ego in lane 2 only, and the truck changes into lane 1 in one step,
// into the ego's body. With it, the truck waits and changes in behind the ego.
TEST(Sublane, ATruckThatMustMergeDoesNotChangeIntoAStraddlingEgo) {
  for (const double res : {0.0, 0.8}) {
    for (const double dx : {-3.0, 0.0, 3.0}) {
      SumoSession sim(lanedrop(res));
      const RoadFrame frame = roadFrameFromSumo(routeEdges("r"));
      CommandedEgo ego{sim};
      sim.addVehicle("truck", "r", "slow_truck", "0", std::to_string(1100 + 6 + dx), "20");
      ego.start(1100, 1, 20.0);
      sim.requireRunning("truck");
      ego.y = -3.45;
      int overlapping_steps = 0;
      bool merged = false;
      for (int k = 0; k < 300 && sim.vehicleStatus("truck") == VehicleStatus::kRunning; ++k) {
        ego.step();
        const VehicleInfo t = readVehicle("truck", frame);
        if (overlaps(boxOf(t), egoBox(ego.x, ego.y))) ++overlapping_steps;
        if (t.edgeId == "ld3" && t.laneIndex == 1) merged = true;
      }
      if (res > 0.0) {
        EXPECT_EQ(overlapping_steps, 0) << "sublane model, truck at dx " << dx;
        EXPECT_TRUE(merged) << "the truck never left its ending lane, dx " << dx;
      } else {
        EXPECT_GT(overlapping_steps, 0) << "without the sublane model the mechanism is gone?";
      }
    }
  }
}

// SUMO's collision check does not cover a side overlap while the ego's centre is still in its
// own lane, also under the sublane model: the co-simulator's own oriented-box check must.
TEST(Sublane, SumoMissesASideOverlapUntilTheEgoCentreCrossesTheLine) {
  SumoSession sim(lanedrop(0.8));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("r"));
  CommandedEgo ego{sim};
  sim.addVehicle("car", "r", "car", "1", "502", "20");
  ego.start(500, 2, 20.0);
  sim.requireRunning("car");
  libsumo::Vehicle::setLaneChangeMode("car", 0);
  libsumo::Vehicle::setMaxSpeed("car", 20.0);
  int ours_only = 0, both = 0;
  for (int k = 0; k < 40; ++k) {
    ego.y = std::max(-5.25, ego.y - 0.1);  // slide right, 1 m/s
    ego.step();
    const VehicleInfo c = readVehicle("car", frame);
    const bool ours = overlaps(boxOf(c), egoBox(ego.x, ego.y));
    const bool sumo = !sim.collisionsLastStep().empty();
    EXPECT_FALSE(sumo && !ours) << "SUMO reports a collision where the boxes are apart";
    if (ours && !sumo) {
      ++ours_only;
      EXPECT_GT(ego.y, -3.5) << "SUMO missed an overlap after the centre crossed";
    }
    if (ours && sumo) ++both;
  }
  EXPECT_GT(ours_only, 0);
  EXPECT_GT(both, 0);
}

// A lane change under the sublane model takes seconds at the type's maxSpeedLat; readVehicle's
// v_d is the lateral motion (finite differences of d), not the heading's reading of it.
TEST(Sublane, ReadVehicleGivesTheLateralSpeedOfALaneChangeInProgress) {
  SumoSession sim(lanedrop(0.8));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("r"));
  sim.addVehicle("car", "r", "car", "1", "500", "20");
  sim.waitForInsertion("car", 1.0);
  libsumo::Vehicle::setMaxSpeed("car", 20.0);
  libsumo::Vehicle::setLaneChangeMode("car", 0);
  libsumo::Vehicle::changeSublane("car", 3.5);
  VehicleInfo prev = readVehicle("car", frame);
  double y_front = libsumo::Vehicle::getPosition("car").y;
  double max_vd = 0.0, t_start = -1.0, t_end = -1.0;
  for (int k = 0; k < 80; ++k) {
    sim.step();
    const VehicleInfo v = readVehicle("car", frame);
    // SUMO moves the car (its front bumper, SUMO's reference point) by the lateral speed of the
    // step just taken. (Its centre lags by up to 0.1 m/s while the lateral speed changes: SUMO
    // turns the body by only 5/8 of the motion's angle, about its front.)
    const double y = libsumo::Vehicle::getPosition("car").y;
    EXPECT_NEAR(v.road.vd, (y - y_front) / sim.stepLength(), 1e-6) << "t " << sim.time();
    y_front = y;
    max_vd = std::max(max_vd, v.road.vd);
    if (v.road.d > prev.road.d + 1e-6 && t_start < 0) t_start = sim.time();
    if (v.road.d > prev.road.d + 1e-6) t_end = sim.time();
    prev = v;
  }
  EXPECT_NEAR(max_vd, 1.0, 1e-6);          // the default maxSpeedLat
  EXPECT_GT(t_end - t_start, 3.0);         // 3.5 m at most 1 m/s
  EXPECT_NEAR(prev.world.y, -1.75, 1e-6);  // at the centre of lane 2
}

}  // namespace
}  // namespace mhgame::sim
