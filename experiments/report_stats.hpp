#pragma once
// Statistics of a sweep's results (`mhgame report`): Wilson score intervals for rates,
// quantiles, percentile-bootstrap intervals of the mean (seeded, so reports are reproducible),
// paired bootstrap of differences between variants on the same seeds, and the report itself
// (markdown, CSV, plot data) and the run of its plot script, scripts/plot_report.py.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "experiments/results_db.hpp"

namespace mhgame::sim {

struct Interval {
  double lo = 0, hi = 0;
};

/// Wilson score interval of k successes in n trials (z = 1.959964: 95 %). n = 0 gives [0, 1].
Interval wilsonInterval(std::size_t k, std::size_t n, double z = 1.959963984540054);

/// Quantile with linear interpolation between order statistics (R type 7, numpy's default).
/// `q` in [0, 1]; the sample need not be sorted. NaN for an empty sample.
double quantile(std::vector<double> x, double q);
double mean(const std::vector<double>& x);

/// A small deterministic PRNG (splitmix64) so bootstrap results are the same on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next();
  /// Uniform integer in [0, n) (Lemire's method with rejection; unbiased).
  std::uint64_t below(std::uint64_t n);

 private:
  std::uint64_t state_;
};

/// Percentile bootstrap interval of the mean: `resamples` resamples with replacement, the
/// (1-level)/2 and (1+level)/2 quantiles of their means. Empty sample: NaN bounds.
Interval bootstrapMeanInterval(const std::vector<double>& x, std::uint64_t seed,
                               int resamples = 2000, double level = 0.95);

/// Paired comparison of a and b (same length, same seeds in the same order): the mean of
/// a[i] - b[i] and its bootstrap interval (pairs resampled together).
struct PairedDiff {
  std::size_t n = 0;
  double mean_diff = 0;
  Interval ci;
};
PairedDiff pairedBootstrap(const std::vector<double>& a, const std::vector<double>& b,
                           std::uint64_t seed, int resamples = 2000, double level = 0.95);

/// Distribution summary of one metric in one group.
struct MetricSummary {
  std::size_t n = 0;  ///< runs with a value (NULL values are left out)
  double mean = 0, median = 0, p5 = 0, p95 = 0;
  Interval mean_ci;
};
MetricSummary summarize(const std::vector<double>& x, std::uint64_t seed, int resamples = 2000);

/// One row of the report: a parameter value and a variant.
struct GroupStats {
  std::string param_value;  ///< value of the --by key ("" if none; "v1 / v2" for keys "k1,k2")
  std::string variant;
  std::size_t runs = 0;    ///< every stored run of the group
  std::size_t ok = 0;      ///< finished runs (the statistics use these)
  std::size_t failed = 0;  ///< failed or timed out
  std::size_t collisions = 0;
  Interval collision_ci;
  MetricSummary min_ttc, min_gap, jerk_long_rms, jerk_lat_rms, accel_long_rms, accel_lat_rms,
      mean_speed, time_loss, follower_decel_max;
  /// What the ego's lane changes made its new and old followers brake (imposed_* metrics):
  /// per run the mean over its events, the new followers' hardest, the time they lost.
  MetricSummary imposed_decel_mean, imposed_decel_new_max, imposed_decel_led_new_max,
      imposed_time_loss;
  /// Pooled over the runs: the followers watched and the share braking harder than b_safe.
  double imposed_events = 0, imposed_hard_share = 0;
  double fallback_rate = 0;  ///< fallbacks / replans, pooled (NaN without replans)
  double latency_p50_ms = 0, latency_p95_ms = 0;  ///< medians over runs of per-run p50 / p95
  // Where the plans came from, pooled over the finished runs: replans, and those without a solver
  // plan (plans_previous + plans_brake; the older `fallbacks` where a run has no plans_*).
  double replans = 0, plans_previous = 0, plans_brake = 0, no_plan = 0;
  /// Plans of the ego's best response (planner.response_plans), summed; NaN if no run has them.
  double plans_response = 0;
  double no_plan_share = 0;           ///< no_plan / replans (NaN without replans)
  double no_plan_longest_streak = 0;  ///< the most replans in a row without one, over the runs
  /// Cars collided with by class (sim/collision.hpp), summed; NaN if no run has the class counts.
  double collisions_rear_ended = 0, collisions_cut_in = 0, collisions_ego_at_fault = 0;
  double latency_p95_worst_ms = 0;  ///< the largest per-run p95
  double latency_max_ms = 0;        ///< the largest replan latency of any run
  /// The same for the replans of 8 players (the ego and 7 replicas), NaN if none had 8.
  double latency_8_players_p95_worst_ms = 0, latency_8_players_max_ms = 0;
  /// Wall time: the mean per finished run, and the episodes' simulated time over it (pooled).
  double wall_time_mean_s = 0, realtime_factor = 0;
  /// Hypothesis accuracy (sim/prediction_accuracy.hpp), pooled over the runs' predictions
  /// (each run's means weighted by its hyp_outcomes); NaN without any.
  double hyp_outcomes = 0, hyp_lane_changes = 0;
  double hyp_ade_most_probable = 0, hyp_fde_most_probable = 0, hyp_ade_best = 0, hyp_fde_best = 0;
  double hyp_brier = 0, hyp_log_likelihood = 0;
  /// The reliability diagram of P(lane change), per tenth of P: predictions, those followed by
  /// a lane change, and the sum of their P (pooled).
  std::array<double, 10> rel_n{}, rel_changed{}, rel_p_sum{};
};

/// A paired comparison of one variant against the baseline on the same seeds.
struct PairedRow {
  std::string param_value, variant, baseline, metric;
  PairedDiff diff;
};

struct ReportOptions {
  /// parameter key to group by, or several separated by commas ("scenario,prior": one group per
  /// combination, in the runs' order); empty: the first parameter of the runs
  std::string by;
  std::uint64_t seed = 20240613;
  int resamples = 2000;
  std::string baseline;  ///< variant the others are compared with; empty: "game" or the first
};

struct Report {
  std::string by;
  std::string baseline;
  std::vector<std::string> sweep_ids;
  std::vector<GroupStats> groups;
  std::vector<PairedRow> paired;
  std::size_t total_runs = 0, failed_runs = 0;
};

/// The run's value of the --by key(s) (its group's parameter value): "v1 / v2" for keys
/// "k1,k2", "" for no key.
std::string paramValue(const RunRecord& r, const std::string& by);

/// Whether a finished run had a collision (metric `collisions` > 0 or end reason "collision").
bool hadCollision(const RunRecord& r);

/// Computes the report from stored runs. Throws std::runtime_error for an unknown --by key (any
/// of a list).
Report buildReport(const std::vector<RunRecord>& runs, const ReportOptions& opts);

/// The report's markdown; `runs_section` (experiments/report_runs.hpp) goes before the figures.
std::string reportMarkdown(const Report& rep, const std::string& db_path,
                           const std::vector<std::string>& figures,
                           const std::string& runs_section = "");
std::string reportCsv(const Report& rep);
std::string pairedCsv(const Report& rep);
/// One line per run with the values the plots need.
std::string runsCsv(const std::vector<RunRecord>& runs, const std::string& by);
/// The plot script of the source tree this binary was built from: scripts/plot_report.py
/// (under sourceDir(), the way `mhgame run` finds scripts/plot_run.py).
std::string plotScriptPath();

/// What makePlots made: the figure files (in OUT_DIR), or none and why.
struct PlotResult {
  std::vector<std::string> figures;
  std::string error;  ///< empty if the plots were made
};

/// Copies the matplotlib `script` to OUT_DIR/plot_report.py (so the report folder can redraw its
/// plots) and runs `PYTHON OUT_DIR/plot_report.py OUT_DIR BY > OUT_DIR/plot.log 2>&1`. A missing
/// script, a failed copy or a failing run give no figures and an `error`; nothing throws.
PlotResult makePlots(const std::string& python, const std::string& script,
                     const std::string& out_dir, const std::string& by);

}  // namespace mhgame::sim
