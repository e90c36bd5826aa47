// The episode's page from a run folder (view/episode_page.hpp).
#include "view/episode_page.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace mhgame::view {

extern const char* const kEpisodePageTemplate;  // view/episode_page.html, compiled in

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kFormat = 1;
constexpr const char* kPlaceholder = "@MHGAME_DATA@";

// The ego's columns in a step line of view.jsonl.
enum EgoColumn { kX, kY, kHeading, kS, kD, kVs, kVd, kSpeed, kLane, kPlan, kEgoColumns };

// Backward differences of v over t: null at the first sample and where an input is null.
json differences(const json& v, const std::vector<double>& t) {
  json out = json::array();
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i == 0 || !v[i].is_number() || !v[i - 1].is_number() || !(t[i] > t[i - 1])) {
      out.push_back(nullptr);
      continue;
    }
    out.push_back((v[i].get<double>() - v[i - 1].get<double>()) / (t[i] - t[i - 1]));
  }
  return out;
}

struct Builder {
  std::string file;
  json meta = json::object(), lanes = json::array(), cars = json::array(), replans = json::array(),
       collisions = json::array();
  std::vector<double> t;
  json ego = {{"x", json::array()},   {"y", json::array()},     {"heading", json::array()},
              {"s", json::array()},   {"d", json::array()},     {"v_s", json::array()},
              {"v_d", json::array()}, {"speed", json::array()}, {"lane", json::array()},
              {"plan", json::array()}};
  json step_cars = json::array();

  [[noreturn]] void fail(std::size_t line, const std::string& what) const {
    throw ViewError(file + ":" + std::to_string(line) + ": " + what);
  }

  void step(std::size_t n, const json& s) {
    const json& e = s.at("ego");
    if (!e.is_array() || e.size() != kEgoColumns) fail(n, "a step's ego needs 10 columns");
    const double ts = s.at("t").get<double>();
    if (!t.empty() && !(ts > t.back())) fail(n, "step times must increase");
    t.push_back(ts);
    const char* names[] = {"x", "y", "heading", "s", "d", "v_s", "v_d", "speed", "lane", "plan"};
    for (int c = 0; c < kEgoColumns; ++c) ego[names[c]].push_back(e[static_cast<std::size_t>(c)]);
    step_cars.push_back(s.at("cars"));
  }

  void car(std::size_t n, const json& c) {
    const std::size_t i = c.at("i").get<std::size_t>();
    if (i != cars.size()) fail(n, "car " + std::to_string(i) + " out of order");
    cars.push_back({{"id", c.at("id")},
                    {"type", c.value("type", "")},
                    {"length", c.at("length")},
                    {"width", c.at("width")}});
  }

  void record(std::size_t n, const json& j) {
    if (!j.is_object() || j.size() != 1) fail(n, "expected one record per line");
    const auto it = j.begin();  // (not items(): its proxy is a temporary)
    const std::string key = it.key();
    const json& value = it.value();
    if (key == "meta") {
      meta.update(value);
    } else if (key == "road") {
      lanes = value;
    } else if (key == "car") {
      car(n, value);
    } else if (key == "step") {
      step(n, value);
    } else if (key == "replan") {
      replans.push_back(value);
    } else if (key == "collision") {
      collisions.push_back(value);
    } else {
      fail(n, "unknown record '" + key + "'");
    }
  }
};

}  // namespace

json episodeData(const std::string& run_dir) {
  Builder b;
  b.file = (fs::path(run_dir) / "view.jsonl").string();
  std::ifstream in(b.file);
  if (!in)
    throw ViewError(b.file +
                    ": not found (the run was made with episode.view false, or by an mhgame "
                    "without the episode page; run it again)");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  const bool complete_end = [&] {
    in.clear();
    in.seekg(-1, std::ios::end);
    char c = 0;
    return in.get(c) && c == '\n';
  }();
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    try {
      b.record(i + 1, json::parse(lines[i]));
    } catch (const json::exception& e) {
      if (i + 1 == lines.size() && !complete_end) break;  // cut short: a killed run
      b.fail(i + 1, e.what());
    }
  }
  if (b.cars.empty() || b.cars[0].value("id", "") != "ego") b.fail(1, "no ego car record");

  json summary = json::object();
  const fs::path sp = fs::path(run_dir) / "summary.json";
  if (std::ifstream sf{sp}) {
    try {
      summary = json::parse(sf);
    } catch (const json::exception& e) {
      throw ViewError(sp.string() + ": " + e.what());
    }
  }
  json metrics = json::object();
  const json all_metrics = summary.value("metrics", json::object());  // outlives the loop
  for (const auto& [k, v] : all_metrics.items())
    if (v.is_number() || v.is_null()) metrics[k] = v;

  json meta = b.meta;
  meta["scenario"] = summary.value("scenario", "");
  meta["seed"] = summary.value("seed", json(nullptr));
  meta["variant"] = summary.value("variant", "");
  meta["end_reason"] = summary.value("end_reason", "unfinished");
  meta["message"] = summary.value("message", "");
  meta["run"] = fs::path(run_dir).filename().string();

  json& ego = b.ego;
  ego["a_long"] = differences(ego["v_s"], b.t);
  ego["a_lat"] = differences(ego["v_d"], b.t);
  ego["jerk_long"] = differences(ego["a_long"], b.t);
  ego["jerk_lat"] = differences(ego["a_lat"], b.t);
  return {{"format", kFormat},    {"meta", meta},
          {"metrics", metrics},   {"lanes", b.lanes},
          {"cars", b.cars},       {"steps", {{"t", b.t}, {"ego", ego}, {"cars", b.step_cars}}},
          {"replans", b.replans}, {"collisions", b.collisions}};
}

std::string episodePage(const json& data) {
  std::string text = data.dump(-1, ' ', false, json::error_handler_t::replace);
  // No '<' at all: "</script" would end the element and "<!--" change how the parser reads it.
  // In JSON a '<' only occurs in strings, where \u003c is the same character.
  std::string escaped;
  escaped.reserve(text.size());
  for (char c : text) {
    if (c == '<')
      escaped += "\\u003c";
    else
      escaped += c;
  }
  std::string page = kEpisodePageTemplate;
  const std::size_t at = page.find(kPlaceholder);
  if (at == std::string::npos || page.find(kPlaceholder, at + 1) != std::string::npos)
    throw ViewError("the page template needs exactly one " + std::string(kPlaceholder));
  page.replace(at, std::string(kPlaceholder).size(), escaped);
  return page;
}

std::string writeEpisodePage(const std::string& run_dir, const std::string& out) {
  const std::string path = out.empty() ? (fs::path(run_dir) / "episode.html").string() : out;
  const std::string page = episodePage(episodeData(run_dir));
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << page;
    f.close();
    if (!f) {
      std::remove(tmp.c_str());
      throw ViewError("cannot write " + path + " (disk full or no permission?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw ViewError("cannot write " + path + ": " + ec.message());
  }
  return path;
}

}  // namespace mhgame::view
