#pragma once
// Plane geometry shared by the co-simulator: 2-D vectors, poses, angle helpers and the
// conversion between mathematical headings and SUMO's navigation angles. No SUMO dependency.
//
// Conventions used everywhere in mhgame::sim:
// - World frame: SUMO's network coordinates (x east, y north, metres).
// - Heading: radians, counter-clockwise from the +x axis (mathematical convention).
// - SUMO angle: navigation degrees, 0 = north (+y), clockwise, in [0, 360).
// - Pose: the geometric centre of the vehicle's rectangle, unless a name says "front bumper".
#include <algorithm>
#include <cmath>

namespace mhgame::sim {

constexpr double kPi = 3.14159265358979323846;

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

inline Vec2 operator+(Vec2 a, Vec2 b) {
  return {a.x + b.x, a.y + b.y};
}
inline Vec2 operator-(Vec2 a, Vec2 b) {
  return {a.x - b.x, a.y - b.y};
}
inline Vec2 operator-(Vec2 a) {
  return {-a.x, -a.y};
}
inline Vec2 operator*(double k, Vec2 a) {
  return {k * a.x, k * a.y};
}
inline Vec2 operator*(Vec2 a, double k) {
  return {k * a.x, k * a.y};
}
inline double dot(Vec2 a, Vec2 b) {
  return a.x * b.x + a.y * b.y;
}
/// z component of the 3-D cross product (positive when b is counter-clockwise of a).
inline double cross(Vec2 a, Vec2 b) {
  return a.x * b.y - a.y * b.x;
}
inline double norm(Vec2 a) {
  return std::hypot(a.x, a.y);
}
/// Rotates by +90 degrees (the left normal of a direction).
inline Vec2 leftNormal(Vec2 a) {
  return {-a.y, a.x};
}
inline Vec2 unitFromHeading(double heading) {
  return {std::cos(heading), std::sin(heading)};
}
inline double headingOf(Vec2 a) {
  return std::atan2(a.y, a.x);
}

/// Wraps an angle to (-pi, pi].
inline double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

/// Turns the heading `from` toward `to` by at most `max_turn` (rad, >= 0) the short way round:
/// `to` itself when it is within reach, else `from` turned by `max_turn`, wrapped to (-pi, pi].
inline double turnToward(double from, double to, double max_turn) {
  const double delta = wrapAngle(to - from);
  if (std::abs(delta) <= max_turn) return to;
  return wrapAngle(from + std::copysign(max_turn, delta));
}

/// The heading `h` brought within `max_dev` (rad, >= 0) of `center`, wrapped to (-pi, pi].
inline double clampHeadingAround(double h, double center, double max_dev) {
  const double dev = wrapAngle(h - center);
  return std::abs(dev) <= max_dev ? h : wrapAngle(center + std::copysign(max_dev, dev));
}

/// The largest angle (rad) between a body of `length` and its lane at which its front bumper
/// stays within `margin` of the body's axis sideways: asin(min(1, 2 margin / length)). SUMO
/// keeps every car aligned with its lane and places a body turned by theta at its front
/// bumper's lateral offset, (length / 2) sin(theta) beside its centre (tests/sim/sublane_test).
inline double maxBodyAngle(double length, double margin) {
  if (!(length > 0.0) || !(margin > 0.0)) return 0.0;
  return std::asin(std::min(1.0, 2.0 * margin / length));
}

/// Do two lane-aligned bodies, at lateral offsets d_a and d_b with these widths, overlap
/// sideways (one is then in the other's path)?
inline bool overlapSideways(double d_a, double width_a, double d_b, double width_b) {
  return std::abs(d_a - d_b) < 0.5 * (width_a + width_b);
}

/// Mathematical heading (rad, CCW from +x) to SUMO's navigation angle (deg, 0 = north, CW), [0,
/// 360).
inline double navigationDegFromHeading(double heading) {
  double deg = 90.0 - heading * 180.0 / kPi;
  deg = std::fmod(deg, 360.0);
  if (deg < 0.0) deg += 360.0;
  return deg;
}

/// SUMO's navigation angle (deg) to a mathematical heading (rad) in (-pi, pi].
inline double headingFromNavigationDeg(double deg) {
  return wrapAngle((90.0 - deg) * kPi / 180.0);
}

/// A planar pose: position of the vehicle's centre and its heading (rad, CCW from +x).
struct Pose {
  double x = 0.0;
  double y = 0.0;
  double heading = 0.0;
};

/// SUMO's view of a vehicle's pose: front-bumper centre and navigation angle in degrees.
struct SumoPose {
  double x = 0.0;
  double y = 0.0;
  double angleDeg = 0.0;
};

/// Centre pose of a vehicle of the given length to SUMO's front-bumper position and angle, as
/// `libsumo::Vehicle::moveToXY(id, "", -1, x, y, angleDeg, 2)` expects them.
inline SumoPose toSumoPose(const Pose& centre, double length) {
  const Vec2 f = Vec2{centre.x, centre.y} + 0.5 * length * unitFromHeading(centre.heading);
  return {f.x, f.y, navigationDegFromHeading(centre.heading)};
}

/// SUMO's front-bumper position and angle (getPosition, getAngle) to the centre pose.
inline Pose fromSumoPose(const SumoPose& front, double length) {
  const double h = headingFromNavigationDeg(front.angleDeg);
  const Vec2 c = Vec2{front.x, front.y} - 0.5 * length * unitFromHeading(h);
  return {c.x, c.y, h};
}

}  // namespace mhgame::sim
