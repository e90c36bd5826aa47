#include "sim/receding_solver.hpp"

#include <exception>
#include <utility>

namespace mhgame::sim {

RecedingHorizonSolver::RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift)
    : options_(std::move(options)), shift_(shift < 1 ? 1 : shift) {}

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
