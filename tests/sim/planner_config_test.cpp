// The planner section of a scenario config (sim/scenario_config.hpp): the retry protocol of a
// replan, the race of its two solves, and solver keys that reach both solves' options.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "common/config.hpp"
#include "sim/scenario_config.hpp"
#include "sim/sumo_session.hpp"

// The retry protocol of a replan (planner.retry_stage_equilibrium, retry_max_lq_solves): which
// concept and cap the second solve gets, and when there is none.
TEST(PlannerConfig, RetryOptionsFollowTheFirstSolvesConcept) {
  using mhgame::planner::StageEquilibrium;
  using mhgame::sim::RetryConcept;
  mhgame::sim::PlannerSection p;
  p.solver.max_lq_solves = 50;
  p.retry_max_lq_solves = 150;
  p.retry_stage_equilibrium = RetryConcept::kOther;
  p.solver.stage_equilibrium = StageEquilibrium::Nash;
  auto o = mhgame::sim::retryOptions(p);
  ASSERT_TRUE(o.has_value());
  EXPECT_EQ(o->stage_equilibrium, StageEquilibrium::ConstraintPreserving);
  EXPECT_EQ(o->max_lq_solves, 150);
  p.solver.stage_equilibrium = StageEquilibrium::ConstraintPreserving;
  o = mhgame::sim::retryOptions(p);
  ASSERT_TRUE(o.has_value());
  EXPECT_EQ(o->stage_equilibrium, StageEquilibrium::Nash);
  // 0: the first solve's cap.
  p.retry_max_lq_solves = 0;
  EXPECT_EQ(mhgame::sim::retryOptions(p)->max_lq_solves, 50);
  // The same concept as the first solve, or none: no retry.
  p.retry_stage_equilibrium = RetryConcept::kConstraintPreserving;
  EXPECT_FALSE(mhgame::sim::retryOptions(p).has_value());
  p.retry_stage_equilibrium = RetryConcept::kNone;
  EXPECT_FALSE(mhgame::sim::retryOptions(p).has_value());
}

// The race of the two solves (planner.retry_choice, planner.solver_threads): allowed values
// in the errors, and the replan protocol they give.
TEST(PlannerConfig, RetryChoiceAndSolverThreadsAreCheckedAndReachTheProtocol) {
  const std::string base = std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml";
  const auto error = [&](const std::vector<std::string>& ov) -> std::string {
    try {
      (void)mhgame::sim::loadScenario(base, ov);
    } catch (const mhgame::config::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  std::string e = error({"planner.solver_threads=3"});
  EXPECT_NE(e.find("solver_threads"), std::string::npos) << e;
  EXPECT_NE(e.find("[1, 2]"), std::string::npos) << e;
  e = error({"planner.retry_choice=fastest"});
  EXPECT_NE(e.find("on_failure"), std::string::npos) << e;
  EXPECT_NE(e.find("fewest_lq_solves"), std::string::npos) << e;
  e = error({"planner.retry_sticky=true", "planner.retry_choice=fewest_lq_solves"});
  EXPECT_NE(e.find("--set planner.retry_sticky=true"), std::string::npos) << e;
  EXPECT_NE(e.find("on_failure"), std::string::npos) << e;

  const auto cfg = mhgame::sim::loadScenario(
      base, {"planner.retry_choice=fewest_lq_solves", "planner.solver_threads=2"});
  const mhgame::sim::ReplanProtocol p = mhgame::sim::replanProtocol(cfg.planner);
  EXPECT_EQ(p.choice, mhgame::sim::RetryChoice::kFewestLqSolves);
  EXPECT_EQ(p.threads, 2);
  EXPECT_EQ(p.shift, 1);  // replan period 0.2 s over knots of 0.2 s
  ASSERT_TRUE(p.retry.has_value());
  EXPECT_EQ(p.retry->stage_equilibrium, mhgame::planner::StageEquilibrium::ConstraintPreserving);
}

// Solver keys of the planner section: the allowed range in the error, the value in both solves'
// options, the library's default without the key. The step cap's growth (max_step_growth) and
// the feasible phase's progress test (max_stalled_iterations).
TEST(PlannerConfig, SolverKeysAreCheckedAndReachBothSolves) {
  using Options = mhgame::planner::SolverOptions;
  struct Key {
    const char* name;
    const char* bad;
    const char* range;
    const char* good;
    double good_value;
    double (*get)(const Options&);
  };
  const Key keys[] = {
      {"max_step_growth", "0.5", "[1, 1000]", "3", 3.0,
       [](const Options& o) { return o.max_step_growth; }},
      {"max_stalled_iterations", "-1", "[0, 100000]", "4", 4.0,
       [](const Options& o) { return static_cast<double>(o.max_stalled_iterations); }},
  };
  const std::string base = std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml";
  const auto defaults = mhgame::sim::loadScenario(base, {});
  for (const Key& k : keys) {
    const std::string key = std::string("planner.") + k.name;
    try {
      (void)mhgame::sim::loadScenario(base, {key + "=" + k.bad});
      ADD_FAILURE() << key << " " << k.bad << " accepted";
    } catch (const mhgame::config::ConfigError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(k.name), std::string::npos) << msg;
      EXPECT_NE(msg.find(k.range), std::string::npos) << msg;
    }
    const auto cfg = mhgame::sim::loadScenario(base, {key + "=" + k.good});
    const mhgame::sim::ReplanProtocol p = mhgame::sim::replanProtocol(cfg.planner);
    EXPECT_EQ(k.get(p.first), k.good_value) << key;
    ASSERT_TRUE(p.retry.has_value());
    EXPECT_EQ(k.get(*p.retry), k.good_value) << key;
    EXPECT_EQ(k.get(mhgame::sim::replanProtocol(defaults.planner).first), k.get(Options{})) << key;
  }
}

// planner.replan_period_s: replans happen at SUMO steps, so the period is a whole number of
// steps, at least one.
TEST(PlannerConfig, ReplanPeriodIsAWholeNumberOfSumoSteps) {
  const std::string cfg = std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml";
  const auto error = [&](const std::vector<std::string>& set) -> std::string {
    try {
      mhgame::sim::loadScenario(cfg, set);
    } catch (const mhgame::config::ConfigError& e) {
      EXPECT_EQ(e.keyPath(), "planner.replan_period_s") << e.what();
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error({"planner.replan_period_s=1e-300"}).find("at least one step"), std::string::npos);
  EXPECT_NE(error({"planner.replan_period_s=0.25"}).find("whole multiple of sumo.step_length"),
            std::string::npos);
  EXPECT_NE(error({"planner.replan_period_s=0.05"}).find("--set planner.replan_period_s=0.05"),
            std::string::npos);
  EXPECT_EQ(error({"planner.replan_period_s=0.3"}), "");
  EXPECT_EQ(error({"planner.replan_period_s=0.1"}), "");
  EXPECT_EQ(error({"sumo.step_length=0.05", "planner.replan_period_s=0.25"}), "");
}

// sumo.lateral_resolution: 0 (off) or [0.1, 5] m; --lateral-resolution in extra_args is refused
// (the key passes it), and the value reaches SUMO's command line.
TEST(SumoConfig, LateralResolutionIsOffOrAtLeastATenthOfAMetre) {
  const std::string cfg = std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml";
  const auto error = [&](const std::vector<std::string>& set,
                         const std::string& key = "sumo.lateral_resolution") -> std::string {
    try {
      mhgame::sim::loadScenario(cfg, set);
    } catch (const mhgame::config::ConfigError& e) {
      EXPECT_EQ(e.keyPath(), key) << e.what();
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error({"sumo.lateral_resolution=0.01"}).find("[0.1, 5]"), std::string::npos);
  EXPECT_NE(error({"sumo.lateral_resolution=-1"}).find("lateral_resolution"), std::string::npos);
  EXPECT_NE(error({"sumo.lateral_resolution=7"}).find("lateral_resolution"), std::string::npos);
  EXPECT_NE(error({"sumo.extra_args=[--lateral-resolution,0.4]"}, "sumo.extra_args")
                .find("sumo.lateral_resolution"),
            std::string::npos);
  EXPECT_EQ(error({"sumo.lateral_resolution=0"}), "");
  EXPECT_EQ(mhgame::sim::loadScenario(cfg, {}).sumo.lateral_resolution, 0.8);
  mhgame::sim::SumoOptions o;
  o.netFile = "n.net.xml";
  o.lateralResolution = 0.4;
  const auto c = mhgame::sim::sumoCommandLine(o);
  const auto it = std::find(c.begin(), c.end(), "--lateral-resolution");
  ASSERT_NE(it, c.end());
  EXPECT_DOUBLE_EQ(std::stod(*(it + 1)), 0.4);
  o.lateralResolution = 0.0;
  const auto off = mhgame::sim::sumoCommandLine(o);
  EXPECT_EQ(std::find(off.begin(), off.end(), "--lateral-resolution"), off.end());
}
