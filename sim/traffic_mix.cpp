// Driver mixes: per-car lane-change and car-following parameters drawn at insertion.
#include "sim/traffic_mix.hpp"

#include <libsumo/libsumo.h>

#include <sstream>
#include <utility>

#include "sim/sumo_session.hpp"

namespace mhgame::sim {
namespace {

// A draw in [lo, hi]; a fixed value (lo == hi) takes none.
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo == hi ? lo : std::uniform_real_distribution<double>(lo, hi)(rng);
}

std::string text(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

}  // namespace

const char* toString(TrafficMix m) {
  switch (m) {
    case TrafficMix::kStandard:
      return "standard";
    case TrafficMix::kCooperative:
      return "cooperative";
    case TrafficMix::kUncooperative:
      return "uncooperative";
    case TrafficMix::kVaried:
      return "varied";
  }
  return "?";
}

DriverDraw drawDriver(TrafficMix mix, bool passenger, std::mt19937_64& rng) {
  // The table of sim/traffic_mix.hpp: {lo, hi} per parameter, drawn in this order.
  struct Ranges {
    double coop[2], assertive[2], speed_gain[2], pushy[2], tau[2], sigma[2];
    bool followers;
  };
  static constexpr Ranges kCooperative{{0.9, 1.0}, {0.5, 1.0}, {0.2, 0.8}, {0.0, 0.0},
                                       {1.2, 1.8}, {0.0, 0.2}, false};
  static constexpr Ranges kUncooperative{{0.0, 0.2}, {2.0, 4.0}, {2.0, 4.0}, {0.5, 1.0},
                                         {0.6, 1.0}, {0.3, 0.6}, false};
  static constexpr Ranges kVaried{{0.0, 1.0}, {0.5, 3.0}, {0.2, 3.0}, {0.0, 0.5},
                                  {0.6, 1.8}, {0.0, 0.5}, true};
  DriverDraw d;
  if (mix == TrafficMix::kStandard) return d;
  const Ranges& r = mix == TrafficMix::kCooperative     ? kCooperative
                    : mix == TrafficMix::kUncooperative ? kUncooperative
                                                        : kVaried;
  const auto draw = [&](const double(&range)[2]) { return uniform(rng, range[0], range[1]); };
  d.lc_cooperative = draw(r.coop);
  d.lc_cooperative_speed = draw(r.coop);
  d.lc_assertive = draw(r.assertive);
  d.lc_speed_gain = draw(r.speed_gain);
  d.lc_pushy = draw(r.pushy);
  d.tau = draw(r.tau);
  d.sigma = draw(r.sigma);
  if (r.followers) {
    const double f = uniform(rng, 0.0, 1.0);  // drawn for every car: the stream stays aligned
    if (passenger) d.follower = f < 1.0 / 3.0 ? "" : f < 2.0 / 3.0 ? "mhgame_idm" : "mhgame_eidm";
  }
  return d;
}

std::string followerTypesXml() {
  // The size and limits of highway3's car_normal; speedFactor 1 (a car keeps its own).
  const char* common =
      R"(vClass="passenger" length="4.5" width="1.8" minGap="2.5" accel="2.6" decel="4.5" )"
      R"(emergencyDecel="9" maxSpeed="33.33" tau="1.0")";
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- written by mhgame for sumo.traffic_mix varied (sim/traffic_mix.hpp) -->\n"
    << "<additional>\n"
    << "    <vType id=\"mhgame_idm\" carFollowModel=\"IDM\" " << common << "/>\n"
    << "    <vType id=\"mhgame_eidm\" carFollowModel=\"EIDM\" " << common << "/>\n"
    << "</additional>\n";
  return x.str();
}

TrafficMixer::TrafficMixer(TrafficMix mix, std::uint64_t seed, bool sublane,
                           std::set<std::string> exclude)
    : mix_(mix),
      sublane_(sublane),
      rng_(seed * 0x9E3779B97F4A7C15ULL + 0x6d6978ULL),
      seen_(std::move(exclude)) {}

int TrafficMixer::apply(const std::vector<std::string>& ids) {
  if (mix_ == TrafficMix::kStandard) return 0;
  int changed = 0;
  for (const std::string& id : ids) {
    if (!seen_.insert(id).second) continue;
    sumoCall("traffic mix for vehicle '" + id + "'", [&] {
      const bool passenger = libsumo::Vehicle::getVehicleClass(id) == "passenger";
      const DriverDraw d = drawDriver(mix_, passenger, rng_);
      if (!d.follower.empty()) {
        const double speed_factor = libsumo::Vehicle::getSpeedFactor(id);
        libsumo::Vehicle::setType(id, d.follower);
        libsumo::Vehicle::setSpeedFactor(id, speed_factor);
      }
      const auto lc = [&](const char* key, double v) {
        libsumo::Vehicle::setParameter(id, std::string("laneChangeModel.") + key, text(v));
      };
      lc("lcCooperative", d.lc_cooperative);
      lc("lcCooperativeSpeed", d.lc_cooperative_speed);
      lc("lcAssertive", d.lc_assertive);
      lc("lcSpeedGain", d.lc_speed_gain);
      if (sublane_) lc("lcPushy", d.lc_pushy);
      libsumo::Vehicle::setTau(id, d.tau);
      libsumo::Vehicle::setImperfection(id, d.sigma);
    });
    ++changed;
  }
  return changed;
}

}  // namespace mhgame::sim
