#include "sim/receding_solver.hpp"

#include <exception>
#include <utility>

namespace mhgame::sim {

RecedingHorizonSolver::RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift,
                                             std::optional<planner::SolverOptions> retry)
    : options_(std::move(options)),
      retry_options_(std::move(retry)),
      shift_(shift < 1 ? 1 : shift) {}

RecedingHorizonSolver::Attempt RecedingHorizonSolver::solve(
    const planner::MultiHypothesisScene& scene, const std::string& key) {
  Attempt a;
  planner::WarmStart warm;
  if (last_ && last_key_ == key) {
    warm.previous = &*last_;
    warm.shift = shift_;
    a.warm = true;
  }
  try {
    const auto game = planner::buildGame(scene);
    if (!solver_ || solver_key_ != key) {
      solver_ = std::make_unique<planner::GameSolver>(game.problem, options_);
      solver_key_ = key;
    }
    a.result = solver_->solve(game.problem, warm);
    if (a.result.status != planner::SolveStatus::Converged && retry_options_) {
      const planner::SolveStats first = a.result.stats;
      const planner::SolveStatus first_status = a.result.status;
      a.retried = true;
      solver_->set_options(*retry_options_);
      a.result = solver_->solve(game.problem, warm);
      solver_->set_options(options_);
      a.result.stats.outer_iterations += first.outer_iterations;
      a.result.stats.lq_solves += first.lq_solves;
      a.result.stats.lq_stages += first.lq_stages;
      a.result.stats.time_total += first.time_total;
      a.result.stats.time_data += first.time_data;
      a.result.stats.time_lq += first.time_lq;
      a.result.message = "retried under " +
                         std::string(planner::to_string(retry_options_->stage_equilibrium)) +
                         " after " + planner::to_string(first_status) +
                         (a.result.message.empty() ? "" : ": " + a.result.message);
    }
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
  } else {
    last_.reset();
  }
  return a;
}

}  // namespace mhgame::sim
