// The Slurm backend: the scripts of --dry-run, sharding plus --merge without Slurm, and a real
// submission to the one-node cluster of scripts/slurm-local-cluster (as root), whose merged
// table must equal the same sweep run locally.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "tests/app/run_binary.hpp"
#include "tests/experiments/batch_test_util.hpp"

#ifndef MHGAME_SOURCE_DIR
#define MHGAME_SOURCE_DIR MHGAME_TEST_DATA_DIR "/.."
#endif

namespace mhgame::sim {
namespace {
namespace fs = std::filesystem;
using testing::runMhgame;

class SweepSlurmTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::makeTempDir("slurm"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string dir_;
};

TEST_F(SweepSlurmTest, DryRunPrintsTheArrayAndMergeScripts) {
  const std::string sweep = writeSweep(dir_, sweepText(""));
  const auto r = runMhgame("sweep " + sweep + " --backend slurm --dry-run --shards 3 --out " +
                           dir_ + "/out --set slurm.partition=debug");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("#SBATCH --array=0-2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("#SBATCH --partition=debug"), std::string::npos);
  EXPECT_NE(r.out.find("--shard \"${SLURM_ARRAY_TASK_ID}/3\""), std::string::npos);
  EXPECT_NE(r.out.find("--merge --out"), std::string::npos);
  EXPECT_NE(r.out.find("--dependency=afterok:"), std::string::npos);
  EXPECT_NE(r.out.find("--set 'slurm.partition=debug'"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ + "/out"));
}

TEST_F(SweepSlurmTest, ShardsMergeIntoTheLocalTable) {
  const std::string sweep = writeSweep(dir_, sweepText(""));
  ASSERT_EQ(runMhgame("sweep " + sweep + " --jobs 2 --out " + dir_ + "/local").code, 0);
  const std::string out = dir_ + "/sharded";
  for (int i = 0; i < 3; ++i) {
    const auto r = runMhgame("sweep " + sweep + " --shard " + std::to_string(i) + "/3 --db " + out +
                             "/shards/shard-" + std::to_string(i) + ".sqlite --out " + out);
    ASSERT_EQ(r.code, 0) << r.err;
  }
  const auto r = runMhgame("sweep " + sweep + " --merge --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("8 runs from 3 shards"), std::string::npos) << r.out;
  EXPECT_EQ(dumpTable(out + "/results.sqlite"), dumpTable(dir_ + "/local/results.sqlite"));
  // Merging again changes nothing.
  ASSERT_EQ(runMhgame("sweep " + sweep + " --merge --out " + out).code, 0);
  EXPECT_EQ(rows(out).size(), 8u);
}

// Starts the one-node cluster in its own folder and port range; stops it by its pid files.
class LocalCluster {
 public:
  explicit LocalCluster(const std::string& dir) : dir_(dir) {
    const int port = 21000 + static_cast<int>(getpid() % 4000) * 2;
    env_ = "MHGAME_SLURM_DIR=" + dir_ + " MHGAME_SLURM_PORT=" + std::to_string(port) + " ";
    const std::string cmd = env_ + std::string(MHGAME_SOURCE_DIR) +
                            "/scripts/slurm-local-cluster start >" + dir_ + "/start.out 2>&1";
    started_ = std::system(cmd.c_str()) == 0;
    setenv("SLURM_CONF", (dir_ + "/slurm.conf").c_str(), 1);
  }
  ~LocalCluster() {
    const std::string cmd =
        env_ + std::string(MHGAME_SOURCE_DIR) + "/scripts/slurm-local-cluster stop >/dev/null 2>&1";
    (void)!std::system(cmd.c_str());
    unsetenv("SLURM_CONF");
  }
  LocalCluster(const LocalCluster&) = delete;
  LocalCluster& operator=(const LocalCluster&) = delete;
  bool started() const { return started_; }
  std::string startLog() const { return testing::readFile(dir_ + "/start.out"); }

 private:
  std::string dir_, env_;
  bool started_ = false;
};

TEST_F(SweepSlurmTest, ArrayOnTheLocalClusterMatchesTheLocalRun) {
  if (geteuid() != 0)
    GTEST_SKIP() << "the one-node Slurm cluster (scripts/slurm-local-cluster) needs root";
  const std::string sweep = writeSweep(dir_, sweepText("--sleep, 0.1"));
  ASSERT_EQ(runMhgame("sweep " + sweep + " --jobs 2 --out " + dir_ + "/local").code, 0);
  const std::string cluster_dir = dir_ + "/cluster";
  fs::create_directories(cluster_dir);
  LocalCluster cluster(cluster_dir);
  ASSERT_TRUE(cluster.started()) << cluster.startLog();
  const std::string out = dir_ + "/slurm";
  const std::string cmd = "timeout 300 " + std::string(MHGAME_BINARY) + " sweep " + sweep +
                          " --backend slurm --shards 3 --wait --out " + out + " >" + dir_ +
                          "/submit.out 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_EQ(status, 0) << testing::readFile(dir_ + "/submit.out") << "\n"
                       << testing::readFile(cluster_dir + "/log/slurmctld.log");
  EXPECT_NE(testing::readFile(dir_ + "/submit.out").find("submitted job array"), std::string::npos);
  ASSERT_TRUE(fs::exists(out + "/shards/shard-2.sqlite"));
  EXPECT_EQ(dumpTable(out + "/results.sqlite"), dumpTable(dir_ + "/local/results.sqlite"));
}

}  // namespace
}  // namespace mhgame::sim
