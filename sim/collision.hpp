#pragma once
// Collision geometry: oriented rectangles (exact overlap test by separating axes, distance
// between rectangles) and covers of a rectangle by circles for the planner's constraints.
// No SUMO dependency. Poses are the rectangle's centre and heading (see sim/geometry.hpp).
#include <array>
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

}  // namespace mhgame::sim
