#pragma once
// One multi-hypothesis game solve from a scene config, and the files `mhgame solve` writes:
// trajectory.csv, stats.json, multipliers.csv, config.yaml, plot.png.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/scene_config.hpp"
#include "planner/multi_hypothesis.hpp"
#include "planner/solver.hpp"

namespace mhgame::app {

struct SolveJob {
  SolveScene config;
  planner::MultiHypothesisGame game;
  planner::SolveResult result;
};

/// Builds the game of the scene and solves it (cold start). Throws planner::InvalidProblem for a
/// bad scene; a solver failure is a status in the result, not an exception.
SolveJob runSolve(const SolveScene& config);

/// stats.json content: status, residuals, counts, timings, and per-agent summaries
/// (min/max/final longitudinal speed, final position).
nlohmann::json solveStats(const SolveJob& job);

/// Writes trajectory.csv, stats.json, multipliers.csv and config.yaml into `dir` (created).
/// Throws std::runtime_error naming the file on an I/O failure.
void writeSolveOutputs(const SolveJob& job, const std::string& dir);

/// Runs scripts/plot_solve.py on one or more trajectory files (label@path). Returns false (and
/// logs why) if the plot could not be made; the data files stay valid either way.
bool plotTrajectories(const std::vector<std::string>& runs, const SolveScene& config,
                      const std::string& out_png, const std::string& title);

}  // namespace mhgame::app
