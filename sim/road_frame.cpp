// Road frame: polyline reference line with interpolated normals, and the route builder.
#include "sim/road_frame.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mhgame::sim {
namespace {

constexpr double kDupTol = 1e-9;

Vec2 unit(Vec2 a) {
  const double n = norm(a);
  return {a.x / n, a.y / n};
}

std::vector<Vec2> dropDuplicates(const std::vector<Vec2>& in) {
  std::vector<Vec2> out;
  out.reserve(in.size());
  for (const Vec2& p : in) {
    if (out.empty() || norm(p - out.back()) > kDupTol) out.push_back(p);
  }
  return out;
}

// Drops interior vertices where the polyline turns by so little that without them it moves by
// less than kStraightTol (every dropped vertex stays that close to the segment that replaces
// it). They are not kinks: at the on-ramp's junction a 0.01-degree vertex 3 m before a
// 2.7-degree kink kept that kink's turn within 3 m (a 2.6 % speed error at d = 3.5 m).
// Exactly collinear vertices are kept (a straight road's vertices do not move).
std::vector<Vec2> dropNearStraightVertices(const std::vector<Vec2>& in) {
  constexpr double kStraightTol = 1e-3;  // m
  if (in.size() < 3) return in;
  std::vector<Vec2> out{in[0]};
  std::size_t firstDropped = 1;  // in[firstDropped .. i - 1] were dropped since out.back()
  for (std::size_t i = 1; i + 1 < in.size(); ++i) {
    const Vec2 a = out.back(), b = in[i + 1];
    const Vec2 ab = b - a;
    const double l = norm(ab);
    bool drop = l > 0.0 && std::abs(cross(in[i] - in[i - 1], in[i + 1] - in[i])) > 0.0;
    for (std::size_t j = firstDropped; drop && j <= i; ++j) {
      const double along = dot(in[j] - a, ab) / l;
      drop = along > 0.0 && along < l && std::abs(cross(ab, in[j] - a)) / l < kStraightTol;
    }
    if (!drop) {
      out.push_back(in[i]);
      firstDropped = i + 1;
    }
  }
  out.push_back(in.back());
  return out;
}

double polylineLength(const std::vector<Vec2>& pts) {
  double l = 0.0;
  for (std::size_t i = 1; i < pts.size(); ++i) l += norm(pts[i] - pts[i - 1]);
  return l;
}

Vec2 pointAtArcLength(const std::vector<Vec2>& pts, double s) {
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double l = norm(pts[i] - pts[i - 1]);
    if (s <= l || i + 1 == pts.size())
      return pts[i - 1] + (std::clamp(s, 0.0, l) / l) * (pts[i] - pts[i - 1]);
    s -= l;
  }
  return pts.back();
}

}  // namespace

ReferenceLine::ReferenceLine(std::vector<Vec2> points) {
  const std::vector<Vec2> in = dropNearStraightVertices(dropDuplicates(points));
  if (in.size() < 2) throw std::invalid_argument("ReferenceLine: fewer than two distinct points");
  // Long straight segments get extra vertices near their ends, so that the normal rotation at a
  // kink is confined to the kink's neighbourhood instead of tilting the whole segment (a 1.5 km
  // segment after a junction would otherwise shift s by centimetres). Between such a vertex at
  // L from a kink of angle theta and the kink, the normal turns by theta / 2, and a point at
  // offset d moves (1 -+ d theta / (2 L)) times as fast as its s: L = kTurnLength theta keeps
  // that within 1 % at |d| = 3.5 m (a lane width). L was 2 m for every kink: at the on-ramp's
  // 6-degree kinks the ego's world speed in the ramp lane (d = -3.4) dipped by 9 % for 0.2 s.
  // Segments up to kLongSegment get no extra vertex: the turn spreads over the whole segment.
  constexpr double kLongSegment = 20.0;
  constexpr double kNear = 2.0;          // m, at least (also where the polyline does not turn)
  constexpr double kTurnLength = 175.0;  // m per radian of the kink
  auto kinkAngle = [&](std::size_t i) {  // at in[i]; 0 at the ends
    if (i == 0 || i + 1 >= in.size()) return 0.0;
    const Vec2 u = in[i] - in[i - 1], v = in[i + 1] - in[i];
    return std::abs(std::atan2(cross(u, v), dot(u, v)));
  };
  pts_.push_back(in[0]);
  for (std::size_t i = 1; i < in.size(); ++i) {
    const Vec2 a = in[i - 1];
    const Vec2 b = in[i];
    const double l = norm(b - a);
    if (l > kLongSegment) {
      double la = std::max(kNear, kTurnLength * kinkAngle(i - 1));
      double lb = std::max(kNear, kTurnLength * kinkAngle(i));
      if (la + lb > 0.8 * l) {  // both turns share the segment
        const double f = 0.8 * l / (la + lb);
        la *= f;
        lb *= f;
      }
      pts_.push_back(a + (la / l) * (b - a));
      pts_.push_back(b - (lb / l) * (b - a));
    }
    pts_.push_back(b);
  }
  const std::size_t n = pts_.size();
  cum_.assign(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) cum_[i] = cum_[i - 1] + norm(pts_[i] - pts_[i - 1]);
  vnormal_.resize(n);
  vnormal_[0] = unit(leftNormal(pts_[1] - pts_[0]));
  vnormal_[n - 1] = unit(leftNormal(pts_[n - 1] - pts_[n - 2]));
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Vec2 n1 = unit(leftNormal(pts_[i] - pts_[i - 1]));
    const Vec2 n2 = unit(leftNormal(pts_[i + 1] - pts_[i]));
    const Vec2 m = n1 + n2;
    if (norm(m) < 1e-6)
      throw std::invalid_argument("ReferenceLine: the polyline reverses at a vertex");
    vnormal_[i] = unit(m);
  }
}

std::size_t ReferenceLine::segmentAt(double s) const {
  const auto it = std::upper_bound(cum_.begin(), cum_.end(), s);
  std::size_t i = it == cum_.begin() ? 0 : static_cast<std::size_t>(it - cum_.begin()) - 1;
  return std::min(i, pts_.size() - 2);
}

Vec2 ReferenceLine::toWorld(double s, double d) const {
  const std::size_t i = segmentAt(s);
  const double len = cum_[i + 1] - cum_[i];
  const double t = (s - cum_[i]) / len;
  const double tc = std::clamp(t, 0.0, 1.0);
  const Vec2 n = unit(vnormal_[i] + tc * (vnormal_[i + 1] - vnormal_[i]));
  return pts_[i] + t * (pts_[i + 1] - pts_[i]) + d * n;
}

Vec2 ReferenceLine::normal(double s) const {
  const std::size_t i = segmentAt(s);
  const double t = std::clamp((s - cum_[i]) / (cum_[i + 1] - cum_[i]), 0.0, 1.0);
  return unit(vnormal_[i] + t * (vnormal_[i + 1] - vnormal_[i]));
}

double ReferenceLine::heading(double s) const {
  const Vec2 n = normal(s);
  return headingOf(Vec2{n.y, -n.x});
}

ReferenceLine::Jacobian ReferenceLine::jacobian(double s, double d) const {
  const std::size_t i = segmentAt(s);
  const double len = cum_[i + 1] - cum_[i];
  const double t = (s - cum_[i]) / len;
  const Vec2 D = pts_[i + 1] - pts_[i];
  const Vec2 E = vnormal_[i + 1] - vnormal_[i];
  const double tc = std::clamp(t, 0.0, 1.0);
  const Vec2 nRaw = vnormal_[i] + tc * E;
  const double nLen = norm(nRaw);
  const Vec2 nHat = (1.0 / nLen) * nRaw;
  Vec2 dnHatDt{0.0, 0.0};
  if (t >= 0.0 && t <= 1.0) dnHatDt = (1.0 / nLen) * (E - dot(nHat, E) * nHat);
  return {(1.0 / len) * (D + d * dnHatDt), nHat};
}

ReferenceLine::Projection ReferenceLine::toRoad(Vec2 p) const {
  const std::size_t nseg = pts_.size() - 1;
  double bestAbsD = std::numeric_limits<double>::infinity();
  Projection best;
  auto consider = [&](std::size_t i, double t, Vec2 nRaw) {
    const Vec2 nHat = unit(nRaw);
    const Vec2 foot = pts_[i] + t * (pts_[i + 1] - pts_[i]);
    const double d = dot(p - foot, nHat);
    if (std::abs(d) < bestAbsD) {
      bestAbsD = std::abs(d);
      best = {cum_[i] + t * (cum_[i + 1] - cum_[i]), d};
    }
  };
  constexpr double kTol = 1e-9;
  for (std::size_t i = 0; i < nseg; ++i) {
    const Vec2 A = pts_[i];
    const Vec2 D = pts_[i + 1] - A;
    const Vec2 nA = vnormal_[i];
    const Vec2 E = vnormal_[i + 1] - nA;
    const Vec2 q = p - A;
    // cross(q - t D, nA + t E) = 0  <=>  a t^2 + b t + c = 0
    const double a = -cross(D, E);
    const double b = cross(q, E) - cross(D, nA);
    const double c = cross(q, nA);
    double roots[2];
    int nroots = 0;
    if (std::abs(a) <= 1e-12 * norm(D)) {
      if (b != 0.0) roots[nroots++] = -c / b;
    } else {
      double disc = b * b - 4.0 * a * c;
      if (disc < 0.0 && disc > -1e-12 * b * b) disc = 0.0;
      if (disc >= 0.0) {
        const double sq = std::sqrt(disc);
        const double qq = -0.5 * (b + std::copysign(sq, b));
        roots[nroots++] = qq / a;
        if (qq != 0.0) roots[nroots++] = c / qq;
      }
    }
    for (int k = 0; k < nroots; ++k) {
      double t = roots[k];
      // One Newton step polishes the root.
      const double f = (a * t + b) * t + c;
      const double fp = 2.0 * a * t + b;
      if (fp != 0.0) t -= f / fp;
      if (t >= -kTol && t <= 1.0 + kTol)
        consider(i, std::clamp(t, 0.0, 1.0), nA + std::clamp(t, 0.0, 1.0) * E);
    }
    // Straight extensions beyond the ends (constant normal).
    if (i == 0) {
      const double t = cross(q, nA) / cross(D, nA);
      if (t < 0.0) consider(i, t, nA);
    }
    if (i + 1 == nseg) {
      const Vec2 nB = vnormal_[i + 1];
      const double t = cross(q, nB) / cross(D, nB);
      if (t > 1.0) consider(i, t, nB);
    }
  }
  if (!std::isfinite(bestAbsD)) {  // no foot point (far inside a tight curve): nearest vertex
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      const double dist = norm(p - pts_[i]);
      if (dist < bestAbsD) {
        bestAbsD = dist;
        best = {cum_[i], dot(p - pts_[i], vnormal_[i])};
      }
    }
  }
  return best;
}

std::vector<Vec2> offsetPolyline(const std::vector<Vec2>& in, double d) {
  const std::vector<Vec2> pts = dropDuplicates(in);
  if (pts.size() < 2) throw std::invalid_argument("offsetPolyline: fewer than two distinct points");
  std::vector<Vec2> out(pts.size());
  const std::size_t n = pts.size();
  out[0] = pts[0] + d * unit(leftNormal(pts[1] - pts[0]));
  out[n - 1] = pts[n - 1] + d * unit(leftNormal(pts[n - 1] - pts[n - 2]));
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Vec2 n1 = unit(leftNormal(pts[i] - pts[i - 1]));
    const Vec2 n2 = unit(leftNormal(pts[i + 1] - pts[i]));
    const Vec2 m = unit(n1 + n2);
    out[i] = pts[i] + (d / dot(m, n1)) * m;
  }
  return out;
}

const RoadLane& RoadSection::nearestLane(double d) const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < lanes.size(); ++i) {
    if (std::abs(lanes[i].dCenter - d) < std::abs(lanes[best].dCenter - d)) best = i;
  }
  return lanes[best];
}

double RoadSection::dLeftEdge() const {
  double m = -std::numeric_limits<double>::infinity();
  for (const RoadLane& l : lanes) m = std::max(m, l.dLeft());
  return m;
}

RoadFrame RoadFrame::fromEdges(const std::vector<EdgeGeometry>& route) {
  if (route.empty()) throw std::invalid_argument("RoadFrame: empty route");
  for (const EdgeGeometry& e : route) {
    if (e.lanes.empty()) throw std::invalid_argument("RoadFrame: edge '" + e.id + "' has no lanes");
    for (const LaneGeometry& l : e.lanes) {
      if (dropDuplicates(l.shape).size() < 2) {
        throw std::invalid_argument("RoadFrame: lane '" + l.id +
                                    "' has fewer than two distinct shape points");
      }
    }
  }
  // Backwards: the last edge's lane 0, then for each earlier edge the lane whose end is nearest
  // (laterally) to the start of the following piece, offset so that the two meet.
  const std::size_t n = route.size();
  std::vector<std::vector<Vec2>> pieces(n);
  pieces[n - 1] = dropDuplicates(route[n - 1].lanes[0].shape);
  for (std::size_t k = n - 1; k-- > 0;) {
    const Vec2 target = pieces[k + 1].front();
    double bestLat = std::numeric_limits<double>::infinity();
    std::size_t bestLane = 0;
    for (std::size_t l = 0; l < route[k].lanes.size(); ++l) {
      const std::vector<Vec2> sh = dropDuplicates(route[k].lanes[l].shape);
      const Vec2 end = sh.back();
      const Vec2 nrm = unit(leftNormal(sh.back() - sh[sh.size() - 2]));
      const double lat = dot(target - end, nrm);
      if (std::abs(lat) < std::abs(bestLat)) {
        bestLat = lat;
        bestLane = l;
      }
    }
    const std::vector<Vec2> sh = dropDuplicates(route[k].lanes[bestLane].shape);
    pieces[k] = std::abs(bestLat) > 1e-3 ? offsetPolyline(sh, bestLat) : sh;
  }
  std::vector<Vec2> all;
  for (const auto& pc : pieces) all.insert(all.end(), pc.begin(), pc.end());
  ReferenceLine ref(all);

  std::vector<RoadSection> sections;
  for (std::size_t k = 0; k < n; ++k) {
    RoadSection sec;
    sec.edgeId = route[k].id;
    sec.sBegin = ref.toRoad(pieces[k].front()).s;
    sec.sEnd = ref.toRoad(pieces[k].back()).s;
    for (std::size_t l = 0; l < route[k].lanes.size(); ++l) {
      const LaneGeometry& lg = route[k].lanes[l];
      const std::vector<Vec2> sh = dropDuplicates(lg.shape);
      const Vec2 mid = pointAtArcLength(sh, 0.5 * polylineLength(sh));
      const double factor = lg.length > 0.0 ? polylineLength(sh) / lg.length : 1.0;
      const double limit =
          lg.max_speed > 0.0 ? lg.max_speed * factor : std::numeric_limits<double>::infinity();
      sec.lanes.push_back({static_cast<int>(l), lg.id, ref.toRoad(mid).d, lg.width, factor, limit});
    }
    sections.push_back(std::move(sec));
  }
  return RoadFrame(std::move(ref), std::move(sections));
}

const RoadSection& RoadFrame::sectionAt(double s) const {
  for (const RoadSection& sec : sections_) {
    if (s < sec.sEnd) return sec;
  }
  return sections_.back();
}

int RoadFrame::sectionIndex(const std::string& edgeId) const {
  for (std::size_t i = 0; i < sections_.size(); ++i) {
    if (sections_[i].edgeId == edgeId) return static_cast<int>(i);
  }
  return -1;
}

RoadState RoadFrame::toRoad(const WorldState& w) const {
  const ReferenceLine::Projection pr = ref_.toRoad({w.x, w.y});
  const ReferenceLine::Jacobian J = ref_.jacobian(pr.s, pr.d);
  const Vec2 v = w.speed * unitFromHeading(w.heading);
  const double det = cross(J.ds, J.dd);
  return {pr.s, pr.d, cross(v, J.dd) / det, cross(J.ds, v) / det};
}

WorldState RoadFrame::toWorld(const RoadState& r) const {
  const Vec2 p = ref_.toWorld(r.s, r.d);
  const ReferenceLine::Jacobian J = ref_.jacobian(r.s, r.d);
  const Vec2 v = r.vs * J.ds + r.vd * J.dd;
  const double speed = norm(v);
  // The heading of the velocity; below kHeadingSpeed it blends into the road's heading (all of
  // it at a standstill). Near a standstill the direction of a small velocity is meaningless: a
  // lateral 1e-4 m/s at vs = 0 would turn the car across the road, and SUMO then reads the
  // jump of the front bumper as speed.
  constexpr double kHeadingSpeed = 0.5;  // m/s
  if (speed >= kHeadingSpeed) return {p.x, p.y, headingOf(v), speed};
  const double h = ref_.heading(r.s);
  const Vec2 vh = v + (kHeadingSpeed - speed) * Vec2{std::cos(h), std::sin(h)};
  return {p.x, p.y, headingOf(vh), speed};
}

double RoadFrame::relativeHeading(const WorldState& w) const {
  const ReferenceLine::Projection pr = ref_.toRoad({w.x, w.y});
  return wrapAngle(w.heading - headingOf(ref_.jacobian(pr.s, pr.d).ds));
}

}  // namespace mhgame::sim
