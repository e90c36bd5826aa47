#include "sim/receding_solver.hpp"

#include <exception>
#include <utility>

namespace mhgame::sim {

RecedingHorizonSolver::RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift,
                                             std::optional<planner::SolverOptions> retry,
                                             bool sticky)
    : options_(std::move(options)),
      retry_options_(std::move(retry)),
      shift_(shift < 1 ? 1 : shift),
      sticky_(sticky) {}

RecedingHorizonSolver::Attempt RecedingHorizonSolver::solve(
    const planner::MultiHypothesisScene& scene, const std::string& key) {
  Attempt a;
  planner::WarmStart warm;
  if (last_ && last_key_ == key) {
    warm.previous = &*last_;
    warm.shift = shift_;
    a.warm = true;
    a.retry_first = sticky_ && retry_options_ && last_by_retry_;
  }
  try {
    const auto game = planner::buildGame(scene);
    if (!solver_ || solver_key_ != key) {
      solver_ = std::make_unique<planner::GameSolver>(game.problem, options_);
      solver_key_ = key;
    }
    if (a.retry_first) solver_->set_options(*retry_options_);
    a.result = solver_->solve(game.problem, warm);
    if (a.result.status != planner::SolveStatus::Converged && retry_options_) {
      const planner::SolveStats first_stats = a.result.stats;
      const planner::SolveStatus first_status = a.result.status;
      a.retried = true;
      const planner::SolverOptions& second = a.retry_first ? options_ : *retry_options_;
      solver_->set_options(second);
      a.result = solver_->solve(game.problem, warm);
      a.result.stats.outer_iterations += first_stats.outer_iterations;
      a.result.stats.lq_solves += first_stats.lq_solves;
      a.result.stats.lq_stages += first_stats.lq_stages;
      a.result.stats.time_total += first_stats.time_total;
      a.result.stats.time_data += first_stats.time_data;
      a.result.stats.time_lq += first_stats.time_lq;
      a.result.stats.time_lq_multipliers += first_stats.time_lq_multipliers;
      a.result.message = "retried under " +
                         std::string(planner::to_string(second.stage_equilibrium)) + " after " +
                         planner::to_string(first_status) +
                         (a.result.message.empty() ? "" : ": " + a.result.message);
    }
    if (a.retry_first && !a.retried)
      a.result.message =
          "solved under " + std::string(planner::to_string(retry_options_->stage_equilibrium)) +
          " first (sticky retry)" + (a.result.message.empty() ? "" : ": " + a.result.message);
    if (a.retry_first || a.retried) solver_->set_options(options_);
  } catch (const std::exception& ex) {
    a.result = planner::SolveResult{};
    a.result.status = planner::SolveStatus::NumericalFailure;
    a.result.message = ex.what();
    a.threw = true;
    solver_.reset();
  }
  if (a.result.status == planner::SolveStatus::Converged) {
    last_ = a.result;
    last_key_ = key;
    last_by_retry_ = a.retry_first != a.retried;
  } else {
    last_.reset();
    last_by_retry_ = false;
  }
  return a;
}

}  // namespace mhgame::sim
