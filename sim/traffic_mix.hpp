#pragma once
// Driver mixes for the background traffic (`sumo.traffic_mix`): each car SUMO inserts gets its
// lane-change and car-following behaviour drawn from the mix, on top of the route file's vehicle
// types (which keep its size, speeds and desired-speed spread). `standard` leaves the route
// file's types as they are.
//
// | mix           | lcCooperative, lcCooperativeSpeed | lcAssertive | lcSpeedGain | lcPushy* | tau
// (s)  | sigma    | followers            |
// |---------------|-----------------------------------|-------------|-------------|----------|----------|----------|----------------------|
// | cooperative   | 0.9-1                             | 0.5-1       | 0.2-0.8     | 0 | 1.2-1.8  |
// 0-0.2    | the route file's     | | uncooperative | 0-0.2                             | 2-4 | 2-4
// | 0.5-1    | 0.6-1.0  | 0.3-0.6  | the route file's     | | varied        | 0-1 | 0.5-3       |
// 0.2-3       | 0-0.5    | 0.6-1.8  | 0-0.5    | Krauss / IDM / EIDM  | (uniform draws; * SL2015
// only, i.e. with the sublane model). In `varied` a passenger car is given, with probability 1/3
// each, its own follower model, IDM or EIDM (vehicle types mhgame_idm / mhgame_eidm, written into
// the run folder as an additional file; a car keeps its speed factor). The draws come from the
// episode's traffic seed: the same seed, the same drivers.
#include <cstdint>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace mhgame::sim {

enum class TrafficMix { kStandard, kCooperative, kUncooperative, kVaried };

/// The mix's name as in the config: standard, cooperative, uncooperative, varied.
const char* toString(TrafficMix m);

/// One driver drawn from a mix.
struct DriverDraw {
  double lc_cooperative = 1, lc_cooperative_speed = 1, lc_assertive = 1, lc_speed_gain = 1;
  double lc_pushy = 0, tau = 1, sigma = 0.5;
  std::string follower;  ///< "" keeps the car's type; else the type to switch to
};

/// Draws one driver (a passenger car may switch follower model; others never do).
DriverDraw drawDriver(TrafficMix mix, bool passenger, std::mt19937_64& rng);

/// The additional file `varied` needs (the IDM and EIDM types), as XML text.
std::string followerTypesXml();

/// Applies a mix to the cars SUMO inserts (SUMO). Not thread-safe (libsumo).
class TrafficMixer {
 public:
  /// The cars of `exclude` (the ego, scripted vehicles) keep their drivers.
  TrafficMixer(TrafficMix mix, std::uint64_t seed, bool sublane, std::set<std::string> exclude);
  /// Gives every car of `ids` not seen before its driver. Returns how many it changed.
  int apply(const std::vector<std::string>& ids);
  TrafficMix mix() const { return mix_; }

 private:
  TrafficMix mix_;
  bool sublane_;
  std::mt19937_64 rng_;
  std::set<std::string> seen_;  ///< given a driver, or excluded
};

}  // namespace mhgame::sim
