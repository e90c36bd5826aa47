// The solver options in configs (sim/solver_section.hpp): the keys of the `solver:` section of
// scene files and of the closed loop's `planner:` section, their defaults, their ranges, and
// every key through YAML and back.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "app/scene_config.hpp"
#include "sim/scenario_config.hpp"
#include "tests/app/run_binary.hpp"

namespace mhgame::app {
namespace {

using planner::SolverOptions;

std::string paper(const std::string& name) {
  return std::string(MHGAME_SOURCE_DIR) + "/configs/paper/" + name;
}

// Every member, compared one by one (lq: the one option configs set).
void expectSameOptions(const SolverOptions& a, const SolverOptions& b) {
  EXPECT_EQ(a.stage_equilibrium, b.stage_equilibrium);
  EXPECT_EQ(a.max_outer_iterations, b.max_outer_iterations);
  EXPECT_EQ(a.max_lq_solves, b.max_lq_solves);
  EXPECT_EQ(a.max_active_set_iterations, b.max_active_set_iterations);
  EXPECT_EQ(a.time_budget_seconds, b.time_budget_seconds);
  EXPECT_EQ(a.tol_step, b.tol_step);
  EXPECT_EQ(a.tol_feasibility, b.tol_feasibility);
  EXPECT_EQ(a.tol_complementarity, b.tol_complementarity);
  EXPECT_EQ(a.tol_dual, b.tol_dual);
  EXPECT_EQ(a.max_line_search_steps, b.max_line_search_steps);
  EXPECT_EQ(a.max_step, b.max_step);
  EXPECT_EQ(a.max_step_growth, b.max_step_growth);
  EXPECT_EQ(a.batch_drops, b.batch_drops);
  EXPECT_EQ(a.primal_dual_iterations, b.primal_dual_iterations);
  EXPECT_EQ(a.primal_dual_adds, b.primal_dual_adds);
  EXPECT_EQ(a.bisect_singular_batches, b.bisect_singular_batches);
  EXPECT_EQ(a.max_phase1_exclusions, b.max_phase1_exclusions);
  EXPECT_EQ(a.constraint_curvature, b.constraint_curvature);
  EXPECT_EQ(a.max_dual_infeasible_iterations, b.max_dual_infeasible_iterations);
  EXPECT_EQ(a.max_stalled_iterations, b.max_stalled_iterations);
  EXPECT_EQ(a.lq.singular_tol, b.lq.singular_tol);
}

// A closed-loop scenario with no planner keys (loading does not open the network).
std::string bareScenario() {
  static const std::string path = [] {
    const std::string dir = testing::makeTempDir("solver-options");
    const std::string p = dir + "/bare.yaml";
    std::ofstream(p) << "sumo: {network: none.net.xml}\nego: {route: [hw]}\n";
    return p;
  }();
  return path;
}

TEST(SolverOptionsConfig, TheKeysInTheirOrder) {
  const std::string yaml = config::toYaml(SolverOptions{});
  const std::vector<std::string> keys = {"stage_equilibrium",
                                         "max_outer_iterations",
                                         "max_lq_solves",
                                         "tolerance",
                                         "time_budget_s",
                                         "max_step",
                                         "max_step_growth",
                                         "primal_dual_iterations",
                                         "primal_dual_adds",
                                         "batch_drops",
                                         "max_active_set_iterations",
                                         "bisect_singular_batches",
                                         "max_phase1_exclusions",
                                         "constraint_curvature",
                                         "max_stalled_iterations",
                                         "singular_tol"};
  std::string expected;
  for (const auto& k : keys) expected += k + ":";
  std::string found;
  for (size_t at = 0; at < yaml.size(); at = yaml.find('\n', at) + 1)
    found += yaml.substr(at, yaml.find(':', at) - at + 1);
  EXPECT_EQ(found, expected) << yaml;
}

TEST(SolverOptionsConfig, DefaultsAreTheLibrarysAndTheClosedLoops) {
  // A scene file without a solver: section solves with the library's defaults.
  SolveScene scene = parseScene("ego: {}\n", "bare.yaml");
  expectSameOptions(scene.solver, SolverOptions{});
  // The closed loop's: the library's with these changes.
  SolverOptions closed;
  closed.max_outer_iterations = 20;
  closed.max_lq_solves = 50;
  closed.tol_step = closed.tol_feasibility = closed.tol_complementarity = 1e-4;
  closed.bisect_singular_batches = true;
  closed.max_phase1_exclusions = 24;
  closed.constraint_curvature = false;
  const sim::ScenarioConfig cfg = sim::loadScenario(bareScenario(), {});
  expectSameOptions(cfg.planner.solver, closed);
  expectSameOptions(sim::closedLoopSolverDefaults(), closed);
}

struct KeyValue {
  const char* key;
  const char* value;  // in range and not a default
  std::function<bool(const SolverOptions&)> holds;
};
void PrintTo(const KeyValue& k, std::ostream* os) {
  *os << k.key;
}

class EveryKey : public ::testing::TestWithParam<KeyValue> {};

TEST_P(EveryKey, ReadsWritesAndReadsBack) {
  const auto& k = GetParam();
  const std::string set = std::string("solver.") + k.key + "=" + k.value;
  const SolveScene scene = loadScene(paper("passing.yaml"), {set});
  EXPECT_TRUE(k.holds(scene.solver)) << set;
  const SolveScene again = parseScene(sceneToYaml(scene), "effective.yaml");
  EXPECT_TRUE(k.holds(again.solver)) << sceneToYaml(scene);
  expectSameOptions(again.solver, scene.solver);
  // The closed loop reads the same key in its planner: section.
  const std::string in_planner = std::string("planner.") + k.key + "=" + k.value;
  const sim::ScenarioConfig cfg = sim::loadScenario(bareScenario(), {in_planner});
  EXPECT_TRUE(k.holds(cfg.planner.solver)) << in_planner;
  const std::string yaml = sim::scenarioToYaml(cfg);
  EXPECT_NE(yaml.find(std::string("  ") + k.key + ": "), std::string::npos) << yaml;
}

INSTANTIATE_TEST_SUITE_P(
    Table, EveryKey,
    ::testing::Values(
        KeyValue{"stage_equilibrium", "constraint_preserving",
                 [](const SolverOptions& o) {
                   return o.stage_equilibrium == planner::StageEquilibrium::ConstraintPreserving;
                 }},
        KeyValue{"max_outer_iterations", "7",
                 [](const SolverOptions& o) { return o.max_outer_iterations == 7; }},
        KeyValue{"max_lq_solves", "333",
                 [](const SolverOptions& o) { return o.max_lq_solves == 333; }},
        KeyValue{"tolerance", "2.5e-7",
                 [](const SolverOptions& o) {
                   return o.tol_step == 2.5e-7 && o.tol_feasibility == 2.5e-7 &&
                          o.tol_complementarity == 2.5e-7 && o.tol_dual == 1e-8;
                 }},
        KeyValue{"time_budget_s", "0.125",
                 [](const SolverOptions& o) { return o.time_budget_seconds == 0.125; }},
        KeyValue{"max_step", "0", [](const SolverOptions& o) { return o.max_step == 0.0; }},
        KeyValue{"max_step_growth", "1.5",
                 [](const SolverOptions& o) { return o.max_step_growth == 1.5; }},
        KeyValue{"primal_dual_iterations", "3",
                 [](const SolverOptions& o) { return o.primal_dual_iterations == 3; }},
        KeyValue{"primal_dual_adds", "all",
                 [](const SolverOptions& o) {
                   return o.primal_dual_adds == planner::PrimalDualAdds::AllViolated;
                 }},
        KeyValue{"batch_drops", "true", [](const SolverOptions& o) { return o.batch_drops; }},
        KeyValue{"max_active_set_iterations", "44",
                 [](const SolverOptions& o) { return o.max_active_set_iterations == 44; }},
        KeyValue{"bisect_singular_batches", "true",
                 [](const SolverOptions& o) { return o.bisect_singular_batches; }},
        KeyValue{"max_phase1_exclusions", "5",
                 [](const SolverOptions& o) { return o.max_phase1_exclusions == 5; }},
        KeyValue{"constraint_curvature", "false",
                 [](const SolverOptions& o) { return !o.constraint_curvature; }},
        KeyValue{"max_stalled_iterations", "0",
                 [](const SolverOptions& o) { return o.max_stalled_iterations == 0; }},
        KeyValue{"singular_tol", "1e-9",
                 [](const SolverOptions& o) { return o.lq.singular_tol == 1e-9; }}),
    [](const ::testing::TestParamInfo<KeyValue>& param_info) { return param_info.param.key; });

struct OutOfRange {
  const char* key;
  const char* value;
  const char* expected;  // the range as the error says it
};
void PrintTo(const OutOfRange& k, std::ostream* os) {
  *os << k.key;
}

class OutOfRangeKey : public ::testing::TestWithParam<OutOfRange> {};

TEST_P(OutOfRangeKey, IsAnErrorNamingTheKeyAndTheRange) {
  const auto& k = GetParam();
  for (const std::string section : {"solver", "planner"}) {
    const std::string set = section + "." + k.key + "=" + k.value;
    try {
      if (section == "solver") {
        loadScene(paper("passing.yaml"), {set});
      } else {
        sim::loadScenario(bareScenario(), {set});
      }
      ADD_FAILURE() << "accepted " << set;
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.keyPath(), section + "." + k.key) << e.what();
      EXPECT_EQ(e.location(), "--set " + set) << e.what();
      EXPECT_NE(e.detail().find(std::string("expected ") + k.expected), std::string::npos)
          << e.what();
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, OutOfRangeKey,
    ::testing::Values(OutOfRange{"stage_equilibrium", "open_loop",
                                 "one of nash, constraint_preserving"},
                      OutOfRange{"max_outer_iterations", "0", "a value in [1, 100000]"},
                      OutOfRange{"max_lq_solves", "10000001", "a value in [1, 10000000]"},
                      OutOfRange{"tolerance", "0", "a value > 0 and <= 1"},
                      OutOfRange{"time_budget_s", "-1", "a value in [0, 1e+06]"},
                      OutOfRange{"max_step", "-0.5", "a value in [0, 1e+09]"},
                      OutOfRange{"max_step_growth", "0.5", "a value in [1, 1000]"},
                      OutOfRange{"primal_dual_iterations", "-1", "a value in [0, 100000]"},
                      OutOfRange{"primal_dual_adds", "some", "one of per_run, all"},
                      OutOfRange{"batch_drops", "maybe", "a boolean (true or false)"},
                      OutOfRange{"max_active_set_iterations", "0", "a value in [1, 10000000]"},
                      OutOfRange{"bisect_singular_batches", "2", "a boolean (true or false)"},
                      OutOfRange{"max_phase1_exclusions", "-3", "a value in [0, 10000000]"},
                      OutOfRange{"constraint_curvature", "yes please", "a boolean (true or false)"},
                      OutOfRange{"max_stalled_iterations", "100001", "a value in [0, 100000]"},
                      OutOfRange{"singular_tol", "0.01", "a value in [1e-16, 0.001]"}),
    [](const ::testing::TestParamInfo<OutOfRange>& param_info) { return param_info.param.key; });

TEST(SolverOptionsConfig, AnIntegerKeyBeyondIntIsNotAnInteger) {
  try {
    loadScene(paper("passing.yaml"), {"solver.max_lq_solves=3000000000"});
    FAIL() << "accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(e.detail().find("expected an integer, a value in [1, 10000000]"), std::string::npos)
        << e.what();
  }
}

TEST(SolverOptionsConfig, LibraryOnlyOptionsAreNotKeys) {
  try {
    loadScene(paper("passing.yaml"), {"solver.tol_dual=1e-3"});
    FAIL() << "accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.keyPath(), "solver.tol_dual");
    EXPECT_NE(e.detail().find("unknown key"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mhgame::app
