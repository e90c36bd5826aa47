// libsumo reader for the road frame: lane shapes and widths of the route's edges.
#include "sim/road_frame_sumo.hpp"

#include <libsumo/libsumo.h>

#include <stdexcept>

#include "sim/sim_error.hpp"

namespace mhgame::sim {

EdgeGeometry readEdgeGeometry(const std::string& edgeId) {
  EdgeGeometry e;
  e.id = edgeId;
  try {
    const int n = libsumo::Edge::getLaneNumber(edgeId);
    for (int i = 0; i < n; ++i) {
      const std::string laneId = edgeId + "_" + std::to_string(i);
      LaneGeometry lg;
      lg.id = laneId;
      lg.width = libsumo::Lane::getWidth(laneId);
      lg.length = libsumo::Lane::getLength(laneId);
      lg.max_speed = libsumo::Lane::getMaxSpeed(laneId);
      for (const libsumo::TraCIPosition& p : libsumo::Lane::getShape(laneId).value) {
        lg.shape.push_back({p.x, p.y});
      }
      e.lanes.push_back(std::move(lg));
    }
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kInput,
                   "edge '" + edgeId + "' is not on the network: " + ex.what());
  }
  return e;
}

std::vector<LaneGeometry> networkLanes() {
  std::vector<LaneGeometry> lanes;
  try {
    for (const std::string& id : libsumo::Lane::getIDList()) {
      LaneGeometry lg;
      lg.id = id;
      lg.width = libsumo::Lane::getWidth(id);
      for (const libsumo::TraCIPosition& p : libsumo::Lane::getShape(id).value)
        lg.shape.push_back({p.x, p.y});
      lanes.push_back(std::move(lg));
    }
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kRuntime, std::string("reading the lanes: ") + ex.what());
  }
  return lanes;
}

RoadFrame roadFrameFromSumo(const std::vector<std::string>& routeEdgeIds) {
  std::vector<EdgeGeometry> edges;
  for (const std::string& id : routeEdgeIds) {
    if (!id.empty() && id[0] == ':') continue;
    edges.push_back(readEdgeGeometry(id));
  }
  try {
    return RoadFrame::fromEdges(edges);
  } catch (const std::invalid_argument& ex) {
    throw SimError(SimError::Kind::kInput,
                   std::string("cannot build the road frame: ") + ex.what());
  }
}

RoadFrame roadFrameForVehicle(const std::string& vehicleId) {
  std::vector<std::string> edges;
  try {
    edges = libsumo::Vehicle::getRoute(vehicleId);
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kRuntime, "vehicle '" + vehicleId + "': " + ex.what());
  }
  return roadFrameFromSumo(edges);
}

std::vector<std::string> routeEdges(const std::string& routeId) {
  try {
    return libsumo::Route::getEdges(routeId);
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kInput, "route '" + routeId + "' is not defined: " + ex.what());
  }
}

}  // namespace mhgame::sim
