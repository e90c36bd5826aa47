// Driver mixes (sim/traffic_mix.hpp): the draws stay in the documented ranges, and in SUMO each
// inserted car carries its draw (read back through libsumo), keeping its speed factor.
#include "sim/traffic_mix.hpp"

#include <gtest/gtest.h>
#include <libsumo/libsumo.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "sim/sumo_session.hpp"

namespace mhgame::sim {
namespace {

struct Range {
  double lo, hi;
};
struct Table {
  Range coop, assertive, speed_gain, pushy, tau, sigma;
};
// The table of sim/traffic_mix.hpp.
const std::map<TrafficMix, Table> kTable = {
    {TrafficMix::kCooperative, {{0.9, 1}, {0.5, 1}, {0.2, 0.8}, {0, 0}, {1.2, 1.8}, {0, 0.2}}},
    {TrafficMix::kUncooperative, {{0, 0.2}, {2, 4}, {2, 4}, {0.5, 1}, {0.6, 1.0}, {0.3, 0.6}}},
    {TrafficMix::kVaried, {{0, 1}, {0.5, 3}, {0.2, 3}, {0, 0.5}, {0.6, 1.8}, {0, 0.5}}}};

bool in(double v, Range r) {
  return v >= r.lo && v <= r.hi;
}

TEST(TrafficMix, DrawsStayInTheTableAndRepeatWithTheSeed) {
  for (const auto& [mix, t] : kTable) {
    std::mt19937_64 rng(7), again(7), trucks(8);
    int idm = 0, eidm = 0;
    const int n = 3000;
    for (int i = 0; i < n; ++i) {
      const DriverDraw d = drawDriver(mix, true, rng);
      EXPECT_TRUE(in(d.lc_cooperative, t.coop) && in(d.lc_cooperative_speed, t.coop))
          << toString(mix);
      EXPECT_TRUE(in(d.lc_assertive, t.assertive) && in(d.lc_speed_gain, t.speed_gain))
          << toString(mix);
      EXPECT_TRUE(in(d.lc_pushy, t.pushy) && in(d.tau, t.tau) && in(d.sigma, t.sigma))
          << toString(mix);
      idm += d.follower == "mhgame_idm";
      eidm += d.follower == "mhgame_eidm";
      const DriverDraw e = drawDriver(mix, true, again);
      EXPECT_EQ(e.lc_assertive, d.lc_assertive);
      EXPECT_EQ(e.follower, d.follower);
      // A truck never changes its follower model.
      EXPECT_EQ(drawDriver(mix, false, trucks).follower, "");
    }
    if (mix == TrafficMix::kVaried) {
      // Each a third of the cars: binomial sd sqrt(n p (1 - p)) = 26, so within 5 sd.
      EXPECT_NEAR(idm, n / 3, 130);
      EXPECT_NEAR(eidm, n / 3, 130);
    } else {
      EXPECT_EQ(idm + eidm, 0);
    }
  }
}

double lcParam(const std::string& id, const char* key) {
  return std::stod(libsumo::Vehicle::getParameter(id, std::string("laneChangeModel.") + key));
}

TEST(TrafficMix, EachCarSumoInsertsCarriesItsDriver) {
  const std::string dir = ::testing::TempDir() + "traffic-mix";
  std::filesystem::create_directories(dir);
  const std::string types = dir + "/types.add.xml";
  std::ofstream(types) << followerTypesXml();
  for (const TrafficMix mix :
       {TrafficMix::kStandard, TrafficMix::kUncooperative, TrafficMix::kVaried}) {
    SumoOptions o;
    o.netFile = std::string(MHGAME_SOURCE_DIR) + "/networks/highway3/highway3.net.xml";
    o.routeFiles = {std::string(MHGAME_SOURCE_DIR) + "/networks/highway3/highway3.rou.xml"};
    o.additionalFiles = {types};
    o.seed = 3;
    o.lateralResolution = 0.8;
    SumoSession sim(o);
    // prefill.0 (inserted at the first step) is excluded: it keeps its route-file type's driver.
    TrafficMixer mixer(mix, 3, true, {"prefill.0"});
    std::map<std::string, double> speed_factor;  // at first sight, before the mix
    int checked = 0, switched = 0;
    for (int k = 0; k < 100; ++k) {
      sim.step();
      const auto ids = sim.vehicleIds();
      for (const auto& id : ids)
        if (!speed_factor.count(id)) speed_factor[id] = libsumo::Vehicle::getSpeedFactor(id);
      mixer.apply(ids);
      for (const auto& id : ids) {
        EXPECT_DOUBLE_EQ(libsumo::Vehicle::getSpeedFactor(id), speed_factor[id]) << id;
        const std::string type = libsumo::Vehicle::getTypeID(id);
        if (id == "prefill.0") {
          // Every route-file type cooperates at 0.3 or more, the uncooperative mix at most 0.2.
          if (mix == TrafficMix::kUncooperative) {
            EXPECT_GE(lcParam(id, "lcCooperative"), 0.3);
          }
          continue;
        }
        if (mix == TrafficMix::kStandard) {
          // The route file's: car_normal 1.0, car_aggressive 0.3.
          if (type == "car_normal") {
            EXPECT_DOUBLE_EQ(lcParam(id, "lcCooperative"), 1.0);
          }
          if (type == "car_aggressive") {
            EXPECT_DOUBLE_EQ(lcParam(id, "lcCooperative"), 0.3);
          }
          continue;
        }
        const Table& t = kTable.at(mix);
        EXPECT_TRUE(in(lcParam(id, "lcCooperative"), t.coop)) << id;
        EXPECT_TRUE(in(lcParam(id, "lcCooperativeSpeed"), t.coop)) << id;
        EXPECT_TRUE(in(lcParam(id, "lcAssertive"), t.assertive)) << id;
        EXPECT_TRUE(in(lcParam(id, "lcSpeedGain"), t.speed_gain)) << id;
        EXPECT_TRUE(in(lcParam(id, "lcPushy"), t.pushy)) << id;
        EXPECT_TRUE(in(libsumo::Vehicle::getTau(id), t.tau)) << id;
        ++checked;
        if (k == 99 && type.rfind("mhgame_", 0) == 0) ++switched;
      }
    }
    if (mix != TrafficMix::kStandard) {
      EXPECT_GT(checked, 1000) << toString(mix);
    }
    if (mix == TrafficMix::kVaried) {
      EXPECT_GT(switched, 10);
    }
    if (mix == TrafficMix::kUncooperative) {
      EXPECT_EQ(switched, 0);
    }
  }
}

}  // namespace
}  // namespace mhgame::sim
