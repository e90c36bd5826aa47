// Replans of recorded closed-loop episodes whose solve gave no plan the ego could take (the
// replans.csv plan column said `previous` or `brake`), re-solved one by one with the closed
// loop's protocol (sim::RecedingHorizonSolver with the recording's scenario config, from a cold
// start as each was in its episode) and put through the closed loop's choice of plan
// (sim/plan_check.hpp). The scenes and how they were recorded: tests/sim/data/README.md.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/plan_check.hpp"
#include "sim/receding_solver.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene_io.hpp"

namespace mhgame::sim {
namespace {

struct RecordedScene {
  std::string name;    ///< network, seed, prior and time, for messages
  std::string config;  ///< the recording's scenario config, relative to the source tree
  std::string key;
  std::string recorded;  ///< the status and plan of the replan in its episode
  double t = 0;
  planner::MultiHypothesisScene scene;
};

// Recorded scenes of tests/sim/data (README.md there): `file` one scene per line with its
// recording's network, seed, prior, config and recorded status.
std::vector<RecordedScene> recordedScenes(const std::string& file) {
  const std::string path = std::string(MHGAME_SOURCE_DIR) + "/tests/sim/data/" + file;
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot read " << path;
  std::vector<RecordedScene> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto j = nlohmann::json::parse(line);
    RecordedScene r;
    r.config = j.at("config").get<std::string>();
    r.t = j.at("t").get<double>();
    r.name = j.at("network").get<std::string>() + " seed " +
             std::to_string(j.at("seed").get<int>()) + " prior " + j.at("prior").dump() + " t " +
             j.at("t").dump();
    r.key = j.at("key").get<std::string>();
    r.recorded = j.at("recorded").at("status").get<std::string>() + " -> " +
                 j.at("recorded").at("plan").get<std::string>();
    r.scene = sceneFromJson(j.at("scene"));
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<RecordedScene> noPlanScenes() {
  return recordedScenes("no-plan-scenes.jsonl");
}

// A car's size from its circle cover (sim/hypotheses.cpp: n circles of coverRectangle(L, W, n),
// centres L / n apart, radius hypot(L / 2n, W / 2) plus half the safety margin).
AgentBody bodyFromCover(const planner::AgentSpec& a, double safety_margin) {
  const auto& o = a.circle_offsets;
  if (o.size() < 2) return {std::nan(""), std::nan("")};
  const double slice = o[1] - o[0];
  const double r = a.circle_radius - 0.5 * safety_margin;
  return {slice * static_cast<double>(o.size()), 2.0 * std::sqrt(r * r - 0.25 * slice * slice)};
}

VehicleInfo carAt(const std::string& id, const planner::AgentSpec& a, double safety_margin) {
  VehicleInfo v;
  v.id = id;
  v.road = {a.state[1], a.state[0], a.state[3], a.state[2]};  // s, d, v_s, v_d
  const AgentBody b = bodyFromCover(a, safety_margin);
  v.length = b.length;
  v.width = b.width;
  return v;
}

struct Outcome {
  planner::SolveStatus status = planner::SolveStatus::NumericalFailure;
  bool threw = false;
  bool primal_feasible = false;
  bool plan = false;  ///< an equilibrium, or a feasible plan the check accepts
  std::string message;
};

// The scene's cars as the closed loop's check sees them: the ego, the replicas' cars at their
// start states (the recording keeps no others), s measured from the scene's origin.
struct SceneCars {
  VehicleInfo ego;
  std::vector<VehicleInfo> all;
  std::vector<HypothesisInfo> agents;
};
SceneCars sceneCars(const RecordedScene& rs, const PlannerSection& pc) {
  SceneCars c;
  c.ego = carAt("ego", rs.scene.ego, pc.safety_margin);
  for (const auto& other : rs.scene.others) {
    HypothesisInfo h;
    h.car = other.car;
    h.p = other.p.value_or(0.0);
    c.agents.push_back(h);
    bool seen = false;
    for (const auto& v : c.all) seen = seen || v.id == other.car;
    if (!seen) c.all.push_back(carAt(other.car, other.spec, pc.safety_margin));
  }
  return c;
}

// The closed loop's check of a feasible plan (feasiblePlanIsClear) of `res`, the solve of `rs`.
bool checkAccepts(const RecordedScene& rs, const planner::SolveResult& res,
                  const PlannerSection& pc) {
  const SceneCars c = sceneCars(rs, pc);
  const EgoPlan p = egoPlanFromResult(res, rs.t, rs.scene.dt, 0.0, PlanSource::Feasible);
  return feasiblePlanIsClear(p, res, c.agents, 0.0, c.ego, c.all, pc);
}

// Re-solves one scene as its replan did (a fresh solver: a cold start) and applies the closed
// loop's choice: an equilibrium, else a feasible plan that the check accepts.
Outcome resolve(RecordedScene rs) {
  const ScenarioConfig cfg = loadScenario(std::string(MHGAME_SOURCE_DIR) + "/" + rs.config, {});
  const PlannerSection& pc = cfg.planner;
  rs.scene.collision_hull = pc.collision_hull;  // as `mhgame bench scenes`
  rs.scene.lane_change_guess = pc.lane_change_guess;
  RecedingHorizonSolver rhs(replanProtocol(pc));
  RecedingHorizonSolver::Attempt a = rhs.solve(rs.scene, rs.key);
  // The closed loop's choice (sim::solverPlan), and as in the closed loop a rejected plan gets
  // the elastic retry.
  const SceneCars cars = sceneCars(rs, pc);
  auto plan = [&] {
    return !solverPlan(a.result, cars.agents, 0.0, rs.t, cars.ego, cars.all, pc).empty();
  };
  Outcome o;
  o.plan = plan();
  if (!o.plan && rhs.retryElastic(rs.scene, a)) o.plan = plan();
  o.status = a.result.status;
  o.threw = a.threw;
  o.primal_feasible = a.result.verdict.primal_feasible;
  o.message = a.result.message + " (soft violation " +
              std::to_string(a.result.verdict.soft_violation) + " m, at the start " +
              std::to_string(a.result.verdict.soft_violation_start) + " m)";
  return o;
}

// The check above can accept: the equilibria of 17 consecutive highway replans
// (highway-seed3-scenes.jsonl, solved in order as `mhgame bench scenes` does), whose hulls keep
// the boxes apart, pass it with the cars rebuilt from the scene, and the rebuilt ego is the
// scenario's (4.5 m x 1.8 m).
TEST(NoPlanScenes, TheRebuiltCheckAcceptsEquilibria) {
  const ScenarioConfig cfg =
      loadScenario(std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml", {});
  std::ifstream in(std::string(MHGAME_SOURCE_DIR) + "/tests/sim/data/highway-seed3-scenes.jsonl");
  RecedingHorizonSolver rhs(replanProtocol(cfg.planner));
  int converged = 0;
  std::string line;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    RecordedScene rs;
    rs.t = j.at("t").get<double>();
    rs.scene = sceneFromJson(j.at("scene"));
    rs.scene.collision_hull = cfg.planner.collision_hull;
    const VehicleInfo ego = carAt("ego", rs.scene.ego, cfg.planner.safety_margin);
    EXPECT_NEAR(ego.length, cfg.ego.length, 1e-9);
    EXPECT_NEAR(ego.width, cfg.ego.width, 1e-9);
    const auto a = rhs.solve(rs.scene, j.at("key").get<std::string>());
    if (a.result.status != planner::SolveStatus::Converged) continue;
    ++converged;
    EXPECT_TRUE(checkAccepts(rs, a.result, cfg.planner)) << "t " << rs.t;
  }
  EXPECT_GE(converged, 10);
}

// Today: the scenes load, their cars' sizes come back from the covers, and every one solves
// without the builder or solver throwing. How many give a plan is printed (the next test asserts
// which).
TEST(NoPlanScenes, LoadAndSolveWithoutThrowing) {
  const auto scenes = noPlanScenes();
  ASSERT_GE(scenes.size(), 5u);
  ASSERT_LE(scenes.size(), 15u);
  int with_plan = 0;
  for (const auto& rs : scenes) {
    SCOPED_TRACE(rs.name);
    // Every car's size is a real car's (0.5-20 m long, 1-3 m wide).
    const ScenarioConfig cfg = loadScenario(std::string(MHGAME_SOURCE_DIR) + "/" + rs.config, {});
    for (const auto& o : rs.scene.others) {
      const AgentBody b = bodyFromCover(o.spec, cfg.planner.safety_margin);
      EXPECT_TRUE(b.length > 0.5 && b.length < 20.0 && b.width > 1.0 && b.width < 3.0)
          << o.agent << ": " << b.length << " x " << b.width;
    }
    const Outcome o = resolve(rs);
    EXPECT_FALSE(o.threw) << o.message;
    with_plan += o.plan ? 1 : 0;
    std::cout << "[ scene    ] " << rs.name << " (recorded " << rs.recorded
              << "): " << planner::to_string(o.status)
              << (o.primal_feasible ? " (primal feasible)" : "") << (o.plan ? " plan" : " no plan")
              << ": " << o.message << "\n";
  }
  std::cout << "[ scenes   ] " << with_plan << " of " << scenes.size() << " give a plan\n";
  ::testing::Test::RecordProperty("scenes_with_plan", with_plan);
}

// Issue #35's target for these replans: each gives a plan (an equilibrium, or a feasible plan the
// closed loop's check accepts). Without the elastic retry none did; with it
// (planner.elastic_weight, the default, started from the hard solve's best iterate) every one does.
// (From a cold start two still ran into the LQ-solve cap: onramp seed 10 at 48.9 s and onramp seed
// 4 at 42.7 s.)
TEST(NoPlanScenes, EveryRecordedNoPlanSceneNowGivesAPlan) {
  for (const auto& rs : noPlanScenes()) {
    const Outcome o = resolve(rs);
    EXPECT_TRUE(o.plan) << rs.name << ": " << planner::to_string(o.status) << ": " << o.message;
  }
}

// The elastic retry with two threads (its second concept alongside the first, stopped once the
// first's result is usable) gives the results of one thread, solve for solve: statuses,
// messages, flags, statistics, trajectories and multipliers. The no-plan scenes take their
// elastic plans under the first concept; elastic-second-concept.jsonl (a 10-player on-ramp
// merge) under the second, after the first gave no usable result: both branches run.
TEST(NoPlanScenes, TwoThreadsGiveTheElasticResultsOfOne) {
  int first_concept = 0, second_concept = 0;
  std::vector<RecordedScene> scenes = noPlanScenes();
  for (auto& rs : recordedScenes("elastic-second-concept.jsonl")) scenes.push_back(std::move(rs));
  for (const auto& rs : scenes) {
    SCOPED_TRACE(rs.name);
    const ScenarioConfig cfg = loadScenario(std::string(MHGAME_SOURCE_DIR) + "/" + rs.config, {});
    planner::MultiHypothesisScene scene = rs.scene;
    scene.collision_hull = cfg.planner.collision_hull;
    scene.lane_change_guess = cfg.planner.lane_change_guess;
    ReplanProtocol p1 = replanProtocol(cfg.planner), p2 = p1;
    p1.threads = 1;
    p2.threads = 2;
    ASSERT_GT(p1.elastic_weight, 0.0);
    ASSERT_TRUE(p1.retry.has_value());
    RecedingHorizonSolver one(p1), two(p2);
    auto a = one.solve(scene, rs.key);
    auto b = two.solve(scene, rs.key);
    // As in the closed loop, a primal-feasible hard plan may be rejected by the check: the elastic
    // retry then runs on its own.
    if (!a.elastic_tried) {
      one.retryElastic(scene, a);
      two.retryElastic(scene, b);
    }
    EXPECT_EQ(a.elastic_tried, b.elastic_tried);
    EXPECT_EQ(a.elastic, b.elastic);
    EXPECT_EQ(a.result.status, b.result.status);
    EXPECT_EQ(a.result.message, b.result.message);
    EXPECT_EQ(a.result.stats.lq_solves, b.result.stats.lq_solves);
    EXPECT_EQ(a.result.stats.outer_iterations, b.result.stats.outer_iterations);
    ASSERT_EQ(a.result.xs.size(), b.result.xs.size());
    for (size_t t = 0; t < a.result.xs.size(); ++t) EXPECT_EQ(a.result.xs[t], b.result.xs[t]);
    ASSERT_EQ(a.result.multipliers.size(), b.result.multipliers.size());
    for (size_t c = 0; c < a.result.multipliers.size(); ++c)
      EXPECT_EQ(a.result.multipliers[c], b.result.multipliers[c]);
    if (a.elastic) {
      const bool second =
          a.result.message.find("under " +
                                std::string(planner::to_string(p1.retry->stage_equilibrium))) !=
          std::string::npos;
      (second ? second_concept : first_concept) += 1;
    }
  }
  EXPECT_GT(first_concept, 0);
  EXPECT_GT(second_concept, 0);
}

// A warm elastic game whose solves give no usable result and whose best iterate breaks a
// lane-change replica's terminal row is solved next from the lane-change guess, before the hard
// solves. warm-elastic-guess.jsonl: two replans of a 10-player on-ramp jam with the same key,
// the first a cold start (its elastic retry's plan is kept), the second warm from it. The
// guess's plan is the one the whole chain (hard solves, the elastic game from their iterate,
// then from the guess) gives a solver without the warm start, in fewer LQ solves.
TEST(NoPlanScenes, AWarmElasticGameThatBreaksALaneChangeIsSolvedFromTheGuessNext) {
  const std::vector<RecordedScene> scenes = recordedScenes("warm-elastic-guess.jsonl");
  ASSERT_EQ(scenes.size(), 2u);
  ASSERT_EQ(scenes[0].key, scenes[1].key);
  const ScenarioConfig cfg =
      loadScenario(std::string(MHGAME_SOURCE_DIR) + "/" + scenes[0].config, {});
  std::vector<planner::MultiHypothesisScene> sc;
  for (const auto& rs : scenes) {
    sc.push_back(rs.scene);
    sc.back().collision_hull = cfg.planner.collision_hull;
    sc.back().lane_change_guess = cfg.planner.lane_change_guess;
  }
  ReplanProtocol p = replanProtocol(cfg.planner);
  p.threads = 1;
  ASSERT_GT(p.elastic_weight, 0.0);
  const auto usable = [](const planner::SolveResult& r) {
    return r.status == planner::SolveStatus::Converged || r.verdict.primal_feasible;
  };
  RecedingHorizonSolver warm(p);
  const auto a = warm.solve(sc[0], scenes[0].key);
  ASSERT_TRUE(a.elastic && usable(a.result)) << a.result.message;
  const auto b = warm.solve(sc[1], scenes[1].key);
  EXPECT_TRUE(b.elastic);
  EXPECT_TRUE(b.elastic_warm);  // the hard game was not solved
  EXPECT_FALSE(b.warm);         // its plan is not from the warm start
  EXPECT_TRUE(b.guess_tried);
  EXPECT_EQ(b.result.message.rfind("elastic game (from the lane-change guess after", 0), 0u)
      << b.result.message;
  EXPECT_TRUE(usable(b.result));
  RecedingHorizonSolver cold(p);
  const auto c = cold.solve(sc[1], scenes[1].key);
  ASSERT_TRUE(c.elastic) << c.result.message;
  ASSERT_NE(c.result.message.find("(from the lane-change guess"), std::string::npos)
      << c.result.message;
  EXPECT_EQ(b.result.status, c.result.status);
  ASSERT_EQ(b.result.xs.size(), c.result.xs.size());
  for (size_t t = 0; t < b.result.xs.size(); ++t) EXPECT_EQ(b.result.xs[t], c.result.xs[t]);
  EXPECT_LT(b.result.stats.lq_solves, c.result.stats.lq_solves);
}

}  // namespace
}  // namespace mhgame::sim
