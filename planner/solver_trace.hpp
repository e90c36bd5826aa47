#pragma once
// A trace of a GameSolver's solve: the solver calls a SolverTrace, set with
// GameSolver::set_trace, at the points a reader follows the solve by (the constraints at the
// start, every LQ solve of the active set, a row excluded for the outer iteration, the dual
// check of a full step, each outer iteration's summary, the line search). Unset (the default)
// the solver only tests a null pointer. StderrTrace prints the events as text lines.
//
// The events refer to the solver's state while the call lasts; a trace that keeps them copies
// what it needs. The calls come from the thread running the solve.
#include <cstdio>
#include <vector>

#include "planner/solver.hpp"

namespace mhgame::planner {

// The constraints of the problem, once per solve before the first outer iteration.
struct ConstraintTraceEvent {
  Index index;  // into GameProblem::constraints
  const Constraint& constraint;
  Index last_knot;     // constraint.last(horizon)
  double value_at_x0;  // c(x0, 0) + offset(0)
};

// One LQ solve of the active set (exactly one event per stats.lq_solves).
struct LqSolveTraceEvent {
  Index outer_iteration;
  bool primal_dual;  // a primal-dual working-set update's solve, else the primal method's
  Index iteration;   // the active-set iteration within its phase
  LqStatus status;   // as the active set reads it (a near-singular bisected part: Singular)
  Index failed_stage, failed_player;  // of a failed solve
  double min_pivot_ratio;
  bool phase1;  // primal method: the current point violates linearised rows
  const std::vector<std::vector<char>>& working_set;  // [c][t], non-zero: in the working set
};

// A violated row that the linearised constraints could not take, excluded for the rest of the
// outer iteration.
struct RowExcludedTraceEvent {
  Index outer_iteration;
  Index constraint, knot;
  bool phase1;
  double linearised_value;  // at the current step
};

// The multipliers of a full active-set step: the largest negative one (dual_violation) and the
// droppable row that has it (-1: none).
struct DualCheckTraceEvent {
  Index outer_iteration;
  double dual_violation;
  Index constraint, knot;
};

// An outer iteration whose active set ended Converged or DualInfeasible, after its measures
// (stats: stationarity, feasibility, ...) and before its stopping tests.
struct OuterIterationTraceEvent {
  Index iteration;
  SolveStatus active_set;
  const SolveStats& stats;
  double cycling_dual_violation;  // of the best working set when the active set cycled
  double max_regularisation;      // of the last LQ solve
};

// The line search of an outer iteration: the l1 violation at the iterate and the step taken.
struct LineSearchTraceEvent {
  Index outer_iteration;
  double phi0;
  double alpha;
  bool accepted;  // sufficient decrease; else the trial with the least violation
};

class SolverTrace {
 public:
  virtual ~SolverTrace() = default;
  virtual void on_constraint(const ConstraintTraceEvent&) {}
  virtual void on_lq_solve(const LqSolveTraceEvent&) {}
  virtual void on_row_excluded(const RowExcludedTraceEvent&) {}
  virtual void on_dual_check(const DualCheckTraceEvent&) {}
  virtual void on_outer_iteration(const OuterIterationTraceEvent&) {}
  virtual void on_line_search(const LineSearchTraceEvent&) {}
};

// Prints every event as one line to `out` (stderr by default); with working_sets, also the
// knots of each constraint in the working set after a primal-dual solve and a failed solve.
class StderrTrace : public SolverTrace {
 public:
  explicit StderrTrace(bool working_sets = false, std::FILE* out = stderr)
      : working_sets_(working_sets), out_(out) {}
  void on_constraint(const ConstraintTraceEvent& e) override;
  void on_lq_solve(const LqSolveTraceEvent& e) override;
  void on_row_excluded(const RowExcludedTraceEvent& e) override;
  void on_dual_check(const DualCheckTraceEvent& e) override;
  void on_outer_iteration(const OuterIterationTraceEvent& e) override;
  void on_line_search(const LineSearchTraceEvent& e) override;

 private:
  bool working_sets_;
  std::FILE* out_;
};

}  // namespace mhgame::planner
