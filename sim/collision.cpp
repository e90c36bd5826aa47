// Oriented-rectangle overlap (separating axes), rectangle distance, circle covers, collision
// classes.
#include "sim/collision.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mhgame::sim {
namespace {

// Interval of a box's projection onto a unit axis.
void project(const std::array<Vec2, 4>& c, Vec2 axis, double& lo, double& hi) {
  lo = hi = dot(c[0], axis);
  for (int i = 1; i < 4; ++i) {
    const double p = dot(c[i], axis);
    lo = std::min(lo, p);
    hi = std::max(hi, p);
  }
}

double pointSegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double l2 = dot(ab, ab);
  const double t = l2 > 0.0 ? std::clamp(dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * ab));
}

double sign(double x) {
  return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

}  // namespace

std::string toString(CollisionClass c) {
  switch (c) {
    case CollisionClass::RearEnded:
      return "rear_ended";
    case CollisionClass::CutIn:
      return "cut_in";
    case CollisionClass::EgoAtFault:
      return "ego_at_fault";
  }
  return "ego_at_fault";
}

CollisionClass classifyCollision(const CollisionPair& before, const CollisionPair& now,
                                 const CollisionClassRule& rule) {
  const RoadBody &e0 = before.ego, &o0 = before.other;
  const bool behind = o0.s < e0.s;
  const bool sideways_overlap = std::abs(o0.d - e0.d) < 0.5 * (e0.width + o0.width);
  const bool ego_moves_into_it = sign(now.other.d - now.ego.d) * now.ego.vd > rule.lateralSpeedTol;
  if (ego_moves_into_it) return CollisionClass::EgoAtFault;
  if (behind && sideways_overlap) return CollisionClass::RearEnded;
  // Towards the other's side of the ego (+1: the other is at larger d before the contact).
  const double side = sign(o0.d - e0.d);
  const double other_in = -side * (now.other.d - o0.d);  // how far the other moved towards the ego
  const double ego_in = side * (now.ego.d - e0.d);       // how far the ego moved towards it
  if (!sideways_overlap && other_in > 0 && other_in > ego_in) return CollisionClass::CutIn;
  return CollisionClass::EgoAtFault;
}

RoadBody rewound(const RoadBody& b, double dt) {
  RoadBody r = b;
  r.s -= b.vs * dt;
  r.d -= b.vd * dt;
  return r;
}

std::array<Vec2, 4> OrientedBox::corners() const {
  const Vec2 c{pose.x, pose.y};
  const Vec2 f = unitFromHeading(pose.heading);
  const Vec2 l = leftNormal(f);
  const double hl = 0.5 * length;
  const double hw = 0.5 * width;
  return {c - hl * f - hw * l, c + hl * f - hw * l, c + hl * f + hw * l, c - hl * f + hw * l};
}

bool overlaps(const OrientedBox& a, const OrientedBox& b, double tolerance) {
  const std::array<Vec2, 4> ca = a.corners();
  const std::array<Vec2, 4> cb = b.corners();
  const Vec2 axes[4] = {
      unitFromHeading(a.pose.heading), leftNormal(unitFromHeading(a.pose.heading)),
      unitFromHeading(b.pose.heading), leftNormal(unitFromHeading(b.pose.heading))};
  for (const Vec2& ax : axes) {
    double alo, ahi, blo, bhi;
    project(ca, ax, alo, ahi);
    project(cb, ax, blo, bhi);
    const double overlap = std::min(ahi, bhi) - std::max(alo, blo);
    if (overlap <= tolerance) return false;  // separating axis found
  }
  return true;
}

double distance(const OrientedBox& a, const OrientedBox& b) {
  if (overlaps(a, b)) return 0.0;
  const std::array<Vec2, 4> ca = a.corners();
  const std::array<Vec2, 4> cb = b.corners();
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      best = std::min(best, pointSegmentDistance(ca[i], cb[j], cb[(j + 1) % 4]));
      best = std::min(best, pointSegmentDistance(cb[i], ca[j], ca[(j + 1) % 4]));
    }
  }
  return best;
}

CircleCover coverRectangle(double length, double width, int n) {
  if (n < 1) throw std::invalid_argument("coverRectangle: need at least one circle");
  if (!(length > 0.0) || !(width > 0.0))
    throw std::invalid_argument("coverRectangle: sizes must be positive");
  CircleCover c;
  const double slice = length / n;
  c.radius = std::hypot(0.5 * slice, 0.5 * width);
  for (int i = 0; i < n; ++i) c.offsets.push_back(-0.5 * length + (i + 0.5) * slice);
  return c;
}

int circlesForSlack(double length, double width, double slack) {
  if (!(slack > 0.0)) throw std::invalid_argument("circlesForSlack: slack must be positive");
  if (!(length > 0.0) || !(width > 0.0))
    throw std::invalid_argument("circlesForSlack: sizes must be positive");
  // hypot(L/2n, W/2) <= (1+k) W/2  <=>  L/2n <= W/2 sqrt((1+k)^2 - 1)
  const double halfSliceMax = 0.5 * width * std::sqrt((1.0 + slack) * (1.0 + slack) - 1.0);
  return std::max(1, static_cast<int>(std::ceil(0.5 * length / halfSliceMax - 1e-12)));
}

std::vector<Circle> placeCover(const CircleCover& cover, const Pose& pose) {
  std::vector<Circle> out;
  const Vec2 f = unitFromHeading(pose.heading);
  for (double o : cover.offsets) out.push_back({Vec2{pose.x, pose.y} + o * f, cover.radius});
  return out;
}

}  // namespace mhgame::sim
