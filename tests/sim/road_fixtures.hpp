#pragma once
// Fixtures of the sim tests that run without SUMO: a straight road and cars on it.
#include <cmath>
#include <string>

#include "sim/road_frame.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim::testing {

/// A straight 3-lane road `length` m long; lane 1's centre is at d = 0 (lanes 3.5 m apart).
inline RoadFrame threeLanes(double length = 3000.0) {
  auto lane = [length](const std::string& id, double y) {
    return LaneGeometry{id, 3.5, {{0, y}, {length, y}}};
  };
  return RoadFrame::fromEdges(
      {{"e", {lane("e_0", -8.75), lane("e_1", -5.25), lane("e_2", -1.75)}}});
}

/// A car `id` at road position (s, d) moving at `vs` along the road (VehicleInfo's default
/// size, 4.5 m x 1.8 m).
inline VehicleInfo vehicle(const std::string& id, double s, double d, double vs) {
  VehicleInfo v;
  v.id = id;
  v.road = {s, d, vs, 0.0};
  return v;
}

// A straight 3-lane edge, lanes 3.5 m apart (lane 0 rightmost), 2 km long.
// The ego at s = 500 m, lateral offset d, 24 m/s along the road, with the config's size.
inline VehicleInfo egoAt(double d, const ScenarioConfig& cfg) {
  VehicleInfo ego;
  ego.id = "ego";
  ego.road = {500.0, d, 24.0, 0.0};
  ego.length = cfg.ego.length;
  ego.width = cfg.ego.width;
  return ego;
}

/// A car `ds` m from the ego (centre to centre) at lateral offset d, one lane to its left.
inline SceneCar carAt(const std::string& id, const VehicleInfo& ego, double ds, double d, double vs,
                      double length, double width) {
  SceneCar c;
  c.info.id = id;
  c.info.edgeId = "e";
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

}  // namespace mhgame::sim::testing
