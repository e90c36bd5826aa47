#pragma once
// Helpers of the sweep tests: a smoke sweep file around the fake worker, and a dump of the
// results table without wall times and timestamps (equal tables for equal outcomes).
#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/results_db.hpp"

namespace mhgame::sim {
namespace {

const std::string kData = std::string(MHGAME_TEST_DATA_DIR) + "/experiments/data";
const std::string kWorker = std::string(MHGAME_TEST_DATA_DIR) + "/experiments/fake_worker.sh";

inline std::string sweepText(const std::string& worker_opts, const std::string& extra = "") {
  std::ostringstream s;
  s << "name: smoke\n"
    << "base: " << kData << "/sweep_base.yaml\n"
    << "grid:\n  hypotheses.lane_change_prior: [0.1, 0.9]\n"
    << "seeds: {first: 1, count: 2}\n"
    << "variants: [game, ignore]\n"
    << "timeout_s: 30\n"
    << "command: [" << kWorker << (worker_opts.empty() ? "" : ", " + worker_opts) << "]\n"
    << extra;
  return s.str();
}

inline std::string writeSweep(const std::string& dir, const std::string& text) {
  const std::string path = dir + "/sweep.yaml";
  std::ofstream(path) << text;
  return path;
}

// The table without wall times and timestamps, sorted by run key: equal for equal outcomes.
inline std::string dumpTable(const std::string& db_path) {
  ResultsDb db(db_path, ResultsDb::Mode::kReadOnly);
  std::vector<std::string> lines;
  for (const auto& r : db.readRuns()) {
    std::ostringstream l;
    l << r.sweep_id << "|" << r.run_key << "|" << r.run_index << "|" << r.config_hash << "|"
      << r.seed << "|" << r.variant << "|" << r.status << "|" << r.end_reason << "|"
      << (r.exit_code ? std::to_string(*r.exit_code) : "NULL") << "|" << r.run_dir << "|"
      << r.config_json << "|" << r.versions_json << "|" << r.log_tail;
    for (const auto& [k, v] : r.params) l << "|" << k << "=" << v;
    for (const auto& [k, v] : r.metrics) l << "|" << k << "=" << (v ? std::to_string(*v) : "NULL");
    lines.push_back(l.str());
  }
  std::sort(lines.begin(), lines.end());
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

inline std::vector<RunRecord> rows(const std::string& dir) {
  return ResultsDb(dir + "/results.sqlite", ResultsDb::Mode::kReadOnly).readRuns();
}

}  // namespace
}  // namespace mhgame::sim
