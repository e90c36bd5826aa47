#pragma once
// The braking the ego's lane changes impose on the others, measured from outside the planner
// (MOBIL's view of politeness): at every change of the ego's lane number (a lane change, or the
// merge from an on-ramp), the car behind it in its new lane (the new follower) and the car
// behind it in the lane it left (the old follower) are followed for `window_s`: the hardest
// braking each shows (SUMO's acceleration, its minimum, as a deceleration >= 0) and the time it
// loses against keeping its speed at the change (the sum over steps of dt (1 - v / v0) while
// v < v0). Summed over an episode: the events, the largest deceleration of new and of old
// followers, the mean of the events' decelerations, the share of events above b_safe (MOBIL's
// safe braking, 4 m/s^2 by default: metrics.hard_brake_decel_mps2) and the total time loss.
// A follower also brakes for others (a car changing in ahead of it, its own lane change, a
// queue): its hardest braking while the ego is its leader (the nearest car ahead of it whose
// body overlaps its path sideways; MOBIL's imposed deceleration is the follower's with the ego
// as its leader) is kept apart (decel_led).
// Only cars on the route's lanes count (lane_of); a car that leaves ends its event early. Plain
// structs and no SUMO: unit-tested on made-up cars.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/scene.hpp"

namespace mhgame::sim {

/// One follower of one lane change.
struct ImposedEvent {
  double t0 = 0;  ///< the step at which the ego's lane number changed
  std::string car;
  bool new_follower = true;  ///< behind the ego in its new lane (else in the lane it left)
  double v0 = 0;             ///< the car's speed at t0
  double decel = 0;          ///< its hardest braking since t0 (m/s^2, >= 0)
  double decel_led = 0;      ///< the same, at the steps the ego is its leader
  double time_loss = 0;      ///< s lost against v0 since t0
  double t_last = 0;         ///< its last observation
};

struct ImposedSummary {
  int events = 0, new_events = 0, old_events = 0;
  double decel_new_max = 0, decel_old_max = 0;  ///< m/s^2; 0 without events of the kind
  double decel_led_new_max = 0;  ///< the new followers' hardest braking with the ego ahead
  double decel_mean = 0;         ///< mean over events (0 without)
  double hard_share = 0;         ///< events braking harder than b_safe
  double time_loss = 0;          ///< s, summed over events
};

class ImposedBrakingTracker {
 public:
  using LaneOf = std::function<std::optional<int>(const VehicleInfo& car)>;
  ImposedBrakingTracker(LaneOf lane_of, double window_s = 5.0, double b_safe = 4.0);

  /// After each step: the ego (road frame), its lane number and every other car.
  void observe(double t, const VehicleInfo& ego, int ego_lane, const std::vector<VehicleInfo>& all);
  const std::vector<ImposedEvent>& events() const { return events_; }
  ImposedSummary summary() const;

 private:
  // The nearest car behind the ego in lane `lane`, or null.
  const VehicleInfo* followerIn(int lane, const VehicleInfo& ego,
                                const std::vector<VehicleInfo>& all) const;
  LaneOf lane_of_;
  double window_, b_safe_;
  std::optional<int> last_lane_;
  double last_t_ = 0;
  std::vector<ImposedEvent> events_;
};

}  // namespace mhgame::sim
