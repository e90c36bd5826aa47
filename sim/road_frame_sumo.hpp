#pragma once
// Builds a RoadFrame from the lanes of a running SUMO simulation (libsumo). Needs an active
// SumoSession; throws SimError (kInput) for unknown edges or vehicles.
#include <string>
#include <vector>

#include "sim/road_frame.hpp"

namespace mhgame::sim {

/// Lane shapes and widths of one edge, lanes by index (libsumo::Edge / libsumo::Lane).
EdgeGeometry readEdgeGeometry(const std::string& edgeId);

/// Every lane of the network, junction-internal lanes included (libsumo::Lane::getIDList), for
/// drawing the road.
std::vector<LaneGeometry> networkLanes();

/// Road frame along the given edges (in driving order). Internal (junction) edges are skipped.
RoadFrame roadFrameFromSumo(const std::vector<std::string>& routeEdges);

/// Road frame along a vehicle's current route (libsumo::Vehicle::getRoute).
RoadFrame roadFrameForVehicle(const std::string& vehicleId);

/// Edges of a route defined in the route files (libsumo::Route::getEdges).
std::vector<std::string> routeEdges(const std::string& routeId);

}  // namespace mhgame::sim
