// Report statistics against hand-computed small cases (Wilson, quantiles, bootstrap, paired
// bootstrap), the grouping of runs, the plot script's run, and `mhgame report` end to end.
#include "experiments/report_stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "tests/app/run_binary.hpp"

namespace mhgame::sim {
namespace {
namespace fs = std::filesystem;

TEST(ReportStats, WilsonIntervalMatchesHandComputedValues) {
  // 0/10: centre = (z^2/2n)/(1+z^2/n) = 0.138766, half width the same.
  Interval w = wilsonInterval(0, 10);
  EXPECT_NEAR(w.lo, 0.0, 1e-12);
  EXPECT_NEAR(w.hi, 0.277532, 1e-5);
  // 5/10: 0.5 -+ z sqrt(0.025 + z^2/400) / (1 + z^2/10) = 0.5 -+ 0.263408.
  w = wilsonInterval(5, 10);
  EXPECT_NEAR(w.lo, 0.236592, 1e-5);
  EXPECT_NEAR(w.hi, 0.763408, 1e-5);
  // 1/2: 0.5 -+ 0.405469.
  w = wilsonInterval(1, 2);
  EXPECT_NEAR(w.lo, 0.094531, 1e-5);
  EXPECT_NEAR(w.hi, 0.905469, 1e-5);
  // 10/10 mirrors 0/10.
  w = wilsonInterval(10, 10);
  EXPECT_NEAR(w.lo, 1 - 0.277532, 1e-5);
  EXPECT_NEAR(w.hi, 1.0, 1e-12);
  w = wilsonInterval(0, 0);
  EXPECT_EQ(w.lo, 0.0);
  EXPECT_EQ(w.hi, 1.0);
}

TEST(ReportStats, QuantilesInterpolateLinearly) {
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.05), 1.15);  // h = 3 * 0.05 = 0.15
  EXPECT_DOUBLE_EQ(quantile({3, 1, 2}, 0.5), 2.0);
  EXPECT_DOUBLE_EQ(quantile({7}, 0.05), 7.0);
  EXPECT_DOUBLE_EQ(quantile({1, 2}, 1.0), 2.0);
  EXPECT_TRUE(std::isnan(quantile({}, 0.5)));
}

TEST(ReportStats, SplitMixIsTheReferenceGenerator) {
  SplitMix64 r(0);
  EXPECT_EQ(r.next(), 0xE220A8397B1DCDAFULL);  // splitmix64's published first output for seed 0
  SplitMix64 a(7), b(7);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.next(), b.next());
  for (int i = 0; i < 100; ++i) EXPECT_LT(a.below(3), 3u);
}

TEST(ReportStats, BootstrapOfHandComputableSamples) {
  // A constant sample: every resample mean is the constant.
  Interval c = bootstrapMeanInterval({2, 2, 2}, 1);
  EXPECT_DOUBLE_EQ(c.lo, 2);
  EXPECT_DOUBLE_EQ(c.hi, 2);
  c = bootstrapMeanInterval({5}, 1);
  EXPECT_DOUBLE_EQ(c.lo, 5);
  EXPECT_DOUBLE_EQ(c.hi, 5);
  // {0, 1}: resample means 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4 -> [0, 1].
  c = bootstrapMeanInterval({0, 1}, 3);
  EXPECT_DOUBLE_EQ(c.lo, 0);
  EXPECT_DOUBLE_EQ(c.hi, 1);
  // {0, 0, 0, 1}: mean = K/4 with K ~ Bin(4, 1/4); P(K <= 2) = 0.949 < 0.975 < P(K <= 3) =
  // 0.996, so the 97.5 % quantile is 3/4 and the 2.5 % quantile 0 (P(K = 0) = 0.316).
  c = bootstrapMeanInterval({0, 0, 0, 1}, 11, 20000);
  EXPECT_DOUBLE_EQ(c.lo, 0);
  EXPECT_DOUBLE_EQ(c.hi, 0.75);
  EXPECT_TRUE(std::isnan(bootstrapMeanInterval({}, 1).lo));
}

TEST(ReportStats, BootstrapIsDeterministicForASeed) {
  const std::vector<double> x{1.5, 2.25, 9, 4, 4.5, 0.5, 3};
  const Interval a = bootstrapMeanInterval(x, 42), b = bootstrapMeanInterval(x, 42);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  EXPECT_LT(a.lo, mean(x));
  EXPECT_GT(a.hi, mean(x));
}

TEST(ReportStats, PairedBootstrapOfDifferences) {
  PairedDiff d = pairedBootstrap({1, 2, 3}, {0, 1, 2}, 5);  // differences all 1
  EXPECT_EQ(d.n, 3u);
  EXPECT_DOUBLE_EQ(d.mean_diff, 1);
  EXPECT_DOUBLE_EQ(d.ci.lo, 1);
  EXPECT_DOUBLE_EQ(d.ci.hi, 1);
  d = pairedBootstrap({0, 2}, {0, 1}, 5);  // differences {0, 1}
  EXPECT_DOUBLE_EQ(d.mean_diff, 0.5);
  EXPECT_DOUBLE_EQ(d.ci.lo, 0);
  EXPECT_DOUBLE_EQ(d.ci.hi, 1);
  EXPECT_THROW(pairedBootstrap({1}, {1, 2}, 1), std::invalid_argument);
}

RunRecord run(const std::string& variant, int seed, const std::string& p, bool collision,
              double ttc) {
  RunRecord r;
  r.sweep_id = "s";
  r.variant = variant;
  r.seed = seed;
  r.run_key = variant + std::to_string(seed) + p;
  r.params = {{"prior", p}};
  r.status = "ok";
  r.end_reason = collision ? "collision" : "completed";
  r.metrics = {{"collisions", collision ? 1.0 : 0.0},
               {"min_ttc_s", ttc},
               {"replans", 100},
               {"fallbacks", 5}};
  return r;
}

TEST(ReportStats, GroupsByParameterAndVariantWithPairedComparisons) {
  std::vector<RunRecord> runs;
  // prior 0.9 listed first: numeric order still puts 0.1 first.
  for (int s = 1; s <= 3; ++s) runs.push_back(run("game", s, "0.9", false, 3.0));
  runs.push_back(run("game", 1, "0.1", true, 1.0));
  runs.push_back(run("game", 2, "0.1", false, 2.0));
  runs.push_back(run("game", 3, "0.1", false, 3.0));
  runs.push_back(run("ignore", 1, "0.1", true, 0.5));
  runs.push_back(run("ignore", 2, "0.1", true, 1.0));
  runs.push_back(run("ignore", 3, "0.1", false, 2.0));
  RunRecord failed = run("ignore", 4, "0.1", false, 0);
  failed.status = "failed";
  runs.push_back(failed);
  const Report rep = buildReport(runs, {});
  EXPECT_EQ(rep.by, "prior");
  EXPECT_EQ(rep.baseline, "game");
  ASSERT_EQ(rep.groups.size(), 3u);
  const GroupStats& g = rep.groups[0];
  EXPECT_EQ(g.param_value, "0.1");
  EXPECT_EQ(g.variant, "game");
  EXPECT_EQ(g.collisions, 1u);
  EXPECT_NEAR(g.collision_ci.hi, wilsonInterval(1, 3).hi, 1e-12);
  EXPECT_DOUBLE_EQ(g.min_ttc.median, 2.0);
  EXPECT_DOUBLE_EQ(g.min_ttc.p5, 1.1);
  EXPECT_DOUBLE_EQ(g.fallback_rate, 0.05);
  const GroupStats& ig = rep.groups[1];
  EXPECT_EQ(ig.variant, "ignore");
  EXPECT_EQ(ig.runs, 4u);
  EXPECT_EQ(ig.ok, 3u);
  EXPECT_EQ(ig.failed, 1u);
  EXPECT_EQ(ig.collisions, 2u);
  // ignore - game on seeds 1..3: collisions {0, 1, 0}, min TTC {-0.5, -1, -1}.
  bool saw_collision = false, saw_ttc = false;
  for (const auto& p : rep.paired) {
    if (p.param_value != "0.1") continue;
    if (p.metric == "collision") {
      saw_collision = true;
      EXPECT_EQ(p.diff.n, 3u);
      EXPECT_NEAR(p.diff.mean_diff, 1.0 / 3, 1e-12);
    }
    if (p.metric == "min_ttc_s") {
      saw_ttc = true;
      EXPECT_NEAR(p.diff.mean_diff, -2.5 / 3, 1e-12);
      EXPECT_GE(p.diff.ci.lo, -1.0);
      EXPECT_LE(p.diff.ci.hi, -0.5);
    }
  }
  EXPECT_TRUE(saw_collision);
  EXPECT_TRUE(saw_ttc);
  ReportOptions bad;
  bad.by = "nope";
  EXPECT_THROW(buildReport(runs, bad), std::runtime_error);
  // The same inputs give the same report, to the last digit.
  EXPECT_EQ(reportCsv(buildReport(runs, {})), reportCsv(rep));
  EXPECT_NE(reportMarkdown(rep, "x.sqlite", {}).find("| 0.1 | ignore | 4 | 3 | 2 |"),
            std::string::npos);
}

// A sweep over scenarios and priors (configs/sweeps/robustness.yaml): one group per network x
// prior, with the replans without a solver plan, the longest streak, the collisions by class
// and the worst latencies, against sums and maxima worked out by hand.
TEST(ReportStats, GroupsByNetworkAndPriorWithPlanSourcesAndCollisionClasses) {
  auto make = [](const std::string& net, const std::string& prior, int seed,
                 std::vector<std::pair<std::string, std::optional<double>>> metrics) {
    RunRecord r;
    r.sweep_id = "robustness";
    r.variant = "game";
    r.seed = seed;
    r.run_key = net + prior + std::to_string(seed);
    r.params = {{"scenario", net}, {"hypotheses.lane_change_prior", prior}};
    r.status = "ok";
    r.end_reason = "completed";
    r.metrics = std::move(metrics);
    return r;
  };
  std::vector<RunRecord> runs;
  runs.push_back(make("highway", "0.5", 1,
                      {{"replans", 300},
                       {"plans_previous", 2},
                       {"plans_brake", 1},
                       {"fallbacks", 3},
                       {"no_plan_longest_streak", 2},
                       {"collisions", 0},
                       {"collisions_rear_ended", 0},
                       {"collisions_ego_at_fault", 0},
                       {"replan_latency_p95_ms", 12},
                       {"replan_latency_max_ms", 40},
                       {"replan_latency_by_players_8_p95_ms", 15},
                       {"replan_latency_by_players_8_max_ms", 35}}));
  runs.push_back(make("highway", "0.5", 2,
                      {{"replans", 300},
                       {"plans_previous", 0},
                       {"plans_brake", 6},
                       {"plans_response", 4},
                       {"fallbacks", 6},
                       {"no_plan_longest_streak", 5},
                       {"collisions", 1},
                       {"collisions_rear_ended", 1},
                       {"collisions_ego_at_fault", 0},
                       {"replan_latency_p95_ms", 18},
                       {"replan_latency_max_ms", 90},
                       {"replan_latency_by_players_8_p95_ms", 25},
                       {"replan_latency_by_players_8_max_ms", 80}}));
  // An older run without plans_* or classes: its fallbacks count, its classes are unknown.
  runs.push_back(make("curved", "0.5", 1,
                      {{"replans", 200},
                       {"fallbacks", 4},
                       {"collisions", 0},
                       {"replan_latency_p95_ms", 30},
                       {"replan_latency_max_ms", 70}}));
  runs.push_back(make("curved", "0.01", 1,
                      {{"replans", 200},
                       {"plans_previous", 1},
                       {"plans_brake", 1},
                       {"no_plan_longest_streak", 1},
                       {"collisions", 3},
                       {"collisions_rear_ended", 0},
                       {"collisions_cut_in", 1},
                       {"collisions_ego_at_fault", 2}}));
  ReportOptions by;
  by.by = "scenario,hypotheses.lane_change_prior";
  const Report rep = buildReport(runs, by);
  ASSERT_EQ(rep.groups.size(), 3u);
  // The runs' order of the combinations (the values are not numbers).
  EXPECT_EQ(rep.groups[0].param_value, "highway / 0.5");
  EXPECT_EQ(rep.groups[1].param_value, "curved / 0.5");
  EXPECT_EQ(rep.groups[2].param_value, "curved / 0.01");
  const GroupStats& hw = rep.groups[0];
  EXPECT_EQ(hw.runs, 2u);
  EXPECT_DOUBLE_EQ(hw.replans, 600);
  EXPECT_DOUBLE_EQ(hw.plans_previous, 2);
  EXPECT_DOUBLE_EQ(hw.plans_brake, 7);
  EXPECT_DOUBLE_EQ(hw.no_plan, 9);
  EXPECT_DOUBLE_EQ(hw.plans_response, 4);  // one run has them: its count
  EXPECT_DOUBLE_EQ(hw.no_plan_share, 9.0 / 600);
  EXPECT_DOUBLE_EQ(hw.no_plan_longest_streak, 5);
  EXPECT_DOUBLE_EQ(hw.collisions_rear_ended, 1);
  EXPECT_DOUBLE_EQ(hw.collisions_ego_at_fault, 0);
  EXPECT_DOUBLE_EQ(hw.latency_p95_ms, 15);  // median of 12 and 18
  EXPECT_DOUBLE_EQ(hw.latency_p95_worst_ms, 18);
  EXPECT_DOUBLE_EQ(hw.latency_max_ms, 90);
  EXPECT_DOUBLE_EQ(hw.latency_8_players_p95_worst_ms, 25);
  EXPECT_DOUBLE_EQ(hw.latency_8_players_max_ms, 80);
  const GroupStats& old = rep.groups[1];
  EXPECT_DOUBLE_EQ(old.no_plan_share, 4.0 / 200);
  EXPECT_TRUE(std::isnan(old.collisions_rear_ended));
  EXPECT_TRUE(std::isnan(old.no_plan_longest_streak));
  EXPECT_TRUE(std::isnan(old.plans_response));
  EXPECT_TRUE(std::isnan(old.latency_8_players_max_ms));
  EXPECT_DOUBLE_EQ(rep.groups[2].collisions_ego_at_fault, 2);
  EXPECT_DOUBLE_EQ(rep.groups[2].collisions_cut_in, 1);
  EXPECT_TRUE(std::isnan(old.collisions_cut_in));
  const std::string md = reportMarkdown(rep, "r.sqlite", {});
  EXPECT_NE(md.find("| scenario,hypotheses.lane_change_prior | variant | replans | no plan % |"),
            std::string::npos)
      << md;
  EXPECT_NE(
      md.find("| highway / 0.5 | game | 600 | 1.50 | 2 | 7 | 4 | 5 | 1 | n/a | 0 | 15 | 18 | 90 | "
              "25 | 80 |"),
      std::string::npos)
      << md;
  EXPECT_NE(
      md.find("| curved / 0.5 | game | 200 | 2.00 | 0 | 0 | n/a | n/a | n/a | n/a | n/a | 30 | "
              "30 | 70 | n/a | n/a |"),
      std::string::npos)
      << md;
  const std::string csv = reportCsv(rep);
  EXPECT_NE(csv.find(",no_plan_share,no_plan_longest_streak,collisions_rear_ended,"),
            std::string::npos);
  EXPECT_NE(csv.find(",600,2,7,4,0.015,5,1,,0,18,90,25,80,"), std::string::npos) << csv;
  // Each key of a list must exist.
  by.by = "scenario,nope";
  try {
    buildReport(runs, by);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no run has the parameter 'nope'"), std::string::npos)
        << e.what();
  }
  // Grouped by the network alone, the priors of a network are one group.
  by.by = "scenario";
  const Report per_net = buildReport(runs, by);
  ASSERT_EQ(per_net.groups.size(), 2u);
  EXPECT_DOUBLE_EQ(per_net.groups[1].replans, 400);
  EXPECT_DOUBLE_EQ(per_net.groups[1].no_plan, 6);
}

// The plot script is a file of the source tree, found the way `mhgame run` finds its own.
// Hypothesis accuracy and wall time pool over the runs: each run's means weighted by its
// predictions; the reliability counts add up. Worked by hand: ADE (100 x 0.5 + 300 x 1.5) / 400.
TEST(ReportStats, PoolsHypothesisAccuracyOverTheRunsPredictions) {
  auto make = [](int seed, double outcomes, double ade, double brier, double wall) {
    const double changes = outcomes > 0 ? seed : 0;  // lane changes seen among the predictions
    RunRecord r;
    r.sweep_id = "fidelity";
    r.variant = "game";
    r.seed = seed;
    r.run_key = std::to_string(seed);
    r.params = {{"scenario", "highway"}};
    r.status = "ok";
    r.end_reason = "completed";
    r.wall_time_s = wall;
    r.metrics = {{"duration_s", 60},
                 {"hyp_outcomes", outcomes},
                 {"hyp_lane_changes", changes},
                 {"hyp_ade_most_probable_m", ade},
                 {"hyp_fde_most_probable_m", 2 * ade},
                 {"hyp_ade_best_m", ade / 2},
                 {"hyp_fde_best_m", ade},
                 {"hyp_brier", brier},
                 {"hyp_log_likelihood", -brier},
                 {"hyp_rel_n_1", outcomes},
                 {"hyp_rel_changed_1", changes},
                 {"hyp_rel_psum_1", 0.1 * outcomes}};
    return r;
  };
  std::vector<RunRecord> runs = {make(1, 100, 0.5, 0.02, 3), make(2, 300, 1.5, 0.06, 5)};
  RunRecord none = make(3, 0, std::nan(""), std::nan(""), 4);  // no predictions (variant sumo)
  runs.push_back(none);
  ReportOptions o;
  o.by = "scenario";
  const Report rep = buildReport(runs, o);
  ASSERT_EQ(rep.groups.size(), 1u);
  const GroupStats& g = rep.groups[0];
  EXPECT_DOUBLE_EQ(g.hyp_outcomes, 400);
  EXPECT_DOUBLE_EQ(g.hyp_lane_changes, 3);  // the run without predictions adds none
  EXPECT_DOUBLE_EQ(g.hyp_ade_most_probable, (100 * 0.5 + 300 * 1.5) / 400);
  EXPECT_DOUBLE_EQ(g.hyp_fde_best, (100 * 0.5 + 300 * 1.5) / 400);
  EXPECT_DOUBLE_EQ(g.hyp_brier, (100 * 0.02 + 300 * 0.06) / 400);
  EXPECT_DOUBLE_EQ(g.rel_n[1], 400);
  EXPECT_DOUBLE_EQ(g.rel_changed[1], 3);
  EXPECT_DOUBLE_EQ(g.rel_p_sum[1], 40);
  EXPECT_DOUBLE_EQ(g.wall_time_mean_s, 4);
  EXPECT_DOUBLE_EQ(g.realtime_factor, 180.0 / 12.0);
  const std::string md = reportMarkdown(rep, "db", {});
  EXPECT_NE(md.find("## Hypothesis accuracy and wall time"), std::string::npos);
  EXPECT_NE(md.find("| highway | game | 400 | 3 | 1.25 |"), std::string::npos) << md;
  EXPECT_NE(reportCsv(rep).find(",rel_n_9,rel_changed_9,rel_p_sum_9"), std::string::npos);
}

TEST(ReportPlots, TheScriptIsTheSourceTreesScriptsPlotReport) {
  EXPECT_EQ(fs::path(plotScriptPath()), fs::path(MHGAME_SOURCE_DIR) / "scripts/plot_report.py");
  EXPECT_TRUE(fs::is_regular_file(plotScriptPath())) << plotScriptPath();
}

TEST(ReportPlots, AMissingScriptGivesNoFiguresAndNamesThePath) {
  const testing::ScopedTempDir dir("plots-missing");
  const std::string script = dir.path() + "/no-such-plot-script.py";
  const PlotResult r = makePlots("/usr/bin/python3", script, dir.path(), "parameter");
  EXPECT_TRUE(r.figures.empty());
  EXPECT_NE(r.error.find(script), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("missing"), std::string::npos) << r.error;
  EXPECT_FALSE(fs::exists(dir.path() + "/plot_report.py"));
}

TEST(ReportPlots, AFailingScriptGivesNoFiguresAndPointsAtItsLog) {
  const testing::ScopedTempDir dir("plots-failing");
  const std::string script = dir.path() + "/failing.sh";
  std::ofstream(script) << "echo \"failing with $1 $2\"\nexit 3\n";
  // The interpreter runs the copy next to the report with OUT_DIR and BY.
  const PlotResult r = makePlots("/bin/sh", script, dir.path(), "planner.politeness");
  EXPECT_TRUE(r.figures.empty());
  EXPECT_NE(r.error.find(dir.path() + "/plot.log"), std::string::npos) << r.error;
  EXPECT_TRUE(fs::exists(dir.path() + "/plot_report.py"));
  EXPECT_EQ(testing::readFile(dir.path() + "/plot.log"),
            "failing with " + dir.path() + " planner.politeness\n");
}

TEST(ReportCommand, WritesMarkdownCsvAndPlots) {
  const std::string dir = testing::makeTempDir("report");
  const std::string data = std::string(MHGAME_TEST_DATA_DIR) + "/experiments/data";
  auto r = testing::runMhgame("sweep " + data + "/smoke_sweep.yaml --out " + dir + "/out");
  ASSERT_EQ(r.code, 0) << r.err;
  r = testing::runMhgame("report " + dir + "/out/results.sqlite --out " + dir + "/rep");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string md = testing::readFile(dir + "/rep/report.md");
  EXPECT_NE(md.find("collision rate [95% CI]"), std::string::npos);
  EXPECT_NE(md.find("Paired comparisons with `game`"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir + "/rep/summary.csv"));
  EXPECT_TRUE(fs::exists(dir + "/rep/paired.csv"));
  const bool matplotlib =
      std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
  if (matplotlib) {
    for (const char* f :
         {"collision_rate.png", "box_min_ttc.png", "box_jerk.png", "safety_efficiency.png"})
      EXPECT_TRUE(fs::exists(dir + "/rep/" + f)) << f << "\n"
                                                 << testing::readFile(dir + "/rep/plot.log");
    EXPECT_EQ(testing::readFile(dir + "/rep/plot_report.py"),
              testing::readFile(std::string(MHGAME_SOURCE_DIR) + "/scripts/plot_report.py"));
  }
  // Deterministic: a second report is identical.
  const std::string csv = testing::readFile(dir + "/rep/summary.csv");
  ASSERT_EQ(
      testing::runMhgame("report " + dir + "/out/results.sqlite --no-plots --out " + dir + "/rep2")
          .code,
      0);
  EXPECT_EQ(testing::readFile(dir + "/rep2/summary.csv"), csv);
  // Errors: an unknown --by key, a file that is not a results database.
  r = testing::runMhgame("report " + dir + "/out/results.sqlite --by nope --out " + dir + "/x");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--by nope"), std::string::npos) << r.err;
  // An unknown baseline variant (the paired section would be dropped without a word).
  r = testing::runMhgame("report " + dir + "/out/results.sqlite --baseline nosuch --out " + dir +
                         "/x");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--baseline nosuch: no run has this variant (variants: "), std::string::npos)
      << r.err;
  // A row whose params are not [key, value] pairs is named, not reported as a blank group.
  {
    const std::string bad = dir + "/bad.sqlite";
    fs::copy_file(dir + "/out/results.sqlite", bad);
    ASSERT_EQ(std::system(("sqlite3 " + bad +
                           " \"UPDATE runs SET params = '[1, 2]' WHERE rowid = "
                           "(SELECT min(rowid) FROM runs)\"")
                              .c_str()),
              0);
    r = testing::runMhgame("report " + bad + " --no-plots --out " + dir + "/y");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("the params column is not a list of [key, value] strings"),
              std::string::npos)
        << r.err;
  }
  r = testing::runMhgame("report " + data + "/sweep_base.yaml");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a usable SQLite database"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mhgame::sim
