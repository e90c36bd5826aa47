// `mhgame sweep` end to end with the fake worker (tests/experiments/fake_worker.sh): row counts
// with
// --jobs 2, crashes and timeouts recorded, SIGKILL then --resume, no duplicates, and the errors
// (bad sweep file before any run, foreign database, read-only or full disk).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "experiments/folder_lock.hpp"
#include "experiments/results_db.hpp"
#include "tests/app/run_binary.hpp"
#include "tests/experiments/batch_test_util.hpp"

namespace mhgame::sim {
namespace {
namespace fs = std::filesystem;
using testing::runMhgame;

class SweepRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::makeTempDir("sweep"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string dir_;
};

TEST_F(SweepRunnerTest, SmokeSweepWithTwoJobsGivesEightRows) {
  const std::string sweep = writeSweep(dir_, sweepText(""));
  const auto r = runMhgame("sweep " + sweep + " --jobs 2 --out " + dir_ + "/out");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rs = rows(dir_ + "/out");
  ASSERT_EQ(rs.size(), 8u);
  std::set<std::string> keys;
  for (const auto& row : rs) {
    keys.insert(row.run_key);
    EXPECT_EQ(row.status, "ok") << row.run_key;
    EXPECT_EQ(row.sumo_version, "1.15.0");
    EXPECT_TRUE(row.metric("min_gap_m").has_value());
    EXPECT_FALSE(row.config_json.empty());
    EXPECT_TRUE(fs::exists(dir_ + "/out/" + row.run_dir + "/run.log")) << row.run_dir;
    EXPECT_TRUE(fs::exists(dir_ + "/out/" + row.run_dir + "/summary.json"));
  }
  EXPECT_EQ(keys.size(), 8u);
  // Not a terminal: plain progress lines.
  EXPECT_NE(r.err.find("[8/8]"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("8/8 done, 0 failed"), std::string::npos) << r.err;
}

TEST_F(SweepRunnerTest, RunningTwiceOrResumingNeverDuplicatesRows) {
  const std::string sweep = writeSweep(dir_, sweepText(""));
  const std::string out = dir_ + "/out";
  ASSERT_EQ(runMhgame("sweep " + sweep + " --jobs 2 --out " + out).code, 0);
  const std::string first = dumpTable(out + "/results.sqlite");
  ASSERT_EQ(runMhgame("sweep " + sweep + " --jobs 2 --out " + out).code, 0);
  EXPECT_EQ(dumpTable(out + "/results.sqlite"), first);
  const auto r = runMhgame("sweep " + sweep + " --resume --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("8 already finished, 0 to run"), std::string::npos) << r.err;
  EXPECT_EQ(dumpTable(out + "/results.sqlite"), first);
  EXPECT_EQ(rows(out).size(), 8u);
}

TEST_F(SweepRunnerTest, ACrashingRunIsRecordedAndTheOthersFinish) {
  const std::string sweep = writeSweep(
      dir_, sweepText("--abort-on, hypotheses.lane_change_prior=0.9, --fail-on, seed=2"));
  const auto r = runMhgame("sweep " + sweep + " --jobs 2 --out " + dir_ + "/out");
  ASSERT_EQ(r.code, 0) << r.err;
  int crashed = 0, failed = 0, ok = 0;
  for (const auto& row : rows(dir_ + "/out")) {
    if (row.end_reason == "crash_SIGABRT") {
      ++crashed;
      EXPECT_EQ(row.status, "failed");
      EXPECT_NE(row.log_tail.find("injected abort"), std::string::npos) << row.log_tail;
      EXPECT_FALSE(row.exit_code.has_value());
    } else if (row.end_reason == "sumo_error") {
      ++failed;
      EXPECT_EQ(row.status, "failed");
      EXPECT_EQ(*row.exit_code, 1);
      EXPECT_TRUE(row.metric("min_gap_m").has_value());  // metrics of a failed run are kept
    } else {
      ++ok;
      EXPECT_EQ(row.status, "ok");
      EXPECT_TRUE(row.log_tail.empty());
    }
  }
  EXPECT_EQ(crashed, 4);
  EXPECT_EQ(failed, 2);
  EXPECT_EQ(ok, 2);
  EXPECT_NE(r.err.find("FAILED"), std::string::npos);
}

TEST_F(SweepRunnerTest, AHangingRunTimesOut) {
  const std::string sweep = writeSweep(dir_, sweepText("--hang-on, seed=2", "") + "");
  const auto t0 = std::chrono::steady_clock::now();
  const auto r =
      runMhgame("sweep " + sweep + " --set timeout_s=0.5 --jobs 2 --out " + dir_ + "/out");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err;
  int timeouts = 0;
  for (const auto& row : rows(dir_ + "/out")) {
    if (row.seed == 2) {
      EXPECT_EQ(row.status, "timeout");
      EXPECT_EQ(row.end_reason, "timeout");
      EXPECT_NE(row.log_tail.find("injected hang"), std::string::npos) << row.log_tail;
      ++timeouts;
    } else {
      EXPECT_EQ(row.status, "ok");
    }
  }
  EXPECT_EQ(timeouts, 4);
  EXPECT_LT(wall, 10.0);
}

TEST_F(SweepRunnerTest, SigkillMidwayThenResumeGivesTheUninterruptedTable) {
  const std::string text = sweepText("--sleep, 0.3");
  const std::string sweep = writeSweep(dir_, text);
  // Reference: uninterrupted.
  ASSERT_EQ(runMhgame("sweep " + sweep + " --jobs 2 --out " + dir_ + "/ref").code, 0);
  // Interrupted: SIGKILL the orchestrator after about two rounds of runs.
  const std::string out = dir_ + "/out";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string log = dir_ + "/killed.log";
    freopen(log.c_str(), "w", stderr);
    execl(MHGAME_BINARY, MHGAME_BINARY, "sweep", sweep.c_str(), "--jobs", "2", "--out", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until at least one row is committed, then kill.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  std::size_t stored = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(out + "/results.sqlite")) continue;
    try {
      stored = rows(out).size();
    } catch (const std::exception&) {
      continue;  // created but not initialised yet
    }
    if (stored >= 2) break;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  stored = rows(out).size();
  ASSERT_GE(stored, 1u);
  ASSERT_LT(stored, 8u) << "the sweep finished before it was killed";
  const auto r = runMhgame("sweep " + sweep + " --jobs 2 --resume --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find(std::to_string(stored) + " already finished"), std::string::npos) << r.err;
  EXPECT_EQ(dumpTable(out + "/results.sqlite"), dumpTable(dir_ + "/ref/results.sqlite"));
  EXPECT_EQ(rows(out).size(), 8u);
}

TEST_F(SweepRunnerTest, BadSweepFilesFailBeforeAnyRun) {
  const std::string out = dir_ + "/out";
  std::string text = sweepText("");
  text.replace(text.find("lane_change_prior:"), 18, "lane_chnage_prior:");
  auto r = runMhgame("sweep " + writeSweep(dir_, text) + " --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("sweep.yaml:4:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean 'hypotheses.lane_change_prior'"), std::string::npos);
  EXPECT_FALSE(fs::exists(out));

  r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --set seeds.count=0 --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("seed range is empty"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));

  r = runMhgame("sweep " + writeSweep(dir_, sweepText("") + "jobz: 2\n") + " --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("sweep.yaml:9:1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean 'jobs'"), std::string::npos) << r.err;

  r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) +
                " --set 'command=[/no/such/worker]' --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("not an executable"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out + "/results.sqlite"));
}

TEST_F(SweepRunnerTest, ASecondSweepOnTheSameFolderIsRefusedNamingTheHolder) {
  const std::string out = dir_ + "/out";
  fs::create_directories(out);
  std::string err;
  {
    // This process holds the folder, as a running sweep would.
    const FolderLock held(out + "/results.sqlite");
    const auto r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --out " + out);
    EXPECT_EQ(r.code, 2) << r.err;
    err = r.err;
    EXPECT_TRUE(fs::is_empty(out + "/runs") || !fs::exists(out + "/runs")) << "it ran anyway";
  }
  EXPECT_NE(err.find("in use by another sweep (pid " + std::to_string(getpid()) + ")"),
            std::string::npos)
      << err;
  // Released with its holder: the same sweep then runs.
  EXPECT_EQ(runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --out " + out).code, 0);
  EXPECT_EQ(rows(out).size(), 8u);
}

TEST_F(SweepRunnerTest, AForeignDatabaseIsNotOverwritten) {
  const std::string out = dir_ + "/out";
  fs::create_directories(out);
  std::ofstream(out + "/results.sqlite") << "my thesis draft\n";
  const auto r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --out " + out);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a usable SQLite database"), std::string::npos) << r.err;
  EXPECT_EQ(testing::readFile(out + "/results.sqlite"), "my thesis draft\n");
  EXPECT_TRUE(fs::is_empty(out + "/runs"));
}

TEST_F(SweepRunnerTest, ReadOnlyOutputFolderGivesAClearError) {
  auto r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --out /proc/mhgame-sweep");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("cannot create the output folder /proc/mhgame-sweep"), std::string::npos)
      << r.err;
  // A read-only file system (root can mount one; root ignores permission bits).
  const std::string ro = dir_ + "/ro";
  fs::create_directories(ro);
  if (mount("tmpfs", ro.c_str(), "tmpfs", MS_RDONLY, "size=64k") != 0)
    GTEST_SKIP() << "cannot mount a read-only tmpfs here (needs root): only /proc was checked";
  r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --out " + ro + "/out");
  umount(ro.c_str());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("Read-only file system"), std::string::npos) << r.err;
}

TEST_F(SweepRunnerTest, AFullDiskGivesAClearError) {
  const std::string small = dir_ + "/small";
  fs::create_directories(small);
  if (mount("tmpfs", small.c_str(), "tmpfs", 0, "size=96k") != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root)";
  // Fill it but for a few pages: the probe or the database writes run out of space.
  {
    std::ofstream fill(small + "/filler", std::ios::binary);
    const std::string block(4096, 'x');
    for (int i = 0; i < 64 && fill; ++i) fill << block;
  }
  std::error_code ec;
  const auto space = fs::space(small, ec);
  (void)space;
  const auto r = runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --out " + small + "/out");
  umount2(small.c_str(), MNT_DETACH);
  EXPECT_EQ(r.code, 1) << r.err;
  const bool clear = r.err.find("disk is full") != std::string::npos ||
                     r.err.find("No space left on device") != std::string::npos;
  EXPECT_TRUE(clear) << r.err;
}

TEST_F(SweepRunnerTest, DryRunPrintsTheWorkerCommands) {
  const auto r =
      runMhgame("sweep " + writeSweep(dir_, sweepText("")) + " --dry-run --out " + dir_ + "/out");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("# 8 runs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("'--set' 'planner.variant=ignore'"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ + "/out"));
}

}  // namespace
}  // namespace mhgame::sim
