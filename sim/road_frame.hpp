#pragma once
// Road frame (lane coordinates) for the planner: s = distance along the ego's route, d = lateral
// offset. Built from lane shapes and widths; the core here has no SUMO dependency (the builder
// that reads the lanes from a running SUMO is in sim/road_frame_sumo.hpp).
//
// Conventions:
// - s: arc length in metres along the reference line, 0 at the start of the route's first edge.
// - d: metres to the LEFT of the reference line (positive left, negative right, looking along the
//   direction of travel).
// - The reference line is the centreline of one lane per route edge, chosen from the last edge's
//   rightmost lane (lane 0) backwards, at each edge boundary taking the lane that continues it
//   geometrically; where no lane continues it (an on-ramp joining the highway), that edge's lane
//   is offset sideways so that the reference stays continuous. So d = 0 is the rightmost lane of
//   the route's last edge and its geometric continuation; on a lane drop the ending lane has
//   d = -(lane width). Junction gaps between edges are bridged by straight segments.
// - The polyline uses normals interpolated linearly between vertex (bisector) normals (segments
//   longer than 20 m get extra vertices 2 m from their ends first), so the
//   map (s, d) -> (x, y) is continuous and its inverse is exact (round trip to machine precision)
//   for |d| below the local radius of curvature. On straight segments d is the Euclidean
//   distance to the line; near a vertex turning by theta it deviates from it by at most a factor
//   1 - cos(theta / 2) (1.2 mm at d = 3.5 m for SUMO's 3-degree arc samples).
// - The sideways offset of a ramp is measured perpendicular to the ramp lane's last segment; on
//   networks/onramp (the ramp meets the highway at 2.8 degrees) the ramp lane comes out at
//   d = -3.40 instead of -3.5, and the remaining 0.1 m is absorbed in the junction gap.
// - Vehicle states are those of the vehicle's centre. Velocities are converted with the exact
//   Jacobian of the map, so on a curve v_s is the rate of s (not the speed along the tangent).
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "sim/geometry.hpp"

namespace mhgame::sim {

/// A polyline reference line with interpolated normals; the geometric core of the road frame.
class ReferenceLine {
 public:
  /// Throws std::invalid_argument with fewer than two distinct points or a reversal (180-degree
  /// turn) between consecutive segments. Consecutive duplicate points are dropped.
  explicit ReferenceLine(std::vector<Vec2> points);

  /// Total arc length.
  double length() const { return cum_.back(); }
  const std::vector<Vec2>& points() const { return pts_; }
  /// Arc length at vertex i.
  double vertexS(std::size_t i) const { return cum_[i]; }

  /// World position of road coordinates (s, d). Beyond the ends the first/last segment is
  /// extended straight.
  Vec2 toWorld(double s, double d) const;

  struct Projection {
    double s = 0.0;
    double d = 0.0;
  };
  /// Road coordinates of a world point: among all segments, the solution of
  /// p = P(s) + d n(s) with the smallest |d|.
  Projection toRoad(Vec2 p) const;

  /// Unit left normal at s (interpolated).
  Vec2 normal(double s) const;
  /// Heading (rad, CCW from +x) of the reference at s, from the interpolated normal.
  double heading(double s) const;

  /// Jacobian of (s, d) -> (x, y): columns dP/ds and dP/dd at (s, d).
  struct Jacobian {
    Vec2 ds;
    Vec2 dd;
  };
  Jacobian jacobian(double s, double d) const;

 private:
  std::size_t segmentAt(double s) const;
  std::vector<Vec2> pts_;
  std::vector<double> cum_;
  std::vector<Vec2> vnormal_;  // unit bisector normal at each vertex
};

/// One lane as read from the network (lane 0 is the rightmost lane of its edge).
struct LaneGeometry {
  std::string id;
  double width = 3.2;
  std::vector<Vec2> shape;  // centreline, in the direction of travel
  double length = 0.0;      // SUMO's lane length (Lane::getLength); 0 = the shape's length
  double max_speed = 0.0;   // SUMO's speed limit (Lane::getMaxSpeed), m/s; 0 = none
};

/// One edge of the route, its lanes ordered by index (0 = rightmost).
struct EdgeGeometry {
  std::string id;
  std::vector<LaneGeometry> lanes;
};

/// A lane in road coordinates.
struct RoadLane {
  int index = 0;         // SUMO lane index on its edge
  std::string id;        // SUMO lane id
  double dCenter = 0.0;  // lateral offset of the lane centre (at the middle of the lane)
  double width = 0.0;
  // Shape length / SUMO lane length. SUMO gives all lanes of an edge the edge's length, so on a
  // curve its lane positions and speeds are scaled: metres = SUMO value x lengthFactor.
  double lengthFactor = 1.0;
  // Speed limit in road-frame metres per second (SUMO's limit x lengthFactor); infinity when
  // the network gives none.
  double speedLimit = std::numeric_limits<double>::infinity();
  double dRight() const { return dCenter - 0.5 * width; }
  double dLeft() const { return dCenter + 0.5 * width; }
};

/// The part of the reference line belonging to one route edge.
struct RoadSection {
  std::string edgeId;
  double sBegin = 0.0;
  double sEnd = 0.0;
  std::vector<RoadLane> lanes;  // by index
  /// The lane whose centre is nearest to d.
  const RoadLane& nearestLane(double d) const;
  double dRightEdge() const { return lanes.front().dRight(); }
  double dLeftEdge() const;
};

/// World state of a vehicle's centre: position, heading (rad, CCW from +x), speed (m/s) along the
/// heading (no side slip).
struct WorldState {
  double x = 0.0;
  double y = 0.0;
  double heading = 0.0;
  double speed = 0.0;
};

/// Road-frame state: s, d and their rates.
struct RoadState {
  double s = 0.0;
  double d = 0.0;
  double vs = 0.0;
  double vd = 0.0;
};

/// The road frame of one route.
class RoadFrame {
 public:
  /// Builds the frame from the route's edges in driving order. Throws std::invalid_argument on an
  /// empty route, an edge without lanes or a lane shape with fewer than two points.
  static RoadFrame fromEdges(const std::vector<EdgeGeometry>& route);

  const ReferenceLine& reference() const { return ref_; }
  const std::vector<RoadSection>& sections() const { return sections_; }
  /// The section containing s; in a junction gap the following section; clamped at the ends.
  const RoadSection& sectionAt(double s) const;
  /// Index of the section of an edge id, or -1.
  int sectionIndex(const std::string& edgeId) const;

  RoadState toRoad(const WorldState& w) const;
  /// Heading is the direction of the velocity, or the reference heading when the speed is below
  /// 1e-6 m/s.
  WorldState toWorld(const RoadState& r) const;
  /// Heading of the vehicle relative to the reference line at its position (rad).
  double relativeHeading(const WorldState& w) const;

 private:
  RoadFrame(ReferenceLine ref, std::vector<RoadSection> sections)
      : ref_(std::move(ref)), sections_(std::move(sections)) {}
  ReferenceLine ref_;
  std::vector<RoadSection> sections_;
};

/// Offsets a polyline sideways by d (positive left) with mitred vertices (exact for straight
/// pieces and constant-width offsets).
std::vector<Vec2> offsetPolyline(const std::vector<Vec2>& pts, double d);

}  // namespace mhgame::sim
