#pragma once
// The solver settings of a config, shared by scene configs (`mhgame solve`, section `solver:`)
// and closed-loop scenarios (`mhgame run`, inside `planner:`): one description of the keys, one
// mapping to planner::SolverOptions.
#include "common/config.hpp"
#include "planner/solver.hpp"

namespace mhgame::sim {

struct SolverSection {
  planner::StageEquilibrium stage_equilibrium = planner::StageEquilibrium::Nash;
  int max_outer_iterations = 100;
  int max_lq_solves = 2000;
  double tolerance = 1e-6;   ///< on the step, feasibility and complementarity
  double time_budget_s = 0;  ///< 0: no wall-clock budget (results independent of machine speed)
  double max_step = 5.0;     ///< cap on the inf-norm of an outer step; 0: no cap
  int primal_dual_iterations = 20;  ///< primal-dual working-set updates before the primal method
  bool batch_drops = false;         ///< primal method: drop every negative multiplier at once first
  int max_active_set_iterations = 200;   ///< LQ solves of one active-set solve (per outer step)
  bool bisect_singular_batches = false;  ///< halve a phase-1 batch that makes the system singular
  int max_phase1_exclusions = 0;  ///< phase 1: Infeasible after this many excluded rows; 0: no cap
  bool constraint_curvature = true;  ///< Lagrangian Hessians with constraint curvature
  double singular_tol =
      planner::LqSolverOptions{}.singular_tol;  ///< stage-system pivot ratio below: singular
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
  v("primal_dual_iterations", c.primal_dual_iterations, Range<int>{0, 100000});
  v("batch_drops", c.batch_drops);
  v("max_active_set_iterations", c.max_active_set_iterations, Range<int>{1, 10000000});
  v("bisect_singular_batches", c.bisect_singular_batches);
  v("max_phase1_exclusions", c.max_phase1_exclusions, Range<int>{0, 10000000});
  v("constraint_curvature", c.constraint_curvature);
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
  o.primal_dual_iterations = c.primal_dual_iterations;
  o.batch_drops = c.batch_drops;
  o.max_active_set_iterations = c.max_active_set_iterations;
  o.bisect_singular_batches = c.bisect_singular_batches;
  o.max_phase1_exclusions = c.max_phase1_exclusions;
  o.constraint_curvature = c.constraint_curvature;
  o.lq.singular_tol = c.singular_tol;
  return o;
}

}  // namespace mhgame::sim
