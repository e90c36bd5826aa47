#pragma once
// Scene extraction: the cars around the ego that the planner models. The selection works on
// plain structs (unit-testable without SUMO); readVehicle / extractScene read them from libsumo.
//
// Selection rule: a car is a candidate if its road-frame distance ds = s_car - s_ego lies in
// [-rangeBehind, rangeAhead] and its relative lane (round((d_car - d_egoLane) / laneWidth), where
// d_egoLane is the centre of the ego's lane in the road frame) is within +-maxLaneOffset. The
// candidates are sorted by |ds| (ties by id, so the order is deterministic) and maxCars are
// kept: the nearest car ahead in the ego's lane (relative lane 0, ds > 0), then, when the ego
// moves to another lane (targetLane), the nearest car behind in that lane (ds < 0), then the
// nearest of the others; the kept ones stay in |ds| order.
#include <limits>
#include <string>
#include <vector>

#include "sim/road_frame.hpp"

namespace mhgame::sim {

/// One vehicle in world and road coordinates (centre of the vehicle), with what the planner needs.
struct VehicleInfo {
  std::string id;
  std::string typeId;
  WorldState world;              // centre, heading (rad), speed (m/s, see sumoSpeed)
  RoadState road;                // s, d, v_s, v_d of the centre
  double relativeHeading = 0.0;  // heading minus the reference heading (rad)
  std::string edgeId;            // SUMO edge and lane (may be an internal ":..." lane)
  std::string laneId;
  int laneIndex = -1;  // SUMO lane index on its edge
  double length = 4.5;
  double width = 1.8;
  double acceleration = 0.0;  // SUMO's longitudinal acceleration x lengthFactor (m/s^2)
  // SUMO's getSpeed. On a curved lane of the road frame, world.speed = sumoSpeed x the lane's
  // lengthFactor (SUMO measures along its lane length, not the shape); elsewhere they are equal.
  double sumoSpeed = 0.0;
  double laneLengthFactor = 1.0;  // lengthFactor of its lane in the frame (1 off the route)
  bool onRouteLane = false;       // on a lane of the frame's route (not off it, not in a junction)
  double speedFactor = 1.0;
  double allowedSpeed = 0.0;  // lane speed limit for the vehicle (m/s)
  double desiredSpeed = 0.0;  // min(maxSpeed, speedFactor * allowedSpeed)
  std::string leaderId;       // "" if none within the look-ahead
  double leaderGap = std::numeric_limits<double>::infinity();     // bumper gap to the leader (m)
  double leaderSpeed = std::numeric_limits<double>::quiet_NaN();  // NaN if no leader
};

struct SceneSelection {
  double rangeAhead = 100.0;       // m
  double rangeBehind = 50.0;       // m
  int maxCars = 3;                 // K
  int maxLaneOffset = 1;           // 1 = ego lane and the adjacent lanes
  double leaderLookAhead = 150.0;  // m, for the leader of each selected car
  int targetLane = 0;  // the ego's target lane relative to its own (+1 left, -1 right, 0 none)
};

struct SceneCar {
  VehicleInfo info;
  int relativeLane = 0;  // +1 = one lane to the ego's left, -1 = right
  double ds = 0.0;       // s_car - s_ego (centre to centre)
  double gap = 0.0;  // |ds| - (length_car + length_ego) / 2: bumper gap along s (< 0: side by side)
};

struct Scene {
  double time = 0.0;
  VehicleInfo ego;
  double egoLaneCenterD = 0.0;
  double egoLaneWidth = 0.0;
  std::vector<SceneCar> cars;  // nearest first
};

/// Relative lane of a lateral offset with respect to a lane centre.
int relativeLane(double d, double laneCenterD, double laneWidth);

/// The selection rule above on plain structs. `others` may contain the ego (skipped by id).
std::vector<SceneCar> selectCars(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                                 double egoLaneCenterD, double egoLaneWidth,
                                 const SceneSelection& cfg);

/// Lane number in the road frame: round(d / laneWidth). 0 is the reference lane (the rightmost
/// lane of the route's last edge and its continuation), +1 the lane to its left. Unlike SUMO's lane
/// index it does not change at edge boundaries (on-ramp, lane drop), so it counts lane changes.
int roadLaneNumber(double d, double laneWidth);

/// Nearest vehicles ahead and behind in the ego's lane (relative lane 0), over all vehicles (not
/// only the selected scene), with bumper gaps along s.
struct LaneGaps {
  std::string leaderId;  // "" if none
  double gapAhead = std::numeric_limits<double>::infinity();
  double leaderSpeed = 0.0;  // along s (v_s)
  std::string followerId;
  double gapBehind = std::numeric_limits<double>::infinity();
  double followerSpeed = 0.0;
  double followerAccel = 0.0;  // m/s^2 along s (SUMO's acceleration of the follower)
};
LaneGaps laneGaps(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                  double egoLaneCenterD, double egoLaneWidth);

/// The nearest vehicles ahead and behind (centre past or behind the ego's along s) whose body
/// [d - width / 2, d + width / 2] overlaps the lane band [centre - width / 2, centre + width / 2]
/// now or within `horizon_s` at its present lateral speed (a car cutting in, a car straddling the
/// line): the cars the braking fallback must keep clear of in that lane. Bumper gaps along s
/// (negative when the cars overlap along s).
LaneGaps corridorGaps(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                      double laneCenterD, double laneWidth, double horizon_s);

/// Vehicles whose rectangle overlaps the ego's (our own check, oriented boxes from SUMO's
/// length and width). Ids in the order of `others`.
std::vector<std::string> overlappingVehicles(const VehicleInfo& ego,
                                             const std::vector<VehicleInfo>& others);

/// Reads one vehicle from libsumo and converts it with the frame (no leader lookup). Throws
/// SimError naming the vehicle if it is not in the simulation.
VehicleInfo readVehicle(const std::string& id, const RoadFrame& frame);

/// Fills leaderId, leaderGap, leaderSpeed (libsumo::Vehicle::getLeader; gap and speed converted
/// to metres with v.laneLengthFactor).
void readLeader(VehicleInfo& v, double lookAhead);

/// Reads the ego and every other vehicle, selects the scene, reads the selected cars' leaders.
/// The ego's lane centre comes from the frame's section at the ego's s.
Scene extractScene(const std::string& egoId, const RoadFrame& frame, const SceneSelection& cfg);

}  // namespace mhgame::sim
