// The braking the ego's lane changes impose on the others (sim/imposed_braking.hpp).
#include "sim/imposed_braking.hpp"

#include <algorithm>

#include "sim/geometry.hpp"

namespace mhgame::sim {

namespace {
// Is the ego car c's leader: ahead of it, its body overlapping c's path sideways, and no other
// car doing so between them?
bool egoLeads(const VehicleInfo& c, const VehicleInfo& ego, const std::vector<VehicleInfo>& all) {
  const auto in_path = [&](const VehicleInfo& v) {
    return overlapSideways(c.road.d, c.width, v.road.d, v.width);
  };
  if (ego.road.s <= c.road.s || !in_path(ego)) return false;
  return std::none_of(all.begin(), all.end(), [&](const VehicleInfo& v) {
    return v.id != c.id && v.id != ego.id && v.road.s > c.road.s && v.road.s < ego.road.s &&
           in_path(v);
  });
}
}  // namespace

ImposedBrakingTracker::ImposedBrakingTracker(LaneOf lane_of, double window_s, double b_safe)
    : lane_of_(std::move(lane_of)), window_(window_s), b_safe_(b_safe) {}

const VehicleInfo* ImposedBrakingTracker::followerIn(int lane, const VehicleInfo& ego,
                                                     const std::vector<VehicleInfo>& all) const {
  const VehicleInfo* best = nullptr;
  for (const VehicleInfo& v : all) {
    if (v.road.s >= ego.road.s || lane_of_(v) != lane) continue;
    if (!best || v.road.s > best->road.s) best = &v;
  }
  return best;
}

void ImposedBrakingTracker::observe(double t, const VehicleInfo& ego, int ego_lane,
                                    const std::vector<VehicleInfo>& all) {
  const double dt = t - last_t_;
  // The open events: this step's braking and time loss of their cars.
  for (ImposedEvent& e : events_) {
    // Ended: its car missing at the last step, or the window over.
    if (e.t_last < last_t_ - 1e-9 || t > e.t0 + window_ + 1e-9) continue;
    const auto it =
        std::find_if(all.begin(), all.end(), [&](const auto& v) { return v.id == e.car; });
    if (it == all.end()) continue;  // left: its event ends at t_last
    if (t > e.t0) {
      e.decel = std::max(e.decel, -it->acceleration);
      if (egoLeads(*it, ego, all)) e.decel_led = std::max(e.decel_led, -it->acceleration);
      if (e.v0 > 0) e.time_loss += dt * std::max(0.0, 1.0 - it->world.speed / e.v0);
    }
    e.t_last = t;
  }
  if (last_lane_ && ego_lane != *last_lane_) {
    const int from = *last_lane_;
    for (const auto& [lane, is_new] : {std::pair{ego_lane, true}, std::pair{from, false}}) {
      if (const VehicleInfo* f = followerIn(lane, ego, all)) {
        ImposedEvent e;
        e.t0 = t;
        e.car = f->id;
        e.new_follower = is_new;
        e.v0 = f->world.speed;
        e.t_last = t;
        events_.push_back(e);
      }
    }
  }
  last_lane_ = ego_lane;
  last_t_ = t;
}

ImposedSummary ImposedBrakingTracker::summary() const {
  ImposedSummary s;
  int hard = 0;
  for (const ImposedEvent& e : events_) {
    ++s.events;
    (e.new_follower ? s.new_events : s.old_events) += 1;
    double& worst = e.new_follower ? s.decel_new_max : s.decel_old_max;
    worst = std::max(worst, e.decel);
    if (e.new_follower) s.decel_led_new_max = std::max(s.decel_led_new_max, e.decel_led);
    s.decel_mean += e.decel;
    s.time_loss += e.time_loss;
    hard += e.decel > b_safe_ ? 1 : 0;
  }
  if (s.events > 0) {
    s.decel_mean /= s.events;
    s.hard_share = static_cast<double>(hard) / s.events;
  }
  return s;
}

}  // namespace mhgame::sim
