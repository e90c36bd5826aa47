// Report statistics (Wilson, quantiles, seeded bootstrap, paired bootstrap), the report's
// markdown and CSV, and the run of its plot script (scripts/plot_report.py).
#include "experiments/report_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/version.hpp"
#include "experiments/sweep_slurm.hpp"

namespace mhgame::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

std::optional<double> asNumber(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return std::nullopt;
  return d;
}

std::string fmt(double x, int prec = 3) {
  if (!std::isfinite(x)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, x);
  return buf;
}
std::string fmtFixed(double x, int prec = 2) {
  if (!std::isfinite(x)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, x);
  return buf;
}
std::string csvNum(double x) {
  if (!std::isfinite(x)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}
std::string csvText(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// Values of a metric over runs (NULLs left out).
std::vector<double> values(const std::vector<const RunRecord*>& runs, const std::string& metric) {
  std::vector<double> out;
  for (const auto* r : runs) {
    const auto v = r->metric(metric);
    if (v && std::isfinite(*v)) out.push_back(*v);
  }
  return out;
}

// The keys of a --by value: one key, or several separated by commas.
std::vector<std::string> byKeys(const std::string& by) {
  std::vector<std::string> keys;
  std::stringstream ss(by);
  for (std::string k; std::getline(ss, k, ',');) keys.push_back(k);
  return keys;
}

// The key pairing runs across variants: the seed and every parameter except those of `by`.
std::string pairKey(const RunRecord& r, const std::string& by) {
  const std::vector<std::string> keys = byKeys(by);
  std::string k = std::to_string(r.seed);
  for (const auto& [key, v] : r.params)
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) k += ";" + key + "=" + v;
  return k;
}

}  // namespace

std::string paramValue(const RunRecord& r, const std::string& by) {
  if (by.empty()) return "";
  std::string out;
  bool first = true;
  for (const auto& key : byKeys(by)) {
    const std::string* v = r.param(key);
    out += (first ? "" : " / ") + (v ? *v : std::string());
    first = false;
  }
  return out;
}

namespace {

struct MetricDef {
  const char* name;
  MetricSummary GroupStats::*field;
};
const std::vector<MetricDef>& summarizedMetrics() {
  static const std::vector<MetricDef> defs{
      {"min_ttc_s", &GroupStats::min_ttc},
      {"min_gap_m", &GroupStats::min_gap},
      {"jerk_long_rms", &GroupStats::jerk_long_rms},
      {"jerk_lat_rms", &GroupStats::jerk_lat_rms},
      {"accel_long_rms", &GroupStats::accel_long_rms},
      {"accel_lat_rms", &GroupStats::accel_lat_rms},
      {"mean_speed_mps", &GroupStats::mean_speed},
      {"time_loss_s", &GroupStats::time_loss},
      {"follower_decel_max_mps2", &GroupStats::follower_decel_max},
      {"imposed_decel_mean_mps2", &GroupStats::imposed_decel_mean},
      {"imposed_decel_new_max_mps2", &GroupStats::imposed_decel_new_max},
      {"imposed_decel_led_new_max_mps2", &GroupStats::imposed_decel_led_new_max},
      {"imposed_time_loss_s", &GroupStats::imposed_time_loss}};
  return defs;
}

}  // namespace

Interval wilsonInterval(std::size_t k, std::size_t n, double z) {
  if (n == 0) return {0, 1};
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(k) / nn;
  const double z2 = z * z;
  const double denom = 1 + z2 / nn;
  const double center = (p + z2 / (2 * nn)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn)) / denom;
  return {std::max(0.0, center - half), std::min(1.0, center + half)};
}

double quantile(std::vector<double> x, double q) {
  if (x.empty()) return kNaN;
  std::sort(x.begin(), x.end());
  const double h = (static_cast<double>(x.size()) - 1) * q;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, x.size() - 1);
  return x[lo] + (h - static_cast<double>(lo)) * (x[hi] - x[lo]);
}

double mean(const std::vector<double>& x) {
  if (x.empty()) return kNaN;
  double s = 0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint64_t SplitMix64::below(std::uint64_t n) {
  // Reject the low values that would bias x % n: threshold = 2^64 mod n.
  const std::uint64_t threshold = (0 - n) % n;
  while (true) {
    const std::uint64_t x = next();
    if (x >= threshold) return x % n;
  }
}

Interval bootstrapMeanInterval(const std::vector<double>& x, std::uint64_t seed, int resamples,
                               double level) {
  if (x.empty()) return {kNaN, kNaN};
  SplitMix64 rng(seed);
  std::vector<double> means;
  means.reserve(static_cast<std::size_t>(resamples));
  const std::uint64_t n = x.size();
  for (int b = 0; b < resamples; ++b) {
    double s = 0;
    for (std::uint64_t i = 0; i < n; ++i) s += x[rng.below(n)];
    means.push_back(s / static_cast<double>(n));
  }
  return {quantile(means, (1 - level) / 2), quantile(means, (1 + level) / 2)};
}

PairedDiff pairedBootstrap(const std::vector<double>& a, const std::vector<double>& b,
                           std::uint64_t seed, int resamples, double level) {
  if (a.size() != b.size()) throw std::invalid_argument("pairedBootstrap: sizes differ");
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  PairedDiff out;
  out.n = d.size();
  out.mean_diff = mean(d);
  out.ci = bootstrapMeanInterval(d, seed, resamples, level);
  return out;
}

MetricSummary summarize(const std::vector<double>& x, std::uint64_t seed, int resamples) {
  MetricSummary s;
  s.n = x.size();
  s.mean = mean(x);
  s.median = quantile(x, 0.5);
  s.p5 = quantile(x, 0.05);
  s.p95 = quantile(x, 0.95);
  s.mean_ci = bootstrapMeanInterval(x, seed, resamples);
  return s;
}

bool hadCollision(const RunRecord& r) {
  if (r.end_reason == "collision") return true;
  const auto c = r.metric("collisions");
  return c && *c > 0;
}

namespace {

using GroupKey = std::pair<std::string, std::string>;  // (parameter value, variant)
using RunGroups = std::map<GroupKey, std::vector<const RunRecord*>>;

// The parameter keys and variants of the runs, in first-seen order.
struct RunAxes {
  std::vector<std::string> keys, variants;
};

RunAxes runAxes(const std::vector<RunRecord>& runs, Report& rep) {
  RunAxes ax;
  std::set<std::string> sweeps;
  for (const auto& r : runs) {
    sweeps.insert(r.sweep_id);
    for (const auto& [k, v] : r.params)
      if (std::find(ax.keys.begin(), ax.keys.end(), k) == ax.keys.end()) ax.keys.push_back(k);
    if (std::find(ax.variants.begin(), ax.variants.end(), r.variant) == ax.variants.end())
      ax.variants.push_back(r.variant);
  }
  rep.sweep_ids.assign(sweeps.begin(), sweeps.end());
  return ax;
}

// The grouping key (--by, default the first parameter) and the baseline variant (--baseline,
// default "game" or the first variant). Throws std::runtime_error for an unknown --by key.
void chooseByAndBaseline(const RunAxes& ax, const ReportOptions& opts, Report& rep) {
  const auto& keys = ax.keys;
  const auto& variants = ax.variants;
  rep.by = opts.by.empty() ? (keys.empty() ? "" : keys.front()) : opts.by;
  for (const auto& k : rep.by.empty() ? std::vector<std::string>{} : byKeys(rep.by)) {
    if (std::find(keys.begin(), keys.end(), k) != keys.end()) continue;
    std::string list;
    for (const auto& key : keys) list += (list.empty() ? "" : ", ") + key;
    throw std::runtime_error("--by " + rep.by + ": no run has the parameter '" + k +
                             "' (parameters: " + (list.empty() ? "none" : list) +
                             "; several keys are separated by commas)");
  }
  rep.baseline = opts.baseline;
  if (!rep.baseline.empty() &&
      std::find(variants.begin(), variants.end(), rep.baseline) == variants.end()) {
    std::string list;
    for (const auto& v : variants) list += (list.empty() ? "" : ", ") + v;
    throw std::runtime_error(
        "--baseline " + rep.baseline +
        ": no run has this variant (variants: " + (list.empty() ? "none" : list) + ")");
  }
  if (rep.baseline.empty())
    rep.baseline = std::find(variants.begin(), variants.end(), "game") != variants.end()
                       ? "game"
                       : (variants.empty() ? "" : variants.front());
}

// Parameter values: numeric order if all are numbers, else first-seen order.
std::vector<std::string> parameterValues(const std::vector<RunRecord>& runs,
                                         const std::string& by) {
  std::vector<std::string> pvalues;
  for (const auto& r : runs) {
    const std::string v = paramValue(r, by);
    if (std::find(pvalues.begin(), pvalues.end(), v) == pvalues.end()) pvalues.push_back(v);
  }
  const bool numeric = std::all_of(pvalues.begin(), pvalues.end(),
                                   [](const std::string& s) { return asNumber(s).has_value(); });
  if (numeric)
    std::stable_sort(
        pvalues.begin(), pvalues.end(),
        [](const std::string& a, const std::string& b) { return *asNumber(a) < *asNumber(b); });
  return pvalues;
}

// The largest value of a metric over the runs; NaN if none has it.
double largest(const std::vector<const RunRecord*>& runs, const std::string& metric) {
  const std::vector<double> v = values(runs, metric);
  return v.empty() ? kNaN : *std::max_element(v.begin(), v.end());
}

// The sum of a metric over the runs that have it; NaN if none has it.
double total(const std::vector<const RunRecord*>& runs, const std::string& metric) {
  const std::vector<double> v = values(runs, metric);
  double sum = 0;
  for (double x : v) sum += x;
  return v.empty() ? kNaN : sum;
}

// The plan sources, the replans without a solver plan, the collisions by class and the worst
// latencies of a group's finished runs.
void addPlanStats(const std::vector<const RunRecord*>& fin, GroupStats& g) {
  g.replans = g.plans_previous = g.plans_brake = g.no_plan = 0;
  for (const auto* r : fin) {
    g.replans += r->metric("replans").value_or(0);
    const auto previous = r->metric("plans_previous"), brake = r->metric("plans_brake");
    g.plans_previous += previous.value_or(0);
    g.plans_brake += brake.value_or(0);
    g.no_plan += previous || brake ? previous.value_or(0) + brake.value_or(0)
                                   : r->metric("fallbacks").value_or(0);
  }
  g.no_plan_share = g.replans > 0 ? g.no_plan / g.replans : kNaN;
  g.plans_response = total(fin, "plans_response");
  g.no_plan_longest_streak = largest(fin, "no_plan_longest_streak");
  g.collisions_rear_ended = total(fin, "collisions_rear_ended");
  g.collisions_cut_in = total(fin, "collisions_cut_in");
  g.collisions_ego_at_fault = total(fin, "collisions_ego_at_fault");
  g.latency_p95_worst_ms = largest(fin, "replan_latency_p95_ms");
  g.latency_max_ms = largest(fin, "replan_latency_max_ms");
  g.latency_8_players_p95_worst_ms = largest(fin, "replan_latency_by_players_8_p95_ms");
  g.latency_8_players_max_ms = largest(fin, "replan_latency_by_players_8_max_ms");
}

// Wall time and hypothesis accuracy, pooled over a group's finished runs.
void addAccuracyStats(const std::vector<const RunRecord*>& fin, GroupStats& g) {
  double wall = 0, simulated = 0;
  for (const auto* r : fin) {
    wall += r->wall_time_s;
    simulated += r->metric("duration_s").value_or(0);
  }
  g.wall_time_mean_s = fin.empty() ? kNaN : wall / static_cast<double>(fin.size());
  g.realtime_factor = wall > 0 ? simulated / wall : kNaN;
  // The counts add up (NaN where no run has them); the means are weighted by the predictions.
  g.hyp_outcomes = total(fin, "hyp_outcomes");
  g.hyp_lane_changes = total(fin, "hyp_lane_changes");
  for (std::size_t b = 0; b < g.rel_n.size(); ++b) {
    const std::string sb = std::to_string(b);
    g.rel_n[b] = total(fin, "hyp_rel_n_" + sb);
    g.rel_changed[b] = total(fin, "hyp_rel_changed_" + sb);
    g.rel_p_sum[b] = total(fin, "hyp_rel_psum_" + sb);
  }
  const std::pair<double GroupStats::*, const char*> means[] = {
      {&GroupStats::hyp_ade_most_probable, "hyp_ade_most_probable_m"},
      {&GroupStats::hyp_fde_most_probable, "hyp_fde_most_probable_m"},
      {&GroupStats::hyp_ade_best, "hyp_ade_best_m"},
      {&GroupStats::hyp_fde_best, "hyp_fde_best_m"},
      {&GroupStats::hyp_brier, "hyp_brier"},
      {&GroupStats::hyp_log_likelihood, "hyp_log_likelihood"}};
  for (const auto& [field, name] : means) {
    double sum = 0, n = 0;
    for (const auto* r : fin) {
      const double k = r->metric("hyp_outcomes").value_or(0);
      if (!(k > 0)) continue;
      sum += k * r->metric(name).value_or(kNaN);
      n += k;
    }
    g.*field = n > 0 ? sum / n : kNaN;
  }
}

// The statistics of one group from its runs (`all`) and its finished runs (`fin`).
GroupStats groupStats(const std::string& pv, const std::string& variant,
                      const std::vector<const RunRecord*>& all,
                      const std::vector<const RunRecord*>& fin, const ReportOptions& opts) {
  GroupStats g;
  g.param_value = pv;
  g.variant = variant;
  g.runs = all.size();
  g.ok = fin.size();
  g.failed = g.runs - g.ok;
  for (const auto* r : fin) g.collisions += hadCollision(*r) ? 1 : 0;
  g.collision_ci = wilsonInterval(g.collisions, g.ok);
  for (const auto& def : summarizedMetrics()) {
    const std::uint64_t s = opts.seed ^ fnv1a(pv + "|" + variant + "|" + def.name);
    g.*(def.field) = summarize(values(fin, def.name), s, opts.resamples);
  }
  double fallbacks = 0, replans = 0;
  for (const auto* r : fin) {
    fallbacks += r->metric("fallbacks").value_or(0);
    replans += r->metric("replans").value_or(0);
  }
  g.fallback_rate = replans > 0 ? fallbacks / replans : kNaN;
  g.latency_p50_ms = quantile(values(fin, "replan_latency_p50_ms"), 0.5);
  g.latency_p95_ms = quantile(values(fin, "replan_latency_p95_ms"), 0.5);
  addPlanStats(fin, g);
  addAccuracyStats(fin, g);
  double hard = 0;
  for (const auto* r : fin) {
    const double n = r->metric("imposed_events").value_or(0);
    g.imposed_events += n;
    hard += n * r->metric("imposed_hard_brake_share").value_or(0);
  }
  g.imposed_hard_share = g.imposed_events > 0 ? hard / g.imposed_events : kNaN;
  return g;
}

// A metric of a run for the paired comparisons ("collision": 1 or 0).
std::optional<double> pairedValue(const RunRecord& r, const std::string& m) {
  if (m == "collision") return hadCollision(r) ? 1.0 : 0.0;
  return r.metric(m);
}

// The paired difference of one metric between a variant's runs and the baseline's runs with
// the same pair key; nullopt if no pair has both values finite.
std::optional<PairedRow> pairedRow(const std::string& pv, const std::string& variant,
                                   const std::string& m, const std::vector<const RunRecord*>& runs,
                                   const std::map<std::string, const RunRecord*>& base,
                                   const Report& rep, const ReportOptions& opts) {
  std::vector<std::pair<std::string, std::pair<double, double>>> pairs;
  for (const auto* r : runs) {
    const auto b = base.find(pairKey(*r, rep.by));
    if (b == base.end()) continue;
    const std::optional<double> va = pairedValue(*r, m), vb = pairedValue(*b->second, m);
    if (va && vb && std::isfinite(*va) && std::isfinite(*vb))
      pairs.push_back({b->first, {*va, *vb}});
  }
  if (pairs.empty()) return std::nullopt;
  std::sort(pairs.begin(), pairs.end());  // by pair key: independent of storage order
  std::vector<double> a, b;
  for (const auto& p : pairs) {
    a.push_back(p.second.first);
    b.push_back(p.second.second);
  }
  PairedRow row;
  row.param_value = pv;
  row.variant = variant;
  row.baseline = rep.baseline;
  row.metric = m;
  row.diff =
      pairedBootstrap(a, b, opts.seed ^ fnv1a(pv + "|" + variant + "|paired|" + m), opts.resamples);
  return row;
}

// Paired comparisons against the baseline on the same seeds (and other parameters).
void addPairedRows(const std::vector<std::string>& pvalues,
                   const std::vector<std::string>& variants, const RunGroups& ok,
                   const ReportOptions& opts, Report& rep) {
  const std::vector<std::string> paired_metrics{"collision",
                                                "min_ttc_s",
                                                "min_gap_m",
                                                "jerk_long_rms",
                                                "time_loss_s",
                                                "mean_speed_mps",
                                                "follower_decel_max_mps2"};
  for (const auto& pv : pvalues) {
    const auto base_it = ok.find({pv, rep.baseline});
    if (base_it == ok.end()) continue;
    std::map<std::string, const RunRecord*> base;
    for (const auto* r : base_it->second) base[pairKey(*r, rep.by)] = r;
    for (const auto& variant : variants) {
      if (variant == rep.baseline) continue;
      const auto it = ok.find({pv, variant});
      if (it == ok.end()) continue;
      for (const auto& m : paired_metrics) {
        auto row = pairedRow(pv, variant, m, it->second, base, rep, opts);
        if (row) rep.paired.push_back(std::move(*row));
      }
    }
  }
}

}  // namespace

Report buildReport(const std::vector<RunRecord>& runs, const ReportOptions& opts) {
  Report rep;
  const RunAxes ax = runAxes(runs, rep);
  chooseByAndBaseline(ax, opts, rep);
  const std::vector<std::string> pvalues = parameterValues(runs, rep.by);

  RunGroups all, ok;
  for (const auto& r : runs) {
    const auto key = std::make_pair(paramValue(r, rep.by), r.variant);
    all[key].push_back(&r);
    if (r.status == "ok") ok[key].push_back(&r);
    ++rep.total_runs;
    if (r.status != "ok") ++rep.failed_runs;
  }
  for (const auto& pv : pvalues) {
    for (const auto& variant : ax.variants) {
      const auto key = std::make_pair(pv, variant);
      if (!all.count(key)) continue;
      rep.groups.push_back(groupStats(pv, variant, all[key], ok[key], opts));
    }
  }
  addPairedRows(pvalues, ax.variants, ok, opts, rep);
  return rep;
}

namespace {

// A count that may be unknown (NaN: no run had the metric).
std::string fmtCount(double x) {
  return std::isfinite(x) ? fmtFixed(x, 0) : "n/a";
}

// The report's table of plan sources, collisions by class and worst latencies.
void planTable(const Report& rep, const std::string& by, std::ostringstream& md) {
  md << "\n## Plans, collisions by class, replan latency\n\n";
  md << "| " << by
     << " | variant | replans | no plan % | previous | brake | response | longest no-plan "
        "streak | "
        "collisions rear-ended | collisions cut in | collisions ego at fault | "
        "replan p95 (ms, median of runs) | "
        "replan p95 (ms, worst run) | replan max (ms) | 8 players p95 (ms, worst run) | "
        "8 players max (ms) |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : rep.groups) {
    md << "| " << g.param_value << " | " << g.variant << " | " << fmtCount(g.replans) << " | "
       << fmtFixed(100.0 * g.no_plan_share, 2) << " | " << fmtCount(g.plans_previous) << " | "
       << fmtCount(g.plans_brake) << " | " << fmtCount(g.plans_response) << " | "
       << fmtCount(g.no_plan_longest_streak) << " | " << fmtCount(g.collisions_rear_ended) << " | "
       << fmtCount(g.collisions_cut_in) << " | " << fmtCount(g.collisions_ego_at_fault) << " | "
       << fmt(g.latency_p95_ms) << " | " << fmt(g.latency_p95_worst_ms) << " | "
       << fmt(g.latency_max_ms) << " | " << fmt(g.latency_8_players_p95_worst_ms) << " | "
       << fmt(g.latency_8_players_max_ms) << " |\n";
  }
  md << "\nNo plan: replans without a solver plan (the previous plan kept, or braking), pooled "
        "over the runs' replans. Response: replans that followed the ego's best response to the "
        "cars' constant-velocity predictions (a solver plan, not the game's). Collisions by class: "
        "the cars collided with, `rear_ended` (hit "
        "from behind in the ego's lane), `cut_in` (a car that moved sideways into the ego, which "
        "did not move into it) or `ego_at_fault` (everything else). 8 players: the "
        "replans with the ego and 7 replicas; n/a if none had 8.\n";
}

}  // namespace

std::string reportMarkdown(const Report& rep, const std::string& db_path,
                           const std::vector<std::string>& figures,
                           const std::string& runs_section) {
  std::ostringstream md;
  const std::string by = rep.by.empty() ? "(no parameter)" : rep.by;
  md << "# Sweep report\n\n";
  md << "Source: `" << db_path << "`; sweep";
  md << (rep.sweep_ids.size() == 1 ? " " : "s ");
  for (std::size_t i = 0; i < rep.sweep_ids.size(); ++i)
    md << (i ? ", " : "") << "`" << rep.sweep_ids[i] << "`";
  md << ". " << rep.total_runs << " runs, " << rep.failed_runs
     << " failed or timed out (left out of the statistics). Grouped by `" << by
     << "` and variant.\n\n";
  md << "Intervals are 95 %: Wilson score for rates, percentile bootstrap (2000 resamples, "
        "seeded) for means. Minimum TTC leaves out runs in which no TTC was observed.\n\n";

  md << "## Safety\n\n";
  md << "| " << by
     << " | variant | runs | ok | collisions | collision rate [95% CI] | "
        "min TTC n | min TTC median | min TTC p5 | min TTC mean [95% CI] | min gap median | "
        "min gap p5 | min gap mean [95% CI] |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : rep.groups) {
    const double rate = g.ok ? static_cast<double>(g.collisions) / static_cast<double>(g.ok) : kNaN;
    md << "| " << g.param_value << " | " << g.variant << " | " << g.runs << " | " << g.ok << " | "
       << g.collisions << " | " << fmtFixed(rate, 3) << " [" << fmtFixed(g.collision_ci.lo, 3)
       << ", " << fmtFixed(g.collision_ci.hi, 3) << "] | " << g.min_ttc.n << " | "
       << fmt(g.min_ttc.median) << " | " << fmt(g.min_ttc.p5) << " | " << fmt(g.min_ttc.mean)
       << " [" << fmt(g.min_ttc.mean_ci.lo) << ", " << fmt(g.min_ttc.mean_ci.hi) << "] | "
       << fmt(g.min_gap.median) << " | " << fmt(g.min_gap.p5) << " | " << fmt(g.min_gap.mean)
       << " [" << fmt(g.min_gap.mean_ci.lo) << ", " << fmt(g.min_gap.mean_ci.hi) << "] |\n";
  }
  planTable(rep, by, md);
  auto ci = [](const MetricSummary& m) {
    return fmt(m.mean) + " [" + fmt(m.mean_ci.lo) + ", " + fmt(m.mean_ci.hi) + "]";
  };
  md << "\n## Comfort and efficiency (means [95% CI])\n\n";
  md << "| " << by
     << " | variant | jerk long RMS | jerk lat RMS | accel long RMS | "
        "accel lat RMS | mean speed (m/s) | time loss (s) | follower decel max (m/s^2) | "
        "fallback rate | replan p50 (ms) | replan p95 (ms) |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : rep.groups) {
    md << "| " << g.param_value << " | " << g.variant << " | " << ci(g.jerk_long_rms) << " | "
       << ci(g.jerk_lat_rms) << " | " << ci(g.accel_long_rms) << " | " << ci(g.accel_lat_rms)
       << " | " << ci(g.mean_speed) << " | " << ci(g.time_loss) << " | " << ci(g.follower_decel_max)
       << " | " << fmtFixed(g.fallback_rate, 3) << " | " << fmt(g.latency_p50_ms) << " | "
       << fmt(g.latency_p95_ms) << " |\n";
  }
  md << "\nReplan latency: median over runs of each run's p50 and p95. Follower decel max: the "
        "hardest braking of the car behind the ego in its lane, per run (what the ego's cut-ins "
        "and brakings cost the car behind it).\n";
  md << "\n## Politeness toward others\n\n";
  md << "| " << by
     << " | variant | followers watched | braking harder than b_safe | decel per follower (m/s^2) "
        "| new follower's hardest (m/s^2) | ... with the ego its leader (m/s^2) | their time loss "
        "(s) |\n";
  md << "|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : rep.groups) {
    md << "| " << g.param_value << " | " << g.variant << " | " << fmtCount(g.imposed_events)
       << " | " << fmtFixed(g.imposed_hard_share, 3) << " | " << ci(g.imposed_decel_mean) << " | "
       << ci(g.imposed_decel_new_max) << " | " << ci(g.imposed_decel_led_new_max) << " | "
       << ci(g.imposed_time_loss) << " |\n";
  }
  md << "\nAt every change of the ego's lane (a lane change or a merge) the car behind it in its "
        "new lane and the one behind it in the lane it left are watched for 5 s: their hardest "
        "braking, the share above b_safe (metrics.hard_brake_decel_mps2, 4 m/s^2 by default; "
        "pooled over the followers) and the time they lose against keeping their speed; "
        "\"with the ego its leader\": the new follower's hardest braking at the steps the ego "
        "is the nearest car ahead in its path (what it brakes for others is left out). Means "
        "over the runs [95% CI]; runs without a lane change have none.\n";
  md << "\n## Hypothesis accuracy and wall time\n\n";
  md << "| " << by
     << " | variant | predictions | lane changes | ADE most probable (m) | FDE most probable (m) "
        "| ADE best (m) | FDE best (m) | Brier | log-likelihood | wall per run (s) | x real time "
        "|\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : rep.groups) {
    md << "| " << g.param_value << " | " << g.variant << " | " << fmtCount(g.hyp_outcomes) << " | "
       << fmtCount(g.hyp_lane_changes) << " | " << fmt(g.hyp_ade_most_probable) << " | "
       << fmt(g.hyp_fde_most_probable) << " | " << fmt(g.hyp_ade_best) << " | "
       << fmt(g.hyp_fde_best) << " | " << fmt(g.hyp_brier) << " | " << fmt(g.hyp_log_likelihood)
       << " | " << fmt(g.wall_time_mean_s) << " | " << fmt(g.realtime_factor) << " |\n";
  }
  md << "\nPredictions: per car and replan whose plan came from the solver, its replicas' "
        "trajectories against what it did over the next 3 s (pooled over the runs); ADE / FDE: "
        "mean / final displacement error of the most probable and of the best replica; Brier and "
        "log-likelihood: of the lane-change probability (the sum over its lane-change replicas) "
        "against whether the car changed lanes. Wall time: the run's (SUMO's warm-up included); "
        "x real time: the episodes' time over it.\n";
  if (!rep.paired.empty()) {
    md << "\n## Paired comparisons with `" << rep.baseline << "` (same seeds)\n\n";
    md << "Difference variant - " << rep.baseline
       << " per seed; mean and paired-bootstrap 95 % interval. `collision` is the difference "
          "in collision rate.\n\n";
    md << "| " << by << " | variant | metric | pairs | mean difference [95% CI] |\n";
    md << "|---|---|---|---|---|\n";
    for (const auto& p : rep.paired) {
      md << "| " << p.param_value << " | " << p.variant << " | " << p.metric << " | " << p.diff.n
         << " | " << fmt(p.diff.mean_diff) << " [" << fmt(p.diff.ci.lo) << ", " << fmt(p.diff.ci.hi)
         << "] |\n";
    }
  }
  md << runs_section;
  if (!figures.empty()) {
    md << "\n## Figures\n\n";
    for (const auto& f : figures) md << "![" << f << "](" << f << ")\n\n";
  }
  return md.str();
}

std::string reportCsv(const Report& rep) {
  std::ostringstream out;
  out << "by,param_value,variant,runs,ok,failed,collisions,collision_rate,collision_lo,"
         "collision_hi";
  for (const auto& def : summarizedMetrics()) {
    const std::string n = def.name;
    out << "," << n << "_n," << n << "_mean," << n << "_median," << n << "_p5," << n << "_p95," << n
        << "_ci_lo," << n << "_ci_hi";
  }
  out << ",fallback_rate,replan_latency_p50_ms,replan_latency_p95_ms,replans,plans_previous,"
         "plans_brake,plans_response,no_plan_share,no_plan_longest_streak,collisions_rear_ended,"
         "collisions_cut_in,collisions_ego_at_fault,replan_latency_p95_worst_ms,replan_latency_max_"
         "ms,"
         "replan_latency_8_players_p95_worst_ms,replan_latency_8_players_max_ms,"
         "wall_time_mean_s,realtime_factor,hyp_outcomes,hyp_lane_changes,"
         "hyp_ade_most_probable_m,hyp_fde_most_probable_m,hyp_ade_best_m,hyp_fde_best_m,"
         "hyp_brier,hyp_log_likelihood";
  for (int b = 0; b < 10; ++b) out << ",rel_n_" << b << ",rel_changed_" << b << ",rel_p_sum_" << b;
  out << "\n";
  for (const auto& g : rep.groups) {
    const double rate = g.ok ? static_cast<double>(g.collisions) / static_cast<double>(g.ok) : kNaN;
    out << csvText(rep.by) << "," << csvText(g.param_value) << "," << csvText(g.variant) << ","
        << g.runs << "," << g.ok << "," << g.failed << "," << g.collisions << "," << csvNum(rate)
        << "," << csvNum(g.collision_ci.lo) << "," << csvNum(g.collision_ci.hi);
    for (const auto& def : summarizedMetrics()) {
      const MetricSummary& m = g.*(def.field);
      out << "," << m.n << "," << csvNum(m.mean) << "," << csvNum(m.median) << "," << csvNum(m.p5)
          << "," << csvNum(m.p95) << "," << csvNum(m.mean_ci.lo) << "," << csvNum(m.mean_ci.hi);
    }
    out << "," << csvNum(g.fallback_rate) << "," << csvNum(g.latency_p50_ms) << ","
        << csvNum(g.latency_p95_ms);
    for (double x : {g.replans,
                     g.plans_previous,
                     g.plans_brake,
                     g.plans_response,
                     g.no_plan_share,
                     g.no_plan_longest_streak,
                     g.collisions_rear_ended,
                     g.collisions_cut_in,
                     g.collisions_ego_at_fault,
                     g.latency_p95_worst_ms,
                     g.latency_max_ms,
                     g.latency_8_players_p95_worst_ms,
                     g.latency_8_players_max_ms,
                     g.wall_time_mean_s,
                     g.realtime_factor,
                     g.hyp_outcomes,
                     g.hyp_lane_changes,
                     g.hyp_ade_most_probable,
                     g.hyp_fde_most_probable,
                     g.hyp_ade_best,
                     g.hyp_fde_best,
                     g.hyp_brier,
                     g.hyp_log_likelihood})
      out << "," << csvNum(x);
    for (std::size_t b = 0; b < g.rel_n.size(); ++b)
      out << "," << csvNum(g.rel_n[b]) << "," << csvNum(g.rel_changed[b]) << ","
          << csvNum(g.rel_p_sum[b]);
    out << "\n";
  }
  return out.str();
}

std::string pairedCsv(const Report& rep) {
  std::ostringstream out;
  out << "by,param_value,variant,baseline,metric,pairs,mean_diff,ci_lo,ci_hi\n";
  for (const auto& p : rep.paired) {
    out << csvText(rep.by) << "," << csvText(p.param_value) << "," << csvText(p.variant) << ","
        << csvText(p.baseline) << "," << p.metric << "," << p.diff.n << ","
        << csvNum(p.diff.mean_diff) << "," << csvNum(p.diff.ci.lo) << "," << csvNum(p.diff.ci.hi)
        << "\n";
  }
  return out.str();
}

std::string runsCsv(const std::vector<RunRecord>& runs, const std::string& by) {
  static const std::vector<std::string> cols{
      "min_ttc_s",      "min_gap_m",      "jerk_long_rms", "jerk_lat_rms",
      "accel_long_rms", "mean_speed_mps", "time_loss_s",   "follower_decel_max_mps2"};
  std::ostringstream out;
  out << "param_value,variant,seed,status,end_reason,collision";
  for (const auto& c : cols) out << "," << c;
  out << "\n";
  for (const auto& r : runs) {
    out << csvText(paramValue(r, by)) << "," << csvText(r.variant) << "," << r.seed << ","
        << r.status << "," << csvText(r.end_reason) << "," << (hadCollision(r) ? 1 : 0);
    for (const auto& c : cols) {
      const auto v = r.metric(c);
      out << "," << (v ? csvNum(*v) : "");
    }
    out << "\n";
  }
  return out.str();
}

std::string plotScriptPath() {
  return (fs::path(sourceDir()) / "scripts" / "plot_report.py").string();
}

PlotResult makePlots(const std::string& python, const std::string& script,
                     const std::string& out_dir, const std::string& by) {
  PlotResult res;
  const fs::path out(out_dir);
  std::error_code ec;
  if (!fs::is_regular_file(script, ec)) {
    res.error = "the plot script " + script + " is missing";
    return res;
  }
  const fs::path copy = out / "plot_report.py";
  fs::copy_file(script, copy, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    res.error = "cannot copy the plot script to " + copy.string() + ": " + ec.message();
    return res;
  }
  const fs::path log = out / "plot.log";
  const std::string cmd = shellQuote(python) + " " + shellQuote(copy.string()) + " " +
                          shellQuote(out.string()) + " " + shellQuote(by) + " >" +
                          shellQuote(log.string()) + " 2>&1";
  if (std::system(cmd.c_str()) == 0) {
    res.figures = {"collision_rate.png", "box_min_ttc.png", "box_jerk.png",
                   "safety_efficiency.png"};
    // Only with hypothesis-accuracy data (runs of a planner with hypotheses).
    if (fs::is_regular_file(out / "reliability.png", ec)) res.figures.push_back("reliability.png");
  } else {
    res.error =
        "the plots failed (" + python + " with matplotlib needed; see " + log.string() + ")";
  }
  return res;
}

}  // namespace mhgame::sim
