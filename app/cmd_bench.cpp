// `mhgame bench paper [--repeat R]`: the nine Table I cases of the paper, cold start, timed;
// `mhgame bench closed-loop [--seeds A-B]`: default highway episodes, real-time factor and replan
// latency, per seed and pooled;
// `mhgame bench scenes FILE`: re-solves the planner scenes a run recorded (scenes.jsonl) with
// the config's solver settings and collision geometry (planner.collision_hull).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "app/solve_job.hpp"
#include "common/version.hpp"
#include "sim/closed_loop.hpp"
#include "sim/metrics.hpp"
#include "sim/receding_solver.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene_io.hpp"

namespace mhgame::app {

namespace {

struct PaperCase {
  const char* example;
  const char* config;
  std::vector<std::string> overrides;
  const char* p_label;
  double paper_total_s, paper_data_s;
  int paper_lq;
};

const std::vector<PaperCase>& paperCases() {
  static const std::vector<PaperCase> cases{
      {"A", "passing.yaml", {"p.lane_change=0.01"}, "0.01", 2.15, 0.77, 7},
      {"A", "passing.yaml", {"p.lane_change=0.5"}, "0.50", 1.99, 0.73, 7},
      {"A", "passing.yaml", {"p.lane_change=0.99"}, "0.99", 3.12, 2.03, 11},
      {"B", "lane-change.yaml", {"p.fast=0.01"}, "0.01", 2.26, 0.73, 8},
      {"B", "lane-change.yaml", {"p.fast=0.66"}, "0.66", 19.08, 5.24, 70},
      {"B", "lane-change.yaml", {"p.fast=0.99"}, "0.99", 2.35, 0.71, 9},
      {"C",
       "double-lane-change.yaml",
       {"p.red_fast=0.99", "p.green_lane_change=0.01"},
       "0.99, 0.01",
       1.92,
       0.70,
       7},
      {"C",
       "double-lane-change.yaml",
       {"p.red_fast=0.01", "p.green_lane_change=0.99"},
       "0.01, 0.99",
       3.43,
       1.04,
       13},
      {"C",
       "double-lane-change.yaml",
       {"p.red_fast=0.99", "p.green_lane_change=0.99"},
       "0.99, 0.99",
       30.76,
       6.62,
       113},
  };
  return cases;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

std::string machine() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores";
}

struct BenchArgs {
  int repeat = 5;
  std::string out;
  std::string config;
  int seed = 1;
  std::string seeds;  // bench closed-loop: "N" or "FIRST-LAST"
  std::string scenes;
};

int benchPaper(const BenchArgs& a, const CommonOptions& opts) {
  const std::string dir = sourceDir() + "/configs/paper/";
  nlohmann::json all = nlohmann::json::array();
  std::ostringstream md;
  md << "Machine: " << machine() << "; " << a.repeat << " repeats, cold start, median.\n\n";
  for (const char* concept_name : {"nash", "constraint_preserving"}) {
    md << "| Ex | p | concept | status | total (ms) | data (ms) | LQ (ms) | multipliers (ms) | "
          "LQ solves | stages reused | paper total (s) | paper LQ | speed-up "
          "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    double sum_ms = 0;
    for (const auto& c : paperCases()) {
      std::vector<std::string> ov = opts.overrides;
      ov.insert(ov.end(), c.overrides.begin(), c.overrides.end());
      ov.push_back(std::string("solver.stage_equilibrium=") + concept_name);
      std::vector<double> total, data, lqt, mult;
      std::string status;
      long lq = 0;
      double reused = 0.0;  // share of the LQ solves' backward-pass stages not recomputed
      for (int r = 0; r < a.repeat; ++r) {
        SolveJob job;
        try {
          job = runSolve(loadScene(dir + c.config, ov));
        } catch (const std::logic_error& e) {
          status = std::string("not run: ") + e.what();
          break;
        }
        total.push_back(job.result.stats.time_total);
        data.push_back(job.result.stats.time_data);
        lqt.push_back(job.result.stats.time_lq);
        mult.push_back(job.result.stats.time_lq_multipliers);
        status = planner::to_string(job.result.status);
        lq = job.result.stats.lq_solves;
        const double stages = static_cast<double>(lq) * job.game.problem.horizon;
        reused = stages > 0 ? 1.0 - static_cast<double>(job.result.stats.lq_stages) / stages : 0.0;
      }
      const double t_ms = 1e3 * median(total), d_ms = 1e3 * median(data);
      const double lq_ms = 1e3 * median(lqt), mult_ms = 1e3 * median(mult);
      sum_ms += t_ms;
      md << "| " << c.example << " | " << c.p_label << " | " << concept_name << " | " << status
         << " | " << std::fixed << std::setprecision(2) << t_ms << " | " << d_ms << " | " << lq_ms
         << " | " << mult_ms << " | " << lq << " | " << std::setprecision(0) << 100.0 * reused
         << " % | " << std::setprecision(2) << c.paper_total_s << " | " << c.paper_lq << " | "
         << std::setprecision(0) << (t_ms > 0 ? 1e3 * c.paper_total_s / t_ms : 0.0) << "x |\n";
      md.unsetf(std::ios::fixed);
      all.push_back({{"example", c.example},
                     {"p", c.p_label},
                     {"concept", concept_name},
                     {"status", status},
                     {"median_total_s", median(total)},
                     {"median_data_s", median(data)},
                     {"median_lq_s", median(lqt)},
                     {"median_lq_multipliers_s", median(mult)},
                     {"lq_solves", lq},
                     {"lq_stages_reused", reused},
                     {"paper_total_s", c.paper_total_s},
                     {"paper_data_s", c.paper_data_s},
                     {"paper_lq_iters", c.paper_lq}});
    }
    md << "\nSum of medians (" << concept_name << "): " << std::fixed << std::setprecision(1)
       << sum_ms << " ms (paper, MATLAB: 67.1 s)\n\n";
    md.unsetf(std::ios::fixed);
  }
  std::cout << md.str();
  const std::string out = a.out.empty() ? "bench-paper.json" : a.out;
  std::ofstream f(out);
  if (!f) throw std::runtime_error("cannot write " + out);
  f << std::setw(2) << nlohmann::json{{"machine", machine()}, {"repeat", a.repeat}, {"cases", all}}
    << "\n";
  std::cout << "JSON in " << out << "\n";
  return kExitOk;
}

// "N" or "FIRST-LAST" (inclusive); empty optional on a malformed or empty range.
std::optional<std::vector<int>> parseSeeds(const std::string& text) {
  const auto dash = text.find('-');
  auto num = [](const std::string& t) -> std::optional<int> {
    if (t.empty() || t.size() > 9 || t.find_first_not_of("0123456789") != std::string::npos)
      return std::nullopt;
    return std::stoi(t);
  };
  const auto first = num(text.substr(0, dash));
  const auto last = dash == std::string::npos ? first : num(text.substr(dash + 1));
  if (!first || !last || *last < *first) return std::nullopt;
  std::vector<int> seeds;
  for (int s = *first; s <= *last; ++s) seeds.push_back(s);
  return seeds;
}

// One episode per seed: a row each as it ends (real-time factor, latency, fallbacks); with
// several seeds, a pooled row and how many seeds reach 10x real time. Then the replan latency
// by the game's size (players: the ego and one replica per hypothesis), pooled over the seeds.
int benchClosedLoop(const BenchArgs& a, const CommonOptions& opts) {
  std::vector<int> seeds{a.seed};
  if (!a.seeds.empty()) {
    const auto parsed = parseSeeds(a.seeds);
    if (!parsed) {
      std::cerr << "error: --seeds '" << a.seeds
                << "': expected a seed N or a range FIRST-LAST with FIRST <= LAST (e.g. 1-20)\n";
      return kExitUsage;
    }
    seeds = *parsed;
  }
  const std::string cfg_path =
      a.config.empty() ? sourceDir() + "/configs/sumo/highway.yaml" : a.config;
  sim::ScenarioConfig cfg = sim::loadScenario(cfg_path, opts.overrides);
  cfg.sumo.fcd_output = false;
  const std::string dir = a.out.empty() ? "out/bench-closed-loop" : a.out;
  std::cout << "Machine: " << machine() << "\n"
            << "| scenario | seed | end | episode (s) | warm-up (s) | wall (s) | x real time | "
               "replans | latency p50 (ms) | p95 (ms) | max (ms) | fallbacks |\n"
            << "|---|---|---|---|---|---|---|---|---|---|---|---|" << std::endl;
  std::vector<double> all_ms;
  std::map<int, std::vector<double>> by_players;
  double episode_sum = 0, wall_sum = 0;
  long replans = 0, fallbacks = 0;
  int fast = 0, exit_code = kExitOk;
  for (int seed : seeds) {
    const std::string run_dir = seeds.size() > 1 ? dir + "/seed-" + std::to_string(seed) : dir;
    const auto t0 = std::chrono::steady_clock::now();
    const sim::EpisodeResult r = sim::runEpisode(cfg, seed, run_dir);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r.exit_code != 0) exit_code = r.exit_code;
    const auto& m = r.summary["metrics"];
    // The episode's simulated time (from the ego's insertion) over the whole wall time (SUMO's
    // warm-up before the ego departs included): a conservative real-time factor.
    const double episode_s = m.value("duration_s", 0.0);
    const double warmup_s = r.summary.value("ego_start_time_s", 0.0);
    episode_sum += episode_s;
    wall_sum += wall;
    replans += m.value("replans", 0L);
    fallbacks += m.value("fallbacks", 0L);
    fast += wall > 0 && episode_s >= 10.0 * wall ? 1 : 0;
    // An episode without replans (variant sumo) has no latency: null in summary.json.
    const auto latency = [&m](const char* key) -> std::string {
      const auto it = m.find(key);
      if (it == m.end() || !it->is_number()) return "-";
      std::ostringstream os;
      os << std::fixed << std::setprecision(1) << it->get<double>();
      return os.str();
    };
    std::cout << std::fixed << std::setprecision(1) << "| " << cfg.name << " | " << seed << " | "
              << r.end_reason << " | " << episode_s << " | " << warmup_s << " | " << wall << " | "
              << (wall > 0 ? episode_s / wall : 0.0) << " | " << m.value("replans", 0) << " | "
              << latency("replan_latency_p50_ms") << " | " << latency("replan_latency_p95_ms")
              << " | " << latency("replan_latency_max_ms") << " | " << m.value("fallbacks", 0)
              << " |" << std::endl;
    for (const auto& [n, v] : r.latency_ms_by_players) {
      by_players[n].insert(by_players[n].end(), v.begin(), v.end());
      all_ms.insert(all_ms.end(), v.begin(), v.end());
    }
  }
  std::cout << std::fixed << std::setprecision(1);
  if (seeds.size() > 1)
    std::cout << "| " << cfg.name << " | all " << seeds.size() << " | " << fast << " of "
              << seeds.size() << " at >= 10x | " << episode_sum << " | | " << wall_sum << " | "
              << (wall_sum > 0 ? episode_sum / wall_sum : 0.0) << " | " << replans << " | "
              << sim::percentile(all_ms, 0.5) << " | " << sim::percentile(all_ms, 0.95) << " | "
              << sim::percentile(all_ms, 1.0) << " | " << fallbacks << " |\n";
  if (!by_players.empty()) {
    std::cout << "\n| players | replans | latency p50 (ms) | p95 (ms) | max (ms) |\n"
              << "|---|---|---|---|---|\n";
    for (const auto& [n, v] : by_players)
      std::cout << "| " << n << " | " << v.size() << " | " << sim::percentile(v, 0.5) << " | "
                << sim::percentile(v, 0.95) << " | " << sim::percentile(v, 1.0) << " |\n";
  }
  return exit_code;
}

// Re-solves recorded scenes in order with the replan protocol of the closed loop (warm start
// from the last converged solve of the same shape): same scenes, same config -> the statuses
// and LQ counts of the recording run's replans.csv. With --out, one CSV row per scene.
int benchScenes(const BenchArgs& a, const CommonOptions& opts) {
  const std::string cfg_path =
      a.config.empty() ? sourceDir() + "/configs/sumo/highway.yaml" : a.config;
  const sim::ScenarioConfig cfg = sim::loadScenario(cfg_path, opts.overrides);
  std::ifstream in(a.scenes);
  if (!in) {
    std::cerr << "error: cannot read " << a.scenes
              << " (record one with `mhgame run CONFIG --set episode.record_scenes=true`)\n";
    return kExitUsage;
  }
  std::ofstream csv;
  if (!a.out.empty()) {
    csv.open(a.out);
    if (!csv) {
      std::cerr << "error: cannot write " << a.out << "\n";
      return kExitFailure;
    }
    csv << std::setprecision(9)
        << "t,status,warm,outer_iterations,lq_solves,solve_ms,elastic,usable,soft_violation\n";
  }
  sim::RecedingHorizonSolver rhs(sim::replanProtocol(cfg.planner));
  std::map<std::string, int> statuses;
  std::vector<double> ms, lq_conv;
  long lq_total = 0;
  int unusable = 0;  // neither an equilibrium nor primal feasible: no solver plan
  double stages_all = 0, stages_done = 0;  // backward-pass stages: of all LQ solves, computed
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    double t = 0;
    std::string key;
    planner::MultiHypothesisScene scene;
    try {
      const auto j = nlohmann::json::parse(line);
      t = j.at("t").get<double>();
      key = j.at("key").get<std::string>();
      scene = sim::sceneFromJson(j.at("scene"));
      scene.collision_hull = cfg.planner.collision_hull;  // the geometry is a setting under study
      scene.lane_change_guess = cfg.planner.lane_change_guess;  // so is the cold-start guess
    } catch (const std::exception& e) {
      std::cerr << "error: " << a.scenes << " line " << n << ": " << e.what() << "\n";
      return kExitUsage;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto att = rhs.solve(scene, key);
    const double dt_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const std::string st = planner::to_string(att.result.status);
    ++statuses[st];
    ms.push_back(dt_ms);
    lq_total += att.result.stats.lq_solves;
    if (!att.result.xs.empty()) {
      stages_all += static_cast<double>(att.result.stats.lq_solves) *
                    static_cast<double>(att.result.xs.size() - 1);
      stages_done += static_cast<double>(att.result.stats.lq_stages);
    }
    const bool converged = att.result.status == planner::SolveStatus::Converged;
    if (converged) lq_conv.push_back(static_cast<double>(att.result.stats.lq_solves));
    const bool usable = converged || att.result.verdict.primal_feasible;
    if (!usable) ++unusable;
    if (csv)
      csv << t << ',' << st << ',' << (att.warm ? 1 : 0) << ',' << att.result.stats.outer_iterations
          << ',' << att.result.stats.lq_solves << ',' << dt_ms << ',' << (att.elastic ? 1 : 0)
          << ',' << (usable ? 1 : 0) << ',' << att.result.verdict.soft_violation << '\n';
  }
  double total = 0;
  for (double v : ms) total += v;
  std::ostringstream st;
  for (const auto& [k, v] : statuses) st << (st.tellp() > 0 ? ", " : "") << k << " " << v;
  std::cout << "Machine: " << machine() << "\n"
            << "| scenes | statuses | without a plan | LQ solves | stages reused | converged: LQ "
               "p50 / p95 | solve p50 / p95 / max (ms) | total (s) |\n"
            << "|---|---|---|---|---|---|---|---|\n"
            << std::fixed << std::setprecision(1) << "| " << ms.size() << " | " << st.str() << " | "
            << unusable << " | " << lq_total << " | "
            << (stages_all > 0 ? 100.0 * (1.0 - stages_done / stages_all) : 0.0) << " % | "
            << sim::percentile(lq_conv, 0.5) << " / " << sim::percentile(lq_conv, 0.95) << " | "
            << sim::percentile(ms, 0.5) << " / " << sim::percentile(ms, 0.95) << " / "
            << sim::percentile(ms, 1.0) << " | " << std::setprecision(2) << total / 1000.0
            << " |\n";
  return kExitOk;
}

}  // namespace

void addBenchCommand(CLI::App& app, CommonOptions& opts, Action& action) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks (figures in docs/benchmarks.md)");
  bench->require_subcommand(1);
  CLI::App* paper =
      bench->add_subcommand("paper", "Solve the paper's nine Table I cases and compare timings");
  paper->add_option("--repeat", args->repeat, "Repeats per case (median reported)")
      ->check(CLI::Range(1, 1000));
  paper->add_option("--out", args->out, "JSON output file (default bench-paper.json)");
  addOverrideOption(*paper, opts);
  paper->callback(
      [args, &opts, &action] { action = [args, &opts] { return benchPaper(*args, opts); }; });
  CLI::App* loop = bench->add_subcommand(
      "closed-loop", "One closed-loop episode: real-time factor and replan latency");
  loop->add_option("--config", args->config, "Scenario (default configs/sumo/highway.yaml)");
  loop->add_option("--seed", args->seed, "Traffic seed")->check(CLI::Range(0, 2147483647));
  loop->add_option("--seeds", args->seeds,
                   "Seeds FIRST-LAST, one episode each (runs in OUT/seed-N), pooled statistics");
  loop->add_option("--out", args->out, "Run folder (default out/bench-closed-loop)");
  addOverrideOption(*loop, opts);
  loop->callback(
      [args, &opts, &action] { action = [args, &opts] { return benchClosedLoop(*args, opts); }; });
  CLI::App* scenes = bench->add_subcommand(
      "scenes", "Re-solve the planner scenes a run recorded (episode.record_scenes), in order");
  scenes->add_option("scenes", args->scenes, "scenes.jsonl of a run")->required();
  scenes->add_option("--config", args->config,
                     "Scenario whose planner settings to use (default configs/sumo/highway.yaml)");
  scenes->add_option("--out", args->out, "Per-scene CSV (t, status, warm, outer, LQ solves, ms)");
  addOverrideOption(*scenes, opts);
  scenes->callback(
      [args, &opts, &action] { action = [args, &opts] { return benchScenes(*args, opts); }; });
}

}  // namespace mhgame::app
