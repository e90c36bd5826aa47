// Planner scenes as JSON (scenes.jsonl of `mhgame run`, read by `mhgame bench scenes`).
#include "sim/scene_io.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace mhgame::sim {
namespace {

using planner::Component;
using planner::MultiHypothesisScene;

MultiHypothesisScene everyField() {
  MultiHypothesisScene s;
  s.knots = 12;
  s.dt = 0.2;
  s.integrator = planner::Integrator::ZeroOrderHold;
  s.collision_distance = 2.7;
  s.collision_recovery_s = 2.0;
  s.follow_guess = false;      // not the default: must round-trip
  s.collision_hull = true;     // likewise
  s.lane_change_guess = true;  // likewise
  s.ego.state = {0.1, 3.0, 0.0, 27.3};
  s.ego.guess_state = {0.1, 3.0, 0.0, 25.0};
  s.ego.control_weights = {4.0, 1.0};
  s.ego.speed_weight = 1.0;
  s.ego.speed_target = 30.0 + 1.0 / 3.0;  // not a short decimal: must round-trip exactly
  s.ego.speed_steps = {{4, 22.0 + 2.0 / 9.0}, {7, 28.0}};
  s.ego.lane_weight = 0.5;
  s.ego.lane_center = 3.5;
  s.ego.lane_from_stage = 2;
  s.ego.bounds = {{Component::kVLong, 0.0, 40.0},
                  {Component::kALong, -6.0, 3.0},
                  {Component::kPLat, -std::numeric_limits<double>::infinity(), 8.0}};
  s.ego.circle_offsets = {-1.5, 0.0, 1.5};
  s.ego.circle_radius = 1.1;
  s.ego.follow = {{"car1:keep", 2.0, 1.0, std::vector<double>(13, 0.5)}};
  s.ego.lane_end = planner::AgentSpec::LaneEnd{1496.0, -1.75, 1.0, 0.1};
  planner::OtherAgentSpec o;
  o.agent = "car1:keep";
  o.car = "car1";
  o.p = 0.7;
  o.politeness = 1.5;
  o.avoids_ego = false;
  o.spec.state = {3.5, 20.0, 0.0, 22.0};
  o.spec.terminal_lateral = 0.0;
  o.spec.avoid = {"ego"};
  o.spec.bounds = {{Component::kALat, -2.0, std::numeric_limits<double>::infinity()}};
  s.others.push_back(o);
  planner::OtherAgentSpec c;  // a car the ego is certain about (no p)
  c.agent = "car2";
  c.car = "car2";
  s.others.push_back(c);
  return s;
}

TEST(SceneIo, EveryFieldRoundTripsExactly) {
  const MultiHypothesisScene s = everyField();
  const nlohmann::json j = sceneToJson(s);
  const MultiHypothesisScene r = sceneFromJson(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(sceneToJson(r), j);
  EXPECT_EQ(r.ego.speed_target, s.ego.speed_target);
  EXPECT_EQ(r.ego.bounds[2].lo, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.others[0].spec.bounds[0].hi, std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.integrator, planner::Integrator::ZeroOrderHold);
  ASSERT_TRUE(r.ego.lane_end.has_value());
  EXPECT_EQ(r.ego.lane_end->s_end, 1496.0);
  ASSERT_EQ(r.ego.speed_steps.size(), 2u);
  EXPECT_EQ(r.ego.speed_steps[0].from_stage, 4);
  EXPECT_EQ(r.ego.speed_steps[0].target, s.ego.speed_steps[0].target);
  ASSERT_EQ(r.ego.follow.size(), 1u);
  EXPECT_EQ(r.ego.follow[0].relaxed, s.ego.follow[0].relaxed);
  EXPECT_FALSE(r.others[1].p.has_value());
  EXPECT_EQ(*r.others[0].politeness, 1.5);
  EXPECT_FALSE(r.others[0].avoids_ego);
  EXPECT_FALSE(r.follow_guess);
  // A scene recorded before follow_guess existed reads with the default (true).
  nlohmann::json old = j;
  old.erase("follow_guess");
  EXPECT_TRUE(sceneFromJson(old).follow_guess);
  EXPECT_TRUE(r.collision_hull);
  old.erase("collision_hull");
  EXPECT_FALSE(sceneFromJson(old).collision_hull);
  EXPECT_TRUE(r.lane_change_guess);
  old.erase("lane_change_guess");  // recorded before it existed: the default (false)
  EXPECT_FALSE(sceneFromJson(old).lane_change_guess);
  old["ego"].erase("speed_steps");  // recorded before speed steps existed: none
  EXPECT_TRUE(sceneFromJson(old).ego.speed_steps.empty());
  // The same game: same constraints, same initial state.
  const auto ga = planner::buildGame(s), gb = planner::buildGame(r);
  EXPECT_EQ(ga.problem.constraints.size(), gb.problem.constraints.size());
  EXPECT_EQ(ga.problem.x0, gb.problem.x0);
  EXPECT_EQ(ga.agent_names, gb.agent_names);
}

TEST(SceneIo, MalformedScenesNameTheField) {
  nlohmann::json j = sceneToJson(everyField());
  j["ego"].erase("lane_weight");
  try {
    sceneFromJson(j);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.ego.lane_weight"), std::string::npos) << e.what();
  }
  j = sceneToJson(everyField());
  j["others"][0]["spec"]["bounds"][0]["component"] = "jerk";
  try {
    sceneFromJson(j);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.others[0].spec.bounds[0].component"),
              std::string::npos)
        << e.what();
  }
  j = sceneToJson(everyField());
  j["integrator"] = "rk4";
  EXPECT_THROW(sceneFromJson(j), std::runtime_error);
}

TEST(SceneIo, OutOfRangeValuesAreInputErrorsNamingTheField) {
  // A hand-edited scenes.jsonl must not reach the solver as a "solver failure".
  const auto message = [](nlohmann::json j) -> std::string {
    try {
      sceneFromJson(j);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  nlohmann::json j = sceneToJson(everyField());
  j["dt"] = 0.0;
  EXPECT_NE(message(j).find("scene.dt"), std::string::npos);
  j["dt"] = -0.2;
  EXPECT_NE(message(j).find("scene.dt"), std::string::npos);
  j = sceneToJson(everyField());
  j["knots"] = 0;
  EXPECT_NE(message(j).find("scene.knots"), std::string::npos);
  j = sceneToJson(everyField());
  j["others"][0]["p"] = 7.5;
  EXPECT_NE(message(j).find("scene.others[0].p: expected a probability"), std::string::npos);
  EXPECT_EQ(message(sceneToJson(everyField())), "");
}

}  // namespace
}  // namespace mhgame::sim
