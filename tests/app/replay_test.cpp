// `mhgame replay`: the trajectory hash, the golden-record comparison, and the command on copies
// of a case (a deliberate change fails and names the first diverging step, --update re-blesses,
// a wall-clock budget is refused with exit code 2).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>

#include "common/config.hpp"
#include "replay/replay_case.hpp"
#include "replay/replay_trajectory.hpp"
#include "tests/app/run_binary.hpp"

namespace mhgame::app {
namespace {

namespace fs = std::filesystem;
using mhgame::testing::makeTempDir;
using mhgame::testing::readFile;
using mhgame::testing::runMhgame;

const std::string kReplayDir = std::string(MHGAME_SOURCE_DIR) + "/tests/replay";

#if defined(__SANITIZE_ADDRESS__)
const char* kModeFlag = " --tolerance";  // other code generation than the blessing build
#else
const char* kModeFlag = "";
#endif

TEST(ReplayHash, Sha256KnownVectors) {
  EXPECT_EQ(sim::sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sim::sha256Hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  // 56 bytes: the padding spills into a second block.
  EXPECT_EQ(sim::sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sim::sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(ReplayHash, CanonicalRowRoundsToOneMicro) {
  const auto r = sim::canonicalRow({12.3, 1234.5678904, -0.0000004, 29.9999996, -1e-14});
  EXPECT_EQ(r.text, "12.300000,1234.567890,0.000000,30.000000,0.000000");
  EXPECT_DOUBLE_EQ(r.v[3], 30.0);
}

TEST(ReplayHash, FirstDivergence) {
  std::vector<sim::TrajectoryRow> a{sim::canonicalRow({0.1, 1, 0, 20, 0}),
                                    sim::canonicalRow({0.2, 3, 0, 20, 0})};
  auto b = a;
  EXPECT_FALSE(sim::firstDivergence(a, b));
  b[1] = sim::canonicalRow({0.2, 3.000001, 0, 20, 0});
  EXPECT_EQ(sim::firstDivergence(a, b), 1u);
  b = a;
  b.pop_back();
  EXPECT_EQ(sim::firstDivergence(a, b), 1u);
  // The hash is the SHA-256 of the golden trajectory file's text.
  EXPECT_EQ(sim::canonicalText(a),
            "t,s,d,v_s,v_d\n0.100000,1.000000,0.000000,20.000000,0.000000\n"
            "0.200000,3.000000,0.000000,20.000000,0.000000\n");
}

// A golden record with only what the comparison reads.
nlohmann::json syntheticRecord(const std::string& hash, double mean_speed, int collisions,
                               double checkpoint_s) {
  return {
      {"format", sim::kGoldenFormat},
      {"end_reason", "completed"},
      {"ego_start_time_s", 1.0},
      {"trajectory", {{"sha256", hash}}},
      {"metrics", {{"mean_speed_mps", mean_speed}, {"collisions", collisions}}},
      {"solver_status_counts", {{"Converged", 10}}},
      {"checkpoints", {{{"t_rel", 1.0}, {"s", checkpoint_s}, {"d", 0}, {"v_s", 20}, {"v_d", 0}}}}};
}

TEST(ReplayCompare, HashModeNeedsTheSameTrajectoryToleranceModeTheMetrics) {
  const std::vector<sim::TrajectoryRow> g{sim::canonicalRow({1.1, 0, 0, 20, 0}),
                                          sim::canonicalRow({1.2, 2, 0, 20, 0})};
  auto n = g;
  n[1] = sim::canonicalRow({1.2, 2.01, 0, 20.1, 0});
  const auto golden = syntheticRecord(sim::sha256Hex(sim::canonicalText(g)), 25.0, 0, 100.0);
  const sim::ReplayTolerance tol;

  auto same = sim::compareWithGolden(golden, g, golden, g, sim::ReplayMode::kHash, tol);
  EXPECT_TRUE(same.pass);

  const auto close = syntheticRecord("bbbb", 25.1, 0, 100.2);
  auto exact = sim::compareWithGolden(golden, g, close, n, sim::ReplayMode::kHash, tol);
  EXPECT_FALSE(exact.pass);
  EXPECT_FALSE(exact.hash_match);
  ASSERT_TRUE(exact.divergence);
  EXPECT_EQ(*exact.divergence, 1u);
  ASSERT_FALSE(exact.failures.empty());
  EXPECT_NE(exact.failures[0].find("first divergence at step 2"), std::string::npos)
      << exact.failures[0];
  auto within = sim::compareWithGolden(golden, g, close, n, sim::ReplayMode::kTolerance, tol);
  EXPECT_TRUE(within.pass) << (within.failures.empty() ? "" : within.failures[0]);

  // Outside the tolerances: a metric, a collision count (exact by default), a checkpoint.
  for (const auto& bad :
       {syntheticRecord("bbbb", 40.0, 0, 100.0), syntheticRecord("bbbb", 25.0, 1, 100.0),
        syntheticRecord("bbbb", 25.0, 0, 105.0)}) {
    auto r = sim::compareWithGolden(golden, g, bad, n, sim::ReplayMode::kTolerance, tol);
    EXPECT_FALSE(r.pass) << bad.dump();
  }
}

TEST(ReplayCompare, ATamperedTrajectoryOrAMissingHashFailsAndHashesAreShownWhole) {
  const std::vector<sim::TrajectoryRow> g{sim::canonicalRow({1.1, 0, 0, 20, 0}),
                                          sim::canonicalRow({1.2, 2, 0, 20, 0})};
  const std::string gh = sim::sha256Hex(sim::canonicalText(g));
  const auto golden = syntheticRecord(gh, 25.0, 0, 100.0);
  const sim::ReplayTolerance tol;
  // The stored rows edited (one value): the record's own hash no longer describes them.
  auto edited = g;
  edited[1] = sim::canonicalRow({1.2, 2.5, 0, 20, 0});
  for (auto mode : {sim::ReplayMode::kHash, sim::ReplayMode::kTolerance}) {
    const auto r = sim::compareWithGolden(golden, edited, golden, g, mode, tol);
    EXPECT_FALSE(r.pass);
    ASSERT_FALSE(r.failures.empty());
    EXPECT_NE(r.failures[0].find("does not match the hash of its golden record"), std::string::npos)
        << r.failures[0];
  }
  // No hash at all: a broken record, not a "stale" one.
  auto no_hash = golden;
  no_hash.erase("trajectory");
  const auto r = sim::compareWithGolden(no_hash, g, golden, g, sim::ReplayMode::kHash, tol);
  EXPECT_FALSE(r.pass);
  ASSERT_FALSE(r.failures.empty());
  EXPECT_NE(r.failures[0].find("no trajectory hash"), std::string::npos) << r.failures[0];
  // Two hashes that share their first 16 characters are told apart.
  const std::string other = gh.substr(0, 16) + std::string(gh.size() - 16, '0');
  const auto d = sim::compareWithGolden(golden, g, syntheticRecord(other, 25.0, 0, 100.0), g,
                                        sim::ReplayMode::kHash, tol);
  ASSERT_FALSE(d.failures.empty());
  EXPECT_NE(d.failures[0].find("golden " + gh + ", now " + other), std::string::npos)
      << d.failures[0];
}

TEST(ReplaySuite, EveryCaseLoadsIsDeterministicAndHasAGoldenRecord) {
  const auto files = sim::listReplayCases(kReplayDir);
  EXPECT_GE(files.size(), 6u);
  std::set<std::string> networks, hashes;
  for (const auto& f : files) {
    const sim::ReplayCase c = sim::loadReplayCase(f);
    const sim::ScenarioConfig cfg = sim::loadReplayScenario(c);
    EXPECT_EQ(cfg.planner.solver.time_budget_seconds, 0.0) << f;
    EXPECT_LE(cfg.episode.duration_s, 30.0) << f << ": keep replay cases short";
    EXPECT_TRUE(fs::exists(sim::goldenJsonPath(c))) << f;
    EXPECT_TRUE(fs::exists(sim::goldenTrajectoryPath(c))) << f;
    networks.insert(fs::path(cfg.sumo.network).stem().string());
    // Two cases with one trajectory: the traffic never reached the ego (a wasted case).
    const auto golden = nlohmann::json::parse(readFile(sim::goldenJsonPath(c)));
    EXPECT_TRUE(hashes.insert(golden["trajectory"].value("sha256", "")).second)
        << f << ": the same ego trajectory as another case";
  }
  for (const char* net : {"highway3.net", "onramp.net", "lanedrop.net"})
    EXPECT_TRUE(networks.count(net)) << "no replay case on " << net;
}

// A copy of the cut-in case in a temp folder (without golden records), with extra overrides.
std::string copyCutInCase(const std::string& tag, const std::vector<std::string>& extra_set) {
  const std::string dir = makeTempDir(tag);
  std::ofstream f(dir + "/cut-in.case.yaml");
  f << "scenario: " << kReplayDir << "/scenarios/cut-in.yaml\n"
    << "seed: 1\nvariant: game\nduration_s: 14\ncheckpoints_s: [3, 6, 9, 14]\n";
  if (!extra_set.empty()) {
    f << "set:\n";
    for (const auto& s : extra_set) f << "  - " << s << "\n";
  }
  f.close();
  return dir;
}

TEST(ReplayCli, AChangedCostWeightFailsAtTheFirstDivergingStepAndUpdateReblesses) {
  const std::string dir = copyCutInCase("replay-weight", {});
  const std::string out = dir + "/out";
  // Blessed in the copy (independent of the state of tests/replay's records), then it passes.
  auto r = runMhgame("replay " + dir + " --update --out " + out);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("new golden record"), std::string::npos) << r.out;
  r = runMhgame("replay " + dir + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("1 of 1 cases passed"), std::string::npos) << r.out;

  // A different cost weight: fails and names the first diverging step.
  {
    std::ofstream f(dir + "/cut-in.case.yaml", std::ios::app);
    f << "set: [planner.lane_weight=3]\n";
  }
  r = runMhgame("replay " + dir + " --out " + out);
  ASSERT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("FAIL"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("trajectory hash differs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("metrics differ"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("planner.lane_weight: 0.5 -> 3"), std::string::npos) << r.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex("first divergence at step ([0-9]+)")))
      << r.out;
  const std::size_t step = std::stoul(m[1].str());
  ASSERT_GE(step, 1u);
  // The named step is right: the rows before it agree, that one does not.
  const auto golden = sim::readCanonicalTrajectory(dir + "/cut-in.trajectory.csv");
  const auto now = sim::readStepsTrajectory(out + "/cut-in/steps.csv");
  ASSERT_LE(step, std::min(golden.size(), now.size()));
  for (std::size_t i = 0; i + 1 < step; ++i) EXPECT_EQ(golden[i].text, now[i].text) << i;
  EXPECT_NE(golden[step - 1].text, now[step - 1].text);

  // --update re-blesses and reports the change; then the copy passes.
  r = runMhgame("replay " + dir + " --update --out " + out);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("updated"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("first divergence at step " + std::to_string(step)), std::string::npos);
  r = runMhgame("replay " + dir + " --out " + out);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("ok (identical"), std::string::npos) << r.out;
  const auto blessed = nlohmann::json::parse(readFile(dir + "/cut-in.golden.json"));
  EXPECT_EQ(blessed["trajectory"]["sha256"],
            sim::sha256Hex(readFile(dir + "/cut-in.trajectory.csv")));
  fs::remove_all(dir);
}

TEST(ReplayCli, AWallClockBudgetIsRefusedWithExitCode2) {
  const std::string dir = copyCutInCase("replay-budget", {"planner.time_budget_s=0.05"});
  auto r = runMhgame("replay " + dir + " --out " + dir + "/out");
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("replay case 'cut-in'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("planner.time_budget_s"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/out/cut-in/steps.csv")) << "nothing may run";
  fs::remove_all(dir);
}

TEST(ReplayCli, ABrokenGoldenRecordOrTrajectoryFailsNamingTheFile) {
  const std::string dir = copyCutInCase("replay-broken", {});
  const std::string out = dir + "/out";
  ASSERT_EQ(runMhgame("replay " + dir + " --update --out " + out).code, 0);
  // One digit of the stored trajectory changed.
  const std::string traj = readFile(dir + "/cut-in.trajectory.csv");
  const auto pos = traj.find_first_of("123456789", traj.size() / 2);
  ASSERT_NE(pos, std::string::npos);
  std::string tampered = traj;
  tampered[pos] = tampered[pos] == '9' ? '8' : static_cast<char>(tampered[pos] + 1);
  std::ofstream(dir + "/cut-in.trajectory.csv", std::ios::binary) << tampered;
  auto r = runMhgame("replay " + dir + " --out " + out);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("does not match the hash of its golden record"), std::string::npos) << r.out;
  std::ofstream(dir + "/cut-in.trajectory.csv", std::ios::binary) << traj;
  // A golden record that is a JSON array.
  std::ofstream(dir + "/cut-in.golden.json") << "[1, 2, 3]\n";
  r = runMhgame("replay " + dir + " --out " + out);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("cut-in.golden.json: not a golden record (a JSON object expected, found "
                       "array)"),
            std::string::npos)
      << r.out << r.err;
  fs::remove_all(dir);
}

TEST(ReplayCli, AMissingGoldenRecordFailsAndNamesUpdate) {
  const std::string dir = copyCutInCase("replay-missing", {});
  auto r = runMhgame("replay " + dir + " --out " + dir + "/out");
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("no golden record"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--update"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

TEST(ReplayCli, CaseSelectsOnlyTheNamedCases) {
  const std::string out = makeTempDir("replay-case");
  auto r = runMhgame("replay " + kReplayDir + " --case highway-sumo --out " + out + kModeFlag);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("replay: 1 case from"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[1/1] highway-sumo: ok"), std::string::npos) << r.out;
  r = runMhgame("replay " + kReplayDir + " --case no-such-case --out " + out);
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("no replay case named 'no-such-case'"), std::string::npos) << r.err;
  fs::remove_all(out);
}

TEST(ReplayCli, ABadCaseFileIsAConfigurationError) {
  const std::string dir = makeTempDir("replay-bad");
  {
    std::ofstream f(dir + "/x.case.yaml");
    f << "scenario: nowhere.yaml\nseed: 1\nvariant: gaem\n";
  }
  auto r = runMhgame("replay " + dir);
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("x.case.yaml:3"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mhgame::app
