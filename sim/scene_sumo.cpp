// libsumo reader for the scene: vehicle states, sizes, speed factors, leaders.
#include <libsumo/libsumo.h>

#include <algorithm>

#include "sim/scene.hpp"
#include "sim/sim_error.hpp"
#include "sim/sumo_session.hpp"

namespace mhgame::sim {

VehicleInfo readVehicle(const std::string& id, const RoadFrame& frame) {
  VehicleInfo v;
  v.id = id;
  try {
    const libsumo::TraCIPosition p = libsumo::Vehicle::getPosition(id);
    if (p.x == libsumo::INVALID_DOUBLE_VALUE) {
      throw SimError(SimError::Kind::kRuntime,
                     "vehicle '" + id + "' is not on the network (not inserted)");
    }
    v.typeId = libsumo::Vehicle::getTypeID(id);
    v.length = libsumo::Vehicle::getLength(id);
    v.width = libsumo::Vehicle::getWidth(id);
    const Pose c = fromSumoPose({p.x, p.y, libsumo::Vehicle::getAngle(id)}, v.length);
    v.edgeId = libsumo::Vehicle::getRoadID(id);
    v.laneId = libsumo::Vehicle::getLaneID(id);
    v.laneIndex = libsumo::Vehicle::getLaneIndex(id);
    v.sumoSpeed = libsumo::Vehicle::getSpeed(id);
    double factor = 1.0;
    const int sec = frame.sectionIndex(v.edgeId);
    if (sec >= 0 && v.laneIndex >= 0) {
      const auto& lanes = frame.sections()[static_cast<std::size_t>(sec)].lanes;
      if (static_cast<std::size_t>(v.laneIndex) < lanes.size()) {
        factor = lanes[static_cast<std::size_t>(v.laneIndex)].lengthFactor;
        v.onRouteLane = true;
      }
    }
    v.laneLengthFactor = factor;
    v.world = {c.x, c.y, c.heading, v.sumoSpeed * factor};
    v.road = frame.toRoad(v.world);
    // On a lane of the frame the lateral velocity is SUMO's lateral speed: under the sublane
    // model a lane change moves the car sideways over seconds, and SUMO's angle then turns by
    // less than the motion does (1.8 degrees at 1 m/s and 20 m/s, where atan(1/20) is 2.9), so
    // the heading would under-read v_d by a third. Off the frame's lanes (an internal junction
    // lane, an edge off the route) the heading is all there is.
    if (v.onRouteLane) v.road.vd = libsumo::Vehicle::getLateralSpeed(id);
    v.relativeHeading = frame.relativeHeading(v.world);
    v.acceleration = libsumo::Vehicle::getAcceleration(id) * factor;
    v.speedFactor = libsumo::Vehicle::getSpeedFactor(id);
    v.allowedSpeed = libsumo::Vehicle::getAllowedSpeed(id);
    v.desiredSpeed = std::min(libsumo::Vehicle::getMaxSpeed(id), v.speedFactor * v.allowedSpeed);
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kRuntime, "reading vehicle '" + id + "': " + ex.what());
  }
  return v;
}

void readLeader(VehicleInfo& v, double lookAhead) {
  sumoCall("leader of vehicle '" + v.id + "'", [&] {
    const std::pair<std::string, double> l = libsumo::Vehicle::getLeader(v.id, lookAhead);
    v.leaderId = l.first;
    if (!l.first.empty()) {
      // getLeader measures from the follower's front bumper + minGap to the leader's rear.
      v.leaderGap = (l.second + libsumo::Vehicle::getMinGap(v.id)) * v.laneLengthFactor;
      v.leaderSpeed = libsumo::Vehicle::getSpeed(l.first) * v.laneLengthFactor;
    }
  });
}

Scene extractScene(const std::string& egoId, const RoadFrame& frame, const SceneSelection& cfg) {
  Scene sc;
  sc.time = sumoCall("reading the time", [] { return libsumo::Simulation::getTime(); });
  sc.ego = readVehicle(egoId, frame);
  readLeader(sc.ego, cfg.leaderLookAhead);
  const RoadLane& lane = frame.sectionAt(sc.ego.road.s).nearestLane(sc.ego.road.d);
  sc.egoLaneCenterD = lane.dCenter;
  sc.egoLaneWidth = lane.width;
  std::vector<VehicleInfo> others;
  for (const std::string& id :
       sumoCall("vehicle list", [] { return libsumo::Vehicle::getIDList(); })) {
    if (id != egoId) others.push_back(readVehicle(id, frame));
  }
  sc.cars = selectCars(sc.ego, others, sc.egoLaneCenterD, sc.egoLaneWidth, cfg);
  for (SceneCar& c : sc.cars) readLeader(c.info, cfg.leaderLookAhead);
  return sc;
}

}  // namespace mhgame::sim
