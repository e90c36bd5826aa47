// Driver mixes: per-car lane-change and car-following parameters drawn at insertion.
#include "sim/traffic_mix.hpp"

#include <libsumo/libsumo.h>

#include <sstream>

#include "sim/sumo_session.hpp"

namespace mhgame::sim {
namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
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
  DriverDraw d;
  switch (mix) {
    case TrafficMix::kStandard:
      break;
    case TrafficMix::kCooperative:
      d.lc_cooperative = uniform(rng, 0.9, 1.0);
      d.lc_cooperative_speed = uniform(rng, 0.9, 1.0);
      d.lc_assertive = uniform(rng, 0.5, 1.0);
      d.lc_speed_gain = uniform(rng, 0.2, 0.8);
      d.lc_pushy = 0.0;
      d.tau = uniform(rng, 1.2, 1.8);
      d.sigma = uniform(rng, 0.0, 0.2);
      break;
    case TrafficMix::kUncooperative:
      d.lc_cooperative = uniform(rng, 0.0, 0.2);
      d.lc_cooperative_speed = uniform(rng, 0.0, 0.2);
      d.lc_assertive = uniform(rng, 2.0, 4.0);
      d.lc_speed_gain = uniform(rng, 2.0, 4.0);
      d.lc_pushy = uniform(rng, 0.5, 1.0);
      d.tau = uniform(rng, 0.6, 1.0);
      d.sigma = uniform(rng, 0.3, 0.6);
      break;
    case TrafficMix::kVaried: {
      d.lc_cooperative = uniform(rng, 0.0, 1.0);
      d.lc_cooperative_speed = uniform(rng, 0.0, 1.0);
      d.lc_assertive = uniform(rng, 0.5, 3.0);
      d.lc_speed_gain = uniform(rng, 0.2, 3.0);
      d.lc_pushy = uniform(rng, 0.0, 0.5);
      d.tau = uniform(rng, 0.6, 1.8);
      d.sigma = uniform(rng, 0.0, 0.5);
      const double f = uniform(rng, 0.0, 1.0);  // drawn for every car: the stream stays aligned
      if (passenger) d.follower = f < 1.0 / 3.0 ? "" : f < 2.0 / 3.0 ? "mhgame_idm" : "mhgame_eidm";
      break;
    }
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

TrafficMixer::TrafficMixer(TrafficMix mix, std::uint64_t seed, bool sublane)
    : mix_(mix), sublane_(sublane), rng_(seed * 0x9E3779B97F4A7C15ULL + 0x6d6978ULL) {}

int TrafficMixer::apply(const std::vector<std::string>& ids, const std::set<std::string>& exclude) {
  if (mix_ == TrafficMix::kStandard) return 0;
  int changed = 0;
  for (const std::string& id : ids) {
    if (exclude.count(id) || !seen_.insert(id).second) continue;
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
