// view.jsonl of a real closed-loop episode (sim/episode_view.hpp) against the run's own CSVs,
// written by other code paths: the ego where steps.csv has it, one replan record per row of
// replans.csv, and every equilibrium plan starting where the ego was when it was made. The
// owners of the collision constraints follow planner.responsibility.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/app/run_binary.hpp"

namespace mhgame::sim {
namespace {

using mhgame::testing::readFile;
using mhgame::testing::runMhgame;
using mhgame::testing::ScopedTempDir;
using nlohmann::json;

std::vector<json> records(const std::string& dir, const std::string& key) {
  std::vector<json> out;
  std::stringstream in(readFile(dir + "/view.jsonl"));
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line);
    if (j.contains(key)) out.push_back(j[key]);
  }
  return out;
}

// Rows of a CSV without quoted cells (steps.csv's t, x, y columns come before any text).
std::vector<std::map<std::string, std::string>> csvRows(const std::string& path) {
  std::stringstream in(readFile(path));
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    if (header.empty()) {
      header = cells;
      continue;
    }
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

std::string cutIn() {
  return std::string(MHGAME_TEST_DATA_DIR) + "/sim/scenarios/cut-in.yaml";
}

TEST(EpisodeView, AgreesWithTheRunsCsvs) {
  ScopedTempDir dir("view-cut-in");
  const auto res = runMhgame("run " + cutIn() + " --no-plot --out " + dir.path());
  ASSERT_EQ(res.code, 0) << res.err;
  const auto steps = csvRows(dir.path() + "/steps.csv");
  const auto view_steps = records(dir.path(), "step");
  ASSERT_EQ(view_steps.size(), steps.size());
  std::map<std::string, std::pair<double, double>> ego_at;  // steps.csv's t -> x, y
  for (size_t i = 0; i < steps.size(); ++i) {
    const double x = std::stod(steps[i].at("x")), y = std::stod(steps[i].at("y"));
    EXPECT_NEAR(view_steps[i]["t"].get<double>(), std::stod(steps[i].at("t")), 1e-9);
    EXPECT_NEAR(view_steps[i]["ego"][0].get<double>(), x, 0.006) << "step " << i;
    EXPECT_NEAR(view_steps[i]["ego"][1].get<double>(), y, 0.006) << "step " << i;
    ego_at[steps[i].at("t")] = {x, y};
  }
  const auto replans = csvRows(dir.path() + "/replans.csv");
  const auto view_replans = records(dir.path(), "replan");
  ASSERT_EQ(view_replans.size(), replans.size());
  int checked = 0;
  for (size_t i = 0; i < replans.size(); ++i) {
    const json& r = view_replans[i];
    EXPECT_EQ(r["status"], replans[i].at("status"));
    EXPECT_EQ(r["source"], replans[i].at("plan"));
    const auto at = ego_at.find(replans[i].at("t"));
    if (r["source"] != "equilibrium" || at == ego_at.end()) continue;
    ASSERT_GE(r["plan"].size(), 4u);
    EXPECT_NEAR(r["plan"][0].get<double>(), at->second.first, 0.02) << "replan at " << r["t"];
    EXPECT_NEAR(r["plan"][1].get<double>(), at->second.second, 0.02) << "replan at " << r["t"];
    ++checked;
  }
  EXPECT_GT(checked, 20);
  // The cutter's replicas are in the game with a trajectory over the horizon.
  bool cutter = false;
  for (const json& r : view_replans)
    for (const json& a : r["agents"])
      cutter = cutter || (a["car"] == "cutter" && a["xy"].size() == r["plan"].size());
  EXPECT_TRUE(cutter);
}

TEST(EpisodeView, UnderTheReplicasResponsibilityEveryReplicaOwnsItsConstraint) {
  ScopedTempDir dir("view-replicas");
  const auto res = runMhgame("run " + cutIn() +
                             " --no-plot --set planner.responsibility=replicas --set "
                             "episode.duration_s=4 --out " +
                             dir.path());
  ASSERT_EQ(res.code, 0) << res.err;
  int agents = 0;
  for (const json& r : records(dir.path(), "replan"))
    for (const json& a : r["agents"]) {
      EXPECT_EQ(a["owner"], "replica") << a["car"] << " at " << r["t"];
      ++agents;
    }
  EXPECT_GT(agents, 10);
}

}  // namespace
}  // namespace mhgame::sim
