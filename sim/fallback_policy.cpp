// The fallback policy after a solve without a plan to take (sim/fallback_policy.hpp).
#include "sim/fallback_policy.hpp"

#include <algorithm>
#include <cmath>

#include "sim/collision.hpp"
#include "sim/hypotheses.hpp"

namespace mhgame::sim {

EgoPlan brakingPlan(double t0, const std::array<double, 4>& x0, double lane_d, double dt, int knots,
                    double decel) {
  EgoPlan p;
  p.t0 = t0;
  p.dt = dt;
  p.source = PlanSource::Brake;
  std::array<double, 4> x = x0;
  p.x.push_back(x);
  for (int k = 0; k < knots; ++k) {
    // Lateral: critically damped PD toward the lane centre; longitudinal: brake to a stop. A car
    // does not slide sideways: the lateral speed stays within 0.3 times the longitudinal one,
    // so the lateral motion ends when the car stops.
    double a_s = -decel;
    if (x[3] + a_s * dt < 0) a_s = -x[3] / dt;
    const double vd_max = 0.3 * (x[3] + a_s * dt);
    const double a_d = std::clamp(std::clamp(-1.0 * (x[0] - lane_d) - 2.0 * x[2], -2.0, 2.0),
                                  (-vd_max - x[2]) / dt, (vd_max - x[2]) / dt);
    x = {x[0] + x[2] * dt + 0.5 * a_d * dt * dt, x[1] + x[3] * dt + 0.5 * a_s * dt * dt,
         x[2] + a_d * dt, x[3] + a_s * dt};
    p.u.push_back({a_d, a_s});
    p.x.push_back(x);
  }
  return p;
}

double fallbackDeceleration(double v_ego, double gap, double v_leader, double min_gap, double least,
                            double max_decel) {
  const double hi = std::max(least, max_decel);
  if (!std::isfinite(gap)) return least;
  const double v_l = std::max(0.0, v_leader);
  const double room = gap - min_gap + v_l * v_l / (2.0 * hi);
  if (gap <= min_gap || room <= 0.0) return hi;
  const double v = std::max(0.0, v_ego);
  return std::clamp(v * v / (2.0 * room), least, hi);
}

BrakingFallback brakingFallback(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                const RoadFrame& frame, const PlannerSection& pc, double window) {
  const RoadSection& sec = frame.sectionAt(ego.road.s);
  const RoadLane* lane = &sec.nearestLane(ego.road.d);
  LaneGaps gaps = corridorGaps(ego, all, lane->dCenter, lane->width, window);
  auto rear_room = [&](const LaneGaps& g) {
    return g.gapBehind - (g.followerSpeed - ego.road.vs) * window;  // +inf without a follower
  };
  if (rear_room(gaps) < pc.follow_min_gap_m) {  // not clear behind: the other lanes it overlaps
    for (const RoadLane& l : sec.lanes) {
      if (&l == lane || ego.road.d + 0.5 * ego.width <= l.dRight() ||
          ego.road.d - 0.5 * ego.width >= l.dLeft())
        continue;
      const LaneGaps g = corridorGaps(ego, all, l.dCenter, l.width, window);
      if (rear_room(g) > rear_room(gaps)) {
        lane = &l;
        gaps = g;
      }
    }
  }
  // A fixed 3 m/s^2 ran into a leader braking for a lane drop (lanedrop seed 4); braking at
  // least 3 m/s^2 with nothing ahead slowed the ego for no reason after failed cold starts.
  const double a_max = -pc.a_long_min;
  BrakingFallback out;
  out.lane_d = lane->dCenter;
  out.decel = fallbackDeceleration(ego.road.vs, gaps.gapAhead, gaps.leaderSpeed,
                                   pc.follow_min_gap_m, pc.fallback_min_decel, a_max);
  // Lane ends are looked for as far as braking at the least deceleration reaches (and 50 m).
  const double v = std::max(0.0, ego.road.vs);
  const double reach = v * v / (2.0 * std::max(pc.fallback_min_decel, 0.5)) + 50.0;
  if (const auto end = laneEndAhead(frame, ego.road.s, lane->dCenter, reach))
    out.decel = std::max(
        out.decel, fallbackDeceleration(ego.road.vs, end->s_end - ego.road.s - 0.5 * ego.length,
                                        0.0, pc.follow_min_gap_m, pc.fallback_min_decel, a_max));
  return out;
}

bool planCutsInFront(const EgoPlan& plan, double t_now, double window, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& cars, const PlannerSection& pc) {
  auto side_by_side = [&](const VehicleInfo& c, double d_ego) {
    return std::abs(c.road.d - d_ego) < 0.5 * (c.width + ego.width);
  };
  // Already behind the ego in its path: a follower it did not cut in front of.
  auto follows_now = [&](const VehicleInfo& c) {
    return c.id == ego.id || (side_by_side(c, ego.road.d) && c.road.s < ego.road.s);
  };
  for (double tau = 0; tau <= window + 1e-9; tau += plan.dt) {
    const auto xe = plan.at(t_now + tau);  // once per knot, as in planIsClear
    for (const auto& c : cars) {
      const double s_c = c.road.s + c.road.vs * tau;
      if (s_c >= xe[1] || !side_by_side(c, xe[0]) || follows_now(c)) continue;
      const double gap = xe[1] - s_c - 0.5 * (ego.length + c.length);
      if (gap < laneChangeRearGap(c.road.vs, xe[3], pc)) return true;
    }
  }
  return false;
}

std::vector<VehicleInfo> carsNear(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                  double range) {
  std::vector<VehicleInfo> near;
  for (const auto& c : all)
    if (c.id != ego.id && std::abs(c.road.s - ego.road.s) < range) near.push_back(c);
  return near;
}

bool planIsClear(const EgoPlan& plan, double t_now, double horizon, const VehicleInfo& ego,
                 const std::vector<VehicleInfo>& cars, double margin) {
  for (double tau = 0; tau <= horizon + 1e-9; tau += plan.dt) {
    const auto xe = plan.at(t_now + tau);
    OrientedBox be{{xe[1], xe[0], 0.0}, ego.length + 2 * margin, ego.width + 2 * margin};
    for (const auto& c : cars) {
      OrientedBox bc{
          {c.road.s + c.road.vs * tau, c.road.d + c.road.vd * tau, 0.0}, c.length, c.width};
      if (overlaps(be, bc)) return false;
    }
  }
  return true;
}

EgoPlan fallbackPlan(EgoPlan previous, double t, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& all, const RoadFrame& frame,
                     const PlannerSection& pc) {
  const std::vector<VehicleInfo> near = carsNear(ego, all);  // every car within 300 m
  // The previous plan is kept only while it still covers the checked window (half the
  // horizon) and is clear over it: an old plan is not followed past its end.
  const double window = pc.horizon_s * 0.5;
  const bool covers = previous.covers(t, window);
  // Nor is it kept if it cuts in front of a car closer than that car needs not to brake.
  if (covers && previous.source != PlanSource::Brake &&
      planIsClear(previous, t, window, ego, near, 0.2) &&
      !(pc.kept_plan_rear_gap && planCutsInFront(previous, t, window, ego, near, pc))) {
    previous.source = PlanSource::Previous;
    return previous;
  }
  const BrakingFallback fb = brakingFallback(ego, all, frame, pc, window);
  return brakingPlan(t, {ego.road.d, ego.road.s, ego.road.vd, ego.road.vs}, fb.lane_d, pc.knot_dt,
                     static_cast<int>(std::lround(pc.horizon_s / pc.knot_dt)), fb.decel);
}

}  // namespace mhgame::sim
