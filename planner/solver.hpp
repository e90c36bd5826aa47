#pragma once
// The constrained feedback Nash game solver (GameSolver): an SQP outer loop (linearise the
// dynamics and constraints, quadraticise each player's Lagrangian J - mu c + lambda'(f - x+),
// constraint curvature entering with the minus sign), an active-set method over the
// inequalities in which every iteration is one equality-constrained LQ feedback game solve
// (lq_game.hpp): optional primal-dual working-set updates first, then the primal method (ratio
// test, add the blocking row, drop the most negative multiplier, cycle guard), a backtracking
// line search on the l1 constraint violation, a KKT-based stop and statuses that never say
// Converged when a condition fails. Workspace is sized once per problem shape in the
// constructor; solve(problem, result) does not touch the heap.
//
// Convergence (status Converged) requires, at the returned point with the returned
// multipliers: inf-norm of the LQ step <= tol_step (for stage concept Nash this is every
// player's first-order stationarity), constraint violation <= tol_feasibility,
// max |mu g| <= tol_complementarity, and every inequality multiplier >= -tol_dual.
// With StageEquilibrium::ConstraintPreserving the step condition means stationarity in that
// concept; the multipliers are then a least-squares fit of each player's Nash KKT conditions
// and stats.lq_residual (also inside kkt_residual) shows how far the point is from Nash.
#include <atomic>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "planner/game.hpp"
#include "planner/lq_game.hpp"
#include "planner/solver_options.hpp"

namespace mhgame::planner {

struct SolveStats {
  Index outer_iterations = 0;
  Index lq_solves = 0;
  // Backward-pass stages computed over those LQ solves: an active-set step reuses the stages
  // after the last knot whose working-set rows changed (LqGameSolver::resolve).
  Index lq_stages = 0;
  Index active_constraints = 0;  // inequality (constraint, knot) pairs in the final working set
  double kkt_residual = 0.0;     // max of the four below and (Nash only) the lq_residual
  double stationarity = 0.0;     // inf-norm of the last LQ step
  double feasibility = 0.0;      // max constraint violation at the returned point
  double complementarity = 0.0;
  double dual_violation = 0.0;      // max(0, -mu) over active inequalities
  double lq_residual = 0.0;         // multiplier least-squares residual of the last LQ solve
  double max_regularisation = 0.0;  // largest proximal term added to a control Hessian
  Index regularised_stages = 0;     // (player, stage) pairs regularised, summed over LQ solves
  double min_step_length = 1.0;     // smallest accepted line-search step
  double time_total = 0.0, time_data = 0.0, time_lq = 0.0;  // seconds
  double time_lq_multipliers = 0.0;  // part of time_lq: the LQ solves' multiplier recovery
  // With a time budget: how far the solve ran past it (the budget is checked before every LQ
  // solve and outer iteration, so by up to one LQ solve and one linearisation). 0: within it.
  double time_over_budget = 0.0;
};

// What the returned trajectory is good for, apart from the equilibrium status: the plan's
// constraints evaluated on the returned xs/us by the nonlinear constraint functions (not their
// linearisation), every constraint of every player (the ego's and each replica's).
struct PlanVerdict {
  // max_violation and dynamics_violation <= SolverOptions::tol_feasibility: the plan starts at
  // x0, follows the dynamics and satisfies every constraint.
  bool primal_feasible = false;
  // Largest violation: |c| of an equality, max(0, -c) of an inequality (problem units).
  double max_violation = 0.0;
  // Where it is: index into GameProblem::constraints and knot (-1, -1: no constraint violated).
  Index worst_constraint = -1, worst_knot = -1;
  // Inf-norm of x0 - xs[0] and of f(xs[t], us[t]) - xs[t+1]: 0 for every iterate the solver
  // rolls out; a solve that stops before its first step returns its initial guess, which may
  // not start at x0 or follow the dynamics. Part of primal_feasible (<= tol_feasibility).
  double dynamics_violation = 0.0;
  // status == Converged: the plan is an equilibrium (every convergence condition holds).
  bool equilibrium = false;
  // Soft rows (planner/elastic.hpp): the largest violation of a softened row without its
  // slack, i.e. by how much the plan breaks a row the hard game would hold (0: none, or no
  // soft rows). Not part of primal_feasible, which measures the game as posed.
  double soft_violation = 0.0;
  // The same at each soft row's first knot only (knot 1 for most: its positions follow from x0
  // alone under explicit Euler): the part of soft_violation the start state forces. The closed
  // loop bounds what a plan adds to it (planner.elastic_max_added_violation_m).
  double soft_violation_start = 0.0;
  // soft_violation per knot (T + 1 entries; zeros without soft rows): where in the plan it is.
  std::vector<double> soft_violation_knots;
};

struct SolveResult {
  SolveStatus status = SolveStatus::NumericalFailure;
  // Of the returned iterate. A solve that does not converge returns the best iterate its
  // outer loop saw (least constraint violation, then least KKT residual; docs/solver.md, "Plan
  // verdict and best iterate"), with its policy, multipliers, working set and measures in
  // stats; the message says so when that is not the last one.
  PlanVerdict verdict;
  std::string message;
  std::vector<Vector> xs;  // T+1 joint states
  std::vector<Vector> us;  // T joint controls
  // Joint affine feedback policy u_t = K_t x_t + k_t (rows of player i = its control block).
  std::vector<Matrix> K;
  std::vector<Vector> k;
  // multipliers[c](t): multiplier of constraint c at knot t (0 where inactive / not defined).
  // Sign convention: Lagrangian J - mu * c(x, u); inequalities need mu >= 0.
  std::vector<Vector> multipliers;
  std::vector<std::vector<char>> working_set;  // [c][t] inequality in the working set
  std::vector<std::vector<Vector>> costates;   // [player][t], t < T
  SolveStats stats;

  // Player i's block of the policy at stage t.
  Matrix player_gain(const GameProblem& p, Index player, Index t) const;
  Vector player_offset(const GameProblem& p, Index player, Index t) const;
};

// A cap on a solve's LQ solves that the caller may lower while the solve runs, from another
// thread (the closed loop's race of two stage concepts, sim/receding_solver.hpp). The solve
// checks it, with SolverOptions::max_lq_solves, before every LQ solve and stops with
// MaxIterations when its count has reached it. A solve that it never stops gives the same
// result as one without it.
struct SolveControl {
  std::atomic<Index> max_lq_solves{std::numeric_limits<Index>::max()};
  // Lowers the cap to n (never raises it).
  void lower_to(Index n) {
    Index cur = max_lq_solves.load(std::memory_order_relaxed);
    while (n < cur && !max_lq_solves.compare_exchange_weak(cur, n, std::memory_order_relaxed)) {
    }
  }
};

struct WarmStart {
  const SolveResult* previous = nullptr;
  Index shift = 0;  // stages to shift by (receding horizon)
};

class SolverTrace;  // solver_trace.hpp

class GameSolver {
 public:
  // Validates the problem and sizes every buffer for its shape. Throws InvalidProblem.
  explicit GameSolver(const GameProblem& shape, SolverOptions options = {});
  // Solves a problem of the constructed shape (throws InvalidProblem otherwise).
  SolveResult solve(const GameProblem& problem, const WarmStart& warm = {});
  // Allocation-free variant when `result` comes from make_result() (or a previous solve of
  // this shape); other storage is re-sized first.
  void solve(const GameProblem& problem, SolveResult& result, const WarmStart& warm = {});
  // With a caller's cap (nullptr: none), read before every LQ solve.
  void solve(const GameProblem& problem, SolveResult& result, const WarmStart& warm,
             const SolveControl* control);
  SolveResult make_result() const;
  const SolverOptions& options() const { return opt_; }
  // The last LQ game (linearisation at the last outer iterate) and its solution (in step
  // coordinates), for inspection and tests.
  const LqGame& last_lq_game() const { return lq_; }
  const LqSolution& last_lq_solution() const { return sol_; }
  void set_options(const SolverOptions& o);
  // Events of the following solves go to `trace` (solver_trace.hpp; nullptr: none, the
  // default). Not owned: it must outlive the solves. A trace does not change a result.
  void set_trace(SolverTrace* trace) { trace_ = trace; }
  SolverTrace* trace() const { return trace_; }

 private:
  // What the steps of one active-set run (one linearisation, active_set.cpp) share.
  struct ActiveSetRun {
    bool lq_fresh = true;       // the next LQ solve is the run's first (a whole backward pass)
    bool cur_feasible = false;  // the current step satisfies the linearised inequality rows
    bool have_prev = false;     // prev_sol_ holds a good LQ solution of this run
    bool batch = false;         // dropping every negative multiplier at once (batch_drops)
    double best_dual = 0.0;     // least dual violation of a full step so far (best_sol_, W_best_)
    Index last_drop_c = -1, last_drop_t = -1;  // the row the last single drop removed
    bool singular_bisect = false;  // halving a phase-1 batch that made the stage system singular
    Index phase1_exclusions = 0;   // rows phase 1 excluded (max_phase1_exclusions)
    Index phase1_batch = 0;        // most violated rows phase 1 adds next (see start_active_set)
    bool phase1_halved = false;    // the present phase-1 batch was halved
  };
  // What the SQP outer loop carries from one iteration to the next.
  struct OuterLoop {
    Index iteration = 0;
    Index dual_infeasible_run = 0;  // consecutive active sets without a dual-feasible one
    double step_cap = 0.0;          // this outer step's cap (SolverOptions::max_step_growth)
    // SolverOptions::max_stalled_iterations: the step length at the first feasible iterate of
    // the present run without progress (< 0: none), that iterate's number, and the length of
    // the steps taken since.
    double stall_step = -1.0, stall_travel = 0.0;
    Index stall_iter = 0;
    // The iterate is a rollout from x0 (every one after a step; the first when it is a warm
    // start's or a rollout from x0): only such an iterate is kept as the best.
    bool from_x0 = false;
  };
  // The best iterate the outer loop has measured (GameSolver::keep_if_best): its point, the
  // LQ solution's policy there (step coordinates), multipliers, working set and measures.
  // Sized in the constructor: keeping one copies into it.
  struct BestIterate {
    bool have = false;
    Index iteration = -1;
    double violation = 0.0, kkt_residual = 0.0;
    std::vector<Vector> xs, us, k;
    std::vector<Matrix> K;
    std::vector<Vector> mu;                   // [c]
    std::vector<std::vector<Vector>> lambda;  // [i][t]
    std::vector<std::vector<char>> W;         // [c][t]
    SolveStats stats;
  };
  // How the primal method goes on after a failed LQ solve.
  enum class AfterFailure { Retry, Proceed, Stop };

  static double now_seconds();
  void check_shape(const GameProblem& p) const;
  void initialise(const GameProblem& p, const WarmStart& warm);
  // The outer loop (solver.cpp): linearise, active set, measures, stopping tests, line search.
  SolveStatus outer_loop(const GameProblem& p, std::string& msg);
  void evaluate_derivatives(const GameProblem& p);
  void build_rows(const GameProblem& p);
  double violation(const GameProblem& p, const std::vector<Vector>& xs,
                   const std::vector<Vector>& us, double* l1) const;
  // After an iterate's measures: true when the solve stops here (status and msg set).
  bool stop_after_iterate(bool dual_infeasible, double cycling_dual, SolveStatus& status,
                          std::string& msg);
  bool kkt_converged() const;
  bool stalled(bool dual_infeasible, SolveStatus& status, std::string& msg);
  // Backtracking line search on the l1 violation into xtrial_, utrial_; updates the step cap.
  void line_search(const GameProblem& p, bool dual_infeasible);
  void trace_constraints(const GameProblem& p) const;
  // The active set (active_set.cpp).
  double lin_value(Index c, Index t, const std::vector<Vector>& dx,
                   const std::vector<Vector>& du) const;
  double dual_violation(const GameProblem& p, const LqSolution& s, Index* worst_c,
                        Index* worst_t) const;
  // f(c, t) for every inequality (constraint, knot) outside the working set and not blocked.
  template <class F>
  void for_each_free_inequality(const GameProblem& p, F&& f) const;
  // f(c, t, mu) for every inequality row of the working set in the last LQ game's rows.
  template <class F>
  void for_each_working_inequality(const GameProblem& p, const LqSolution& s, F&& f) const;
  // f(c, t) for the inequality rows outside the working set that the last LQ solution
  // violates, all of them or the worst knot of each run (PrimalDualAdds).
  template <class F>
  void for_each_violated_row(const GameProblem& p, PrimalDualAdds rule, F&& f) const;
  // The active-set method for one linearisation (active_set_steps), then every player's
  // multipliers of the solution it ends with.
  SolveStatus active_set(const GameProblem& p, std::string& msg);
  SolveStatus active_set_steps(const GameProblem& p, std::string& msg);
  void start_active_set(const GameProblem& p);
  bool linearised_start_feasible(const GameProblem& p) const;
  // The LQ solve of the working set's rows (a resolve after the run's first), counted.
  LqStatus solve_lq();
  LqStatus counted_lq_solve();
  void trace_lq_solve(bool primal_dual, Index it, LqStatus st) const;
  // Primal-dual working-set updates; true when they end the active set (status set).
  bool primal_dual_updates(const GameProblem& p, std::string& msg, SolveStatus& status);
  Index primal_dual_update(const GameProblem& p);
  // The primal method's steps.
  LqStatus primal_lq_solve(const GameProblem& p, Index it);
  AfterFailure after_failed_solve(const GameProblem& p, LqStatus st, Index it, std::string& msg,
                                  SolveStatus& status);
  bool exclude_added_rows(const GameProblem& p, std::string& msg);
  void accept_solution();
  bool step_to_blocking_row(const GameProblem& p);
  bool add_phase1_batch(const GameProblem& p);
  bool check_multipliers(const GameProblem& p, std::string& msg, SolveStatus& status);
  void take_whole_step();
  // Recovers the multipliers of the last LQ solution's players that own working-set
  // inequality rows (the ones the active set reads).
  void recover_working_owners(const GameProblem& p);
  void add_recovery_time(double seconds);
  void rollout(const GameProblem& p, double alpha);
  void take_multipliers(const GameProblem& p);
  void measure(const GameProblem& p);
  // The best-iterate order: less violation (all within tol_feasibility count as none), then a
  // lower KKT residual; true when (violation, kkt) is strictly better than the kept iterate.
  bool better_than_best(double violation, double kkt) const;
  // After an iterate's measures and stopping tests: keeps it if it is the best so far.
  void keep_if_best();
  // A solve ending without convergence returns the best iterate when it is better than the
  // point the solve stopped at, whose KKT residual is `kkt` (infinite: not measured there); the
  // outer loop's state is restored to it and msg says so.
  void restore_best(const GameProblem& p, double kkt, std::string& msg);
  void write_result(const GameProblem& p, SolveResult& r) const;
  void write_verdict(const GameProblem& p, SolveResult& r);
  bool time_exceeded() const;
  // The LQ-solve cap reached: the options' or the caller's (SolveControl); sets msg.
  bool lq_cap_reached(std::string& msg) const;
  std::uint64_t working_set_hash() const;

  SolverOptions opt_;
  Index nx_, nu_, T_, N_, C_;
  LqGameDims dims_;
  LqGame lq_;
  LqGameSolver lqs_;
  LqSolution sol_, prev_sol_, best_sol_;
  std::vector<Vector> xbar_, ubar_, xtrial_, utrial_, dx_, du_;
  Vector uzero_, gx_, gu_, tmpx_;
  Matrix dummy_ux_, dummy_uu_;
  std::vector<Vector> mu_;                                // [c] (T+1)
  std::vector<std::vector<Vector>> lambda_;               // [i][t]
  std::vector<std::vector<char>> W_, blocked_, W_best_;   // [c][t]
  std::vector<std::vector<std::vector<Index>>> row_con_;  // [i][t][r] -> constraint
  std::vector<Matrix> Gx_, Gu_;                           // [c]: nx x (T+1), nu x (T+1)
  std::vector<Vector> gval_;                              // [c]: T+1
  std::vector<char> recover_mask_;                        // [i], recover_working_owners
  std::vector<std::uint64_t> hashes_;
  std::vector<std::pair<Index, Index>> added_;
  ActiveSetRun as_;
  OuterLoop outer_;
  BestIterate best_;
  bool at_best_ = false;        // the outer loop's state is the kept best iterate (no step since)
  bool from_best_ = false;      // restore_best restored it: the policy to write is best_.K, best_.k
  bool start_from_x0_ = false;  // initialise's point is a rollout from x0
  double t_start_ = 0.0;
  const SolveControl* control_ = nullptr;  // the running solve's caller cap, if any
  SolverTrace* trace_ = nullptr;
  SolveStats stats_;
};

}  // namespace mhgame::planner
