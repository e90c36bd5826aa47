// The episode page's data from a run folder (view/episode_page.hpp): the records of view.jsonl
// assembled, the ego's accelerations and jerks against hand-computed differences, the errors
// of folders it cannot use, and the page's inlining of text that would end its script element.
#include "view/episode_page.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "tests/app/run_binary.hpp"

namespace mhgame::view {
namespace {

using mhgame::testing::readFile;
using mhgame::testing::ScopedTempDir;
using nlohmann::json;

// A step line: ego at x = s, d = 0, v_s = vs.
std::string step(double t, double vs, const std::string& cars = "[]") {
  const json j = {{"step",
                   {{"t", t},
                    {"ego", {t * 10, 0.0, 0.0, t * 10, 0.0, vs, 0.0, vs, 0, "equilibrium"}},
                    {"cars", json::parse(cars)}}}};
  return j.dump() + "\n";
}

const std::string kHead =
    "{\"meta\":{\"step_length\":0.1,\"knot_dt\":0.2}}\n"
    "{\"car\":{\"i\":0,\"id\":\"ego\",\"type\":\"ego\",\"length\":4.5,\"width\":1.8}}\n"
    "{\"road\":[{\"id\":\"e_0\",\"width\":3.5,\"shape\":[0,0,100,0]}]}\n"
    "{\"car\":{\"i\":1,\"id\":\"c\",\"type\":\"truck\",\"length\":12,\"width\":2.5}}\n";

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

TEST(EpisodeData, AssemblesTheRecordsAndDifferentiatesTheEgoSpeeds) {
  ScopedTempDir dir("view");
  // v_s 10, 11, 13, 13 at 0.1 s: accelerations -, 10, 20, 0; jerks -, -, 100, -200.
  write(
      dir.path() + "/view.jsonl",
      kHead + step(1.0, 10) + step(1.1, 11, "[1, 5.0, 3.5, 0.0]") + step(1.2, 13) +
          "{\"replan\":{\"t\":1.0,\"status\":\"Converged\",\"source\":\"equilibrium\"}}\n" +
          step(1.3, 13) +
          "{\"collision\":{\"t\":1.3,\"other\":\"c\",\"class\":\"cut_in\",\"source\":\"ours\"}}\n");
  write(dir.path() + "/summary.json",
        R"({"scenario": "s", "seed": 4, "variant": "game", "end_reason": "collision",
            "metrics": {"min_gap_m": 1.5, "ttc": null, "note": "text"}})");
  const json d = episodeData(dir.path());
  EXPECT_EQ(d["format"], 1);
  EXPECT_EQ(d["meta"]["scenario"], "s");
  EXPECT_EQ(d["meta"]["seed"], 4);
  EXPECT_EQ(d["meta"]["step_length"], 0.1);
  EXPECT_EQ(d["metrics"], json::parse(R"({"min_gap_m": 1.5, "ttc": null})"));  // numbers only
  ASSERT_EQ(d["cars"].size(), 2u);
  EXPECT_EQ(d["cars"][1]["length"], 12);
  EXPECT_EQ(d["lanes"][0]["id"], "e_0");
  const json& s = d["steps"];
  ASSERT_EQ(s["t"].size(), 4u);
  EXPECT_EQ(s["cars"][1], json::parse("[1, 5.0, 3.5, 0.0]"));
  EXPECT_EQ(s["ego"]["x"][2], 12.0);
  const json& a = s["ego"]["a_long"];
  const json& j = s["ego"]["jerk_long"];
  EXPECT_TRUE(a[0].is_null());
  EXPECT_NEAR(a[1].get<double>(), 10.0, 1e-9);
  EXPECT_NEAR(a[2].get<double>(), 20.0, 1e-9);
  EXPECT_NEAR(a[3].get<double>(), 0.0, 1e-9);
  EXPECT_TRUE(j[0].is_null());
  EXPECT_TRUE(j[1].is_null());
  EXPECT_NEAR(j[2].get<double>(), 100.0, 1e-6);
  EXPECT_NEAR(j[3].get<double>(), -200.0, 1e-6);
  EXPECT_EQ(d["replans"].size(), 1u);
  ASSERT_EQ(d["collisions"].size(), 1u);
  EXPECT_EQ(d["collisions"][0]["class"], "cut_in");
}

TEST(EpisodeData, AFolderWithoutViewJsonlSaysHowToGetOne) {
  ScopedTempDir dir("view");
  try {
    episodeData(dir.path());
    FAIL() << "no error";
  } catch (const ViewError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.path() + "/view.jsonl"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("episode.view"), std::string::npos) << e.what();
  }
}

TEST(EpisodeData, ABadLineIsNamedByFileAndLine) {
  ScopedTempDir dir("view");
  const std::string cases[] = {kHead + "{\"step\": oops}\n" + step(1.0, 1),
                               kHead + "{\"frame\": {}}\n", kHead + step(1.0, 1) + step(1.0, 1)};
  const char* expected[] = {"view.jsonl:5:", "unknown record 'frame'", "step times must increase"};
  for (int i = 0; i < 3; ++i) {
    write(dir.path() + "/view.jsonl", cases[i]);
    try {
      episodeData(dir.path());
      ADD_FAILURE() << "case " << i << ": no error";
    } catch (const ViewError& e) {
      EXPECT_NE(std::string(e.what()).find(expected[i]), std::string::npos)
          << "case " << i << ": " << e.what();
    }
  }
}

TEST(EpisodeData, ALastLineCutShortIsLeftOut) {
  ScopedTempDir dir("view");
  const std::string cut = step(1.1, 2);
  write(dir.path() + "/view.jsonl", kHead + step(1.0, 1) + cut.substr(0, cut.size() / 2));
  const json d = episodeData(dir.path());
  EXPECT_EQ(d["steps"]["t"].size(), 1u);
  EXPECT_EQ(d["meta"]["end_reason"], "unfinished");  // no summary.json
}

// A message holding "</script>" or "<!--" must not end the data's script element: the page
// holds no '<' of the data, and the JSON between the element's tags parses back to the data.
TEST(EpisodePage, InlinesTheDataSoThatNoTextEndsItsScript) {
  ScopedTempDir dir("view");
  const std::string msg = "bad </script><!--<script> end";
  const json replan = {{"replan", {{"t", 1.0}, {"message", msg}}}};
  write(dir.path() + "/view.jsonl", kHead + step(1.0, 1) + replan.dump() + "\n");
  const json data = episodeData(dir.path());
  const std::string page = episodePage(data);
  const std::string open = "<script id=\"mhgame-data\" type=\"application/json\">";
  const std::size_t a = page.find(open);
  ASSERT_NE(a, std::string::npos);
  const std::size_t b = page.find("</script>", a);
  ASSERT_NE(b, std::string::npos);
  const std::string inlined = page.substr(a + open.size(), b - a - open.size());
  EXPECT_EQ(inlined.find('<'), std::string::npos);
  EXPECT_EQ(json::parse(inlined), data);
  EXPECT_EQ(json::parse(inlined)["replans"][0]["message"], msg);
}

TEST(EpisodePage, IsWrittenIntoTheRunFolder) {
  ScopedTempDir dir("view");
  write(dir.path() + "/view.jsonl", kHead + step(1.0, 1));
  EXPECT_EQ(writeEpisodePage(dir.path()), dir.path() + "/episode.html");
  const std::string page = readFile(dir.path() + "/episode.html");
  EXPECT_EQ(page.rfind("<!DOCTYPE html>", 0), 0u) << page.substr(0, 40);
  EXPECT_EQ(page.find("@MHGAME_DATA@"), std::string::npos);
  EXPECT_THROW(writeEpisodePage(dir.path(), dir.path() + "/no-such-folder/x.html"), ViewError);
}

}  // namespace
}  // namespace mhgame::view
