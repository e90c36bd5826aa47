#pragma once
// The solver settings of a config, shared by scene configs (`mhgame solve`, section `solver:`)
// and closed-loop scenarios (`mhgame run`, inside `planner:`): one description of the keys, one
// mapping to planner::SolverOptions.
#include "common/config.hpp"
#include "planner/solver.hpp"

namespace mhgame::sim {

namespace detail {
inline constexpr planner::SolverOptions kLibraryDefaults{};  // constant-initialised
}  // namespace detail

/// Defaults: the library's (planner::SolverOptions), read from it rather than copied.
struct SolverSection {
  planner::StageEquilibrium stage_equilibrium = detail::kLibraryDefaults.stage_equilibrium;
  int max_outer_iterations = static_cast<int>(detail::kLibraryDefaults.max_outer_iterations);
  int max_lq_solves = static_cast<int>(detail::kLibraryDefaults.max_lq_solves);
  /// on the step, feasibility and complementarity
  double tolerance = detail::kLibraryDefaults.tol_step;
  /// 0: no wall-clock budget (results independent of machine speed)
  double time_budget_s = detail::kLibraryDefaults.time_budget_seconds;
  /// cap on the inf-norm of an outer step; 0: no cap
  double max_step = detail::kLibraryDefaults.max_step;
  /// the cap grows by this after a capped step that made the predicted progress; 1: fixed
  double max_step_growth = detail::kLibraryDefaults.max_step_growth;
  /// primal-dual working-set updates before the primal method
  int primal_dual_iterations = static_cast<int>(detail::kLibraryDefaults.primal_dual_iterations);
  /// violated rows a primal-dual update adds: the worst knot of each run, or all
  planner::PrimalDualAdds primal_dual_adds = detail::kLibraryDefaults.primal_dual_adds;
  /// primal method: drop every negative multiplier at once first
  bool batch_drops = detail::kLibraryDefaults.batch_drops;
  /// LQ solves of one active-set solve (per outer step)
  int max_active_set_iterations =
      static_cast<int>(detail::kLibraryDefaults.max_active_set_iterations);
  /// halve a phase-1 batch that makes the system singular
  bool bisect_singular_batches = detail::kLibraryDefaults.bisect_singular_batches;
  /// phase 1: Infeasible after this many excluded rows; 0: no cap
  int max_phase1_exclusions = static_cast<int>(detail::kLibraryDefaults.max_phase1_exclusions);
  /// Lagrangian Hessians with constraint curvature
  bool constraint_curvature = detail::kLibraryDefaults.constraint_curvature;
  /// feasible outer iterations without progress (the step halved, or shortened by half the
  /// length travelled) before a NoProgress stop; 0: off
  int max_stalled_iterations = static_cast<int>(detail::kLibraryDefaults.max_stalled_iterations);
  /// stage-system pivot ratio below this: singular
  double singular_tol = detail::kLibraryDefaults.lq.singular_tol;
};

/// The keys of a SolverSection, described into whatever section `v` reads or writes.
template <class V>
void describeSolverFields(V& v, SolverSection& c) {
  using config::Above;
  using config::OneOf;
  using config::Range;
  v("stage_equilibrium", c.stage_equilibrium,
    OneOf<planner::StageEquilibrium>{
        {{"nash", planner::StageEquilibrium::Nash},
         {"constraint_preserving", planner::StageEquilibrium::ConstraintPreserving}}});
  v("max_outer_iterations", c.max_outer_iterations, Range<int>{1, 100000});
  v("max_lq_solves", c.max_lq_solves, Range<int>{1, 10000000});
  v("tolerance", c.tolerance, Above<double>{0.0, 1.0});
  v("time_budget_s", c.time_budget_s, Range<double>{0.0, 1e6});
  v("max_step", c.max_step, Range<double>{0.0, 1e9});
  v("max_step_growth", c.max_step_growth, Range<double>{1.0, 1e3});
  v("primal_dual_iterations", c.primal_dual_iterations, Range<int>{0, 100000});
  v("primal_dual_adds", c.primal_dual_adds,
    OneOf<planner::PrimalDualAdds>{{{"per_run", planner::PrimalDualAdds::MostViolatedPerRun},
                                    {"all", planner::PrimalDualAdds::AllViolated}}});
  v("batch_drops", c.batch_drops);
  v("max_active_set_iterations", c.max_active_set_iterations, Range<int>{1, 10000000});
  v("bisect_singular_batches", c.bisect_singular_batches);
  v("max_phase1_exclusions", c.max_phase1_exclusions, Range<int>{0, 10000000});
  v("constraint_curvature", c.constraint_curvature);
  v("max_stalled_iterations", c.max_stalled_iterations, Range<int>{0, 100000});
  v("singular_tol", c.singular_tol, Range<double>{1e-16, 1e-3});
}

/// As a section of its own (`solver:` in scene configs).
template <class V>
void describe(V& v, SolverSection& c) {
  describeSolverFields(v, c);
}

/// The planner's options for these settings.
inline planner::SolverOptions toSolverOptions(const SolverSection& c) {
  planner::SolverOptions o;
  o.stage_equilibrium = c.stage_equilibrium;
  o.max_outer_iterations = c.max_outer_iterations;
  o.max_lq_solves = c.max_lq_solves;
  o.tol_step = c.tolerance;
  o.tol_feasibility = c.tolerance;
  o.tol_complementarity = c.tolerance;
  o.time_budget_seconds = c.time_budget_s;
  o.max_step = c.max_step;
  o.max_step_growth = c.max_step_growth;
  o.primal_dual_iterations = c.primal_dual_iterations;
  o.primal_dual_adds = c.primal_dual_adds;
  o.batch_drops = c.batch_drops;
  o.max_active_set_iterations = c.max_active_set_iterations;
  o.bisect_singular_batches = c.bisect_singular_batches;
  o.max_phase1_exclusions = c.max_phase1_exclusions;
  o.constraint_curvature = c.constraint_curvature;
  o.max_stalled_iterations = c.max_stalled_iterations;
  o.lq.singular_tol = c.singular_tol;
  return o;
}

}  // namespace mhgame::sim
