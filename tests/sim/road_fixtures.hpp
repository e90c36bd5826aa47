#pragma once
// Fixtures of the sim tests that run without SUMO: a straight road and cars on it.
#include <string>

#include "sim/road_frame.hpp"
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

}  // namespace mhgame::sim::testing
