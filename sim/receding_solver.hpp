#pragma once
// The solver side of one replan in the closed loop, shared by `mhgame run` and `mhgame bench
// scenes` (which re-solves recorded scenes) so that both follow the same protocol: the game
// of the scene is built, the solver instance is kept while the problem shape (the scene's key)
// stays the same, and a solve is warm-started from the last result of the same key shifted by
// `shift` stages: the last equilibrium, or a plan that satisfies every constraint without being
// one (a capped or stalled solve's best iterate; its rows with negative multipliers left out of
// the working set). A solve with neither, or an elastic result, drops it: the next replan starts
// cold. Until 2026-12-24 only an equilibrium was kept: in the robustness study at 4c7749c, 94 %
// of the replans without a plan were cold starts right after a replan without an equilibrium.
// An elastic result with its slacks taken out, as a warm start of the hard game, gave about three
// times the replans without a plan on 120 episodes (docs/closed-loop.md, "Warm starts").
//
// Optionally a second solve under other options (another stage-equilibrium concept, its own
// caps) from the same start. Which of the two results a replan takes is a rule of LQ-solve
// counts (RetryChoice), never of timing:
// - kOnFailure: the first solve's if it converged, else the second's (which runs only then);
// - kFewestLqSolves: both run; the converged one with fewer LQ solves, the first on a tie
//   (the second's if neither converged).
// With `threads` 2 the second solve runs alongside the first in a worker thread, and each
// stops the other (planner::SolveControl) as soon as the other can no longer be taken; a solve
// is stopped only then, so the replan's result and its statistics are those of `threads` 1.
// The LQ solves of a solve whose result is not taken, which can depend on timing, are counted
// apart (Attempt::other_lq_solves).
// With `sticky`, a replan warm-started from a result that needed the second options is solved
// under them first (and under the first options second).
//
// With `elastic_weight` > 0, a replan whose solves give neither an equilibrium nor a plan that
// satisfies every constraint is solved once more, cold, under the first options, as the elastic
// game of the same scene (planner/elastic.hpp: the rows a start state can violate softened with
// that weight), and takes that result when it converged or is primal feasible; when it is
// neither, under the retry's options (with `threads` 2 that solve runs alongside and is stopped
// once the first's result is usable: the results of one thread). (Elastic mode as in SNOPT:
// entered only where the hard rows fail.) The closed loop also retries a replan whose
// feasible plan its check rejects (retryElastic). An elastic result is never the hard game's
// warm start (its shape differs); it is the elastic game's: the next replan of the same key
// solves the elastic game first, warm-started from it (when that gives no usable result and its
// best iterate breaks a lane-change replica's terminal equality, once more from the lane-change
// guess), and goes back to the hard solves (cold) only when that gives no usable result.
// Without this, a scene whose start breaks a row kept every replan cold: in lane-drop seed 22
// at prior 0.99 (sublane traffic, b14a82c) 55 replans in a row spent the hard solve's LQ-solve
// cap (150) before an elastic solve of about 20 that converged with the same 11 cm violation,
// 270-820 ms each.
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "planner/multi_hypothesis.hpp"
#include "planner/solver.hpp"

namespace mhgame::sim {

enum class RetryChoice { kOnFailure, kFewestLqSolves };

/// How a replan is solved (see the file comment).
struct ReplanProtocol {
  planner::SolverOptions first;
  std::optional<planner::SolverOptions> retry;  ///< the second solve's options, if any
  planner::Index shift = 1;                     ///< stages a warm start is shifted by
  bool sticky = false;
  RetryChoice choice = RetryChoice::kOnFailure;
  int threads = 1;              ///< 1 or 2
  double elastic_weight = 0.0;  ///< > 0: the elastic retry (see the file comment)
};

/// One background thread that runs one task at a time (the second solve of a replan).
class SolveWorker {
 public:
  SolveWorker();
  ~SolveWorker();
  SolveWorker(const SolveWorker&) = delete;
  SolveWorker& operator=(const SolveWorker&) = delete;
  /// Starts `task` on the worker; the previous task must have been waited for.
  void start(std::function<void()> task);
  /// Waits for the task started last; rethrows what it threw.
  void wait();

 private:
  void loop();
  std::mutex m_;
  std::condition_variable cv_;
  std::function<void()> task_;
  std::exception_ptr error_;
  bool busy_ = false, quit_ = false;
  std::thread thread_;
};

class RecedingHorizonSolver {
 public:
  explicit RecedingHorizonSolver(ReplanProtocol protocol);
  RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift,
                        std::optional<planner::SolverOptions> retry = std::nullopt,
                        bool sticky = false);

  struct Attempt {
    planner::SolveResult result;  ///< status NumericalFailure with the message when it threw
    bool warm = false;   ///< warm-started from the previous result (an equilibrium or feasible)
    bool threw = false;  ///< the builder or solver rejected the problem
    /// `result` is the second solve's: under kOnFailure the first did not converge (the stats
    /// count both solves), under kFewestLqSolves the second converged in fewer LQ solves or
    /// neither converged (the stats are the second's).
    bool retried = false;
    /// Solved first under the retry's options (sticky, after a result that needed them).
    bool retry_first = false;
    /// LQ solves of the solve whose result was not taken, when result.stats does not count
    /// them: always under kFewestLqSolves, and under kOnFailure the second solve that two
    /// threads started and the first's convergence stopped. Depends on timing with two threads.
    planner::Index other_lq_solves = 0;
    /// `result` is the elastic retry's (its stats count the hard solves too).
    bool elastic = false;
    /// The elastic retry ran (taken or not).
    bool elastic_tried = false;
    /// `result` is the elastic game's, solved first, warm-started from the last elastic result
    /// or, when that gave no usable plan, from the lane-change guess (see the file comment);
    /// the hard game was not solved.
    bool elastic_warm = false;
    /// This replan solved the elastic game from the lane-change guess (it is not solved again:
    /// its result gave no usable plan, or is `result`, or was rejected by the caller's check).
    bool guess_tried = false;
  };
  /// Solves the scene's game. An equilibrium or a primal-feasible result is kept for the next
  /// warm start (see the file comment).
  Attempt solve(const planner::MultiHypothesisScene& scene, const std::string& key);
  /// The elastic retry (see the file comment) of an attempt at `scene` that solve() did not
  /// retry itself (its plan is primal feasible, but the caller's check rejected it); true when
  /// it took the elastic result into `a`. False without elastic_weight, for an attempt that has
  /// had its elastic retry, or one whose build or solve threw.
  bool retryElastic(const planner::MultiHypothesisScene& scene, Attempt& a);
  /// The hard solves (cold) and, when they give no usable plan, the elastic retry, for an
  /// attempt whose plan came from the warm-started elastic game and that the caller's check
  /// rejected: the hard game may have a plan again. True when the new result is an equilibrium
  /// or primal feasible. False, `a` unchanged, for any other attempt.
  bool retryHard(const planner::MultiHypothesisScene& scene, Attempt& a);
  /// The next solve() starts cold (a caller that skipped replans: the kept result is stale).
  /// The solvers and their workspaces stay.
  void forgetWarmStart() {
    last_.reset();
    last_elastic_.reset();
    last_by_retry_ = false;
  }

 private:
  // The hard solves of a replan into `a` (a fresh attempt), warm-started from last_ under the
  // same key; `elastic_first`, if any, is a solve of this replan that came before (its LQ
  // solves and message are added).
  void solveHard(const planner::MultiHypothesisScene& scene, const std::string& key, Attempt& a,
                 const planner::SolveResult* elastic_first);
  // The elastic retry of a replan whose hard solves gave no usable plan (see the file comment).
  void elasticRetry(const planner::MultiHypothesisScene& scene, Attempt& a);
  // The elastic game of the scene solved from `warm` (none: from the hard attempt's iterate);
  // true when its result is usable and taken into `a`, else `a` is unchanged but its message.
  bool solveElastic(const planner::MultiHypothesisScene& scene, Attempt& a,
                    const planner::WarmStart* warm);
  // The elastic game `p` under the first options into r[0] and, when that result is not
  // usable, under the retry's into r[1]: one after the other, or with two threads at once (the
  // second stopped as soon as r[0] is usable, its LQ solves then counted in
  // a.other_lq_solves; what it threw rethrown only when its result is needed). Returns how many
  // results to look at, in order; 0 when the warm start is of another shape than p.
  int elasticSolves(const planner::GameProblem& p, const planner::WarmStart* warm,
                    planner::SolveResult (&r)[2], Attempt& a);
  // Keeps the attempt's result as the next warm start of `key` when it is an equilibrium or
  // primal feasible: the hard game's or the elastic game's (see the file comment); else drops
  // both warm starts.
  void keepWarmStart(const Attempt& a, const std::string& key, bool by_retry);

  ReplanProtocol protocol_;
  std::unique_ptr<planner::GameSolver> elastic_solver_, elastic_second_;  ///< first, retry options
  std::unique_ptr<planner::GameSolver> solver_, second_solver_;
  std::string solver_key_;
  std::unique_ptr<SolveWorker> worker_;
  std::optional<planner::SolveResult> last_;          ///< the hard game's warm start
  std::optional<planner::SolveResult> last_elastic_;  ///< the elastic game's warm start
  std::string last_key_;                              ///< of last_ or last_elastic_
  bool last_by_retry_ = false;                        ///< last_ converged under the retry's options
  std::string last_call_key_;  ///< the key of the last solve() (for retryElastic, retryHard)
};

}  // namespace mhgame::sim
