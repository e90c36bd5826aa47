#pragma once
// The solver side of one replan in the closed loop, shared by `mhgame run` and `mhgame bench
// scenes` (which re-solves recorded scenes) so that both follow the same protocol: the game
// of the scene is built, the solver instance is kept while the problem shape (the scene's key)
// stays the same, and a solve is warm-started from the last converged result of the same key
// shifted by `shift` stages. A failed solve drops that result. Optionally, a solve that does not
// converge is repeated from the same start with other options (another stage-equilibrium
// concept, its own caps). With `sticky`, a replan warm-started from a result that needed the
// retry's options is solved under them first (and under the first options if that fails).
#include <memory>
#include <optional>
#include <string>

#include "planner/multi_hypothesis.hpp"
#include "planner/solver.hpp"

namespace mhgame::sim {

class RecedingHorizonSolver {
 public:
  RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift,
                        std::optional<planner::SolverOptions> retry = std::nullopt,
                        bool sticky = false);

  struct Attempt {
    planner::SolveResult result;  ///< status NumericalFailure with the message when it threw
    bool warm = false;            ///< warm-started from the previous converged result
    bool threw = false;           ///< the builder or solver rejected the problem
    /// The first solve did not converge and `result` is the second's (its stats count both).
    bool retried = false;
    /// Solved first under the retry's options (sticky, after a result that needed them).
    bool retry_first = false;
  };
  /// Solves the scene's game. On Converged the result is kept for the next warm start.
  Attempt solve(const planner::MultiHypothesisScene& scene, const std::string& key);

 private:
  planner::SolverOptions options_;
  std::optional<planner::SolverOptions> retry_options_;
  planner::Index shift_;
  bool sticky_;
  std::unique_ptr<planner::GameSolver> solver_;
  std::string solver_key_;
  std::optional<planner::SolveResult> last_;
  std::string last_key_;
  bool last_by_retry_ = false;  ///< last_ converged under the retry's options
};

}  // namespace mhgame::sim
