// Scene configs: the paper's files load with the agents the paper names; bad scene input is an
// error naming the key (and, through the binary, exit code 2).
#include "app/scene_config.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "tests/app/run_binary.hpp"

namespace mhgame::app {
namespace {

std::string paper(const std::string& name) {
  return std::string(MHGAME_SOURCE_DIR) + "/configs/paper/" + name;
}

TEST(SceneConfig, PaperConfigsHaveThePapersAgents) {
  EXPECT_EQ(agentNames(loadScene(paper("passing.yaml"), {})),
            (std::vector<std::string>{"ego", "red_stay", "red_lane_change", "green"}));
  for (const char* f : {"lane-change.yaml", "lane-change-fine.yaml", "double-lane-change.yaml"})
    EXPECT_EQ(agentNames(loadScene(paper(f), {})),
              (std::vector<std::string>{"ego", "red_slow", "red_fast", "green"}))
        << f;
}

TEST(SceneConfig, ProbabilitiesAndPolitenessFollowThePMap) {
  auto s = toScene(loadScene(paper("passing.yaml"), {"p.lane_change=0.75"}));
  ASSERT_EQ(s.others.size(), 3u);
  EXPECT_DOUBLE_EQ(*s.others[0].p, 0.25);                 // red_stay: 1 - p
  EXPECT_DOUBLE_EQ(s.others[1].politenessWeight(), 3.0);  // 0.75 / 0.25
  EXPECT_DOUBLE_EQ(s.others[0].politenessWeight(), 1.0 / 3);
  EXPECT_DOUBLE_EQ(s.others[2].politenessWeight(), 0.0);  // green: certain, weight 0
  // The lane-change replica inherits red's cost and overrides its terminal lane and guess.
  EXPECT_DOUBLE_EQ(s.others[1].spec.control_weights[1], 10.0);
  EXPECT_DOUBLE_EQ(*s.others[1].spec.terminal_lateral, -2.0);
  EXPECT_DOUBLE_EQ((*s.others[1].spec.guess_state)[2], -0.1);
  EXPECT_FALSE(s.others[0].avoids_ego);
  EXPECT_EQ(s.others[0].spec.avoid, std::vector<std::string>{"green"});
}

TEST(SceneConfig, ExplicitPolitenessOverridesTheOdds) {
  auto s = toScene(loadScene(paper("double-lane-change.yaml"), {}));
  EXPECT_NEAR(s.others[0].politenessWeight(), 0.01 / 0.99, 1e-15);  // red_slow: (1-p1)/p1... odds
  // The authors' choice: the slow replica's weight set to 0 explicitly.
  std::string text = testing::readFile(paper("double-lane-change.yaml"));
  const std::string from = "    p: 1-red_fast\n";
  text.replace(text.find(from), from.size(), from + "    politeness: 0\n");
  auto s0 = toScene(parseScene(text, "c.yaml"));
  EXPECT_DOUBLE_EQ(s0.others[0].politenessWeight(), 0.0);
  EXPECT_NEAR(s0.others[1].politenessWeight(), 99.0, 1e-9);
}

struct BadScene {
  const char* label;
  std::vector<std::string> overrides;
  std::string key_path;
  std::string part;
};
void PrintTo(const BadScene& b, std::ostream* os) {
  *os << b.label;
}

class BadScenes : public ::testing::TestWithParam<BadScene> {};

TEST_P(BadScenes, NameTheKey) {
  const auto& b = GetParam();
  try {
    loadScene(paper("passing.yaml"), b.overrides);
    FAIL() << "accepted: " << b.label;
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.keyPath(), b.key_path) << e.what();
    EXPECT_NE(std::string(e.what()).find(b.part), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, BadScenes,
    ::testing::Values(
        BadScene{"p_one", {"p.lane_change=1"}, "p.lane_change", "strictly inside (0, 1)"},
        BadScene{"p_zero", {"p.lane_change=0"}, "p.lane_change", "strictly inside (0, 1)"},
        BadScene{"sum_above_one",
                 {"hypotheses=[{car: red, name: a, p: 0.6}, {car: red, name: b, p: 0.6}]"},
                 "hypotheses[1].p",
                 "sum to 1.2"},
        BadScene{"unknown_avoid", {"ego.avoid=[blue]"}, "ego.avoid[0]", "unknown agent 'blue'"},
        BadScene{"hypothesis_without_car",
                 {"hypotheses=[{name: a, p: 0.5}]"},
                 "hypotheses[0].car",
                 "missing required key"},
        BadScene{"hypothesis_unknown_car",
                 {"hypotheses=[{car: blue, name: a, p: 0.5}]"},
                 "hypotheses[0].car",
                 "unknown car 'blue'"},
        BadScene{"unknown_p_name",
                 {"hypotheses=[{car: red, name: a, p: fast}]"},
                 "hypotheses[0].p",
                 "neither a number nor a name"},
        BadScene{"misspelt_p_name_in_a_set",
                 {"p.lane_chnge=0.99"},
                 "p.lane_chnge",
                 "--set p.lane_chnge=0.99: p.lane_chnge: no hypothesis uses the probability "
                 "'lane_chnge' (the names the hypotheses use: lane_change)"},
        BadScene{"bad_component",
                 {"ego.bounds=[{component: p_up, min: 0}]"},
                 "ego.bounds[0].component",
                 "one of p_lat"},
        BadScene{"bad_state_length", {"ego.state=[1, 2]"}, "ego.state", "a list of 4 numbers"},
        BadScene{"bad_integrator", {"integrator=rk4"}, "integrator", "explicit_euler"},
        BadScene{"bad_concept",
                 {"solver.stage_equilibrium=open_loop"},
                 "solver.stage_equilibrium",
                 "constraint_preserving"}),
    [](const ::testing::TestParamInfo<BadScene>& param_info) { return param_info.param.label; });

TEST(SceneConfig, BadSceneExitsWithCode2AndNamesTheKey) {
  auto r = testing::runMhgame("solve " + paper("passing.yaml") + " --set p.lane_change=1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("p.lane_change"), std::string::npos) << r.err;
}

TEST(SceneConfig, ComparePChecksEveryValueBeforeTheFirstSolve) {
  const testing::ScopedTempDir tmp("compare-p");
  auto r = testing::runMhgame("solve " + paper("passing.yaml") +
                              " --compare-p lane_change=0.5,7 --out " + tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--compare-p lane_change=0.5,7: p.lane_change: value '7': expected a "
                       "probability strictly inside (0, 1)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp.path() + "/p_lane_change-0.5")) << "solved 0.5 first";
}

TEST(SceneConfig, ANanProbabilityIsNamedAsAProbability) {
  try {
    loadScene(paper("passing.yaml"), {"p.lane_change=.nan"});
    FAIL() << "accepted a NaN probability";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.keyPath(), "p.lane_change");
    EXPECT_NE(std::string(e.what()).find("strictly inside (0, 1)"), std::string::npos) << e.what();
  }
}

TEST(SceneConfig, EffectiveConfigRoundTrips) {
  auto c = loadScene(paper("passing.yaml"), {"p.lane_change=0.25"});
  auto again = parseScene(sceneToYaml(c), "effective.yaml");
  EXPECT_EQ(sceneToYaml(again), sceneToYaml(c));
  EXPECT_EQ(agentNames(again), agentNames(c));
}

}  // namespace
}  // namespace mhgame::app
