// `mhgame run` as a user meets it: SIGINT and SIGTERM alike stop the episode at the next step
// with every output written whole (summary.json with its end_reason, CSVs that end with a full
// line) and the shell's exit code 128 + the signal's number; a reused output folder keeps none
// of an earlier run's outputs; input SUMO would only warn about is an error naming the key.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "tests/app/run_binary.hpp"

namespace mhgame::app {
namespace {

using testing::readFile;
using testing::ScopedTempDir;

class StopSignal : public ::testing::TestWithParam<int> {};

TEST_P(StopSignal, FlushesOutputsWithEndReasonAndExitCode) {
  const int sig = GetParam();
  const ScopedTempDir tmp("signal");
  const std::string& dir = tmp.path();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string cfg = std::string(MHGAME_SOURCE_DIR) + "/configs/sumo/highway.yaml";
    execl(MHGAME_BINARY, MHGAME_BINARY, "run", cfg.c_str(), "--no-plot", "--out", dir.c_str(),
          "--set", "episode.duration_s=600", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until the episode is under way (steps.csv and replans.csv have rows), then signal it.
  for (int i = 0; i < 600; ++i) {
    if (readFile(dir + "/steps.csv").size() > 2000 && readFile(dir + "/replans.csv").size() > 500)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
  auto summary = nlohmann::json::parse(readFile(dir + "/summary.json"), nullptr, false);
  ASSERT_FALSE(summary.is_discarded());
  EXPECT_EQ(summary["end_reason"], "interrupted");
  for (const char* csv : {"/steps.csv", "/replans.csv"}) {
    const std::string text = readFile(dir + csv);
    ASSERT_GT(text.size(), 500u) << csv;
    EXPECT_EQ(text.back(), '\n') << csv << " ends mid-line";
  }
}

INSTANTIATE_TEST_SUITE_P(Signals, StopSignal, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& p) {
                           return p.param == SIGINT ? "Sigint" : "Sigterm";
                         });

TEST(RunOutputs, AReusedFolderKeepsNoOutputOfAnEarlierRun) {
  const ScopedTempDir tmp("reused-out");
  const std::string& dir = tmp.path();
  for (const char* f : {"/summary.json", "/steps.csv", "/plot.png"})
    std::ofstream(dir + f) << "stale";
  // A run that ends before its first step (the network does not exist).
  const auto r = testing::runMhgame("run " + std::string(MHGAME_SOURCE_DIR) +
                                    "/configs/sumo/highway.yaml --no-plot --out " + dir +
                                    " --set sumo.network=missing.net.xml");
  EXPECT_NE(r.code, 0);
  for (const char* f : {"/summary.json", "/steps.csv", "/plot.png"})
    EXPECT_EQ(readFile(dir + f).find("stale"), std::string::npos) << f << " is the earlier run's";
}

TEST(RunOutputs, ADirectoryWhereAnOutputGoesIsAnErrorNamingIt) {
  const ScopedTempDir tmp("dir-out");
  std::filesystem::create_directories(tmp.path() + "/summary.json/x");
  const auto r = testing::runMhgame("run " + std::string(MHGAME_SOURCE_DIR) +
                                    "/configs/sumo/highway.yaml --no-plot --out " + tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(tmp.path() + "/summary.json is a directory"), std::string::npos) << r.err;
}

TEST(RunOutputs, AFullDiskEndsTheRunWithExitOneNamingTheFile) {
  const ScopedTempDir tmp("full-disk");
  const std::string small = tmp.path() + "/small";
  std::filesystem::create_directories(small);
  // Room for the config and the first rows, not for a 30 s episode's steps.csv.
  if (mount("tmpfs", small.c_str(), "tmpfs", 0, "size=48k") != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root)";
  const auto r = testing::runMhgame("run " + std::string(MHGAME_SOURCE_DIR) +
                                    "/configs/sumo/highway.yaml --no-plot --out " + small +
                                    "/out --set episode.duration_s=30 --set sumo.fcd_output=false");
  const std::string summary = readFile(small + "/out/summary.json");
  umount2(small.c_str(), MNT_DETACH);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  const bool named = r.err.find("cannot write " + small + "/out/") != std::string::npos ||
                     r.out.find("cannot write " + small + "/out/") != std::string::npos;
  EXPECT_TRUE(named) << r.out << r.err;
  EXPECT_EQ(r.out.find(": completed"), std::string::npos) << r.out;
  // A summary is either whole (saying io_error) or absent: never cut.
  if (!summary.empty()) {
    EXPECT_FALSE(nlohmann::json::parse(summary, nullptr, false).is_discarded()) << summary;
  }
}

TEST(RunInput, ADeparturePastTheFirstEdgesEndIsAnInputError) {
  const ScopedTempDir tmp("depart-pos");
  const auto r = testing::runMhgame("run " + std::string(MHGAME_SOURCE_DIR) +
                                    "/configs/sumo/highway.yaml --no-plot --out " + tmp.path() +
                                    " --set ego.depart_pos=1e5");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("ego.depart_pos: 100000.000000 m is past the end of the first edge"),
            std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace mhgame::app
