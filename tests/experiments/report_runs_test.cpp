// "Runs to look at" (experiments/report_runs.hpp): which runs of a group are picked, in which
// order and each once, and how their pages are linked from the report's folder.
#include "experiments/report_runs.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/app/run_binary.hpp"

namespace mhgame::sim {
namespace {

using mhgame::testing::ScopedTempDir;

RunRecord run(int seed, const std::string& prior, const std::string& status,
              std::vector<std::pair<std::string, std::optional<double>>> metrics) {
  RunRecord r;
  r.seed = seed;
  r.variant = "game";
  r.params = {{"prior", prior}};
  r.status = status;
  r.end_reason = status == "ok" ? "completed" : "timeout";
  r.run_dir = "runs/p" + prior + "_s" + std::to_string(seed);
  r.metrics = std::move(metrics);
  return r;
}

TEST(RunsToLookAt, PicksFailuresCollisionsThenTheWorstRunsEachOnce) {
  const std::vector<RunRecord> runs = {
      run(1, "0.5", "ok",
          {{"no_plan_share", 0.02}, {"min_gap_m", 3.0}, {"follower_decel_max_mps2", 2.0}}),
      run(2, "0.5", "ok", {{"collisions", 1}, {"collisions_ego_at_fault", 1}, {"min_gap_m", -1.0}}),
      run(3, "0.5", "timeout", {}),
      run(4, "0.5", "ok",
          {{"no_plan_share", 0.0}, {"min_gap_m", 5.0}, {"follower_decel_max_mps2", 4.5}}),
      run(5, "0.9", "ok", {{"no_plan_share", 0.0}, {"min_gap_m", 7.0}}),
  };
  const auto picked = runsToLookAt(runs, "prior");
  ASSERT_EQ(picked.size(), 5u);
  // Group 0.5: the timeout, the collision, the most no-plan replans (seed 1); the smallest gap
  // is the collision's, listed already, so it gets no second row; then the hardest braking.
  EXPECT_EQ(picked[0].seed, 3);
  EXPECT_EQ(picked[0].why, "timeout (timeout)");
  EXPECT_EQ(picked[1].seed, 2);
  EXPECT_EQ(picked[1].why, "collision: 1 ego_at_fault");
  EXPECT_EQ(picked[2].seed, 1);
  EXPECT_EQ(picked[2].why, "no solver plan in 2.0 % of replans (longest streak 0)");
  EXPECT_EQ(picked[3].seed, 4);
  EXPECT_EQ(picked[3].why, "hardest follower braking, 4.50 m/s^2");
  // Group 0.9: no no-plan replan, so the smallest gap only (its one run).
  EXPECT_EQ(picked[4].param_value, "0.9");
  EXPECT_EQ(picked[4].why, "smallest gap, 7.00 m");
  EXPECT_EQ(runsToLookAt(runs, "prior", 1).size(), 2u);  // one per group
}

TEST(RunsToLookAt, LinksAPageRelativeToTheReportOrSaysHowToMakeIt) {
  ScopedTempDir dir("runs-to-look-at");
  namespace fs = std::filesystem;
  const std::string db_dir = dir.path() + "/sweep";
  fs::create_directories(db_dir + "/runs/with");
  fs::create_directories(db_dir + "/runs/without");
  std::ofstream(db_dir + "/runs/with/episode.html") << "<!DOCTYPE html>";
  std::vector<RunToLookAt> runs = {{"0.5", "game", 1, "runs/with", "smallest gap, 1.00 m"},
                                   {"0.5", "game", 2, "runs/without", "collision"}};
  const std::string md = runsToLookAtMarkdown(runs, "prior", db_dir, db_dir + "/report");
  EXPECT_NE(md.find("| 0.5 | game | 1 | smallest gap, 1.00 m | "
                    "[episode.html](../runs/with/episode.html) |"),
            std::string::npos)
      << md;
  EXPECT_NE(
      md.find("| 0.5 | game | 2 | collision | none yet: `mhgame view " + db_dir + "/runs/without`"),
      std::string::npos)
      << md;
}

}  // namespace
}  // namespace mhgame::sim
