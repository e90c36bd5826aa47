// Hypothesis generator and tactical lane choice for the closed loop.
#include "sim/hypotheses.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/collision.hpp"
#include "sim/geometry.hpp"

namespace mhgame::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Does `sec` have a lane whose centre is within half a lane width of d (the lane at d goes on)?
bool hasLaneAt(const RoadSection& sec, double d) {
  for (const auto& l : sec.lanes)
    if (std::abs(l.dCenter - d) < 0.5 * l.width) return true;
  return false;
}

// Lanes of the section at s whose centre continues to the section at s + ahead (a lane is
// taken to continue when a lane centre there is within half a lane width).
std::vector<const RoadLane*> continuingLanes(const RoadFrame& frame, double s, double ahead) {
  const RoadSection& here = frame.sectionAt(s);
  const double s_ahead = std::min(s + ahead, frame.reference().length() - 1.0);
  std::vector<const RoadLane*> out;
  for (const auto& lane : here.lanes) {
    bool continues = true;
    for (double probe = s; probe <= s_ahead + 1e-9; probe += 20.0) {
      if (!hasLaneAt(frame.sectionAt(probe), lane.dCenter)) {
        continues = false;
        break;
      }
    }
    if (continues) out.push_back(&lane);
  }
  return out;
}

}  // namespace

double egoSpeedTarget(const ScenarioConfig& cfg, const RoadLane& lane) {
  return cfg.ego.respect_speed_limit ? std::min(cfg.ego.desired_speed, lane.speedLimit)
                                     : cfg.ego.desired_speed;
}

double egoSpeedTargetNear(const ScenarioConfig& cfg, const RoadFrame& frame, double s_lo,
                          double s_hi, double d) {
  const auto& secs = frame.sections();
  const auto index = [&](double s) { return &frame.sectionAt(s) - secs.data(); };
  double v = std::numeric_limits<double>::infinity();
  for (auto i = index(s_lo); i <= index(s_hi); ++i)
    v = std::min(v, egoSpeedTarget(cfg, secs[static_cast<size_t>(i)].nearestLane(d)));
  return v;
}

EgoSpeedPlan egoSpeedPlan(const ScenarioConfig& cfg, const RoadFrame& frame, double s, double d,
                          double v, int knots, double dt) {
  EgoSpeedPlan plan;
  if (!cfg.ego.respect_speed_limit || !cfg.ego.anticipate_speed_limits) {
    plan.target = egoSpeedTarget(cfg, frame.sectionAt(s).nearestLane(d));
    return plan;
  }
  const double margin = v * cfg.ego.speed_limit_margin_s;
  const auto at = [&](int t) {
    const double st = s + v * t * dt;
    return egoSpeedTargetNear(cfg, frame, st - margin, st + margin, d);
  };
  plan.target = at(0);
  double last = plan.target;
  for (int t = 1; t < knots; ++t) {
    const double target = at(t);
    if (std::abs(target - last) <= 1e-6) continue;  // the same limit (up to lengthFactor noise)
    plan.steps.push_back({t, target});
    last = target;
  }
  return plan;
}

std::optional<LaneEndAhead> laneEndAhead(const RoadFrame& frame, double s, double d, double ahead) {
  const auto& secs = frame.sections();
  const RoadSection& here = frame.sectionAt(s);
  const RoadLane& lane = here.nearestLane(d);
  const size_t k = static_cast<size_t>(frame.sectionIndex(here.edgeId));
  for (size_t j = k + 1; j < secs.size() && secs[j].sBegin <= s + ahead; ++j) {
    if (hasLaneAt(secs[j], lane.dCenter)) continue;
    // The lane ends with section j - 1; the nearest lane of this section that goes on.
    const RoadLane* next = nullptr;
    for (const auto& l : here.lanes)
      if (l.index != lane.index && hasLaneAt(secs[j], l.dCenter) &&
          (!next || std::abs(l.dCenter - lane.dCenter) < std::abs(next->dCenter - lane.dCenter)))
        next = &l;
    if (!next) return std::nullopt;  // the road itself ends
    LaneEndAhead e;
    e.s_end = secs[j - 1].sEnd;
    e.side = next->dCenter > lane.dCenter ? 1.0 : -1.0;
    e.line = e.side > 0 ? next->dRight() : next->dLeft();
    return e;
  }
  return std::nullopt;
}

double laneChangeRearGap(double v_follower, double v_ego, const PlannerSection& pc,
                         double headway_scale) {
  const double b = pc.lane_change_rear_decel_mps2;
  const double g = pc.lane_change_rear_standstill_m +
                   headway_scale * pc.lane_change_rear_headway_s * v_follower +
                   (v_follower * v_follower - v_ego * v_ego) / (2.0 * b);
  return std::max(pc.lane_change_rear_gap_min_m, g);
}

double rearStoppingGap(double v_follower, double v_ego, const PlannerSection& pc, double gap_now) {
  const double closing = std::max(0.0, v_follower * v_follower - v_ego * v_ego);
  const double standstill = std::min(pc.lane_change_rear_standstill_m, std::max(0.0, gap_now));
  return standstill + closing / (2.0 * pc.lane_change_rear_decel_mps2);
}

double chooseEgoLane(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                     const RoadFrame& frame, const ScenarioConfig& cfg, double current_target_d) {
  const RoadSection& sec = frame.sectionAt(ego.road.s);
  const RoadLane& here = sec.nearestLane(ego.road.d);
  const auto cont = continuingLanes(frame, ego.road.s, 200.0);
  // 1. The route needs a specific lane near its end.
  if (cfg.ego.target_lane && frame.reference().length() - ego.road.s < 400.0) {
    const auto& last = frame.sections().back();
    const int idx = std::min<int>(*cfg.ego.target_lane, static_cast<int>(last.lanes.size()) - 1);
    return last.lanes[static_cast<size_t>(idx)].dCenter;
  }
  // 2. The current lane ends ahead: move to the nearest lane that continues.
  const bool here_continues =
      std::any_of(cont.begin(), cont.end(), [&](const RoadLane* l) { return l->id == here.id; });
  if (!here_continues && !cont.empty()) {
    const RoadLane* best = cont.front();
    for (const RoadLane* l : cont)
      if (std::abs(l->dCenter - here.dCenter) < std::abs(best->dCenter - here.dCenter)) best = l;
    return best->dCenter;
  }
  // 3. Keep a previous choice while it is still a lane that continues.
  if (std::isfinite(current_target_d)) {
    for (const RoadLane* l : cont)
      if (std::abs(l->dCenter - current_target_d) < 0.25 * l->width &&
          std::abs(ego.road.d - current_target_d) > 0.3)
        return l->dCenter;  // still moving toward it
  }
  // 4. Blocked by a slower leader: pass on the left when the left lane has room and speed.
  //    Otherwise, with planner.keep_right, return to a free right lane that is not slower.
  const double v_des = egoSpeedTarget(cfg, here);
  const LaneGaps mine = laneGaps(ego, all, here.dCenter, here.width);
  auto freeSpeed = [&](const LaneGaps& t) {
    return t.gapAhead > 80.0 ? v_des : std::min(v_des, t.leaderSpeed);
  };
  auto adjacent = [&](int side) -> const RoadLane* {  // side +1 left, -1 right
    for (const RoadLane* l : cont)
      if (l->index == here.index + side) return l;
    return nullptr;
  };
  // Room behind: what the new follower needs not to brake (an empty lane has gapBehind = inf),
  // its reaction-time headway scaled by the politeness (hypotheses.politeness_lane_choice).
  const double headway_scale =
      cfg.hypotheses.politeness_lane_choice ? cfg.hypotheses.politeness : 1.0;
  auto roomBehind = [&](const LaneGaps& t, double at_least) {
    return t.gapBehind >= std::max(at_least, laneChangeRearGap(t.followerSpeed, ego.road.vs,
                                                               cfg.planner, headway_scale));
  };
  auto roomIn = [&](const LaneGaps& t) { return t.gapAhead >= 20.0 && roomBehind(t, 0.0); };
  double best_d = here.dCenter;
  if (mine.gapAhead < 80.0 && mine.leaderSpeed < v_des - 2.0) {
    if (const RoadLane* l = adjacent(+1)) {
      const LaneGaps t = laneGaps(ego, all, l->dCenter, l->width);
      if (roomIn(t) && freeSpeed(t) > freeSpeed(mine) + 1.0) best_d = l->dCenter;
    }
  } else if (const RoadLane* r = cfg.planner.keep_right ? adjacent(-1) : nullptr) {
    const LaneGaps t = laneGaps(ego, all, r->dCenter, r->width);
    if (t.gapAhead > 120.0 && roomBehind(t, 30.0) && freeSpeed(t) >= freeSpeed(mine))
      best_d = r->dCenter;
  }
  return best_d;
}

namespace {

// Enough circles that the cover sticks out sideways by at most circle_slack * width / 2 (a truck
// gets more circles than a car), and at least planner.circles_per_car.
int circleCount(double length, double width, const ScenarioConfig& cfg) {
  return std::max(cfg.planner.circles_per_car,
                  circlesForSlack(length, width, cfg.planner.circle_slack));
}

// Below this acceleration (m/s^2) the ego's leader counts as braking (SUMO's dawdling, sigma,
// stays above it).
constexpr double kFirmBraking = 1.0;

planner::AgentSpec carSpec(const VehicleInfo& v, double s_origin, const ScenarioConfig& cfg) {
  planner::AgentSpec a;
  a.state = {v.road.d, v.road.s - s_origin, v.road.vd, v.road.vs};
  a.control_weights = {cfg.hypotheses.control_lat_weight, cfg.hypotheses.control_long_weight};
  a.speed_weight = cfg.hypotheses.speed_weight;
  a.lane_weight = cfg.hypotheses.lane_weight;
  const CircleCover cover = coverRectangle(v.length, v.width, circleCount(v.length, v.width, cfg));
  a.circle_offsets = cover.offsets;
  a.circle_radius = cover.radius + 0.5 * cfg.planner.safety_margin;
  a.bounds.push_back({planner::Component::kVLong, 0.0, kInf});  // no reversing on a highway
  return a;
}

// A car's own cover, then circles at most one radius apart up to `reach` m ahead of its front
// circle: the space ahead of it that the ego must keep out of (or yield to).
std::vector<double> forwardCover(const planner::AgentSpec& car, double reach) {
  std::vector<double> offsets = car.circle_offsets;
  if (offsets.empty() || !(reach > 0.0)) return offsets;
  const double front = *std::max_element(offsets.begin(), offsets.end());
  const double step = std::max(0.5, car.circle_radius);
  const int n = static_cast<int>(std::ceil(reach / step));
  for (int k = 1; k <= n; ++k) offsets.push_back(front + reach * k / n);
  return offsets;
}

// The circle offsets of a yielding replica: planner.follow_headway_s x its speed +
// planner.follow_min_gap_m ahead of its front circle (a car's time headway as space ahead of
// it).
std::vector<double> yieldCover(const planner::AgentSpec& car, double speed,
                               const PlannerSection& pc) {
  return forwardCover(car, pc.follow_headway_s * speed + pc.follow_min_gap_m);
}

// The ego's following constraint behind `leader`. The required gap (p_long(L) - p_long(E) -
// h v(E) >= gap) is relaxed, knot by knot, to the lesser of the present value and what the ego
// holds by braking at half its strongest deceleration until it matches the leader's speed (the
// leader at constant speed), less the 0.5 m the first knot cannot avoid, plus
// `follow_recovery_mps` per second (no faster than the leader moves, once the 0.5 m are made
// up): the gap must grow back, and after a cut-in or a merge it
// shrinks no faster than a firm brake allows. The present value alone (a ramp from it) cannot
// be met while closing in fast; the brake alone forces a hard brake whenever the ego is inside
// the gap. A constant relaxation to the present gap would let the gap shrink at every replan. The
// schedule has an entry per knot whether it relaxes anything or not, so the problem's shape
// does not change from one replan to the next.
planner::AgentSpec::Follow followLeader(const std::string& leader, const VehicleInfo& car,
                                        double ds, double v_ego, const ScenarioConfig& cfg,
                                        int knots, double dt) {
  const PlannerSection& pc = cfg.planner;
  const double v_leader = car.road.vs;
  planner::AgentSpec::Follow f;
  f.leader = leader;
  f.gap = 0.5 * (car.length + cfg.ego.length) + pc.follow_min_gap_m;
  f.headway = pc.follow_headway_s;
  const double h = pc.follow_headway_s;
  const double b = std::max(0.5, 0.5 * std::abs(pc.a_long_min));
  const double t_match = std::max(0.0, (v_ego - v_leader) / b);
  auto nominal = [&](double t) {  // p_long(L) - p_long(E) - h v(E) under the nominal brake
    const double tb = std::min(t, t_match);
    const double v = v_ego - b * tb;
    const double ds_t =
        ds + (v_leader - v_ego) * tb + 0.5 * b * tb * tb + (v_leader - v) * (t - tb);
    return ds_t - h * v;
  };
  // The growth back: follow_recovery_mps, but once the first knot's 0.5 m are made up no
  // faster than the leader moves (the most the ego gains on it by stopping). Behind a stopped
  // leader a faster growth asked the ego to reverse: no plan met it, replan after replan.
  const double v_gain = std::max(0.0, v_leader);
  f.relaxed.resize(static_cast<size_t>(knots + 1));
  for (int t = 0; t <= knots; ++t) {
    const double tt = t * dt;
    const double growth = std::min(pc.follow_recovery_mps * tt, std::max(0.5, v_gain * tt));
    f.relaxed[static_cast<size_t>(t)] = std::min(nominal(0.0), nominal(tt)) - 0.5 + growth;
  }
  return f;
}

double oddsWeight(double p) {
  return p / (1.0 - p);
}

}  // namespace

const char* toString(HypothesisKind kind) {
  switch (kind) {
    case HypothesisKind::Keep:
      return "keep";
    case HypothesisKind::KeepAtCurrent:
      return "keep@current";
    case HypothesisKind::KeepAtLimit:
      return "keep@limit";
    case HypothesisKind::KeepAtLeader:
      return "keep@leader";
    case HypothesisKind::Left:
      return "left";
    case HypothesisKind::Right:
      return "right";
    case HypothesisKind::Cv:
      return "cv";
    case HypothesisKind::Yield:
      return "yield";
  }
  return "?";
}

std::vector<std::pair<HypothesisKind, const RoadLane*>> laneChangeTargets(const RoadFrame& frame,
                                                                          const VehicleInfo& v,
                                                                          double horizon_s) {
  // Adjacent lanes at the car's position that go on over the distance it covers within the
  // horizon: no car is hypothesised into a lane that ends in front of it (the on-ramp's
  // acceleration lane beside the highway, the lane that drops). Such a replica had to reach
  // the ending lane's centre by the last knot, across the path of the ego merging out of it.
  const RoadSection& csec = frame.sectionAt(v.road.s);
  const RoadLane& lane = csec.nearestLane(v.road.d);
  std::vector<std::pair<HypothesisKind, const RoadLane*>> targets;
  const auto goes_on = continuingLanes(frame, v.road.s, std::max(0.0, v.road.vs) * horizon_s);
  for (const auto& l : csec.lanes) {
    if (std::find(goes_on.begin(), goes_on.end(), &l) == goes_on.end()) continue;
    if (l.index == lane.index - 1) targets.push_back({HypothesisKind::Right, &l});
    if (l.index == lane.index + 1) targets.push_back({HypothesisKind::Left, &l});
  }
  return targets;
}

std::vector<std::pair<HypothesisKind, double>> keepLaneSpeeds(const VehicleInfo& v, bool is_leader,
                                                              const ScenarioConfig& cfg) {
  const auto& hc = cfg.hypotheses;
  std::vector<std::pair<HypothesisKind, double>> speeds;  // (kind, desired speed)
  // The ego's leader braking firmly: its keep-lane replica is predicted slowing down.
  const bool leader_brakes =
      hc.braking_lookahead_s > 0.0 && is_leader && v.acceleration < -kFirmBraking;
  const double v_keep = leader_brakes
                            ? std::max(0.0, v.road.vs + v.acceleration * hc.braking_lookahead_s)
                            : v.road.vs;
  if (hc.speed_hypotheses) {
    speeds.push_back({HypothesisKind::KeepAtCurrent, v_keep});
    speeds.push_back(
        {HypothesisKind::KeepAtLimit, v.desiredSpeed > 0 ? v.desiredSpeed : v.road.vs});
    speeds.push_back(
        {HypothesisKind::KeepAtLeader, std::isfinite(v.leaderSpeed) ? v.leaderSpeed : v.road.vs});
  } else {
    speeds.push_back({HypothesisKind::Keep, v_keep});
  }
  return speeds;
}

namespace {

// One replan's planner scene as it is built: the scene's settings, the ego, then every car's
// agents in the order of `cars`, each appended to the scene, the agent list and the shape key.
class SceneBuilder {
 public:
  SceneBuilder(const VehicleInfo& ego, const RoadFrame& frame, const ScenarioConfig& cfg,
               double s_origin)
      : ego_(ego), frame_(frame), cfg_(cfg), pc_(cfg.planner), s_origin_(s_origin) {
    out_.s_origin = s_origin;
    auto& sc = out_.scene;
    sc.knots = std::max(1, static_cast<int>(std::lround(pc_.horizon_s / pc_.knot_dt)));
    sc.dt = pc_.knot_dt;
    sc.integrator = planner::Integrator::ZeroOrderHold;
    sc.collision_recovery_s = pc_.collision_recovery_s;
    sc.follow_guess = pc_.follow_guess;
    sc.lane_change_guess = pc_.lane_change_guess;
    sc.collision_hull = pc_.collision_hull;
  }

  void addEgo(double ego_target_d);
  // The leader is ahead of the ego's front bumper: a car alongside (bumper gap <= 0, e.g. in
  // the lane the ego is merging into) keeps its circles, since a following constraint bounds
  // only the gap along the road and let the ego move sideways into it.
  const SceneCar* leaderIn(const std::vector<SceneCar>& cars, double ego_target_d) const;
  // The car the ego moves in front of: the nearest behind it in its target lane while the ego
  // is not in that lane yet (a lane change or a merge); null otherwise.
  const SceneCar* targetFollowerIn(const std::vector<SceneCar>& cars, double ego_target_d) const;
  void addCar(const SceneCar& car, const SceneCar* leader, const SceneCar* target_follower,
              const CarBelief* belief);
  PlannerScene take() { return std::move(out_); }

 private:
  void addPrediction(const SceneCar& car, const planner::AgentSpec& base, bool is_leader,
                     bool is_target_follower);
  void addKeepLane(const SceneCar& car, const planner::AgentSpec& base, double lane_center,
                   double p_keep, bool ego_yields, bool is_leader, bool is_target_follower);
  // An ego-owned replica `spec` of car v, the car the ego moves in front of: with
  // planner.rear_gap_in_game its cover is stretched forward by the gap v needs not to brake.
  // Never longer than the present bumper gap: a car the ego is already closer to than it needs
  // (it came into view, or closed in) only keeps the ego from closing in further, as the
  // following gap is relaxed to the present one. A car whose body already overlaps the ego's
  // sideways follows it (the ego has cut in, as planCutsInFront counts it): its own cover.
  void keepRearGap(const VehicleInfo& v, planner::AgentSpec& spec) const {
    if (!pc_.rear_gap_in_game || overlapSideways(v.road.d, v.width, ego_.road.d, ego_.width))
      return;
    const double gap = ego_.road.s - v.road.s - 0.5 * (ego_.length + v.length);
    spec.circle_offsets =
        forwardCover(spec, std::min(gap, laneChangeRearGap(v.road.vs, ego_.road.vs, pc_)));
  }
  void addYield(const VehicleInfo& v, const planner::AgentSpec& base, double lane_center,
                const std::pair<HypothesisKind, double>& keep, double p);
  void addLaneChange(const VehicleInfo& v, const planner::AgentSpec& base, HypothesisKind kind,
                     const RoadLane& target, double p);
  // The politeness weight of a replica of probability p and kind `kind` (its class's factor).
  double weightFor(double p, HypothesisKind kind) const {
    switch (pc_.variant) {
      case Variant::kIgnore:
        return oddsWeight(0.01);
      case Variant::kCautious:
        return oddsWeight(0.99);
      default:
        break;
    }
    const HypothesesSection& h = cfg_.hypotheses;
    const double factor = kind == HypothesisKind::Yield ? h.politeness_yield
                          : kind == HypothesisKind::Left || kind == HypothesisKind::Right
                              ? h.politeness_lane_change
                              : h.politeness_keep;
    return h.politeness * factor * oddsWeight(p);
  }

  const VehicleInfo& ego_;
  const RoadFrame& frame_;
  const ScenarioConfig& cfg_;
  const PlannerSection& pc_;
  double s_origin_;
  PlannerScene out_;
};

void SceneBuilder::addEgo(double ego_target_d) {
  const auto& pc = pc_;
  const VehicleInfo& ego = ego_;
  auto& sc = out_.scene;
  const RoadSection& sec = frame_.sectionAt(ego.road.s);
  auto& e = sc.ego;
  e.state = {ego.road.d, ego.road.s - s_origin_, ego.road.vd, ego.road.vs};
  e.control_weights = {pc.accel_lat_weight, pc.accel_long_weight};
  e.speed_weight = pc.speed_weight;
  // Knot by knot, the limits near where the ego's present speed takes it (as for the lane end
  // below).
  const double v_now = std::max(ego.road.vs, 5.0);
  EgoSpeedPlan ego_speeds =
      egoSpeedPlan(cfg_, frame_, ego.road.s, ego.road.d, v_now, sc.knots, sc.dt);
  e.speed_target = ego_speeds.target;
  e.speed_steps = std::move(ego_speeds.steps);
  e.lane_weight = pc.lane_weight;
  e.lane_center = ego_target_d;
  const CircleCover ego_cover = coverRectangle(cfg_.ego.length, cfg_.ego.width,
                                               circleCount(cfg_.ego.length, cfg_.ego.width, cfg_));
  e.circle_offsets = ego_cover.offsets;
  e.circle_radius = ego_cover.radius + 0.5 * pc.safety_margin;
  const double half_w = 0.5 * cfg_.ego.width + pc.road_edge_margin;
  double d_lo = sec.dRightEdge() + half_w, d_hi = sec.dLeftEdge() - half_w;
  d_lo = std::min(d_lo, ego.road.d - 0.05);  // never start outside the road-edge bound
  d_hi = std::max(d_hi, ego.road.d + 0.05);
  e.bounds.push_back({planner::Component::kPLat, d_lo, d_hi});
  e.bounds.push_back({planner::Component::kVLong, pc.v_min, pc.v_max});
  e.bounds.push_back({planner::Component::kALong, pc.a_long_min, pc.a_long_max});
  e.bounds.push_back({planner::Component::kALat, -pc.a_lat_max, pc.a_lat_max});
  // An ending lane: the ego's centre must be on the continuing lane by the lane's end.
  if (const auto end = laneEndAhead(frame_, ego.road.s, ego.road.d, v_now * pc.horizon_s + 50.0);
      end && end->s_end > ego.road.s) {
    planner::AgentSpec::LaneEnd le;
    le.s_end = end->s_end - s_origin_;
    le.side = end->side;
    le.line = end->line + end->side * pc.lane_end_margin;
    le.slope = sec.nearestLane(ego.road.d).width / (v_now * pc.lane_end_funnel_s);
    // Starting outside the funnel (late, or the end came into view close by): the steepest
    // demand that the present state meets, reaching the line by the end.
    const double miss = le.side * (le.line - ego.road.d);  // lateral distance still to go
    const double left = end->s_end - ego.road.s;
    if (miss > le.slope * left) le.slope = miss / left + 1e-6;
    e.lane_end = le;
    out_.key += "lane_end;";
  }
}

const SceneCar* SceneBuilder::leaderIn(const std::vector<SceneCar>& cars,
                                       double ego_target_d) const {
  const RoadSection& sec = frame_.sectionAt(ego_.road.s);
  const SceneCar* leader = nullptr;
  const double target_half_width = 0.5 * sec.nearestLane(ego_target_d).width;
  for (const SceneCar& car : cars) {
    if (car.ds <= 0 || car.gap <= 0 || std::abs(car.info.road.d - ego_target_d) > target_half_width)
      continue;
    if (!leader || car.ds < leader->ds) leader = &car;
  }
  return leader;
}

const SceneCar* SceneBuilder::targetFollowerIn(const std::vector<SceneCar>& cars,
                                               double ego_target_d) const {
  const RoadSection& sec = frame_.sectionAt(ego_.road.s);
  const RoadLane& target = sec.nearestLane(ego_target_d);
  if (&sec.nearestLane(ego_.road.d) == &target) return nullptr;  // in the target lane already
  const SceneCar* follower = nullptr;
  for (const SceneCar& car : cars) {
    if (car.ds >= 0 || std::abs(car.info.road.d - target.dCenter) > 0.5 * target.width) continue;
    if (!follower || car.ds > follower->ds) follower = &car;
  }
  return follower;
}

void SceneBuilder::addCar(const SceneCar& car, const SceneCar* leader,
                          const SceneCar* target_follower, const CarBelief* belief) {
  const VehicleInfo& v = car.info;
  const RoadLane& lane = frame_.sectionAt(v.road.s).nearestLane(v.road.d);
  const bool ahead = car.ds > 0;
  const bool is_leader = &car == leader;
  // A car on an edge off the ego's route (on the highway beside the on-ramp the ego is on) has
  // no lane in the frame: the section at its s is the ego's, whose nearest lane can be metres
  // away (the ramp's, for a car on the highway). Its keep-lane replica holds its lateral
  // offset instead, and it gets no lane-change replicas. (Internal junction lanes lead onto
  // the route's next section, and a car of unknown edge counts as on the route.)
  const bool on_route =
      v.edgeId.empty() || v.edgeId.front() == ':' || frame_.sectionIndex(v.edgeId) >= 0;
  const double lane_center = on_route ? lane.dCenter : v.road.d;
  // Traffic rules: the ego yields to a car ahead of it and to one in another lane of the route
  // (a car in the lane the ego moves into has priority, whether it is ahead or behind); a car
  // behind in the ego's lane must keep its distance.
  const bool ego_yields = ahead || (on_route && car.relativeLane != 0);
  const planner::AgentSpec base = carSpec(v, s_origin_, cfg_);
  // Circles that already overlap the ego's now (a truck's cover beside the ego, a car closer
  // than the margin) keep their radii: the game relaxes the overlap at the first knot and
  // requires the full radii again after planner.collision_recovery_s. (Shrinking the radius
  // to the present clearance let the ego close in a little more at every replan.)
  const bool is_target_follower = &car == target_follower;
  if (pc_.variant == Variant::kPredictThenPlan) {
    addPrediction(car, base, is_leader, is_target_follower);
    return;
  }
  const auto targets = on_route ? laneChangeTargets(frame_, v, pc_.horizon_s)
                                : std::vector<std::pair<HypothesisKind, const RoadLane*>>{};
  // Keep-lane gets 1 - prior also for a car with no lane-change target (off the route, or
  // beside lanes that end): the remainder stands for a move the game does not model, as the
  // paper's green car in Example C. Giving it the whole probability would make the ego's
  // politeness weight jump (p / (1 - p): 4 to infinity at prior 0.2) whenever a car's last
  // target lane comes within a horizon of its end.
  const double prior = cfg_.hypotheses.lane_change_prior;
  const bool believed = belief && !targets.empty();
  const double p_keep = believed ? (*belief)[BeliefClass::Keep] : 1.0 - prior;
  const double p_each = targets.empty() ? 0.0 : prior / static_cast<double>(targets.size());
  addKeepLane(car, base, lane_center, p_keep, ego_yields, is_leader, is_target_follower);
  for (const auto& [kind, l] : targets)
    addLaneChange(v, base, kind, *l, believed ? (*belief)[beliefClass(kind)] : p_each);
}

void SceneBuilder::addPrediction(const SceneCar& car, const planner::AgentSpec& base,
                                 bool is_leader, bool is_target_follower) {
  const VehicleInfo& v = car.info;
  auto& sc = out_.scene;
  planner::OtherAgentSpec o;
  o.agent = v.id + ":" + toString(HypothesisKind::Cv);
  o.car = v.id;
  o.politeness = 0.0;
  o.avoids_ego = false;
  o.spec = base;
  o.spec.bounds = {{planner::Component::kALat, 0.0, 0.0}, {planner::Component::kALong, 0.0, 0.0}};
  // The same constraints as the game: a time headway behind the leader in the target
  // lane (on its prediction), circles against every other prediction.
  const bool follows = is_leader && pc_.follow_headway_s > 0;
  if (follows) {
    sc.ego.follow.push_back(followLeader(o.agent, v, car.ds, ego_.road.vs, cfg_, sc.knots, sc.dt));
  } else {
    sc.ego.avoid.push_back(o.agent);
    if (is_target_follower) keepRearGap(v, o.spec);
  }
  sc.others.push_back(o);
  out_.agents.push_back({v.id, HypothesisKind::Cv, 0.0, 0.0, v.road.d, v.road.vs});
  out_.key += o.agent + (o.avoids_ego ? "+" : "-") + (follows ? "f;" : ";");  // the shape
}

void SceneBuilder::addKeepLane(const SceneCar& car, const planner::AgentSpec& base,
                               double lane_center, double p_keep, bool ego_yields, bool is_leader,
                               bool is_target_follower) {
  const bool may_yield = cfg_.hypotheses.yield_hypotheses && is_target_follower;
  const VehicleInfo& v = car.info;
  auto& sc = out_.scene;
  const auto speeds = keepLaneSpeeds(v, is_leader, cfg_);
  const double y = may_yield ? cfg_.hypotheses.yield_prior : 0.0;
  // The nearest car ahead in the ego's target lane: the ego keeps a time headway behind every
  // keep-lane replica of it (relaxed to the present gap when it is already closer).
  for (size_t k = 0; k < speeds.size(); ++k) {
    const double p_speed =
        p_keep * (cfg_.hypotheses.speed_hypotheses ? cfg_.hypotheses.speed_priors[k] : 1.0);
    if (may_yield) addYield(v, base, lane_center, speeds[k], p_speed * y);
    const double p = p_speed * (1.0 - y);
    planner::OtherAgentSpec o;
    o.agent = v.id + ":" + toString(speeds[k].first);
    o.car = v.id;
    o.p = p;
    o.politeness = weightFor(p, speeds[k].first);
    o.spec = base;
    o.spec.speed_target = speeds[k].second;
    o.spec.lane_center = lane_center;
    // Keep-lane: who is responsible for the gap between the ego and this car.
    // The leader in the ego's target lane gets the following constraint below instead of
    // circles (both would bound the same longitudinal gap: near-dependent active rows).
    const bool follows = is_leader && pc_.follow_headway_s > 0;
    if (pc_.responsibility == Responsibility::kTrafficRules && ego_yields) {
      o.avoids_ego = false;
      if (!follows) sc.ego.avoid.push_back(o.agent);
      if (!follows && is_target_follower) keepRearGap(v, o.spec);
    } else {
      o.avoids_ego = !follows;
    }
    if (follows) {
      sc.ego.follow.push_back(
          followLeader(o.agent, v, car.ds, ego_.road.vs, cfg_, sc.knots, sc.dt));
    }
    sc.others.push_back(o);
    out_.agents.push_back({v.id, speeds[k].first, p, *o.politeness, lane_center, speeds[k].second});
    out_.key += o.agent + (o.avoids_ego ? "+" : "-") + (follows ? "f;" : ";");  // the shape
  }
}

// A keep-lane replica that yields to the ego: it keeps a time headway behind the ego once the
// ego is in its lane. Its collision cover is stretched forward by that headway at its present
// speed (plus planner.follow_min_gap_m), and the collision constraint with the ego is its own:
// the ego beside it in the next lane is clear of the stretched cover, the ego moving in ahead of
// it within the headway makes it brake, and that braking costs the ego through the replica's
// weight. Its collision with the ego at the start is relaxed as any other's
// (planner.collision_recovery_s).
void SceneBuilder::addYield(const VehicleInfo& v, const planner::AgentSpec& base,
                            double lane_center, const std::pair<HypothesisKind, double>& keep,
                            double p) {
  auto& sc = out_.scene;
  const std::string keep_name = toString(keep.first);  // keep, keep@current, ...
  planner::OtherAgentSpec o;
  o.agent = v.id + ":yield" + keep_name.substr(4);
  o.car = v.id;
  o.p = p;
  o.politeness = weightFor(p, HypothesisKind::Yield);
  o.avoids_ego = true;
  o.spec = base;
  o.spec.speed_target = keep.second;
  o.spec.lane_center = lane_center;
  o.spec.circle_offsets = yieldCover(base, std::max(0.0, v.road.vs), pc_);
  sc.others.push_back(o);
  out_.agents.push_back({v.id, HypothesisKind::Yield, p, *o.politeness, lane_center, keep.second});
  out_.key += o.agent + "+y;";  // the shape
}

void SceneBuilder::addLaneChange(const VehicleInfo& v, const planner::AgentSpec& base,
                                 HypothesisKind kind, const RoadLane& target, double p) {
  planner::OtherAgentSpec o;
  o.agent = v.id + ":" + toString(kind);
  o.car = v.id;
  o.p = p;
  o.politeness = weightFor(p, kind);
  o.avoids_ego = true;  // a car changing lanes keeps clear of the ego (paper's ownership)
  o.spec = base;
  o.spec.speed_target = v.road.vs;
  o.spec.lane_center = target.dCenter;
  o.spec.terminal_lateral = target.dCenter;
  out_.scene.others.push_back(o);
  out_.agents.push_back({v.id, kind, p, *o.politeness, target.dCenter, v.road.vs});
  out_.key += o.agent + (o.avoids_ego ? "+;" : "-;");  // ownership changes the shape
}

}  // namespace

PlannerScene buildPlannerScene(const VehicleInfo& ego, const std::vector<SceneCar>& cars,
                               const RoadFrame& frame, const ScenarioConfig& cfg, double s_origin,
                               double ego_target_d,
                               const std::map<std::string, CarBelief>* beliefs) {
  SceneBuilder b(ego, frame, cfg, s_origin);
  b.addEgo(ego_target_d);
  const SceneCar* leader = b.leaderIn(cars, ego_target_d);
  const SceneCar* target_follower = b.targetFollowerIn(cars, ego_target_d);
  for (const SceneCar& car : cars) {
    const CarBelief* belief = nullptr;
    if (beliefs) {
      const auto it = beliefs->find(car.info.id);
      if (it != beliefs->end()) belief = &it->second;
    }
    b.addCar(car, leader, target_follower, belief);
  }
  return b.take();
}

BeliefClass beliefClass(HypothesisKind kind) {
  switch (kind) {
    case HypothesisKind::Left:
      return BeliefClass::Left;
    case HypothesisKind::Right:
      return BeliefClass::Right;
    default:
      return BeliefClass::Keep;
  }
}

std::vector<BeliefClass> beliefClasses(const RoadFrame& frame, const VehicleInfo& v,
                                       double horizon_s) {
  std::vector<BeliefClass> out{BeliefClass::Keep};
  const bool on_route =
      v.edgeId.empty() || v.edgeId.front() == ':' || frame.sectionIndex(v.edgeId) >= 0;
  if (!on_route) return out;
  for (const auto& [kind, lane] : laneChangeTargets(frame, v, horizon_s))
    out.push_back(beliefClass(kind));
  return out;
}

}  // namespace mhgame::sim
