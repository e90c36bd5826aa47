#pragma once
// The solver side of one replan in the closed loop, shared by `mhgame run` and `mhgame bench
// scenes` (which re-solves recorded scenes) so that both follow the same protocol: the game
// of the scene is built, the solver instance is kept while the problem shape (the scene's key)
// stays the same, and a solve is warm-started from the last converged result of the same key
// shifted by `shift` stages. A failed solve drops that result. Optionally, a solve that does not
// converge is repeated from the same start with other options (another stage-equilibrium
// concept, its own caps).
#include <memory>
#include <optional>
#include <string>

#include "planner/multi_hypothesis.hpp"
#include "planner/solver.hpp"

namespace mhgame::sim {

class RecedingHorizonSolver {
 public:
  RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift,
                        std::optional<planner::SolverOptions> retry = std::nullopt);

  struct Attempt {
    planner::SolveResult result;  ///< status NumericalFailure with the message when it threw
    bool warm = false;            ///< warm-started from the previous converged result
    bool threw = false;           ///< the builder or solver rejected the problem
    /// The first solve did not converge and `result` is the retry's (its stats count both).
    bool retried = false;
  };
  /// Solves the scene's game. On Converged the result is kept for the next warm start.
  Attempt solve(const planner::MultiHypothesisScene& scene, const std::string& key);

 private:
  planner::SolverOptions options_;
  std::optional<planner::SolverOptions> retry_options_;
  planner::Index shift_;
  std::unique_ptr<planner::GameSolver> solver_;
  std::string solver_key_;
  std::optional<planner::SolveResult> last_;
  std::string last_key_;
};

}  // namespace mhgame::sim
