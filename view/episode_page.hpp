#pragma once
// The episode's page: one self-contained HTML file (episode.html) that shows a run as it
// happened, the road, the cars, and at every replan the ego's plan, the hypotheses' predicted
// trajectories with their probabilities and owners, the binding constraints and the plan's
// source; a timeline, charts of speed, acceleration and jerk, and the episode's metrics.
//
// The data comes from the run folder alone: view.jsonl (sim/episode_view.hpp, recorded with
// episode.view) and summary.json. The page's template (view/episode_page.html, plain JavaScript
// and a canvas) is compiled in; the data is inlined as JSON (format 1, documented at the top of
// the template), so the page needs no network and no other file.
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace mhgame::view {

/// A run folder the page cannot be made from; the message names the file (and line).
class ViewError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The page's data object from `run_dir`'s view.jsonl and summary.json (absent: an episode that
/// ended before writing it; its metrics are then empty). Per step the ego's longitudinal and
/// lateral accelerations and jerks are backward differences of v_s and v_d (null where there
/// is no earlier step), as the episode's metrics define them. A last line cut short (a killed
/// run) is left out; any other line that is not a known record throws ViewError.
nlohmann::json episodeData(const std::string& run_dir);

/// The page for `data`: the template with the data inlined (every '<' written as \u003c, so
/// that no text in it ends or comments out the script element).
std::string episodePage(const nlohmann::json& data);

/// Writes `out` (default: run_dir/episode.html) through a temporary file renamed into place and
/// returns its path. Throws ViewError.
std::string writeEpisodePage(const std::string& run_dir, const std::string& out = "");

}  // namespace mhgame::view
