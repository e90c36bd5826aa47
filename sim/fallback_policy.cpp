// The fallback policy after a solve without a plan to take (sim/fallback_policy.hpp).
#include "sim/fallback_policy.hpp"

#include "sim/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "sim/collision.hpp"
#include "sim/hypotheses.hpp"
#include "sim/plan_check.hpp"

namespace mhgame::sim {

EgoPlan brakingPlan(double t0, const std::array<double, 4>& x0, double lane_d, double dt, int knots,
                    double decel, double a_lat_max) {
  EgoPlan p;
  p.t0 = t0;
  p.dt = dt;
  p.source = PlanSource::Brake;
  const double a_lat = std::max(0.0, a_lat_max);
  std::array<double, 4> x = x0;
  p.x.push_back(x);
  for (int k = 0; k < knots; ++k) {
    // Longitudinal: brake to a stop (never backwards).
    double a_s = -std::max(0.0, decel);
    double vs = x[3] + a_s * dt;
    if (vs <= 0.0) {
      a_s = -std::max(0.0, x[3]) / dt;
      vs = 0.0;
    }
    // The car brakes along its heading: its lateral speed shrinks with its speed (none is left
    // at a standstill). Braking less to keep a lateral speed let an ego moving sideways at
    // 1.9 m/s at 2 m/s roll on at 2 m/s into the car 0.8 m ahead (on-ramp seed 40).
    const double vd_free = x[3] > 0.0 ? x[2] * (vs / x[3]) : 0.0;
    // Lateral: from there a critically damped PD toward the lane centre, within the lateral
    // acceleration bound, with the lateral speed brought within kLateralSpeedRatio times the
    // longitudinal speed as fast as that bound allows (a car does not slide sideways).
    const double vd_cap = kLateralSpeedRatio * vs;
    const double vd_pd = vd_free + std::clamp(-(x[0] - lane_d) - 2.0 * vd_free, -a_lat, a_lat) * dt;
    const double vd_want = std::clamp(vd_pd, -vd_cap, vd_cap);
    const double dv_max = a_lat * dt;
    const double vd = std::abs(vd_want - vd_free) <= dv_max
                          ? vd_want
                          : vd_free + std::copysign(dv_max, vd_want - vd_free);
    const double a_d = (vd - x[2]) / dt;
    x = {x[0] + x[2] * dt + 0.5 * a_d * dt * dt, x[1] + x[3] * dt + 0.5 * a_s * dt * dt, vd, vs};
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

namespace {

// The deceleration stopping behind the leader in the corridor of centre `d` and `width`
// requires (corridorGaps over `window`).
double leaderBrakingDeceleration(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                 const PlannerSection& pc, double d, double width, double window) {
  const LaneGaps gaps = corridorGaps(ego, all, d, width, window);
  return fallbackDeceleration(ego.road.vs, gaps.gapAhead, gaps.leaderSpeed, pc.follow_min_gap_m,
                              pc.fallback_min_decel, -pc.a_long_min);
}

}  // namespace

double laneBrakingDeceleration(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                               const RoadFrame& frame, const PlannerSection& pc,
                               const RoadLane& lane, double window) {
  // A fixed 3 m/s^2 ran into a leader braking for a lane drop (lanedrop seed 4); braking at
  // least 3 m/s^2 with nothing ahead slowed the ego for no reason after failed cold starts.
  const double a_max = -pc.a_long_min;
  double decel = leaderBrakingDeceleration(ego, all, pc, lane.dCenter, lane.width, window);
  // Lane ends are looked for as far as braking at the least deceleration reaches (and 50 m).
  const double v = std::max(0.0, ego.road.vs);
  const double reach = v * v / (2.0 * std::max(pc.fallback_min_decel, 0.5)) + 50.0;
  if (const auto end = laneEndAhead(frame, ego.road.s, lane.dCenter, reach))
    decel = std::max(
        decel, fallbackDeceleration(ego.road.vs, end->s_end - ego.road.s - 0.5 * ego.length, 0.0,
                                    pc.follow_min_gap_m, pc.fallback_min_decel, a_max));
  return decel;
}

namespace {

// The lanes of the ego's section that its body overlaps, nearest centre first.
std::vector<const RoadLane*> overlappedLanes(const VehicleInfo& ego, const RoadSection& sec) {
  std::vector<const RoadLane*> lanes;
  for (const RoadLane& l : sec.lanes)
    if (ego.road.d + 0.5 * ego.width > l.dRight() && ego.road.d - 0.5 * ego.width < l.dLeft())
      lanes.push_back(&l);
  const RoadLane* nearest = &sec.nearestLane(ego.road.d);
  if (std::find(lanes.begin(), lanes.end(), nearest) == lanes.end()) lanes.push_back(nearest);
  std::stable_sort(lanes.begin(), lanes.end(), [&](const RoadLane* a, const RoadLane* b) {
    return std::abs(a->dCenter - ego.road.d) < std::abs(b->dCenter - ego.road.d);
  });
  return lanes;
}

}  // namespace

BrakingFallback brakingFallback(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                const RoadFrame& frame, const PlannerSection& pc, double window) {
  const RoadSection& sec = frame.sectionAt(ego.road.s);
  const RoadLane* lane = &sec.nearestLane(ego.road.d);
  LaneGaps gaps = corridorGaps(ego, all, lane->dCenter, lane->width, window);
  auto rear_room = [&](const LaneGaps& g) {
    return g.gapBehind - (g.followerSpeed - ego.road.vs) * window;  // +inf without a follower
  };
  if (rear_room(gaps) < pc.follow_min_gap_m) {  // not clear behind: the other lanes it overlaps
    for (const RoadLane* l : overlappedLanes(ego, sec)) {
      if (l == lane) continue;
      const LaneGaps g = corridorGaps(ego, all, l->dCenter, l->width, window);
      if (rear_room(g) > rear_room(gaps)) {
        lane = l;
        gaps = g;
      }
    }
  }
  return {lane->dCenter, laneBrakingDeceleration(ego, all, frame, pc, *lane, window)};
}

std::vector<BrakingCandidate> brakingCandidates(const VehicleInfo& ego,
                                                const std::vector<VehicleInfo>& all,
                                                const RoadFrame& frame, const PlannerSection& pc,
                                                double window) {
  using Kind = BrakingCandidate::Kind;
  const RoadSection& sec = frame.sectionAt(ego.road.s);
  std::vector<const RoadLane*> lanes = overlappedLanes(ego, sec);
  std::vector<Kind> kinds(lanes.size(), Kind::InLane);
  // A lane change under way: the body over a line, moving toward a lane whose centre is ahead of
  // its own in the direction of that motion. That lane first, then the nearest one it leaves.
  const double dir = ego.road.vd > kLaneChangeSpeed    ? 1.0
                     : ego.road.vd < -kLaneChangeSpeed ? -1.0
                                                       : 0.0;
  auto ahead = [&](const RoadLane* l) { return (l->dCenter - ego.road.d) * dir > 0.0; };
  const auto into = std::find_if(lanes.begin(), lanes.end(), ahead);
  const auto from = std::find_if_not(lanes.begin(), lanes.end(), ahead);
  if (dir != 0.0 && into != lanes.end() && from != lanes.end()) {
    lanes = {*into, *from};
    kinds = {Kind::FinishLaneChange, Kind::ReturnToLane};
  }
  // Wherever it steers, the ego also stops behind the car ahead in its body's own corridor (its
  // width, where it is now): finishing a lane change braked for the lane it entered only and
  // ran, sideways, into the car 0.8 m ahead in the lane it left (on-ramp seed 40).
  const double own_corridor =
      leaderBrakingDeceleration(ego, all, pc, ego.road.d, ego.width, window);
  const double a_max = std::max(-pc.a_long_min, pc.fallback_min_decel);
  std::vector<BrakingCandidate> out;
  for (size_t i = 0; i < lanes.size(); ++i) {
    const double own =
        std::max(own_corridor, laneBrakingDeceleration(ego, all, frame, pc, *lanes[i], window));
    for (double decel : {own, 0.5 * (own + a_max), a_max})
      if (out.empty() || out.back().lane_d != lanes[i]->dCenter || decel > out.back().decel)
        out.push_back({kinds[i], lanes[i]->dCenter, decel});
  }
  return out;
}

namespace {
std::string atTau(double tau) {
  char buf[32];
  std::snprintf(buf, sizeof buf, " at +%.1f s", tau);
  return buf;
}
}  // namespace

std::optional<PlanConflict> cutInConflict(const EgoPlan& plan, double t_now, double window,
                                          const VehicleInfo& ego,
                                          const std::vector<VehicleInfo>& cars,
                                          const PlannerSection& pc) {
  // "In a car's path" with the overlap check's 0.2 m margin sideways: standing 0.14 m beside
  // the path of a car arriving at 27 m/s, the ego slid 8 cm closer and SUMO, whose boxes sit a
  // few centimetres off the road frame's, had them overlap (cut-in seed 31, prior 0.5).
  constexpr double kSideMargin = 0.2;
  auto side_by_side = [&](const VehicleInfo& c, double d_ego) {
    return overlapSideways(c.road.d, c.width + 2.0 * kSideMargin, d_ego, ego.width);
  };
  // A car behind with the bodies overlapping sideways already has the ego in its path: a
  // follower the plan did not cut in front of. Moving the ego further into its path (sideways
  // toward its centre by more than kDeeper) still needs the gap in which it stops behind the
  // ego, reacting at once (rearStoppingGap): an ego that has crept part-way into a lane of
  // faster cars near a standstill must not creep on in front of one that cannot stop (cut-in
  // seed 31: standing 1 m into the next lane, the ego moved on sideways at 0.1-0.5 m/s while a
  // car closed in from 70 m at 27 m/s, and was hit). At speed, finishing a lane change in front
  // of a car about as fast stays allowed.
  // A tolerance for drift, small: plans moving it on 3-4 cm at a time each passed a 5 cm one
  // (cut-in seed 31).
  constexpr double kDeeper = 0.01;
  auto already_behind = [&](const VehicleInfo& c) {
    return side_by_side(c, ego.road.d) && c.road.s < ego.road.s;
  };
  for (double tau = 0; tau <= window + 1e-9; tau += plan.dt) {
    const auto xe = plan.at(t_now + tau);  // once per knot, as in planIsClear
    for (const auto& c : cars) {
      const double s_c = c.road.s + c.road.vs * tau;
      if (c.id == ego.id || s_c >= xe[1] || !side_by_side(c, xe[0])) continue;
      double need = laneChangeRearGap(c.road.vs, xe[3], pc);
      if (already_behind(c)) {
        if (std::abs(xe[0] - c.road.d) >= std::abs(ego.road.d - c.road.d) - kDeeper) continue;
        // Its standstill gap only as far as it has it now: a follower stopped 2.1 m behind in a
        // queue does not need 2.5 m for the ego to centre in its lane in front of it (on-ramp
        // seed 19 at prior 0.99 stood for 5 s with its leader driving off).
        const double gap_now = ego.road.s - c.road.s - 0.5 * (ego.length + c.length);
        need = rearStoppingGap(c.road.vs, xe[3], pc, gap_now);
      }
      const double gap = xe[1] - s_c - 0.5 * (ego.length + c.length);
      if (gap < need) {
        char buf[96];
        std::snprintf(buf, sizeof buf, " (gap %.1f m, it needs %.1f m)", gap, need);
        return PlanConflict{c.id, tau, "cuts in front of car " + c.id + atTau(tau) + buf};
      }
    }
  }
  return std::nullopt;
}

bool planCutsInFront(const EgoPlan& plan, double t_now, double window, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& cars, const PlannerSection& pc) {
  return cutInConflict(plan, t_now, window, ego, cars, pc).has_value();
}

std::vector<VehicleInfo> carsNear(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                  double range) {
  std::vector<VehicleInfo> near;
  for (const auto& c : all)
    if (c.id != ego.id && std::abs(c.road.s - ego.road.s) < range) near.push_back(c);
  return near;
}

double carAlong(const VehicleInfo& c, double tau) {
  const double v = std::max(0.0, c.road.vs);
  const double a = std::isfinite(c.acceleration) ? std::min(0.0, c.acceleration) : 0.0;
  if (a >= 0.0) return c.road.s + c.road.vs * tau;
  const double t_stop = v / -a;
  const double t = std::min(tau, t_stop);
  return c.road.s + v * t + 0.5 * a * t * t;
}

std::optional<PlanConflict> overlapConflict(const EgoPlan& plan, double t_now, double horizon,
                                            const VehicleInfo& ego,
                                            const std::vector<VehicleInfo>& cars, double margin) {
  for (double tau = 0; tau <= horizon + 1e-9; tau += plan.dt) {
    const auto xe = plan.at(t_now + tau);
    OrientedBox be{{xe[1], xe[0], 0.0}, ego.length + 2 * margin, ego.width + 2 * margin};
    for (const auto& c : cars) {
      OrientedBox bc{{carAlong(c, tau), c.road.d + c.road.vd * tau, 0.0}, c.length, c.width};
      if (overlaps(be, bc)) {
        char buf[48];
        std::snprintf(buf, sizeof buf, "within %.1f m of car ", margin);
        return PlanConflict{c.id, tau, buf + c.id + atTau(tau)};
      }
    }
  }
  return std::nullopt;
}

bool planIsClear(const EgoPlan& plan, double t_now, double horizon, const VehicleInfo& ego,
                 const std::vector<VehicleInfo>& cars, double margin) {
  return !overlapConflict(plan, t_now, horizon, ego, cars, margin).has_value();
}

namespace {

std::string describe(const BrakingCandidate& c) {
  const char* what = c.kind == BrakingCandidate::Kind::FinishLaneChange
                         ? "finishing the lane change"
                     : c.kind == BrakingCandidate::Kind::ReturnToLane ? "back to the lane it left"
                                                                      : "in lane";
  char buf[160];
  std::snprintf(buf, sizeof buf, "braking %s (d %.2f m at %.2f m/s^2)", what, c.lane_d, c.decel);
  return buf;
}

}  // namespace

EgoPlan checkedBrakingPlan(double t, const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                           const RoadFrame& frame, const PlannerSection& pc) {
  const double window = pc.horizon_s * 0.5;
  const std::array<double, 4> x0{ego.road.d, ego.road.s, ego.road.vd, ego.road.vs};
  const int knots = static_cast<int>(std::lround(pc.horizon_s / pc.knot_dt));
  auto plan = [&](const BrakingCandidate& c) {
    return brakingPlan(t, x0, c.lane_d, pc.knot_dt, knots, c.decel, pc.a_lat_max);
  };
  for (const BrakingCandidate& c : brakingCandidates(ego, all, frame, pc, window)) {
    EgoPlan p = plan(c);
    if (committedPartIsClear(p, ego, all, pc)) {
      p.note = describe(c);
      return p;
    }
  }
  // None passes: the old rule's lane, as hard as the fallback may brake.
  const BrakingCandidate last{BrakingCandidate::Kind::InLane,
                              brakingFallback(ego, all, frame, pc, window).lane_d,
                              std::max(-pc.a_long_min, pc.fallback_min_decel)};
  EgoPlan p = plan(last);
  p.note = "no braking plan passed the check: " + describe(last);
  return p;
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
    previous.note.clear();
    return previous;
  }
  return checkedBrakingPlan(t, ego, all, frame, pc);
}

}  // namespace mhgame::sim
