#pragma once
// The runs of a sweep worth opening, for `mhgame report`'s "Runs to look at": per group (the
// --by value and variant), the runs that failed, those with a collision, and the worst by
// replans without a solver plan, by minimum gap and by the follower's hardest braking; each
// linked to its episode page (episode.html, view/episode_page.hpp) where the run has one.
#include <cstdint>
#include <string>
#include <vector>

#include "experiments/results_db.hpp"

namespace mhgame::sim {

struct RunToLookAt {
  std::string param_value, variant;
  std::int64_t seed = 0;
  std::string run_dir;  ///< relative to the database's folder
  std::string why;      ///< e.g. "collision", "no plan in 4.5 % of replans (longest streak 7)"
};

/// Up to `per_group` runs per group, each once, in this order: failed (or timed out), with a
/// collision, then the worst finished run by no_plan_share (if above 0), by min_gap_m and by
/// follower_decel_max_mps2.
std::vector<RunToLookAt> runsToLookAt(const std::vector<RunRecord>& runs, const std::string& by,
                                      std::size_t per_group = 4);

/// The markdown section: one table row per run, its page linked relative to `out_dir` (the
/// report's folder) when `db_dir`/run_dir/episode.html exists, else the command that writes it.
std::string runsToLookAtMarkdown(const std::vector<RunToLookAt>& runs, const std::string& by,
                                 const std::string& db_dir, const std::string& out_dir);

}  // namespace mhgame::sim
