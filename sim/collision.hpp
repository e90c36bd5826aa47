#pragma once
// Collision geometry: oriented rectangles (exact overlap test by separating axes, distance
// between rectangles), covers of a rectangle by circles for the planner's constraints, and the
// class of a collision of the ego (hit from behind in its lane, or at fault). No SUMO dependency.
// Poses are the rectangle's centre and heading (see sim/geometry.hpp).
#include <array>
#include <string>
#include <vector>

#include "sim/geometry.hpp"

namespace mhgame::sim {

/// A vehicle's footprint: centre pose, length along the heading, width across it.
struct OrientedBox {
  Pose pose;
  double length = 0.0;
  double width = 0.0;
  /// Corners counter-clockwise, starting at the rear right.
  std::array<Vec2, 4> corners() const;
};

/// True if the interiors of the two rectangles overlap by more than `tolerance` metres along every
/// axis (separating axis theorem over the 4 edge normals). Touching boxes (overlap 0) do not
/// overlap; a negative tolerance makes the test conservative (boxes closer than |tolerance|
/// count).
bool overlaps(const OrientedBox& a, const OrientedBox& b, double tolerance = 0.0);

/// Euclidean distance between the two rectangles; 0 if they overlap or touch.
double distance(const OrientedBox& a, const OrientedBox& b);

/// Circles covering a rectangle: n equal circles centred on the rectangle's long axis at the
/// centres of n equal slices (length/n by width); each circle is the circumcircle of its slice,
/// radius = hypot(length / (2 n), width / 2). Guarantee: every point of the rectangle lies in at
/// least one circle (so circles of two vehicles that do not intersect imply rectangles that do not
/// overlap). The cover sticks out by at most radius - width/2 sideways and radius - length/(2n) at
/// the ends.
struct CircleCover {
  double radius = 0.0;
  std::vector<double> offsets;  // centre positions along the heading, relative to the box centre
};

/// Cover with n >= 1 circles; throws std::invalid_argument for n < 1 or non-positive sizes.
CircleCover coverRectangle(double length, double width, int n);

/// The smallest n with radius <= (1 + slack) * width / 2 (slack > 0): the cover sticks out
/// sideways by at most slack * width / 2.
int circlesForSlack(double length, double width, double slack);

struct Circle {
  Vec2 centre;
  double radius = 0.0;
};

/// The cover's circles in world coordinates for a box pose.
std::vector<Circle> placeCover(const CircleCover& cover, const Pose& pose);

/// A vehicle's body in road coordinates (sim/road_frame.hpp): the centre (s along the road, d to
/// the left), its velocity (v_s, v_d), its length along the road and its width across it.
struct RoadBody {
  double s = 0.0, d = 0.0, vs = 0.0, vd = 0.0;
  double length = 4.5, width = 1.8;
};

/// The ego and the other car of a collision, as road-frame bodies.
struct CollisionPair {
  RoadBody ego, other;
};

/// Who a collision of the ego is on. `RearEnded`: the ego was hit from behind by a car in its
/// own lane. `CutIn`: a car moved sideways into the ego (a lane change into it, which SUMO makes
/// in one step) while the ego did not move sideways into it. `EgoAtFault`: anything else (the
/// ego rear-ending its leader, the ego moving sideways into a car alongside or in front of a car
/// behind, and a contact without geometry: the class is conservative for the ego).
enum class CollisionClass { RearEnded, CutIn, EgoAtFault };
/// "rear_ended", "cut_in" or "ego_at_fault" (the names of collisions.csv and summary.json).
std::string toString(CollisionClass c);

struct CollisionClassRule {
  /// m/s: the ego moving sideways towards the other car faster than this moves into its space.
  double lateralSpeedTol = 0.2;
};

/// The class of a contact between the ego and the other car, from the two bodies at the step
/// before the contact was seen (`before`) and at it (`now`). `RearEnded` needs all of:
/// - before the contact, the other car behind the ego (its centre at a smaller s) and the two
///   bodies overlapping sideways (|d_other - d_ego| < the mean of their widths): it came from
///   behind in the ego's lane, not from the side (a car that changed lanes into the ego in one
///   step, as SUMO's lane changes do, was not overlapping sideways before);
/// - at the contact, the ego not moving sideways into it: its v_d towards the other's d at most
///   `rule.lateralSpeedTol`.
/// How hard the ego brakes does not matter: a car that runs into a braking ego from behind
/// rear-ended it. `CutIn` needs: the bodies not overlapping sideways before the contact, the
/// other car's d moved towards the ego's since then by more than the ego's own d moved towards
/// it, and the ego not moving sideways into it (as above). Everything else is `EgoAtFault`.
CollisionClass classifyCollision(const CollisionPair& before, const CollisionPair& now,
                                 const CollisionClassRule& rule = {});

/// A body `dt` seconds earlier at its present velocity: the state before a contact when the
/// step before has none (a car that was not there yet).
RoadBody rewound(const RoadBody& b, double dt);

}  // namespace mhgame::sim
