// The episode's outputs (sim/episode_recorder.hpp) without SUMO: the rows of steps.csv,
// replans.csv and snapshots.csv against hand-written text, the collision counts, and the
// summary's counters.
#include "sim/episode_recorder.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <sstream>

#include "sim/closed_loop.hpp"
#include "sim/sim_error.hpp"
#include "tests/app/run_binary.hpp"

namespace mhgame::sim {
namespace {

using mhgame::testing::ScopedTempDir;

std::vector<std::string> lines(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::string> out;
  for (std::string l; std::getline(f, l);) out.push_back(l);
  return out;
}

VehicleInfo vehicle(const std::string& id, double s, double d) {
  VehicleInfo v;
  v.id = id;
  v.road = {s, d, 20.0, 0.0};
  return v;
}

TEST(EpisodeRecorder, AFolderItCannotWriteIntoIsAnInputError) {
  try {
    EpisodeRecorder r("/nonexistent-mhgame-folder/run", false);
    FAIL() << "no error";
  } catch (const SimError& e) {
    EXPECT_EQ(e.kind(), SimError::Kind::kInput);
    EXPECT_NE(std::string(e.what()).find("cannot write into"), std::string::npos);
  }
}

TEST(EpisodeRecorder, WritesTheHeadersAndOneRowPerStepReplanAndSnapshotCar) {
  ScopedTempDir tmp("recorder");
  {
    EpisodeRecorder rec(tmp.path(), true);
    StepRow row;
    row.record.t = 12.5;
    row.record.s = 1234.56789012;
    row.record.d = -1.75;
    row.record.vs = 25.0;
    row.record.vd = 0.125;
    row.record.laneIndex = 1;
    row.gaps.gapAhead = 42.5;
    row.gaps.leaderId = "car7";
    row.gaps.leaderSpeed = 21.0;
    row.gaps.followerSpeed = 0.0;  // no follower: infinite gap, empty accel
    row.world = {100.0, -2.0, 0.0, 25.0};
    row.sumo_speed = 22.22;
    row.command = {102.25, -2.0, 90.0};
    row.accel = {0.1, -0.5};
    row.plan = PlanSource::Previous;
    row.solver_status = "MaxIterations";
    row.hypotheses = "car7:keep:0.8 car7:left:0.2 ";
    rec.step(row);

    RecedingHorizonSolver::Attempt a;
    a.warm = true;
    a.result.status = planner::SolveStatus::MaxIterations;
    a.result.stats.outer_iterations = 7;
    a.result.stats.lq_solves = 31;
    a.result.stats.active_constraints = 4;
    a.result.stats.kkt_residual = 1.5e-3;
    a.result.message = "cap hit, \"outer\"\nagain";
    rec.replan(12.5, a, a.result.message, PlanSource::Previous, 3, 2.25);

    rec.snapshot(12.5, "periodic", vehicle("ego", 1000.0, 0.0),
                 {vehicle("near", 1050.0, 3.5), vehicle("far", 1100.0, 0.0)});
    EXPECT_EQ(rec.close(), "");
  }
  const auto steps = lines(tmp.path() + "/steps.csv");
  ASSERT_EQ(steps.size(), 2u);
  EXPECT_EQ(steps[0],
            "t,s,d,v_s,v_d,x,y,heading_deg,speed,sumo_speed,lane,cmd_x,cmd_y,cmd_angle,cmd_a_s,"
            "cmd_a_d,gap_ahead,leader_speed,gap_behind,follower_speed,follower_accel,plan,"
            "solver_status,hypotheses");
  // heading 0 (east) is 90 degrees in navigation terms; the gaps are std::to_string's.
  EXPECT_EQ(steps[1],
            "12.5,1234.56789,-1.75,25,0.125,100,-2,90,25,22.22,1,102.25,-2,90,-0.5,0.1,"
            "42.500000,21.000000,,0,,previous,MaxIterations,car7:keep:0.8 car7:left:0.2 ");
  const auto replans = lines(tmp.path() + "/replans.csv");
  ASSERT_EQ(replans.size(), 2u);
  EXPECT_EQ(replans[0],
            "t,status,plan,players,warm,outer_iterations,lq_solves,active_constraints,"
            "kkt_residual,latency_ms,elastic,soft_violation,message");
  // The message's commas, quotes and line breaks become ';'.
  EXPECT_EQ(replans[1],
            "12.5,MaxIterations,previous,3,1,7,31,4,0.0015,2.25,0,0,cap hit; ;outer;;again");
  const auto snaps = lines(tmp.path() + "/snapshots.csv");
  ASSERT_EQ(snaps.size(), 3u);  // the ego and the car within 80 m along and 12 m across
  EXPECT_EQ(snaps[0], "t,why,id,s,d,length,width,is_ego");
  EXPECT_EQ(snaps[1], "12.5,periodic,ego,1000,0,4.5,1.8,1");
  EXPECT_EQ(snaps[2], "12.5,periodic,near,1050,3.5,4.5,1.8,0");
  EXPECT_TRUE(lines(tmp.path() + "/scenes.jsonl").empty());  // opened, no scene yet
}

TEST(EpisodeRecorder, CountsEveryCollisionButEachCarOnce) {
  ScopedTempDir tmp("recorder-collisions");
  EpisodeRecorder rec(tmp.path(), false);
  rec.collision(true, "a");
  rec.collision(false, "a");  // SUMO's report of the same contact
  EXPECT_EQ(rec.collisions(), 1);
  rec.collision(true, "b");
  EXPECT_EQ(rec.collisions(), 2);
}

// With a wall-clock budget the summary counts the replans whose solve overran it and the largest
// overrun; without one it says nothing of budgets (the records of budget-free runs unchanged).
TEST(EpisodeRecorder, TheSummaryReportsTimeBudgetOverruns) {
  for (const double budget : {0.0, 0.05}) {
    ScopedTempDir tmp("recorder-budget");
    EpisodeRecorder rec(tmp.path(), false);
    RecedingHorizonSolver::Attempt within, over, far_over;
    over.result.stats.time_over_budget = 0.003;
    far_over.result.stats.time_over_budget = 0.012;
    for (const auto* a : {&within, &over, &far_over, &within}) {
      rec.replanStarted();
      rec.replan(0.0, *a, "", PlanSource::Brake, 2, 1.0);
    }
    EXPECT_EQ(rec.close(), "");
    ScenarioConfig cfg;
    cfg.planner.solver.time_budget_seconds = budget;
    EpisodeResult r;
    rec.writeSummary(r, cfg, 1, 0.0);
    const auto& m = r.summary["metrics"];
    if (budget == 0.0) {
      EXPECT_FALSE(m.contains("replans_over_budget"));
      EXPECT_FALSE(m.contains("replan_over_budget_max_ms"));
    } else {
      EXPECT_EQ(m["replans_over_budget"], 2);
      EXPECT_DOUBLE_EQ(m["replan_over_budget_max_ms"].get<double>(), 12.0);
    }
  }
}

// Each plan source is counted; a feasible plan is not a fallback; the share and the longest run
// of replans without a solver plan (previous or brake), counted by hand from the sequence.
TEST(EpisodeRecorder, TheSummaryCountsEachPlanSourceAndTheLongestRunWithoutASolverPlan) {
  ScopedTempDir tmp("recorder-plan-sources");
  EpisodeRecorder rec(tmp.path(), false);
  RecedingHorizonSolver::Attempt solved, capped;
  solved.result.status = planner::SolveStatus::Converged;
  capped.result.status = planner::SolveStatus::MaxIterations;
  using P = PlanSource;
  const std::vector<P> plans{P::Equilibrium, P::Previous, P::Brake,    P::Feasible,
                             P::Brake,       P::Previous, P::Previous, P::Equilibrium};
  for (size_t i = 0; i < plans.size(); ++i) {
    rec.replanStarted();
    rec.replan(0.2 * static_cast<double>(i), plans[i] == P::Equilibrium ? solved : capped, "",
               plans[i], 2, 1.0);
  }
  EXPECT_EQ(rec.close(), "");
  EpisodeResult r;
  rec.writeSummary(r, ScenarioConfig{}, 1, 0.0);
  const auto& m = r.summary["metrics"];
  EXPECT_EQ(m["replans"], 8);
  EXPECT_EQ(m["plans_equilibrium"], 2);
  EXPECT_EQ(m["plans_feasible"], 1);
  EXPECT_EQ(m["plans_previous"], 3);
  EXPECT_EQ(m["plans_brake"], 2);
  EXPECT_EQ(m["fallbacks"], 5);
  EXPECT_EQ(m["fallbacks_kept_previous"], 3);
  EXPECT_EQ(m["fallbacks_braking"], 2);
  EXPECT_DOUBLE_EQ(m["no_plan_share"].get<double>(), 5.0 / 8.0);
  EXPECT_EQ(m["no_plan_longest_streak"], 3);  // brake, previous, previous after the feasible one
  // The replans.csv rows name the sources.
  const auto rows = lines(tmp.path() + "/replans.csv");
  ASSERT_EQ(rows.size(), 9u);
  EXPECT_EQ(rows[1].rfind("0,Converged,equilibrium,2,", 0), 0u) << rows[1];
  EXPECT_NE(rows[4].find(",MaxIterations,feasible,"), std::string::npos) << rows[4];
}

TEST(EpisodeRecorder, TheSummaryCountsReplansFallbacksRetriesAndCollisions) {
  ScopedTempDir tmp("recorder-summary");
  EpisodeRecorder rec(tmp.path(), false);
  RecedingHorizonSolver::Attempt solved, failed, retried;
  solved.result.status = planner::SolveStatus::Converged;
  solved.warm = true;
  failed.result.status = planner::SolveStatus::MaxIterations;
  retried.result.status = planner::SolveStatus::Converged;
  retried.retried = true;
  retried.other_lq_solves = 5;
  const std::vector<std::pair<const RecedingHorizonSolver::Attempt*, PlanSource>> replans{
      {&solved, PlanSource::Equilibrium},
      {&failed, PlanSource::Previous},
      {&failed, PlanSource::Brake},
      {&retried, PlanSource::Equilibrium},
      {&failed, PlanSource::Brake}};
  for (size_t i = 0; i < replans.size(); ++i) {
    rec.replanStarted();
    rec.replan(0.2 * static_cast<double>(i), *replans[i].first, "", replans[i].second,
               i < 2 ? 2 : 4, static_cast<double>(i + 1));
  }
  rec.replanStarted();  // a replan that threw before its row
  rec.collision(true, "a");
  rec.collision(false, "a");
  EpisodeResult r;
  r.end_reason = "completed";
  rec.writeSummary(r, ScenarioConfig{}, 7, 3.5);
  std::ifstream f(tmp.path() + "/summary.json");
  const nlohmann::json s = nlohmann::json::parse(f);
  EXPECT_EQ(s, r.summary);
  EXPECT_EQ(s["end_reason"], "completed");
  EXPECT_EQ(s["seed"], 7);
  EXPECT_EQ(s["ego_start_time_s"], 3.5);
  const auto& m = s["metrics"];
  EXPECT_EQ(m["replans"], 6);
  EXPECT_EQ(m["fallbacks"], 3);
  EXPECT_EQ(m["fallbacks_kept_previous"], 1);
  EXPECT_EQ(m["fallbacks_braking"], 2);
  EXPECT_EQ(m["plans_equilibrium"], 2);
  EXPECT_EQ(m["plans_feasible"], 0);
  EXPECT_EQ(m["plans_previous"], 1);
  EXPECT_EQ(m["plans_brake"], 2);
  EXPECT_EQ(m["warm_starts"], 1);
  EXPECT_EQ(m["retries"], 1);
  EXPECT_EQ(m["retries_converged"], 1);
  EXPECT_EQ(m["lq_solves_not_taken"], 5);
  EXPECT_EQ(m["collisions"], 1);
  EXPECT_EQ(m["collisions_ours"], 1);
  EXPECT_EQ(m["collisions_sumo"], 1);
  EXPECT_EQ(m["replan_latency_max_ms"], 5.0);
  EXPECT_EQ(m["replan_latency_by_players"]["2"]["replans"], 2);
  EXPECT_EQ(m["replan_latency_by_players"]["4"]["max_ms"], 5.0);
  EXPECT_EQ(s["solver_status_counts"], (nlohmann::json{{"Converged", 2}, {"MaxIterations", 3}}));
  EXPECT_EQ(r.latency_ms_by_players.at(4), (std::vector<double>{3.0, 4.0, 5.0}));
}

}  // namespace
}  // namespace mhgame::sim
