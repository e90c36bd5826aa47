// Scene selection on plain structs (no SUMO).
#include "sim/scene.hpp"

#include <algorithm>
#include <cmath>

#include "sim/collision.hpp"

namespace mhgame::sim {

int relativeLane(double d, double laneCenterD, double laneWidth) {
  return static_cast<int>(std::lround((d - laneCenterD) / laneWidth));
}

std::vector<SceneCar> selectCars(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                                 double egoLaneCenterD, double egoLaneWidth,
                                 const SceneSelection& cfg) {
  std::vector<SceneCar> cand;
  for (const VehicleInfo& v : others) {
    if (v.id == ego.id) continue;
    const double ds = v.road.s - ego.road.s;
    if (ds > cfg.rangeAhead || ds < -cfg.rangeBehind) continue;
    const int rel = relativeLane(v.road.d, egoLaneCenterD, egoLaneWidth);
    if (std::abs(rel) > cfg.maxLaneOffset) continue;
    cand.push_back({v, rel, ds, std::abs(ds) - 0.5 * (v.length + ego.length)});
  }
  std::sort(cand.begin(), cand.end(), [](const SceneCar& a, const SceneCar& b) {
    const double da = std::abs(a.ds);
    const double db = std::abs(b.ds);
    if (da != db) return da < db;
    return a.info.id < b.info.id;
  });
  if (cfg.maxCars >= 0 && cand.size() > static_cast<std::size_t>(cfg.maxCars)) {
    // Kept however many cars are nearer: first the car ahead in the ego's lane (without it the
    // plan can drive at full speed toward a car stopped ahead: onramp seed 9, one stopped at the
    // end of the acceleration lane 50 m ahead, three cars nearer in the highway's lanes; braking
    // came too late), then, in a lane change, the car behind in the target lane: the one the
    // ego moves in front of, whose yield hypotheses carry the politeness weights. The nearest of
    // the others fill the rest.
    const auto k = static_cast<std::size_t>(cfg.maxCars);
    std::vector<char> keep(cand.size(), 0);
    size_t kept = 0;
    auto protect = [&](auto pred) {
      for (size_t i = 0; i < cand.size() && kept < k; ++i)
        if (pred(cand[i])) {  // cand is nearest first: the first match is the nearest
          if (!keep[i]) ++kept;
          keep[i] = 1;
          return;
        }
    };
    protect([](const SceneCar& c) { return c.relativeLane == 0 && c.ds > 0; });
    if (cfg.targetLane != 0)
      protect([&](const SceneCar& c) { return c.relativeLane == cfg.targetLane && c.ds < 0; });
    for (size_t i = 0; i < cand.size() && kept < k; ++i)
      if (!keep[i]) {
        keep[i] = 1;
        ++kept;
      }
    std::vector<SceneCar> sel;
    for (size_t i = 0; i < cand.size(); ++i)
      if (keep[i]) sel.push_back(cand[i]);
    cand = std::move(sel);
  }
  return cand;
}

int roadLaneNumber(double d, double laneWidth) {
  return static_cast<int>(std::lround(d / laneWidth));
}

namespace {

// The nearest vehicles ahead of and behind the ego (by its centre along s) among those `in`.
template <class In>
LaneGaps nearestAheadAndBehind(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                               In&& in) {
  LaneGaps g;
  for (const VehicleInfo& v : others) {
    if (v.id == ego.id || !in(v)) continue;
    const double ds = v.road.s - ego.road.s;
    const double gap = std::abs(ds) - 0.5 * (v.length + ego.length);
    if (ds >= 0.0 && gap < g.gapAhead) {
      g.gapAhead = gap;
      g.leaderId = v.id;
      g.leaderSpeed = v.road.vs;
    } else if (ds < 0.0 && gap < g.gapBehind) {
      g.gapBehind = gap;
      g.followerId = v.id;
      g.followerSpeed = v.road.vs;
      g.followerAccel = v.acceleration;
    }
  }
  return g;
}

}  // namespace

LaneGaps laneGaps(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                  double egoLaneCenterD, double egoLaneWidth) {
  return nearestAheadAndBehind(ego, others, [&](const VehicleInfo& v) {
    return relativeLane(v.road.d, egoLaneCenterD, egoLaneWidth) == 0;
  });
}

LaneGaps corridorGaps(const VehicleInfo& ego, const std::vector<VehicleInfo>& others,
                      double laneCenterD, double laneWidth, double horizon_s) {
  const double lo = laneCenterD - 0.5 * laneWidth, hi = laneCenterD + 0.5 * laneWidth;
  return nearestAheadAndBehind(ego, others, [&](const VehicleInfo& v) {
    // The lateral interval the body sweeps over the horizon at constant lateral speed.
    const double d_end = v.road.d + v.road.vd * std::max(0.0, horizon_s);
    const double body_lo = std::min(v.road.d, d_end) - 0.5 * v.width;
    const double body_hi = std::max(v.road.d, d_end) + 0.5 * v.width;
    return body_hi > lo && body_lo < hi;
  });
}

std::vector<std::string> overlappingVehicles(const VehicleInfo& ego,
                                             const std::vector<VehicleInfo>& others) {
  std::vector<std::string> out;
  const OrientedBox e{{ego.world.x, ego.world.y, ego.world.heading}, ego.length, ego.width};
  const double reach = 0.5 * std::hypot(ego.length, ego.width);
  for (const VehicleInfo& v : others) {
    if (v.id == ego.id) continue;
    const double r = reach + 0.5 * std::hypot(v.length, v.width);
    if (std::hypot(v.world.x - ego.world.x, v.world.y - ego.world.y) > r) continue;
    if (overlaps(e, {{v.world.x, v.world.y, v.world.heading}, v.length, v.width}))
      out.push_back(v.id);
  }
  return out;
}

}  // namespace mhgame::sim
