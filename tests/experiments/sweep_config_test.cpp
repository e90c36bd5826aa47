// Sweep files: validation before any run (file:line:col errors), expansion into runs, run keys,
// config hashes, worker command lines.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "experiments/sweep_config.hpp"

#ifndef MHGAME_SOURCE_DIR
#define MHGAME_SOURCE_DIR MHGAME_TEST_DATA_DIR "/.."
#endif

namespace mhgame::sim {
namespace {

const std::string kData = std::string(MHGAME_TEST_DATA_DIR) + "/experiments/data";

std::string origin() {
  return kData + "/inline_sweep.yaml";
}  // resolves base: relative to data/

SweepSpec parse(const std::string& text) {
  return parseSweep(text, origin());
}

std::string errorOf(const std::string& text) {
  try {
    parse(text);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kValid =
    "name: t\n"
    "base: sweep_base.yaml\n"
    "grid:\n"
    "  hypotheses.lane_change_prior: [0.1, 0.5, 0.9]\n"
    "  planner.politeness: [1, 2]\n"
    "seeds: {first: 10, count: 3}\n"
    "variants: [game, sumo]\n"
    "set: [sim.duration_s=30]\n";

TEST(SweepConfig, ReadsAValidSweep) {
  const SweepSpec s = parse(kValid);
  EXPECT_EQ(s.name, "t");
  ASSERT_EQ(s.grid.size(), 2u);
  EXPECT_EQ(s.grid[0].key, "hypotheses.lane_change_prior");
  EXPECT_EQ(s.grid[0].values, (std::vector<std::string>{"0.1", "0.5", "0.9"}));
  EXPECT_EQ(s.base_path, kData + "/sweep_base.yaml");
  EXPECT_EQ(*s.seeds.count, 3);
}

TEST(SweepConfig, ExpandsTheGridInADeterministicOrder) {
  const auto runs = expandRuns(parse(kValid));
  ASSERT_EQ(runs.size(), 3u * 2u * 2u * 3u);
  std::set<std::string> keys, dirs;
  for (const auto& r : runs) {
    keys.insert(r.run_key);
    dirs.insert(r.dir_name);
  }
  EXPECT_EQ(keys.size(), runs.size());
  EXPECT_EQ(dirs.size(), runs.size());
  EXPECT_EQ(runs[0].run_key,
            "variant=game;seed=10;hypotheses.lane_change_prior=0.1;planner.politeness=1");
  EXPECT_EQ(runs[0].overrides,
            (std::vector<std::string>{"sim.duration_s=30", "hypotheses.lane_change_prior=0.1",
                                      "planner.politeness=1", "planner.variant=game"}));
  EXPECT_EQ(runs[1].seed, 11);
  EXPECT_EQ(runs[3].variant, "sumo");
  EXPECT_EQ(runs[6].params[1].second, "2");
  // Same inputs, same hashes; every run differs.
  const auto again = expandRuns(parse(kValid));
  EXPECT_EQ(again[5].config_hash, runs[5].config_hash);
  EXPECT_NE(runs[0].config_hash, runs[1].config_hash);
}

TEST(SweepConfig, PointsCombineWithTheGrid) {
  const auto runs =
      expandRuns(parse("base: sweep_base.yaml\n"
                       "grid: {hypotheses.lane_change_prior: [0.1, 0.9]}\n"
                       "points:\n  - {planner.politeness: 1, hypotheses.speed_prior: 0.2}\n"
                       "  - {planner.politeness: 3, hypotheses.speed_prior: 0.8}\n"
                       "seeds: {first: 1, last: 2}\n"));
  ASSERT_EQ(runs.size(), 2u * 2u * 1u * 2u);
  EXPECT_EQ(runs[2].params.size(), 3u);
  EXPECT_EQ(runs[2].params[1], (std::pair<std::string, std::string>{"planner.politeness", "3"}));
}

TEST(SweepConfig, UnknownTopLevelKeyNamesFileLineColumn) {
  const std::string e = errorOf(std::string(kValid) + "timeout: 5\n");
  EXPECT_NE(e.find("inline_sweep.yaml:9:1"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("timeout_s"), std::string::npos) << e;  // did you mean
}

TEST(SweepConfig, EmptyGridIsAnError) {
  EXPECT_NE(errorOf("base: sweep_base.yaml\nseeds: {first: 1, count: 2}\n").find("empty grid"),
            std::string::npos);
  const std::string e =
      errorOf("base: sweep_base.yaml\ngrid: {planner.politeness: []}\nseeds: {count: 2}\n");
  EXPECT_NE(e.find("no values"), std::string::npos) << e;
  EXPECT_NE(e.find(":2:"), std::string::npos) << e;
}

TEST(SweepConfig, AGridKeyWrittenTwiceIsAnErrorNotALostAxis) {
  // Kept silently, the second axis would vanish: one run planned instead of two.
  const std::string e = errorOf(
      "name: t\nbase: sweep_base.yaml\ngrid:\n  hypotheses.lane_change_prior: [0.1, 0.9]\n"
      "  hypotheses.lane_change_prior: [0.5]\nseeds: {first: 1, count: 1}\n");
  EXPECT_NE(e.find("inline_sweep.yaml:5:3: grid.hypotheses.lane_change_prior: duplicate key"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("line 4"), std::string::npos) << e;
}

TEST(SweepConfig, EmptySeedRangeIsAnError) {
  const std::string g = "base: sweep_base.yaml\ngrid: {planner.politeness: [1]}\n";
  EXPECT_NE(errorOf(g + "seeds: {first: 5, count: 0}\n").find("seed range is empty"),
            std::string::npos);
  EXPECT_NE(errorOf(g + "seeds: {first: 5, last: 4}\n").find("seed range is empty"),
            std::string::npos);
  EXPECT_NE(errorOf(g).find("missing required key"), std::string::npos);
}

TEST(SweepConfig, UnknownGridKeyIsCheckedAgainstTheBase) {
  const std::string e = errorOf(
      "base: sweep_base.yaml\ngrid:\n  hypotheses.lane_chnage_prior: [0.1]\nseeds: {count: 1}\n");
  EXPECT_NE(e.find("unknown grid key"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'hypotheses.lane_change_prior'"), std::string::npos) << e;
  EXPECT_NE(e.find("inline_sweep.yaml:3:3"), std::string::npos) << e;
  // A section is not a value.
  EXPECT_NE(errorOf("base: sweep_base.yaml\ngrid: {hypotheses: [1]}\nseeds: {count: 1}\n")
                .find("section"),
            std::string::npos);
  // planner.variant belongs to variants:
  EXPECT_NE(errorOf("base: sweep_base.yaml\ngrid: {planner.variant: [game]}\nseeds: {count: 1}\n")
                .find("variants"),
            std::string::npos);
}

TEST(SweepConfig, CustomKeyCheckReplacesTheDefault) {
  std::vector<std::string> seen;
  const SweepSpec s = parseSweep(
      "base: sweep_base.yaml\ngrid: {not.in.base: [1, 2]}\nseeds: {count: 1}\n", origin(), {},
      [&](const std::string&, const std::vector<std::string>& keys) { seen = keys; });
  EXPECT_EQ(seen, std::vector<std::string>{"not.in.base"});
  EXPECT_EQ(expandRuns(s).size(), 2u);
}

TEST(SweepConfig, UnknownVariantAndMissingBase) {
  const std::string g = "grid: {planner.politeness: [1]}\nseeds: {count: 1}\n";
  const std::string e = errorOf("base: sweep_base.yaml\n" + g + "variants: [game, ignroe]\n");
  EXPECT_NE(e.find("did you mean 'ignore'"), std::string::npos) << e;
  EXPECT_NE(errorOf("base: nothing-here.yaml\n" + g).find("does not exist"), std::string::npos);
}

TEST(SweepConfig, OverridesOfTheSweepFile) {
  const SweepSpec s = parseSweep(kValid, origin(), {"timeout_s=5", "seeds.count=1"});
  EXPECT_DOUBLE_EQ(s.timeout_s, 5);
  EXPECT_EQ(expandRuns(s).size(), 12u);
}

TEST(SweepConfig, WorkerCommandLine) {
  SweepSpec s = parse(kValid);
  const auto runs = expandRuns(s);
  auto argv = workerArgv(s, runs[0], "/out/r0", "/bin/mhgame");
  ASSERT_GE(argv.size(), 6u);
  EXPECT_EQ(argv[0], "/bin/mhgame");
  EXPECT_EQ(argv[1], "run");
  EXPECT_EQ(argv[2], s.base_path);
  EXPECT_EQ(argv[3], "--seed");
  EXPECT_EQ(argv[4], "10");
  EXPECT_EQ(argv.back(), "/out/r0");
  s.command = {"../fake_worker.sh", "--sleep", "1"};
  argv = workerArgv(s, runs[0], "/out/r0", "/bin/mhgame");
  EXPECT_EQ(argv[0], std::string(MHGAME_TEST_DATA_DIR) + "/experiments/fake_worker.sh");
  EXPECT_EQ(argv[3], "run");
}

// `scenarios:` instead of `base:`: every parameter set runs on each named scenario.
const char* kTwoScenarios =
    "name: t\n"
    "scenarios:\n"
    "  straight: sweep_base.yaml\n"
    "  curved: sweep_base_b.yaml\n"
    "grid:\n"
    "  hypotheses.lane_change_prior: [0.01, 0.99]\n"
    "seeds: {first: 1, count: 2}\n"
    "set: [sim.duration_s=30]\n";

TEST(SweepConfig, ScenariosRunEveryParameterSetOnEachBase) {
  const SweepSpec s = parse(kTwoScenarios);
  ASSERT_EQ(s.scenarios.size(), 2u);
  EXPECT_EQ(s.scenarios[1].name, "curved");
  EXPECT_EQ(s.scenarios[1].path, kData + "/sweep_base_b.yaml");
  const auto runs = expandRuns(s);
  ASSERT_EQ(runs.size(), 2u * 2u * 1u * 2u);
  // Scenario first, then the grid, variant and seed; the scenario is the first parameter.
  EXPECT_EQ(runs[0].run_key,
            "variant=game;seed=1;scenario=straight;hypotheses.lane_change_prior=0.01");
  EXPECT_EQ(runs[4].run_key,
            "variant=game;seed=1;scenario=curved;hypotheses.lane_change_prior=0.01");
  EXPECT_EQ(runs[7].params, (std::vector<std::pair<std::string, std::string>>{
                                {"scenario", "curved"}, {"hypotheses.lane_change_prior", "0.99"}}));
  EXPECT_EQ(runs[0].base_path, kData + "/sweep_base.yaml");
  EXPECT_EQ(runs[4].base_path, kData + "/sweep_base_b.yaml");
  // The scenario is not a config override of the worker; it picks the file the worker runs.
  EXPECT_EQ(runs[4].overrides,
            (std::vector<std::string>{"sim.duration_s=30", "hypotheses.lane_change_prior=0.01",
                                      "planner.variant=game"}));
  const auto argv = workerArgv(s, runs[4], "/out/r4", "/bin/mhgame");
  EXPECT_EQ(argv[2], kData + "/sweep_base_b.yaml");
  EXPECT_NE(runs[0].dir_name.find("scenario=straight"), std::string::npos) << runs[0].dir_name;
  // The same overrides and seed on another file are another config.
  EXPECT_EQ(runs[0].overrides, runs[4].overrides);
  EXPECT_NE(runs[0].config_hash, runs[4].config_hash);
  std::set<std::string> keys, dirs;
  for (const auto& r : runs) {
    keys.insert(r.run_key);
    dirs.insert(r.dir_name);
  }
  EXPECT_EQ(keys.size(), runs.size());
  EXPECT_EQ(dirs.size(), runs.size());
}

TEST(SweepConfig, ScenariosAreEachCheckedBeforeAnyRun) {
  std::vector<std::string> key_checked, run_checked;
  const SweepSpec s = parseSweep(kTwoScenarios, origin(), {},
                                 [&](const std::string& base, const std::vector<std::string>&) {
                                   key_checked.push_back(base);
                                 });
  EXPECT_EQ(key_checked,
            (std::vector<std::string>{kData + "/sweep_base.yaml", kData + "/sweep_base_b.yaml"}));
  checkRunConfigs(s, [&](const std::string& base, const std::vector<std::string>&) {
    run_checked.push_back(base);
  });
  EXPECT_EQ(run_checked.size(), 2u * 2u);  // scenarios x parameter sets x variants
  EXPECT_EQ(run_checked.back(), kData + "/sweep_base_b.yaml");
  // A rejection names the scenario file it came from.
  try {
    checkRunConfigs(s, [](const std::string& base, const std::vector<std::string>&) {
      if (base.find("_b.yaml") != std::string::npos)
        throw config::ConfigError("x", "hypotheses.lane_change_prior", "out of range");
    });
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sweep_base_b.yaml (with hypotheses.lane_change_prior="),
              std::string::npos)
        << e.what();
  }
}

TEST(SweepConfig, BadScenariosAreErrorsThatNameTheKey) {
  const std::string rest = "grid: {planner.politeness: [1]}\nseeds: {count: 1}\n";
  std::string e = errorOf("base: sweep_base.yaml\nscenarios: {a: sweep_base.yaml}\n" + rest);
  EXPECT_NE(e.find("not both"), std::string::npos) << e;
  EXPECT_NE(e.find("inline_sweep.yaml:2:"), std::string::npos) << e;
  e = errorOf(rest);
  EXPECT_NE(e.find("missing required key"), std::string::npos) << e;
  EXPECT_NE(e.find("scenarios:"), std::string::npos) << e;
  e = errorOf("scenarios: {}\n" + rest);
  EXPECT_NE(e.find("empty"), std::string::npos) << e;
  e = errorOf("scenarios:\n  a: sweep_base.yaml\n  b: nothing-here.yaml\n" + rest);
  EXPECT_NE(e.find("inline_sweep.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("scenarios.b"), std::string::npos) << e;
  EXPECT_NE(e.find("does not exist"), std::string::npos) << e;
  e = errorOf("scenarios:\n  \"a/b\": sweep_base.yaml\n" + rest);
  EXPECT_NE(e.find("letters, digits"), std::string::npos) << e;
  e = errorOf("scenarios: {a: sweep_base.yaml}\ngrid: {scenario: [x]}\nseeds: {count: 1}\n");
  EXPECT_NE(e.find("cannot also be a grid or point key"), std::string::npos) << e;
  e = errorOf("scenarios: {a: sweep_base.yaml, b: sweep_base.yaml, a: sweep_base_b.yaml}\n" + rest);
  EXPECT_NE(e.find("duplicate key"), std::string::npos) << e;
}

// The sweep files under configs/sweeps.
constexpr const char* kShippedSweeps[] = {"politeness-smoke.yaml", "politeness.yaml",
                                          "politeness-onramp.yaml", "robustness.yaml",
                                          "robustness-smoke.yaml"};

TEST(SweepConfig, ShippedSweepsParseStructurally) {
  // configs/sweeps/*.yaml against the runner contract; the grid key is checked by the real
  // runner's config once it exists, so only the structure is checked here.
  const auto none = [](const std::string&, const std::vector<std::string>&) {};
  for (const char* name : kShippedSweeps) {
    const std::string path = std::string(MHGAME_SOURCE_DIR) + "/configs/sweeps/" + name;
    std::ifstream in(path);
    ASSERT_TRUE(in) << path;
    std::stringstream ss;
    ss << in.rdbuf();
    // The base may not exist yet in a partial checkout: point it at the test base.
    SweepSpec s;
    try {
      s = parseSweep(ss.str(), path, {}, none);
    } catch (const config::ConfigError& e) {
      if (std::string(e.what()).find("does not exist") == std::string::npos) throw;
      s = parseSweep(ss.str(), path, {"base=" + kData + "/sweep_base.yaml"}, none);
    }
    if (std::string(name) == "politeness.yaml") {
      EXPECT_EQ(expandRuns(s).size(), 7u * 20u * 5u);
    }
    if (std::string(name) == "politeness-onramp.yaml") {
      EXPECT_EQ(expandRuns(s).size(), 3u * 20u * 2u);
    }
    if (std::string(name) == "robustness.yaml") {
      // Issue #35's targets: 4 networks x 3 priors x 40 seeds, the game planner.
      const auto runs = expandRuns(s);
      EXPECT_EQ(runs.size(), 4u * 3u * 40u);
      std::set<std::string> networks;
      for (const auto& r : runs) networks.insert(r.params.at(0).second);
      EXPECT_EQ(networks, (std::set<std::string>{"highway", "onramp", "lanedrop", "curved"}));
    }
  }
}

}  // namespace
}  // namespace mhgame::sim
