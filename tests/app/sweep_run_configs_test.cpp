// The shipped sweep files (configs/sweeps) against the real runner's config: every parameter set
// and variant must load as an `mhgame run` scenario, and a bad value is located in the sweep file.
// Here rather than in experiments_tests because it needs the scenario loader of mhgame_sim.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/config.hpp"
#include "experiments/sweep_config.hpp"
#include "sim/scenario_config.hpp"

namespace mhgame::sim {
namespace {

// The sweep files under configs/sweeps.
constexpr const char* kShippedSweeps[] = {"politeness-smoke.yaml", "politeness.yaml",
                                          "politeness-onramp.yaml", "robustness.yaml",
                                          "robustness-smoke.yaml"};

TEST(SweepConfig, ShippedSweepsPassTheRunnersDryParse) {
  // Every parameter set and variant of the shipped sweeps is a valid `mhgame run` config.
  const RunConfigCheck real = [](const std::string& base, const std::vector<std::string>& ov) {
    (void)loadScenario(base, ov);
  };
  for (const char* name : kShippedSweeps) {
    const SweepSpec s = loadSweep(std::string(MHGAME_SOURCE_DIR) + "/configs/sweeps/" + name);
    EXPECT_NO_THROW(checkRunConfigs(s, real)) << name;
  }
  // A value the runner rejects is located at the grid key of the sweep file.
  SweepSpec s = loadSweep(std::string(MHGAME_SOURCE_DIR) + "/configs/sweeps/politeness-smoke.yaml");
  s.grid[0].values.push_back("1.5");
  try {
    checkRunConfigs(s, real);
    FAIL() << "1.5 accepted as a probability";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("politeness-smoke.yaml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("lane_change_prior=1.5"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mhgame::sim
