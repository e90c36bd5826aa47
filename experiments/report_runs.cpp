// "Runs to look at" of a sweep report (experiments/report_runs.hpp).
#include "experiments/report_runs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "experiments/report_stats.hpp"

namespace mhgame::sim {

namespace {

namespace fs = std::filesystem;

std::string fixed(double x, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
  return buf;
}

// The run of `in` with the largest (or, with `lowest`, the smallest) finite `metric`.
const RunRecord* extreme(const std::vector<const RunRecord*>& in, const std::string& metric,
                         bool lowest) {
  const RunRecord* best = nullptr;
  double best_v = 0;
  for (const RunRecord* r : in) {
    const std::optional<double> v = r->metric(metric);
    if (!v || !std::isfinite(*v)) continue;
    if (!best || (lowest ? *v < best_v : *v > best_v)) {
      best = r;
      best_v = *v;
    }
  }
  return best;
}

// "collision" and the cars collided with by class, where the run has the counts.
std::string collisionWhy(const RunRecord& r) {
  std::string why = "collision";
  const char* classes[] = {"rear_ended", "cut_in", "ego_at_fault"};
  std::string sep = ": ";
  for (const char* c : classes) {
    const double n = r.metric(std::string("collisions_") + c).value_or(0);
    if (n > 0) {
      why += sep + fixed(n, 0) + " " + c;
      sep = ", ";
    }
  }
  return why;
}

}  // namespace

std::vector<RunToLookAt> runsToLookAt(const std::vector<RunRecord>& runs, const std::string& by,
                                      std::size_t per_group) {
  // Groups in the order of their first run.
  std::vector<std::pair<std::string, std::string>> order;
  std::map<std::pair<std::string, std::string>, std::vector<const RunRecord*>> groups;
  for (const RunRecord& r : runs) {
    const auto key = std::make_pair(paramValue(r, by), r.variant);
    if (!groups.count(key)) order.push_back(key);
    groups[key].push_back(&r);
  }
  std::vector<RunToLookAt> out;
  for (const auto& key : order) {
    const auto& members = groups[key];
    std::vector<const RunRecord*> ok;
    for (const RunRecord* r : members)
      if (r->status == "ok") ok.push_back(r);
    std::set<const RunRecord*> taken;
    std::size_t n = 0;
    auto take = [&](const RunRecord* r, const std::string& why) {
      if (!r || taken.count(r) || n >= per_group) return;
      taken.insert(r);
      ++n;
      out.push_back({key.first, key.second, r->seed, r->run_dir, why});
    };
    for (const RunRecord* r : members)
      if (r->status != "ok") take(r, r->status + " (" + r->end_reason + ")");
    for (const RunRecord* r : ok)
      if (hadCollision(*r)) take(r, collisionWhy(*r));
    if (const RunRecord* r = extreme(ok, "no_plan_share", false);
        r && r->metric("no_plan_share").value_or(0) > 0)
      take(r, "no solver plan in " + fixed(100 * *r->metric("no_plan_share"), 1) +
                  " % of replans (longest streak " +
                  fixed(r->metric("no_plan_longest_streak").value_or(0), 0) + ")");
    if (const RunRecord* r = extreme(ok, "min_gap_m", true))
      take(r, "smallest gap, " + fixed(*r->metric("min_gap_m"), 2) + " m");
    if (const RunRecord* r = extreme(ok, "follower_decel_max_mps2", false))
      take(r, "hardest follower braking, " + fixed(*r->metric("follower_decel_max_mps2"), 2) +
                  " m/s^2");
  }
  return out;
}

std::string runsToLookAtMarkdown(const std::vector<RunToLookAt>& runs, const std::string& by,
                                 const std::string& db_dir, const std::string& out_dir) {
  std::ostringstream md;
  md << "\n## Runs to look at\n\n"
     << "Per group: failed runs, runs with a collision, then the worst run by replans without a "
        "solver plan, by minimum gap and by the follower's hardest braking. Each links to its "
        "episode page (`episode.html`: the road, the cars, every replan's plan and hypotheses).\n\n"
     << "| " << (by.empty() ? "(no parameter)" : by) << " | variant | seed | why | page |\n"
     << "|---|---|---|---|---|\n";
  std::error_code ec;
  const fs::path out_abs = fs::weakly_canonical(fs::absolute(out_dir), ec);
  for (const RunToLookAt& r : runs) {
    const fs::path run = fs::absolute(fs::path(db_dir) / r.run_dir);
    const fs::path page = run / "episode.html";
    std::string cell;
    if (fs::exists(page, ec)) {
      const fs::path rel = fs::weakly_canonical(page, ec).lexically_relative(out_abs);
      cell = "[episode.html](" + (rel.empty() ? page.string() : rel.generic_string()) + ")";
    } else {
      cell = "none yet: `mhgame view " + run.generic_string() + "`";
    }
    md << "| " << r.param_value << " | " << r.variant << " | " << r.seed << " | " << r.why << " | "
       << cell << " |\n";
  }
  return md.str();
}

}  // namespace mhgame::sim
