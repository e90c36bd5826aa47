// The command line's usage errors and exit codes, run on the real binary.
#include <gtest/gtest.h>

#include "tests/app/run_binary.hpp"

namespace mhgame {
namespace {

using testing::runMhgame;

TEST(Cli, HelpListsCommandsAndExitCodes) {
  auto r = runMhgame("--help");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Exit codes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("solve"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--log-level"), std::string::npos) << r.out;
}

TEST(Cli, VersionPrintsVersion) {
  auto r = runMhgame("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("mhgame " MHGAME_VERSION), std::string::npos) << r.out;
}

TEST(Cli, NoSubcommandIsAUsageError) {
  auto r = runMhgame("");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("subcommand"), std::string::npos) << r.err;
}

TEST(Cli, UnknownSubcommandIsAUsageError) {
  auto r = runMhgame("frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("frobnicate"), std::string::npos) << r.err;
}

TEST(Cli, UnknownOptionIsAUsageError) {
  auto r = runMhgame("solve --no-such-option x.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--no-such-option"), std::string::npos) << r.err;
}

TEST(Cli, BadLogLevelNamesAllowedValues) {
  auto r = runMhgame("--log-level loud solve x.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("loud"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("debug"), std::string::npos) << r.err;
}

TEST(Cli, BadBenchSeedRangeIsAUsageErrorBeforeAnyEpisodeRuns) {
  for (const char* bad : {"5-3", "1-x", "-4", "1-2-3", "12345678901"}) {
    auto r = runMhgame(std::string("bench closed-loop --seeds ") + bad + " --out /nonexistent/out");
    EXPECT_EQ(r.code, 2) << bad << ": " << r.err;
    EXPECT_NE(r.err.find("--seeds '" + std::string(bad) + "'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("FIRST-LAST"), std::string::npos) << r.err;
  }
}

// SUMO driving the ego has no replans: the bench reports its real-time factor, with "-" for
// the latency (it stopped with a JSON type error on the null latency before).
TEST(Cli, BenchClosedLoopOfTheSumoVariantHasNoLatency) {
  const std::string out = ::testing::TempDir() + "bench-sumo-variant";
  auto r = runMhgame(std::string("bench closed-loop --config ") + MHGAME_SOURCE_DIR +
                     "/configs/sumo/highway.yaml --seeds 1-2 --set planner.variant=sumo --set "
                     "episode.duration_s=3 --out " +
                     out);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("| highway | 1 | completed |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| 0 | - | - | - | 0 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| highway | all 2 |"), std::string::npos) << r.out;
}

TEST(Cli, MissingConfigFileIsAConfigError) {
  auto r = runMhgame("solve /nonexistent/scene.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/nonexistent/scene.yaml"), std::string::npos) << r.err;
}

TEST(Cli, MalformedSetIsAConfigError) {
  auto r = runMhgame(std::string("solve ") + MHGAME_SOURCE_DIR +
                     "/configs/paper/passing.yaml --set solver.max_outer_iterations");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("key.path=value"), std::string::npos) << r.err;
}

TEST(Cli, BadOverrideValueNamesTheOverride) {
  auto r = runMhgame(std::string("solve ") + MHGAME_SOURCE_DIR +
                     "/configs/paper/passing.yaml --set solver.max_outer_iterations=-1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--set solver.max_outer_iterations=-1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("[1, 100000]"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace mhgame
