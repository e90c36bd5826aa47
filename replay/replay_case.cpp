// Replay cases (YAML), golden records (JSON) and their comparison for `mhgame replay`.
#include "replay/replay_case.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "common/config.hpp"

namespace mhgame::sim {

namespace fs = std::filesystem;

namespace {

const Variant kAllVariants[] = {Variant::kGame, Variant::kIgnore, Variant::kCautious,
                                Variant::kPredictThenPlan, Variant::kSumo};

// The variant names of sim/scenario_config.cpp (empty: keep the scenario's).
struct VariantCheck {
  std::optional<std::string> operator()(const std::string& v) const {
    if (v.empty()) return std::nullopt;
    for (Variant k : kAllVariants)
      if (v == variantName(k)) return std::nullopt;
    return describe();
  }
  std::string describe() const {
    std::string s = "one of";
    for (Variant k : kAllVariants) s += std::string(" ") + variantName(k);
    return s;
  }
};

std::string fmt(double v, int precision = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

std::string fmtJson(const nlohmann::json& v) {
  if (v.is_number_float()) {
    std::ostringstream s;
    s.precision(10);
    s << v.get<double>();
    return s.str();
  }
  return v.dump();
}

// Flattens a JSON value into key paths ("planner.speed_weight", "episode.vehicles[0].id").
void flatten(const nlohmann::json& v, const std::string& prefix,
             std::map<std::string, nlohmann::json>& out) {
  if (v.is_object()) {
    for (auto it = v.begin(); it != v.end(); ++it)
      flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
  } else if (v.is_array() && !v.empty() && (v[0].is_object() || v[0].is_array())) {
    for (std::size_t i = 0; i < v.size(); ++i)
      flatten(v[i], prefix + "[" + std::to_string(i) + "]", out);
  } else {
    out[prefix] = v;
  }
}

// Numbers within 1e-9 relative count as equal: a trajectory identical to the last digit can give
// metrics that differ in the last bits with the optimisation level (summation order).
bool sameValue(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return x == y || std::abs(x - y) <= 1e-9 * std::max(std::abs(x), std::abs(y));
  }
  return a == b;
}

// Key-by-key differences of two JSON maps, "key: golden -> now" lines.
std::vector<std::string> differences(const nlohmann::json& golden, const nlohmann::json& now) {
  std::map<std::string, nlohmann::json> g, n;
  flatten(golden, "", g);
  flatten(now, "", n);
  std::vector<std::string> out;
  for (const auto& [k, gv] : g) {
    auto it = n.find(k);
    if (it == n.end()) {
      out.push_back(k + ": " + fmtJson(gv) + " -> (absent)");
    } else if (!sameValue(gv, it->second)) {
      std::string a = fmtJson(gv), b = fmtJson(it->second);
      if (a == b) {  // they differ beyond 10 digits: show every digit
        a = gv.dump();
        b = it->second.dump();
      }
      std::string line = k + ": " + a + " -> " + b;
      if (gv.is_number() && it->second.is_number()) {
        const double d = it->second.get<double>() - gv.get<double>();
        line += " (" + std::string(d >= 0 ? "+" : "") + fmtJson(nlohmann::json(d)) + ")";
      }
      out.push_back(line);
    }
  }
  for (const auto& [k, nv] : n)
    if (!g.count(k)) out.push_back(k + ": (absent) -> " + fmtJson(nv));
  return out;
}

std::string rowText(const TrajectoryRow& r) {
  return "s=" + fmt(r.v[1]) + " d=" + fmt(r.v[2]) + " v_s=" + fmt(r.v[3]) + " v_d=" + fmt(r.v[4]);
}

std::string describeDivergence(std::size_t i, const std::vector<TrajectoryRow>& g,
                               const std::vector<TrajectoryRow>& n, double t0) {
  std::ostringstream s;
  const TrajectoryRow& any = i < g.size() ? g[i] : n[i];
  const double t = any.v[0];
  s << "first divergence at step " << i + 1 << " (t = " << fmt(t, 3) << " s, " << fmt(t - t0, 3)
    << " s after the ego's insertion; golden " << g.size() << " steps, now " << n.size() << ")";
  if (i < g.size() && i < n.size()) {
    s << "\n  golden: t=" << fmt(g[i].v[0], 3) << ' ' << rowText(g[i])
      << "\n  now:    t=" << fmt(n[i].v[0], 3) << ' ' << rowText(n[i]) << "\n  diff:  ";
    const char* names[5] = {"t", "s", "d", "v_s", "v_d"};
    for (std::size_t k = 0; k < 5; ++k) {
      const double d = n[i].v[k] - g[i].v[k];
      s << ' ' << names[k] << (d >= 0 ? "=+" : "=") << fmt(d);
    }
  } else if (i >= g.size()) {
    s << "\n  the golden trajectory ends here; the new run goes on (now: " << rowText(n[i]) << ")";
  } else {
    s << "\n  the new run ends here; the golden trajectory goes on (golden: " << rowText(g[i])
      << ")";
  }
  return s.str();
}

double metricTolerance(const std::string& name, double golden, const ReplayTolerance& tol) {
  auto it = tol.metrics.find(name);
  if (it != tol.metrics.end()) return it->second;
  if (name.rfind("collisions", 0) == 0) return 0.0;
  return tol.abs + tol.rel * std::abs(golden);
}

}  // namespace

template <class V>
void describe(V& v, ReplayTolerance& c) {
  v("rel", c.rel, config::Range<double>{0.0, 1e6});
  v("abs", c.abs, config::Range<double>{0.0, 1e9});
  v("position_m", c.position_m, config::Range<double>{0.0, 1e6});
  v("speed_mps", c.speed_mps, config::Range<double>{0.0, 1e3});
  v("metrics", c.metrics, config::Range<double>{0.0, 1e9});
}

template <class V>
void describe(V& v, ReplayCase& c) {
  v("description", c.description);
  v("scenario", c.scenario, config::NoCheck{}, config::Need::kRequired);
  v("seed", c.seed, config::Range<int>{0, 2147483647}, config::Need::kRequired);
  v("variant", c.variant, VariantCheck{});
  v("duration_s", c.duration_s, config::Above<double>{0.0, 1e5});
  v("set", c.set);
  v("checkpoints_s", c.checkpoints_s);
  v.section("tolerance", c.tolerance);
  if constexpr (std::is_same_v<V, config::Reader>) {
    for (double t : c.checkpoints_s)
      if (!(t >= 0) || !std::isfinite(t))
        v.failHere("checkpoints_s", "every checkpoint must be a time >= 0 (s)");
  }
}

ReplayCase loadReplayCase(const std::string& path) {
  ReplayCase c = config::load<ReplayCase>(path);
  c.file = path;
  const fs::path p(path);
  c.dir = p.has_parent_path() ? p.parent_path().string() : ".";
  std::string stem = p.filename().string();
  const std::string suffix = kCaseSuffix;
  if (stem.size() > suffix.size() &&
      stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
    stem.resize(stem.size() - suffix.size());
  c.name = stem;
  return c;
}

std::vector<std::string> listReplayCases(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw config::ConfigError(dir, "", "not a folder (expected a replay folder of *.case.yaml)");
  std::vector<std::string> out;
  const std::string suffix = kCaseSuffix;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (e.is_regular_file() && f.size() > suffix.size() &&
        f.compare(f.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  if (out.empty())
    throw config::ConfigError(dir, "", "no replay cases (*.case.yaml) in this folder");
  return out;
}

std::vector<std::string> replayOverrides(const ReplayCase& c) {
  std::vector<std::string> o{"sumo.fcd_output=false"};
  if (!c.variant.empty()) o.push_back("planner.variant=" + c.variant);
  if (c.duration_s) {
    std::ostringstream s;
    s.precision(17);
    s << *c.duration_s;
    o.push_back("episode.duration_s=" + s.str());
  }
  o.insert(o.end(), c.set.begin(), c.set.end());
  return o;
}

std::string replayScenarioPath(const ReplayCase& c) {
  if (!c.scenario.empty() && c.scenario[0] == '/') return c.scenario;
  return (fs::path(c.dir) / c.scenario).lexically_normal().string();
}

ScenarioConfig loadReplayScenario(const ReplayCase& c) {
  ScenarioConfig cfg = loadScenario(replayScenarioPath(c), replayOverrides(c));
  cfg.sumo.seed = c.seed;
  const std::string where = "replay case '" + c.name + "' (scenario " + c.scenario + "): ";
  if (cfg.planner.solver.time_budget_seconds > 0)
    throw config::ConfigError(
        c.file, "planner.time_budget_s",
        where + "planner.time_budget_s = " +
            fmtJson(nlohmann::json(cfg.planner.solver.time_budget_seconds)) +
            " turns on a wall-clock solver budget, so the run would depend on the machine's "
            "speed and load; a replay case must keep it 0 (off)");
  for (const auto& a : cfg.sumo.extra_args)
    if (a == "--random" || a.rfind("--random=", 0) == 0 || a == "--seed" ||
        a.rfind("--seed=", 0) == 0)
      throw config::ConfigError(c.file, "sumo.extra_args",
                                where + "'" + a +
                                    "' changes SUMO's random seed; a replay case's traffic must "
                                    "come from its `seed` alone");
  return cfg;
}

std::vector<double> checkpointTimes(const ReplayCase& c, const ScenarioConfig& cfg) {
  if (!c.checkpoints_s.empty()) return c.checkpoints_s;
  std::vector<double> out;
  for (double q : {0.25, 0.5, 0.75, 1.0})
    out.push_back(std::round(q * cfg.episode.duration_s * 10.0) / 10.0);
  return out;
}

// Latencies, and the LQ solves of solves whose result was not taken, which depend on when
// each of two solver threads stopped the other (planner.solver_threads).
bool isWallClockMetric(const std::string& name) {
  return name.find("latency") != std::string::npos || name == "lq_solves_not_taken";
}

nlohmann::json makeGoldenRecord(const ReplayCase& c, const ScenarioConfig& cfg,
                                const nlohmann::json& summary,
                                const std::vector<TrajectoryRow>& rows) {
  nlohmann::json g;
  g["format"] = kGoldenFormat;
  g["case"] = c.name;
  if (!c.description.empty()) g["description"] = c.description;
  g["scenario"] = c.scenario;
  g["seed"] = c.seed;
  g["variant"] = variantName(cfg.planner.variant);
  g["overrides"] = replayOverrides(c);
  g["duration_s"] = cfg.episode.duration_s;
  g["end_reason"] = summary.value("end_reason", "");
  if (summary.contains("message")) g["message"] = summary["message"];
  const double t0 = summary.value("ego_start_time_s", 0.0);
  g["ego_start_time_s"] = t0;
  g["trajectory"] = {{"file", c.name + ".trajectory.csv"},
                     {"sha256", sha256Hex(canonicalText(rows))},
                     {"steps", rows.size()},
                     {"columns", kTrajectoryHeader},
                     {"rounding", "printf %.6f of the steps.csv values"}};
  nlohmann::json cps = nlohmann::json::array();
  for (double tr : checkpointTimes(c, cfg)) {
    nlohmann::json cp{{"t_rel", tr}};
    auto it = std::find_if(rows.begin(), rows.end(),
                           [&](const TrajectoryRow& r) { return r.v[0] >= t0 + tr - 1e-6; });
    if (it == rows.end()) {
      cp["reached"] = false;
    } else {
      cp["t"] = it->v[0];
      cp["s"] = it->v[1];
      cp["d"] = it->v[2];
      cp["v_s"] = it->v[3];
      cp["v_d"] = it->v[4];
    }
    cps.push_back(cp);
  }
  g["checkpoints"] = cps;
  nlohmann::json metrics = nlohmann::json::object();
  if (summary.contains("metrics"))
    for (auto it = summary["metrics"].begin(); it != summary["metrics"].end(); ++it)
      if (!isWallClockMetric(it.key())) metrics[it.key()] = it.value();
  g["metrics"] = metrics;
  g["solver_status_counts"] = summary.value("solver_status_counts", nlohmann::json::object());
  g["config"] = summary.value("config", nlohmann::json::object());
  nlohmann::json versions = summary.value("versions", nlohmann::json::object());
#if defined(__clang__)
  versions["compiler"] = std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  versions["compiler"] = std::string("gcc ") + __VERSION__;
#else
  versions["compiler"] = "unknown";
#endif
  g["blessed_with"] = versions;
  return g;
}

namespace {

void addFailure(ReplayComparison& r, const std::string& s) {
  r.pass = false;
  r.failures.push_back(s);
}

// One failure (or note) listing `lines` under `title`, if there are any.
void addFailureList(ReplayComparison& r, const std::string& title,
                    const std::vector<std::string>& lines) {
  if (lines.empty()) return;
  std::string s = title;
  for (const auto& d : lines) s += "\n  " + d;
  addFailure(r, s);
}

void addNoteList(ReplayComparison& r, const std::string& title,
                 const std::vector<std::string>& lines) {
  if (lines.empty()) return;
  std::string s = title;
  for (const auto& d : lines) s += "\n  " + d;
  r.notes.push_back(s);
}

// The trajectory: hash, and the first diverging step from the stored rows. A different hash
// fails in hash mode and is a note in tolerance mode.
void compareTrajectory(const nlohmann::json& golden, const std::vector<TrajectoryRow>& golden_rows,
                       const nlohmann::json& now, const std::vector<TrajectoryRow>& now_rows,
                       bool hash_mode, ReplayComparison& r) {
  const nlohmann::json none = nlohmann::json::object();
  const nlohmann::json gt = golden.value("trajectory", none);
  const std::string gh = gt.is_object() && gt.value("sha256", nlohmann::json()).is_string()
                             ? gt["sha256"].get<std::string>()
                             : "";
  const std::string nh = now.value("trajectory", none).value("sha256", "");
  if (gh.empty()) {
    addFailure(r,
               "the golden record has no trajectory hash (trajectory.sha256): re-bless with "
               "--update");
    return;
  }
  // The stored rows must be the ones the golden hash was made of: an edited or corrupt
  // trajectory.csv would otherwise mislead the step-by-step comparison below.
  if (!golden_rows.empty() && sha256Hex(canonicalText(golden_rows)) != gh) {
    addFailure(r, "the stored trajectory.csv does not match the hash of its golden record (" + gh +
                      "): edited or corrupt; re-bless with --update");
  }
  r.hash_match = gh == nh;
  if (r.hash_match) return;
  std::string line = "trajectory hash differs: golden " + gh + ", now " + nh;
  r.divergence = firstDivergence(golden_rows, now_rows);
  if (r.divergence) {
    line += "\n" + describeDivergence(*r.divergence, golden_rows, now_rows,
                                      golden.value("ego_start_time_s", 0.0));
  } else if (!golden_rows.empty()) {
    line += " (the stored trajectory.csv matches the new run)";
  }
  if (hash_mode) {
    addFailure(r, line);
  } else {
    r.notes.push_back(line);
  }
}

// Hash mode: metrics and solver status counts identical.
void compareExactly(const nlohmann::json& golden, const nlohmann::json& now, ReplayComparison& r) {
  addFailureList(r, "metrics differ:",
                 differences(golden.value("metrics", nlohmann::json::object()),
                             now.value("metrics", nlohmann::json::object())));
  addFailureList(r, "solver status counts differ:",
                 differences(golden.value("solver_status_counts", nlohmann::json::object()),
                             now.value("solver_status_counts", nlohmann::json::object())));
}

// Tolerance mode: every golden metric within its tolerance (a note lists those that moved).
void compareMetricsWithin(const nlohmann::json& gm, const nlohmann::json& nm,
                          const ReplayTolerance& tol, ReplayComparison& r) {
  std::vector<std::string> bad, within;
  for (auto it = gm.begin(); it != gm.end(); ++it) {
    const std::string& k = it.key();
    const nlohmann::json& gv = it.value();
    const nlohmann::json nv = nm.contains(k) ? nm[k] : nlohmann::json();
    if (gv.is_number() && nv.is_number()) {
      const double a = gv.get<double>(), b = nv.get<double>();
      const double lim = metricTolerance(k, a, tol);
      const std::string line = k + ": " + fmtJson(gv) + " -> " + fmtJson(nv) + " (|diff| " +
                               fmtJson(nlohmann::json(std::abs(b - a))) + ", tolerance " +
                               fmtJson(nlohmann::json(lim)) + ")";
      if (std::abs(b - a) > lim) {
        bad.push_back(line);
      } else if (a != b) {
        within.push_back(line);
      }
    } else if (!sameValue(gv, nv)) {
      bad.push_back(k + ": " + fmtJson(gv) + " -> " + fmtJson(nv));
    }
  }
  addFailureList(r, "metrics outside the tolerances:", bad);
  addNoteList(r, "metrics within the tolerances:", within);
}

// Tolerance mode: the same checkpoints, reached alike, positions and speeds within tolerance.
void compareCheckpoints(const nlohmann::json& gc, const nlohmann::json& nc,
                        const ReplayTolerance& tol, ReplayComparison& r) {
  if (gc.size() != nc.size()) {
    addFailure(r, "checkpoints: golden has " + std::to_string(gc.size()) + ", the case now " +
                      std::to_string(nc.size()) + " (re-bless with --update)");
    return;
  }
  for (std::size_t i = 0; i < gc.size(); ++i) {
    const std::string at =
        "checkpoint at +" + fmtJson(gc[i].value("t_rel", nlohmann::json())) + " s: ";
    const bool g_in = gc[i].value("reached", true), n_in = nc[i].value("reached", true);
    if (g_in != n_in) {
      addFailure(r, at + (g_in ? "reached in the golden run, not now"
                               : "not reached in the golden "
                                 "run, reached now"));
      continue;
    }
    if (!g_in) continue;
    std::string out;
    for (const char* k : {"s", "d", "v_s", "v_d"}) {
      const double a = gc[i].value(k, 0.0), b = nc[i].value(k, 0.0);
      const double lim = (k[0] == 'v') ? tol.speed_mps : tol.position_m;
      if (std::abs(b - a) > lim)
        out += std::string(" ") + k + " " + fmt(a) + " -> " + fmt(b) + " (tolerance " +
               fmtJson(nlohmann::json(lim)) + ")";
    }
    if (!out.empty()) addFailure(r, at + out.substr(1));
  }
}

}  // namespace

ReplayComparison compareWithGolden(const nlohmann::json& golden,
                                   const std::vector<TrajectoryRow>& golden_rows,
                                   const nlohmann::json& now,
                                   const std::vector<TrajectoryRow>& now_rows, ReplayMode mode,
                                   const ReplayTolerance& tol) {
  ReplayComparison r;
  const bool hash_mode = mode == ReplayMode::kHash;
  if (golden.value("format", 0) != kGoldenFormat)
    addFailure(r, "the golden record has format " +
                      golden.value("format", nlohmann::json()).dump() + ", this mhgame writes " +
                      std::to_string(kGoldenFormat) + " (re-bless with --update)");
  compareTrajectory(golden, golden_rows, now, now_rows, hash_mode, r);
  const std::string ge = golden.value("end_reason", ""), ne = now.value("end_reason", "");
  if (ge != ne) addFailure(r, "end reason: golden " + ge + ", now " + ne);
  if (hash_mode) {
    compareExactly(golden, now, r);
  } else {
    compareMetricsWithin(golden.value("metrics", nlohmann::json::object()),
                         now.value("metrics", nlohmann::json::object()), tol, r);
    compareCheckpoints(golden.value("checkpoints", nlohmann::json::array()),
                       now.value("checkpoints", nlohmann::json::array()), tol, r);
  }
  // Information only: the effective config and the versions.
  addNoteList(r, "the effective config differs from the golden run's:",
              differences(golden.value("config", nlohmann::json::object()),
                          now.value("config", nlohmann::json::object())));
  addNoteList(r, "blessed with other versions:",
              differences(golden.value("blessed_with", nlohmann::json::object()),
                          now.value("blessed_with", nlohmann::json::object())));
  return r;
}

std::string goldenJsonPath(const ReplayCase& c) {
  return (fs::path(c.dir) / (c.name + ".golden.json")).string();
}

std::string goldenTrajectoryPath(const ReplayCase& c) {
  return (fs::path(c.dir) / (c.name + ".trajectory.csv")).string();
}

}  // namespace mhgame::sim
