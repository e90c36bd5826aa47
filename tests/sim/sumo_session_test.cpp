// Real SUMO, headless, through libsumo. Each test starts and closes its own simulation; never two
// at once (libsumo holds one simulation per process).
#include "sim/sumo_session.hpp"

#include <gtest/gtest.h>
#include <libsumo/libsumo.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "sim/collision.hpp"
#include "sim/road_frame_sumo.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {
namespace {

std::string net(const std::string& name) {
  return std::string(MHGAME_SOURCE_DIR) + "/networks/" + name + "/" + name + ".net.xml";
}
std::string rou(const std::string& name) {
  return std::string(MHGAME_SOURCE_DIR) + "/networks/" + name + "/" + name + ".rou.xml";
}
SumoOptions options(const std::string& name, int seed) {
  SumoOptions o;
  o.netFile = net(name);
  o.routeFiles = {rou(name)};
  o.seed = seed;
  return o;
}

OrientedBox boxOf(const VehicleInfo& v) {
  return {{v.world.x, v.world.y, v.world.heading}, v.length, v.width};
}

TEST(SumoSession, CommandLineHasTheSafetyOptions) {
  SumoOptions o = options("highway3", 5);
  o.fcdOutput = "/tmp/fcd.xml";
  const std::vector<std::string> c = sumoCommandLine(o);
  auto value = [&](const std::string& key) {
    const auto it = std::find(c.begin(), c.end(), key);
    return it == c.end() || it + 1 == c.end() ? std::string("<missing>") : *(it + 1);
  };
  EXPECT_EQ(value("--collision.action"), "warn");
  EXPECT_EQ(value("--collision.mingap-factor"), "0");
  EXPECT_EQ(value("--seed"), "5");
  EXPECT_EQ(value("--step-length"), "0.10000000000000001");
  EXPECT_EQ(value("--time-to-teleport"), "-1");
  EXPECT_EQ(value("--fcd-output"), "/tmp/fcd.xml");
  EXPECT_EQ(std::count(c.begin(), c.end(), "--random"), 0);
}

TEST(CollisionDeduplicator, ReportsEachContactOnce) {
  CollisionDeduplicator d;
  const SumoCollision ab{"a", "b", "collision", "hw_1", 1.0};
  const SumoCollision ba{"b", "a", "collision", "hw_1", 1.1};
  const SumoCollision cd{"c", "d", "side", "hw_0", 1.1};
  EXPECT_EQ(d.update({ab, ab}).size(), 1u);  // a repeat within a step
  EXPECT_TRUE(d.update({ba}).empty());       // same pair, other order, next step
  const auto fresh = d.update({ba, cd});
  ASSERT_EQ(fresh.size(), 1u);
  EXPECT_EQ(fresh[0].collider, "c");
  EXPECT_TRUE(d.update({}).empty());     // both separate
  EXPECT_EQ(d.update({ab}).size(), 1u);  // and a, b collide again: counted again
  EXPECT_EQ(d.distinctCount(), 3u);
}

TEST(Networks, CommittedNetworksMatchTheirSources) {
  const std::string cmd = std::string(MHGAME_SOURCE_DIR) + "/networks/generate --check >/dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST(SumoSession, HighwayStartsStepsAndReadsVehicles) {
  SumoSession sim(options("highway3", 1));
  EXPECT_TRUE(SumoSession::active());
  const RoadFrame frame = roadFrameFromSumo(routeEdges("ego_route"));
  EXPECT_NEAR(frame.reference().length(), 3000.0, 1e-6);
  sim.stepUntil(5.0);
  EXPECT_NEAR(sim.time(), 5.0, 1e-9);
  const std::vector<std::string> ids = sim.vehicleIds();
  EXPECT_GT(ids.size(), 40u);
  int onLaneCentre = 0;
  for (const std::string& id : ids) {
    const VehicleInfo v = readVehicle(id, frame);
    EXPECT_GE(v.road.s, -1.0) << id;
    EXPECT_LE(v.road.s, 3001.0) << id;
    EXPECT_GE(v.world.speed, 0.0);
    EXPECT_LE(v.world.speed, 33.34);
    EXPECT_GT(v.length, 3.0);
    EXPECT_GT(v.speedFactor, 0.6);
    EXPECT_LE(v.desiredSpeed, 33.34);
    // Road frame: lane 0 of the last edge is d = 0; lanes are 3.5 m apart.
    const RoadLane& lane = frame.sections()[0].lanes.at(static_cast<std::size_t>(v.laneIndex));
    if (std::abs(v.road.d - lane.dCenter) < 0.05) ++onLaneCentre;
    EXPECT_NEAR(v.road.d, 3.5 * v.laneIndex, 1.8) << id;
  }
  EXPECT_GE(onLaneCentre, static_cast<int>(ids.size()) - 3);
  sim.close();
  EXPECT_FALSE(SumoSession::active());
}

TEST(SumoSession, StepTimeWithAboutFiftyCars) {
  SumoSession sim(options("highway3", 2));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(10.0);
  const int steps = 300;
  std::size_t cars = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < steps; ++k) {
    sim.step();
    cars += sim.vehicleIds().size();
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<VehicleInfo> all;
  for (const std::string& id : sim.vehicleIds()) all.push_back(readVehicle(id, frame));
  const auto t2 = std::chrono::steady_clock::now();
  const double stepMs = std::chrono::duration<double, std::milli>(t1 - t0).count() / steps;
  const double readMs = std::chrono::duration<double, std::milli>(t2 - t1).count();
  std::printf(
      "[ measure  ] highway3: %.1f cars on average, %.3f ms per SUMO step, %.3f ms to read and "
      "convert %zu vehicles\n",
      static_cast<double>(cars) / steps, stepMs, readMs, all.size());
  EXPECT_GT(static_cast<double>(cars) / steps, 40.0);
  EXPECT_LT(stepMs, 20.0);  // generous bound for a loaded 2-core machine
}

TEST(SumoSession, CommandedEgoLoopAndItsCost) {
  // The co-simulator's per-step work without the planner: command the ego with moveTo, step,
  // extract the scene, gaps and our overlap check, for a 60 s episode at 0.1 s.
  SumoSession sim(options("highway3", 6));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(60.0);  // warm-up: the flow from the entry has filled the road behind the prefill
  sim.addVehicle("ego", "ego_route", "ego", "1", "base", "max");
  sim.waitForInsertion("ego", 30.0);
  sim.takeControl("ego");
  const double length = libsumo::Vehicle::getLength("ego");
  const VehicleInfo start = readVehicle("ego", frame);
  const double v = 24.0;
  const double laneD = 3.5;  // lane 1 (middle)
  double maxDErr = 0.0, maxSpeedErr = 0.0;
  std::size_t carsSeen = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const int steps = 600;
  for (int k = 1; k <= steps; ++k) {
    const double s = start.road.s + v * sim.stepLength() * k;
    const WorldState w = frame.toWorld({s, laneD, v, 0.0});
    sim.moveTo("ego", {w.x, w.y, w.heading}, length, v);
    sim.step();
    const Scene sc = extractScene("ego", frame, SceneSelection{});
    carsSeen += sc.cars.size();
    maxDErr = std::max(maxDErr, std::abs(sc.ego.road.d - laneD));
    if (k > 1) maxSpeedErr = std::max(maxSpeedErr, std::abs(sc.ego.world.speed - v));
    ASSERT_NEAR(sc.ego.road.s, s, 0.01) << "step " << k;
  }
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "[ measure  ] 60 s commanded-ego episode (step + scene + reads, no planner): %.3f s "
      "wall, %.0fx real time, %.1f scene cars on average\n",
      sec, 60.0 / sec, static_cast<double>(carsSeen) / steps);
  EXPECT_LT(maxDErr, 0.01);
  EXPECT_LT(maxSpeedErr, 0.01);  // getSpeed after moveToXY is the displacement per step
  EXPECT_LT(sec, 6.0);           // at least 10x real time without the planner
}

TEST(SumoSession, ForcedSideOverlapIsDetectedByOurCheck) {
  SumoSession sim(options("highway3", 3));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(3.0);
  // A victim on the middle lane well inside the road, and the nearest car behind it in another
  // lane as the car to be moved (so that moveToXY moves it only a few metres).
  std::string victim, mover;
  std::vector<VehicleInfo> all;
  for (const std::string& id : sim.vehicleIds()) all.push_back(readVehicle(id, frame));
  for (const VehicleInfo& v : all) {
    if (v.laneIndex == 1 && v.road.s > 500 && v.road.s < 2000) {
      victim = v.id;
      break;
    }
  }
  ASSERT_FALSE(victim.empty());
  const double sVictim = readVehicle(victim, frame).road.s;
  double best = 1e9;
  for (const VehicleInfo& v : all) {
    if (v.laneIndex != 1 && v.road.s < sVictim && sVictim - v.road.s < best) {
      best = sVictim - v.road.s;
      mover = v.id;
    }
  }
  ASSERT_FALSE(victim.empty());
  ASSERT_FALSE(mover.empty());
  libsumo::Vehicle::setSpeedMode(mover, 0);
  libsumo::Vehicle::setLaneChangeMode(mover, 0);
  const double dt = sim.stepLength();
  auto placeBeside = [&](double lateral) {
    // Predict the victim's pose after the step and place the mover beside it, shifted `lateral`
    // metres to the left (its centre), same heading.
    const VehicleInfo v = readVehicle(victim, frame);
    const double sNext = v.road.s + v.road.vs * dt;
    const WorldState w = frame.toWorld({sNext, v.road.d + lateral, v.road.vs, 0.0});
    const double moverLength = libsumo::Vehicle::getLength(mover);
    const SumoPose sp = toSumoPose({w.x, w.y, w.heading}, moverLength);
    libsumo::Vehicle::moveToXY(mover, "", -1, sp.x, sp.y, sp.angleDeg, 2);
    libsumo::Vehicle::setSpeed(mover, v.world.speed);
    sim.step();
    const VehicleInfo m = readVehicle(mover, frame);
    // moveToXY followed the commanded front-bumper pose exactly.
    EXPECT_NEAR(m.world.x, w.x, 0.01);
    EXPECT_NEAR(m.world.y, w.y, 0.01);
    EXPECT_NEAR(wrapAngle(m.world.heading - w.heading), 0.0, 1e-3);
    return std::pair{readVehicle(victim, frame), m};
  };
  // Control first: 2.3 m to the side (0.5 m gap between 1.8 m wide cars): no overlap.
  auto [v0, m0] = placeBeside(2.3);
  EXPECT_FALSE(overlaps(boxOf(v0), boxOf(m0)));
  EXPECT_GT(distance(boxOf(v0), boxOf(m0)), 0.2);
  // Now 1.0 m to the side: the boxes overlap by about 0.8 m laterally.
  auto [v1, m1] = placeBeside(1.0);
  EXPECT_TRUE(overlaps(boxOf(v1), boxOf(m1)));
  // The same through the scene-level check over every vehicle.
  std::vector<VehicleInfo> everyone;
  for (const std::string& id : sim.vehicleIds()) everyone.push_back(readVehicle(id, frame));
  const std::vector<std::string> hit = overlappingVehicles(m1, everyone);
  EXPECT_NE(std::find(hit.begin(), hit.end(), victim), hit.end());
  // SUMO's own list is reported but may miss such a side-swipe (without the sublane model it
  // checks a vehicle against its leader in the same lane only, and a moveToXY ego is in the
  // other car's lane only once its centre crosses the line); dedup works.
  CollisionDeduplicator dedup;
  const auto fresh = dedup.update(sim.collisionsLastStep());
  const auto again = dedup.update(sim.collisionsLastStep());
  EXPECT_TRUE(again.empty());
  std::printf("[ measure  ] SUMO reported %zu collision(s) for the forced side overlap\n",
              fresh.size());
}

std::map<std::string, std::pair<double, double>> positionsAfter(int seed, double t) {
  SumoSession sim(options("highway3", seed));
  sim.stepUntil(t);
  std::map<std::string, std::pair<double, double>> out;
  for (const std::string& id : sim.vehicleIds()) {
    const libsumo::TraCIPosition p = libsumo::Vehicle::getPosition(id);
    out[id] = {p.x, p.y};
  }
  return out;
}

TEST(SumoSession, SameSeedIsIdenticalDifferentSeedDiffers) {
  const auto a = positionsAfter(7, 20.0);
  const auto b = positionsAfter(7, 20.0);
  const auto c = positionsAfter(8, 20.0);
  ASSERT_GT(a.size(), 40u);
  EXPECT_EQ(a, b);  // bit-identical
  EXPECT_NE(a, c);
}

TEST(SumoSession, MissingFilesGiveClearInputErrors) {
  SumoOptions o = options("highway3", 1);
  o.netFile = "/nonexistent/dir/nowhere.net.xml";
  try {
    SumoSession sim(o);
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_EQ(e.kind(), SimError::Kind::kInput);
    EXPECT_EQ(e.exitCode(), 2);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/nowhere.net.xml"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(SumoSession::active());
  o = options("highway3", 1);
  o.routeFiles.push_back("missing.rou.xml");
  try {
    SumoSession sim(o);
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_NE(std::string(e.what()).find("route file 'missing.rou.xml'"), std::string::npos)
        << e.what();
  }
  o = options("highway3", 1);
  o.fcdOutput = "/nonexistent/dir/fcd.xml";
  EXPECT_THROW(SumoSession{o}, SimError);
}

TEST(SumoSession, APathWithACommaIsAnInputErrorNamingIt) {
  // SUMO would read "a,b.net.xml" as the two files "a" and "b.net.xml".
  const std::string dir = ::testing::TempDir() + "/mhgame,comma";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(net("highway3"), dir + "/net.xml",
                             std::filesystem::copy_options::overwrite_existing);
  SumoOptions o = options("highway3", 1);
  o.netFile = dir + "/net.xml";
  try {
    SumoSession sim(o);
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_EQ(e.exitCode(), 2);
    EXPECT_NE(std::string(e.what()).find("network file '" + dir + "/net.xml' has a comma"),
              std::string::npos)
        << e.what();
  }
  o = options("highway3", 1);
  o.fcdOutput = dir + "/fcd.xml";
  EXPECT_THROW(SumoSession{o}, SimError);
  EXPECT_FALSE(SumoSession::active());
  std::filesystem::remove_all(dir);
}

TEST(SumoSession, InvalidNetworkFileGivesAnErrorNotACrash) {
  const std::string bad = ::testing::TempDir() + "mhgame_bad.net.xml";
  std::ofstream(bad) << "<net><edge id=\"x\" from=\"a\" to=\"b\"><lane id=\"x_0\"";
  SumoOptions o;
  o.netFile = bad;
  try {
    SumoSession sim(o);
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_EQ(e.kind(), SimError::Kind::kInput);
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  EXPECT_FALSE(SumoSession::active());
  // The process can start a valid simulation afterwards.
  SumoSession ok(options("highway3", 1));
  ok.step();
  EXPECT_GT(ok.vehicleIds().size(), 0u);
}

TEST(SumoSession, InvalidRouteFilesGiveInputErrors) {
  const std::string unknownEdge = ::testing::TempDir() + "mhgame_unknown_edge.rou.xml";
  const std::string broken = ::testing::TempDir() + "mhgame_broken.rou.xml";
  std::ofstream(unknownEdge) << "<routes><vType id=\"t\"/><route id=\"r\" edges=\"hw nope\"/>"
                                "<vehicle id=\"v\" type=\"t\" route=\"r\" depart=\"5\"/></routes>";
  std::ofstream(broken) << "<routes><vType id=\"t\"/><route id=\"r\" edges=\"hw\"/>"
                           "<vehicle id=\"v\" type=\"t\" route=\"r\" depart=\"5\"></routes>";
  for (const auto& [file, expected] :
       {std::pair{unknownEdge, std::string("'nope'")}, std::pair{broken, broken}}) {
    SumoOptions o = options("highway3", 1);
    o.routeFiles = {file};
    try {
      SumoSession sim(o);
      FAIL() << "no error for " << file;
    } catch (const SimError& e) {
      EXPECT_EQ(e.kind(), SimError::Kind::kInput);
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    }
    EXPECT_FALSE(SumoSession::active());
  }
}

TEST(SumoSession, OnlyOneSessionAtATime) {
  SumoSession first(options("highway3", 1));
  EXPECT_THROW(SumoSession second(options("highway3", 2)), SimError);
  first.step();  // the first is untouched
  EXPECT_GT(first.vehicleIds().size(), 0u);
}

TEST(SumoSession, UnknownRouteAndEdgeAreInputErrors) {
  SumoSession sim(options("highway3", 1));
  try {
    sim.addVehicle("ego", "no_such_route", "ego");
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_EQ(e.kind(), SimError::Kind::kInput);
    EXPECT_NE(std::string(e.what()).find("no_such_route"), std::string::npos) << e.what();
  }
  EXPECT_THROW(routeEdges("no_such_route"), SimError);
  EXPECT_THROW(roadFrameFromSumo({"hw", "no_such_edge"}), SimError);
}

TEST(SumoSession, EgoThatIsNeverInsertedIsDetected) {
  SumoSession sim(options("highway3", 4));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("ego_route"));
  sim.stepUntil(2.0);
  // Stop a car on the middle lane, then ask for the ego right behind it at 30 m/s: unsafe, so SUMO
  // keeps it pending forever.
  std::string blocker;
  for (const std::string& id : sim.vehicleIds()) {
    if (libsumo::Vehicle::getLaneIndex(id) == 1 && libsumo::Vehicle::getLanePosition(id) > 300.0) {
      blocker = id;
      break;
    }
  }
  ASSERT_FALSE(blocker.empty());
  libsumo::Vehicle::setSpeedMode(blocker, 0);
  libsumo::Vehicle::setSpeed(blocker, 0.0);
  sim.stepUntil(4.0);
  const double pos = libsumo::Vehicle::getLanePosition(blocker);
  sim.addVehicle("ego", "ego_route", "ego", "1", std::to_string(pos - 6.0), "30");
  try {
    sim.waitForInsertion("ego", 2.0);
    FAIL() << "ego was inserted";
  } catch (const SimError& e) {
    EXPECT_NE(std::string(e.what()).find("'ego' was never inserted"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(sim.vehicleStatus("ego"), VehicleStatus::kPending);
  EXPECT_EQ(libsumo::Vehicle::getPosition("ego").x, libsumo::INVALID_DOUBLE_VALUE);
  EXPECT_THROW(readVehicle("ego", frame), SimError);
  EXPECT_THROW(sim.requireRunning("ego"), SimError);
  // A safe insertion works.
  sim.addVehicle("ego2", "ego_route", "ego", "best", "base", "0");
  sim.waitForInsertion("ego2", 30.0);
  EXPECT_EQ(sim.vehicleStatus("ego2"), VehicleStatus::kRunning);
}

TEST(SumoSession, VehicleThatDisappearsIsReported) {
  SumoSession sim(options("highway3", 5));
  const RoadFrame frame = roadFrameFromSumo(routeEdges("ego_route"));
  sim.step();
  const std::string id = sim.vehicleIds().at(0);
  EXPECT_NO_THROW(sim.requireRunning(id));
  libsumo::Vehicle::remove(id);
  sim.step();
  EXPECT_EQ(sim.vehicleStatus(id), VehicleStatus::kAbsent);
  try {
    sim.requireRunning(id, "scene");
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_EQ(e.kind(), SimError::Kind::kRuntime);
    EXPECT_NE(std::string(e.what()).find("scene: vehicle '" + id + "'"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(readVehicle(id, frame), SimError);
}

TEST(SumoSession, OutputsAreWrittenOnClose) {
  const std::string fcd = ::testing::TempDir() + "mhgame_fcd.xml";
  const std::string col = ::testing::TempDir() + "mhgame_collisions.xml";
  const std::string log = ::testing::TempDir() + "mhgame_sumo.log";
  std::remove(fcd.c_str());
  std::remove(col.c_str());
  std::remove(log.c_str());
  {
    SumoOptions o = options("highway3", 1);
    o.fcdOutput = fcd;
    o.collisionOutput = col;
    o.logFile = log;
    SumoSession sim(o);
    sim.stepUntil(2.0);
  }
  std::ifstream f(fcd);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("<timestep time=\"1.000\""), std::string::npos);
  EXPECT_NE(text.find("acceleration="), std::string::npos);
  EXPECT_NE(text.find("</fcd-export>"), std::string::npos);
  EXPECT_TRUE(std::ifstream(col).good());
  EXPECT_TRUE(std::ifstream(log).good());
}

}  // namespace
}  // namespace mhgame::sim
