#pragma once
// The solver's options (SolverOptions) and their one description (describeSolverOptions): for
// each option its config key, its member, its allowed range or values and a one-line doc; the
// default is the member's initialiser. SolverOptions::validate(), the config binding
// (sim/solver_section.hpp) and the docs table (docs/solver_options.md, solverOptionsTable())
// all walk this description. Plain C++: no YAML here.
#include <cstddef>
#include <limits>
#include <string>
#include <utility>

#include "planner/lq_game.hpp"
#include "planner/types.hpp"

namespace mhgame::planner {

// The violated inequality rows that a primal-dual working-set update adds.
enum class PrimalDualAdds {
  // Every violated (constraint, knot).
  AllViolated,
  // Per constraint, the most violated knot of each run of consecutive violated knots (a
  // working-set knot ends a run); rows without a state part (control bounds) all. A row that
  // depends on the state moves with every earlier control, so the rows of one constraint at
  // neighbouring knots are nearly parallel: holding the worst knot of a run usually lifts the
  // others, and holding the whole run over-constrains the step (negative multipliers on all
  // but a few of its knots, which the next update drops again; the paper's Example A at
  // p = 0.01 went 0, 31, 49, 51, 53, 35, ... rows without settling in 20 updates).
  MostViolatedPerRun,
};

struct SolverOptions {
  StageEquilibrium stage_equilibrium = StageEquilibrium::Nash;
  Index max_outer_iterations = 100;
  Index max_lq_solves = 2000;             // over the whole solve, active-set iterations included
  Index max_active_set_iterations = 200;  // per outer iteration
  double time_budget_seconds = 0.0;       // 0: off (default; results machine-independent)
  double tol_step = 1e-6;                 // inf-norm of the LQ step (stationarity)
  double tol_feasibility = 1e-6;          // constraint violation (inf-norm)
  double tol_complementarity = 1e-6;      // max |mu * g| over inequalities
  double tol_dual = 1e-8;                 // inequality multipliers >= -tol_dual
  Index max_line_search_steps = 12;
  // Cap on the inf-norm of an outer step (state and control, problem units): a crude trust
  // region on top of the line search. Full LQ steps from a poor initial guess can land in a
  // basin without a dual-feasible working set (Example A at p = 0.5 did with no cap when it
  // was added; with the present working-set rules it converges without one). 0: off.
  double max_step = 5.0;
  // A trust-region radius's update of that cap: after an outer step that the cap shortened,
  // taken whole from a dual-feasible working set, and that removed at least 3/4 of the
  // constraint violation the linearisation predicted it to, the cap for the next step is
  // this many times longer; after any other step it is max_step again (a feasible point
  // gives no evidence: its violation cannot fall). 1: a fixed cap. From a far initial guess
  // on a nearly linear problem a fixed cap walks max_step per outer iteration (the paper's
  // Example B: 10 and 15 capped steps at p = 0.01 and 0.99).
  double max_step_growth = 2.0;
  // Active set: first drop every negative multiplier at once after a full step; on a repeated
  // working set fall back to dropping the most negative one (classic primal active set).
  bool batch_drops = false;
  // Start each active-set solve with primal-dual working-set updates (violated rows in, chosen
  // by primal_dual_adds; all negative multipliers out; one per LQ solve), then the primal
  // method if that cycles.
  Index primal_dual_iterations = 20;  // 0: primal method only
  PrimalDualAdds primal_dual_adds = PrimalDualAdds::MostViolatedPerRun;
  // Phase 1 adds every violated row at once; a batch that makes the linearised rows
  // inconsistent is halved (most violated first) until it is not. With this on, a batch that
  // makes the stage system singular is halved too, and while halving, a part whose pivot
  // ratio is below 1e-10 counts as singular. Off, a singular batch is excluded whole for the
  // outer iteration (the step then ignores those rows). On helps the closed loop (a lane
  // drop: 37 -> 17 fallbacks) and costs the paper's Example B LQ solves (22 -> 137 at p = 0.01).
  bool bisect_singular_batches = false;
  // Phase 1 (the current point infeasible): stop with Infeasible once this many violated rows
  // have been excluded because the linearised constraints could not take them (a single row
  // that still fails after halving). When the linearisation is out of reach from x0 (a speed
  // or gap that the acceleration bounds cannot reach in time) rows are excluded one by one
  // until an iteration cap; each costs an LQ solve (after a halving, the next batch is twice
  // the part taken, and one row after an exclusion). 0: no cap.
  Index max_phase1_exclusions = 0;
  // Quadraticise each player's Lagrangian with the multiplier-weighted curvature of its
  // non-linear constraints (the default): the Hessian of J - mu c is the cost's Hessian minus
  // mu times the constraint's. Off: cost curvature only (a Gauss-Newton model of the
  // constraints). The KKT conditions checked for convergence are the
  // same, but the feedback gains, and so the feedback equilibrium found, depend on the model.
  bool constraint_curvature = true;
  // Stop with DualInfeasible after this many consecutive outer iterations whose active set
  // found no working set with non-negative multipliers.
  Index max_dual_infeasible_iterations = 10;
  // Progress in the feasible phase, where the l1-violation line search measures none. From a
  // feasible iterate with LQ step length d (stationarity, inf-norm), a step of length s is
  // predicted by the linearisation to leave d - s; progress is a later feasible iterate whose
  // step is at most max(d / 2, d - S / 2), S the length of the steps taken since (a walk under
  // the step cap toward a far solution counts as progress). The solve stops after this many
  // consecutive outer iterations without progress (an infeasible iterate starts the count
  // again): status DualInfeasible if the last iterate's active set found no dual-feasible
  // working set, NoProgress otherwise. 0: off (the outer-iteration cap only). Example B of the
  // paper at p = 0.66 under constraint_preserving wandered among feasible points (steps of 2
  // to 20) until the cap: 910 LQ solves; with 10 it stops after 182.
  Index max_stalled_iterations = 10;
  LqSolverOptions lq;
  // Throws InvalidProblem naming the first option outside its range (describeSolverOptions).
  void validate() const;
};

namespace option {

/// A closed range [lo, hi] (hi = the type's max: no upper bound).
template <class T>
struct Range {
  T lo, hi = std::numeric_limits<T>::max();
};

/// A range open below, (lo, hi] (hi = the type's max: no upper bound).
template <class T>
struct Above {
  T lo, hi = std::numeric_limits<T>::max();
};

/// The names of an enumeration's values (in configs and docs), first to last.
template <class E>
struct Names {
  const std::pair<const char*, E>* values;
  std::size_t size;
  template <std::size_t N>
  constexpr Names(const std::pair<const char*, E> (&v)[N]) : values(v), size(N) {}  // NOLINT
  const std::pair<const char*, E>* begin() const { return values; }
  const std::pair<const char*, E>* end() const { return values + size; }
};

/// true or false.
struct Flag {};

/// One option besides its member and its range.
struct Info {
  /// Key in configs (`solver:` of `mhgame solve` scenes, `planner:` of closed-loop scenarios);
  /// nullptr: the library's only (not in configs).
  const char* key;
  const char* member;  ///< the member of SolverOptions
  const char* doc;     ///< one line
};

/// Further members that one key sets to the same value (see `tolerance`).
template <class T>
struct Tied {
  T* first;
  T* second;
};
template <class T>
Tied<T> tie(T& a, T& b) {
  return {&a, &b};
}

inline constexpr std::pair<const char*, StageEquilibrium> kStageEquilibriumNames[] = {
    {"nash", StageEquilibrium::Nash},
    {"constraint_preserving", StageEquilibrium::ConstraintPreserving}};
inline constexpr std::pair<const char*, PrimalDualAdds> kPrimalDualAddsNames[] = {
    {"per_run", PrimalDualAdds::MostViolatedPerRun}, {"all", PrimalDualAdds::AllViolated}};

}  // namespace option

/// Every option of SolverOptions (`o`: SolverOptions or const SolverOptions), in the order of
/// the config keys. `v` is called as v(info, member, check) with check an option::Range,
/// option::Above, option::Names or option::Flag, and once as v(info, member, check, tied) for
/// the key that sets several members. The LQ solver's other options (SolverOptions::lq, see
/// lq_game.hpp) are not in configs and not described here.
template <class V, class O>
void describeSolverOptions(V& v, O& o) {
  using option::Above;
  using option::Flag;
  using option::Info;
  using option::Names;
  using option::Range;
  v(Info{"stage_equilibrium", "stage_equilibrium", "stage concept of every LQ game solve"},
    o.stage_equilibrium, Names<StageEquilibrium>{option::kStageEquilibriumNames});
  v(Info{"max_outer_iterations", "max_outer_iterations", "cap on the outer (SQP) iterations"},
    o.max_outer_iterations, Range<Index>{1, 100000});
  v(Info{"max_lq_solves", "max_lq_solves",
         "cap on the LQ solves of one solve, active-set iterations included"},
    o.max_lq_solves, Range<Index>{1, 10000000});
  v(Info{"tolerance", "tol_step, tol_feasibility, tol_complementarity",
         "convergence tolerance on the step, the constraint violation and the complementarity"},
    o.tol_step, Above<double>{0.0, 1.0}, option::tie(o.tol_feasibility, o.tol_complementarity));
  v(Info{"time_budget_s", "time_budget_seconds",
         "wall-clock budget of a solve in s; 0: off (results independent of machine speed)"},
    o.time_budget_seconds, Range<double>{0.0, 1e6});
  v(Info{"max_step", "max_step", "cap on the inf-norm of an outer step; 0: no cap"}, o.max_step,
    Range<double>{0.0, 1e9});
  v(Info{"max_step_growth", "max_step_growth",
         "the cap grows by this after a capped step that made the predicted progress; 1: fixed"},
    o.max_step_growth, Range<double>{1.0, 1e3});
  v(Info{"primal_dual_iterations", "primal_dual_iterations",
         "primal-dual working-set updates before the primal method; 0: primal method only"},
    o.primal_dual_iterations, Range<Index>{0, 100000});
  v(Info{"primal_dual_adds", "primal_dual_adds",
         "violated rows a primal-dual update adds: the worst knot of each run, or all"},
    o.primal_dual_adds, Names<PrimalDualAdds>{option::kPrimalDualAddsNames});
  v(Info{"batch_drops", "batch_drops",
         "primal method: drop every negative multiplier at once first"},
    o.batch_drops, Flag{});
  v(Info{"max_active_set_iterations", "max_active_set_iterations",
         "cap on the LQ solves of one active-set solve (per outer iteration)"},
    o.max_active_set_iterations, Range<Index>{1, 10000000});
  v(Info{"bisect_singular_batches", "bisect_singular_batches",
         "phase 1: halve a batch of rows that makes the stage system singular"},
    o.bisect_singular_batches, Flag{});
  v(Info{"max_phase1_exclusions", "max_phase1_exclusions",
         "phase 1: Infeasible after this many excluded rows; 0: no cap"},
    o.max_phase1_exclusions, Range<Index>{0, 10000000});
  v(Info{"constraint_curvature", "constraint_curvature",
         "Lagrangian Hessians with the multiplier-weighted constraint curvature"},
    o.constraint_curvature, Flag{});
  v(Info{"max_stalled_iterations", "max_stalled_iterations",
         "feasible outer iterations without progress before a NoProgress stop; 0: off"},
    o.max_stalled_iterations, Range<Index>{0, 100000});
  v(Info{"singular_tol", "lq.singular_tol",
         "stage-system pivot ratio below which the LQ solver counts it singular"},
    o.lq.singular_tol, Range<double>{1e-16, 1e-3});
  v(Info{nullptr, "tol_dual", "inequality multipliers must be >= -tol_dual"}, o.tol_dual,
    Above<double>{0.0});
  v(Info{nullptr, "max_line_search_steps", "backtracking steps of one line search"},
    o.max_line_search_steps, Range<Index>{1});
  v(Info{nullptr, "max_dual_infeasible_iterations",
         "DualInfeasible after this many outer iterations without a dual-feasible working set"},
    o.max_dual_infeasible_iterations, Range<Index>{1});
}

/// The options as a Markdown table (key, member, default, allowed values, doc): the table of
/// docs/solver_options.md.
std::string solverOptionsTable();

}  // namespace mhgame::planner
