// Tests of the SQP / active-set game solver on small problems with known answers, the paper's
// Example A, statuses, warm start, threads and bad input.
#include "planner/solver.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "lq_test_util.hpp"
#include "planner/solver_trace.hpp"
#include "scenarios.hpp"

namespace mhgame::planner {
namespace {

using testing::integrator_shape;
using testing::one_integrator;
using testing::unreachable_speed;

// One double integrator, one stage: min r u_long^2 + w (v_long(1) - v*)^2, u_long <= b, and an
// inactive bound u_lat >= -10. Known active set {u_long <= b} and multiplier
// mu = -(2 r b + 2 w dt (v0 + dt b - v*)) > 0.
TEST(Solver, KnownActiveSetAndMultiplier) {
  GameProblem g = integrator_shape(1, 0.5);
  g.x0(3) = 1.0;
  const double r = 1.0, w = 4.0, vstar = 3.0, b = 0.5, dt = 0.5, v0 = 1.0;
  Player pl;
  pl.agent = 0;
  pl.cost.add_running(1.0, make_control_cost(0, r * Matrix::Identity(2, 2)));
  pl.cost.add_terminal(w, make_speed_tracking(3, vstar));
  g.players.push_back(pl);
  Constraint c1;
  c1.function = make_control_upper_bound(1, b);
  c1.owner = 0;
  c1.first_knot = 0;
  c1.last_knot = 0;
  Constraint c2 = c1;
  c2.function = make_control_lower_bound(0, -10.0);
  g.constraints = {c1, c2};
  GameSolver solver(g);
  const SolveResult res = solver.solve(g);
  ASSERT_EQ(res.status, SolveStatus::Converged) << res.message;
  // Unconstrained optimum u = w dt (v* - v0) / (r + w dt^2) = 2 > b.
  EXPECT_NEAR(res.us[0](1), b, 1e-9);
  EXPECT_NEAR(res.us[0](0), 0.0, 1e-9);
  const double mu = -(2 * r * b + 2 * w * dt * (v0 + dt * b - vstar));
  EXPECT_GT(mu, 0.0);
  EXPECT_NEAR(res.multipliers[0](0), mu, 1e-8);
  EXPECT_EQ(res.working_set[0][0], 1);
  EXPECT_EQ(res.working_set[1][0], 0);
  EXPECT_NEAR(res.multipliers[1](0), 0.0, 1e-12);
  EXPECT_EQ(res.stats.active_constraints, 1);
  EXPECT_LE(res.stats.kkt_residual, 1e-6);
}

// Honesty: a status is Converged only if every KKT condition holds; any other status comes
// with the violated condition visible in the statistics.
void expect_honest_status(const GameProblem& g, const SolveResult& r, const SolverOptions& o) {
  if (r.status == SolveStatus::Converged) {
    EXPECT_LE(r.stats.stationarity, o.tol_step);
    EXPECT_LE(r.stats.feasibility, o.tol_feasibility);
    EXPECT_LE(r.stats.complementarity, o.tol_complementarity);
    EXPECT_LE(r.stats.dual_violation, o.tol_dual);
    for (size_t c = 0; c < g.constraints.size(); ++c) {
      if (g.constraints[c].kind == ConstraintKind::Inequality) {
        EXPECT_GE(r.multipliers[c].minCoeff(), -o.tol_dual) << "constraint " << c;
      }
    }
  } else if (r.status == SolveStatus::DualInfeasible) {
    EXPECT_GT(r.stats.dual_violation, o.tol_dual);
    EXPECT_FALSE(r.message.empty());
  } else {
    EXPECT_FALSE(r.message.empty());
  }
}

TEST(Solver, ExampleAExtremeProbabilitiesConverge) {
  for (double p : {0.01, 0.99}) {
    GameProblem g = testing::example_a(p);
    GameSolver solver(g);
    const SolveResult res = solver.solve(g);
    EXPECT_EQ(res.status, SolveStatus::Converged) << "p " << p << ": " << res.message;
    expect_honest_status(g, res, solver.options());
    // Terminal lanes reached; collision constraints hold at every knot.
    EXPECT_NEAR(res.xs.back()(0), -2.0, 1e-6);
    EXPECT_NEAR(res.xs.back()(8), -2.0, 1e-6);
    EXPECT_NEAR(res.xs.back()(4), 2.0, 1e-6);
    for (size_t c = 0; c < 3; ++c)
      for (Index t = 0; t <= g.horizon; ++t) {
        const auto ts = static_cast<size_t>(t);
        const Vector u = t < g.horizon ? res.us[ts] : Vector::Zero(8);
        EXPECT_GE(g.constraints[c].function->value(res.xs[ts], u), -1e-6);
      }
    std::printf("Example A p=%.2f: %s outer %ld lq %ld active %ld kkt %.2e reg %.1e time %.1f ms\n",
                p, to_string(res.status), static_cast<long>(res.stats.outer_iterations),
                static_cast<long>(res.stats.lq_solves),
                static_cast<long>(res.stats.active_constraints), res.stats.kkt_residual,
                res.stats.max_regularisation, 1e3 * res.stats.time_total);
  }
}

// Example A at p = 0.5: converges with the default step cap; without it (full SQP steps) this
// solver once ended in a basin with no dual-feasible working set (with the present
// working-set rules it converges). Either way the status is honest.
TEST(Solver, ExampleAIntermediateProbability) {
  GameProblem g = testing::example_a(0.5);
  {
    GameSolver solver(g);
    const SolveResult res = solver.solve(g);
    EXPECT_EQ(res.status, SolveStatus::Converged) << res.message;
    expect_honest_status(g, res, solver.options());
  }
  SolverOptions o;
  o.max_step = 0.0;
  GameSolver solver(g, o);
  const SolveResult res = solver.solve(g);
  expect_honest_status(g, res, solver.options());
  std::printf("Example A p=0.50 without step cap: %s (%s) outer %ld lq %ld dual violation %.2e\n",
              to_string(res.status), res.message.c_str(),
              static_cast<long>(res.stats.outer_iterations), static_cast<long>(res.stats.lq_solves),
              res.stats.dual_violation);
}

// A terminal equality far from the initial guess (at rest at the origin) on a linear-quadratic
// problem: every LQ step points at the one solution z*, d0 = |z*|_inf away. A fixed cap
// (max_step_growth = 1) moves at most max_step per outer step, so it needs at least
// ceil(d0 / max_step) of them; a cap that doubles after each capped step taken whole covers
// max_step (2^k - 1) in k steps: about log2(d0 / max_step + 1), one full step and the final
// check. Both end at the same solution.
TEST(Solver, AStepCapThatGrowsAfterWholeStepsReachesAFarSolutionInFewerOuterIterations) {
  GameProblem g = one_integrator(20, 0.5, 0.0, 1e-3);
  Constraint reach;
  reach.function = make_state_equality(DoubleIntegrator::kLong, 60.0);
  reach.kind = ConstraintKind::Equality;
  reach.owner = 0;
  reach.first_knot = reach.last_knot = g.horizon;
  g.constraints = {reach};
  SolverOptions fixed;
  fixed.max_step = 5.0;
  fixed.max_step_growth = 1.0;
  SolverOptions growing = fixed;
  growing.max_step_growth = 2.0;
  GameSolver a(g, fixed), b(g, growing);
  const SolveResult ra = a.solve(g), rb = b.solve(g);
  ASSERT_EQ(ra.status, SolveStatus::Converged) << ra.message;
  ASSERT_EQ(rb.status, SolveStatus::Converged) << rb.message;
  double d0 = 0.0;
  for (Index t = 0; t <= g.horizon; ++t) {
    const auto ts = static_cast<size_t>(t);
    EXPECT_LT((ra.xs[ts] - rb.xs[ts]).cwiseAbs().maxCoeff(), 1e-6) << "knot " << t;
    d0 = std::max(d0, ra.xs[ts].cwiseAbs().maxCoeff());
    if (t < g.horizon) d0 = std::max(d0, ra.us[ts].cwiseAbs().maxCoeff());
  }
  EXPECT_NEAR(ra.xs.back()(DoubleIntegrator::kLong), 60.0, 1e-6);
  ASSERT_GT(d0, 40.0);  // far: the fixed cap needs many steps
  EXPECT_GE(ra.stats.outer_iterations, static_cast<Index>(std::ceil(d0 / 5.0)));
  EXPECT_LE(rb.stats.outer_iterations,
            static_cast<Index>(std::ceil(std::log2(d0 / 5.0 + 1.0))) + 2);
  std::printf("far terminal equality, d0 %.1f: outer %ld (fixed cap) vs %ld (growing cap)\n", d0,
              static_cast<long>(ra.stats.outer_iterations),
              static_cast<long>(rb.stats.outer_iterations));
}

// sqrt(1 + u_long^2): Newton's method on it maps u to -u^3, so from u = +-1 it alternates
// between +1 and -1 forever (a 2-cycle of equal steps), the classic example of a full Newton
// step that never makes progress.
class SqrtControlCost final : public CostTerm {
 public:
  double value(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>& u) const override {
    return std::sqrt(1.0 + u(1) * u(1));
  }
  void add_derivatives(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>& u,
                       double weight, Eigen::Ref<Vector>, Eigen::Ref<Vector> gu, Eigen::Ref<Matrix>,
                       Eigen::Ref<Matrix>, Eigen::Ref<Matrix> Huu) const override {
    const double s = std::sqrt(1.0 + u(1) * u(1));
    gu(1) += weight * u(1) / s;
    Huu(1, 1) += weight / (s * s * s);
  }
  bool uses_control() const override { return true; }
  void validate(Index, Index nu) const override {
    if (nu < 2) throw InvalidProblem("SqrtControlCost needs two controls");
  }
};

// Feasible phase without progress (SolverOptions::max_stalled_iterations). One double
// integrator, no constraints, cost sum_t sqrt(1 + u_long^2) + u_lat^2, from the guess u_long = 1
// at every stage and with no step cap: every LQ step is the Newton step, u_long -> -u_long^3, so
// the iterates alternate between u_long = 1 and -1 with steps of the same length and never
// converge (the minimum, u = 0, is not reached). With the rule the solve stops with NoProgress
// after max_stalled_iterations outer iterations past the first; without it, it runs to the cap.
// A walk under a fixed step cap toward a far solution (steps shortening by the cap each time)
// is progress: it converges, to the one-step solution, after more than twice as many outer
// iterations as the rule allows without progress.
TEST(Solver, FeasibleIteratesWithoutProgressStopWithNoProgressAndACappedWalkIsProgress) {
  GameProblem g = integrator_shape(5, 0.5);
  Player pl;
  pl.agent = 0;
  Matrix R = Matrix::Zero(2, 2);
  R(0, 0) = 1.0;
  pl.cost.add_running(1.0, make_control_cost(0, R));
  pl.cost.add_running(1.0, std::make_shared<SqrtControlCost>());
  g.players.push_back(pl);
  g.guess.kind = InitialGuess::Kind::Trajectory;
  g.guess.xs.assign(6, Vector::Zero(4));
  g.guess.us.assign(5, Vector::Zero(2));
  for (size_t t = 0; t < 5; ++t) {
    g.guess.us[t](1) = 1.0;
    g.dynamics.step(g.guess.xs[t], g.guess.us[t], g.dt, g.guess.xs[t + 1]);
  }
  SolverOptions on;
  on.max_step = 0.0;
  ASSERT_EQ(on.max_stalled_iterations, 10);  // the default
  SolverOptions off = on;
  off.max_stalled_iterations = 0;
  off.max_outer_iterations = 15;
  GameSolver a(g, on), b(g, off);
  const SolveResult ra = a.solve(g), rb = b.solve(g);
  EXPECT_EQ(ra.status, SolveStatus::NoProgress) << ra.message;
  EXPECT_EQ(ra.stats.outer_iterations, on.max_stalled_iterations + 1) << ra.message;
  EXPECT_NE(ra.message.find("max_stalled_iterations"), std::string::npos) << ra.message;
  EXPECT_EQ(rb.status, SolveStatus::MaxIterations) << rb.message;
  EXPECT_EQ(rb.stats.outer_iterations, 15);
  for (const SolveResult* r : {&ra, &rb}) {
    // Still on the cycle: u_long = +-1 at every stage, the step as long as the first.
    for (size_t t = 0; t < 5; ++t) EXPECT_NEAR(std::abs(r->us[t](1)), 1.0, 1e-6) << "stage " << t;
    EXPECT_GT(r->stats.stationarity, 1.0);
  }

  GameProblem far = one_integrator(20, 0.5, 20.0, 1.0);
  SolverOptions capped;
  capped.max_step = 5.0;
  capped.max_step_growth = 1.0;
  SolverOptions uncapped;
  uncapped.max_step = 0.0;
  GameSolver c(far, capped), d(far, uncapped);
  const SolveResult rc = c.solve(far), rd = d.solve(far);
  ASSERT_EQ(rd.status, SolveStatus::Converged) << rd.message;
  ASSERT_EQ(rc.status, SolveStatus::Converged) << rc.message;
  EXPECT_GT(rc.stats.outer_iterations, 2 * capped.max_stalled_iterations);
  for (size_t t = 0; t <= 20; ++t)
    EXPECT_LT((rc.xs[t] - rd.xs[t]).cwiseAbs().maxCoeff(), 1e-6) << "knot " << t;
}

GameProblem one_player_bounds(double lo, double hi) {
  GameProblem g = one_integrator(5, 0.5, 2.0, 1.0);
  Constraint a;
  a.function = make_state_lower_bound(3, lo);
  a.owner = 0;
  a.first_knot = a.last_knot = 3;
  Constraint b = a;
  b.function = make_state_upper_bound(3, hi);
  g.constraints = {a, b};
  return g;
}

// The primal-dual working-set update (SolverOptions::primal_dual_adds), seen after the first LQ
// solve (max_lq_solves = 1 returns its working set): one integrator accelerating from rest
// toward 2 m/s under v_long <= 0.5 (a state row) and u_long <= 0.3 (a control row). The oracle is
// the unconstrained optimum, solved on its own: v_long rises along the horizon, so the state row
// is violated on one run of knots and the per-run rule takes only its worst knot; the control
// row has no state part, and every knot it is violated at goes in under both rules.
TEST(Solver, PrimalDualUpdateAddsTheWorstKnotOfEachViolatedRunAndEveryViolatedControlRow) {
  const GameProblem free = one_integrator(8, 0.5, 2.0, 1.0);
  GameSolver free_solver(free);
  const SolveResult opt = free_solver.solve(free);
  ASSERT_EQ(opt.status, SolveStatus::Converged) << opt.message;
  GameProblem g = free;
  Constraint speed;
  speed.function = make_state_upper_bound(3, 0.5);
  speed.owner = 0;
  speed.first_knot = 1;
  Constraint accel = speed;
  accel.function = make_control_upper_bound(1, 0.3);
  accel.first_knot = 0;
  accel.last_knot = g.horizon - 1;
  g.constraints = {speed, accel};
  std::vector<char> speed_violated, accel_violated;
  Index worst = -1;
  for (Index t = 0; t <= g.horizon; ++t) {
    const auto ts = static_cast<size_t>(t);
    const double v = opt.xs[ts](3);
    speed_violated.push_back(t >= 1 && v > 0.5 + 1e-9);
    if (speed_violated.back() && (worst < 0 || v > opt.xs[static_cast<size_t>(worst)](3)))
      worst = t;
    accel_violated.push_back(t < g.horizon && opt.us[ts](1) > 0.3 + 1e-9);
  }
  Index runs = 0, n_speed = 0, n_accel = 0;
  for (size_t t = 0; t < speed_violated.size(); ++t) {
    runs += speed_violated[t] && (t == 0 || !speed_violated[t - 1]) ? 1 : 0;
    n_speed += speed_violated[t];
    n_accel += accel_violated[t];
  }
  ASSERT_EQ(runs, 1);  // the problem is what the test needs: one run of several knots
  ASSERT_GE(n_speed, 3);
  ASSERT_GE(n_accel, 2);
  for (PrimalDualAdds rule : {PrimalDualAdds::MostViolatedPerRun, PrimalDualAdds::AllViolated}) {
    SolverOptions o;
    o.primal_dual_adds = rule;
    o.max_lq_solves = 1;
    GameSolver solver(g, o);
    const SolveResult r = solver.solve(g);
    EXPECT_EQ(r.status, SolveStatus::MaxIterations);
    for (Index t = 0; t <= g.horizon; ++t) {
      const auto ts = static_cast<size_t>(t);
      const bool speed_in = rule == PrimalDualAdds::AllViolated ? speed_violated[ts] : t == worst;
      EXPECT_EQ(r.working_set[0][ts] != 0, speed_in) << "v_long row, knot " << t;
      EXPECT_EQ(r.working_set[1][ts] != 0, accel_violated[ts] != 0) << "u_long row, knot " << t;
    }
    // Solved in full, both rules find the same optimum.
    o.max_lq_solves = 2000;
    GameSolver full(g, o);
    const SolveResult f = full.solve(g);
    ASSERT_EQ(f.status, SolveStatus::Converged) << f.message;
    for (Index t = 0; t <= g.horizon; ++t) {
      EXPECT_LE(f.xs[static_cast<size_t>(t)](3), 0.5 + 1e-8);
      if (t < g.horizon) {
        EXPECT_LE(f.us[static_cast<size_t>(t)](1), 0.3 + 1e-8);
      }
    }
  }
}

// Example A at p = 0.01: from the replicas at rest the first LQ step violates the collision rows
// along runs of knots. Both working-set rules reach the same equilibrium; adding every violated
// row over-constrains the step and the primal-dual updates do not settle (the primal method then
// drops rows one by one), so the per-run rule takes fewer LQ solves (9 against 68 when written).
TEST(Solver, PerRunPrimalDualAddsReachTheSameEquilibriumInFewerLqSolves) {
  const GameProblem g = testing::example_a(0.01);
  SolverOptions all;
  all.primal_dual_adds = PrimalDualAdds::AllViolated;
  SolverOptions per_run;
  per_run.primal_dual_adds = PrimalDualAdds::MostViolatedPerRun;
  GameSolver sa(g, all), sr(g, per_run);
  const SolveResult ra = sa.solve(g), rr = sr.solve(g);
  ASSERT_EQ(ra.status, SolveStatus::Converged) << ra.message;
  ASSERT_EQ(rr.status, SolveStatus::Converged) << rr.message;
  for (size_t t = 0; t < ra.xs.size(); ++t)
    EXPECT_LE((ra.xs[t] - rr.xs[t]).cwiseAbs().maxCoeff(), 1e-6) << "knot " << t;
  for (size_t c = 0; c < ra.multipliers.size(); ++c)
    EXPECT_LE((ra.multipliers[c] - rr.multipliers[c]).cwiseAbs().maxCoeff(), 1e-6) << "c " << c;
  EXPECT_LT(rr.stats.lq_solves, ra.stats.lq_solves);
  std::printf("Example A p=0.01 LQ solves: per run %ld, all violated %ld\n",
              static_cast<long>(rr.stats.lq_solves), static_cast<long>(ra.stats.lq_solves));
}

TEST(Solver, ContradictoryEqualitiesReportInfeasible) {
  GameProblem g = one_player_bounds(-10, 10);
  for (double v : {1.0, 2.0}) {
    Constraint c;
    c.function = make_state_equality(0, v);
    c.owner = 0;
    c.kind = ConstraintKind::Equality;
    c.first_knot = c.last_knot = g.horizon;
    g.constraints.push_back(c);
  }
  GameSolver solver(g);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, SolveStatus::Infeasible) << r.message;
  EXPECT_FALSE(r.message.empty());
}

TEST(Solver, ContradictoryBoundsAreNotConverged) {
  // v_long(3) >= 1 and v_long(3) <= 0 cannot both hold.
  GameProblem g = one_player_bounds(1.0, 0.0);
  GameSolver solver(g);
  const SolveResult r = solver.solve(g);
  EXPECT_NE(r.status, SolveStatus::Converged) << r.message;
  EXPECT_EQ(r.status, SolveStatus::Infeasible) << to_string(r.status) << ": " << r.message;
}

// Two lower bounds on the same speed, both violated by the start (v = 0): v_long >= 1 and
// v_long >= 2 at knots 2..5. As equalities together they are inconsistent, so the active set's
// first batch of violated rows fails; it must not then drop every row (the solve would ignore
// the bounds) but retry with the more violated half and converge with v_long = 2 where they
// bind (the target speed is 0).
TEST(Solver, InconsistentBatchOfViolatedRowsIsBisected) {
  GameProblem g = one_integrator(6, 0.5, 0.0, 1.0);
  for (double lo : {1.0, 2.0}) {
    Constraint c;
    c.function = make_state_lower_bound(3, lo);
    c.owner = 0;
    c.first_knot = 2;
    c.last_knot = 5;
    g.constraints.push_back(c);
  }
  GameSolver solver(g);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  for (Index t = 2; t <= 5; ++t) {
    EXPECT_GE(r.xs[static_cast<size_t>(t)](3), 2.0 - 1e-8) << "knot " << t;
    EXPECT_EQ(r.multipliers[0](t), 0.0) << "the weaker bound is not active at knot " << t;
  }
  EXPECT_GT(r.multipliers[1](5), 0.0);
}

// A speed the bounded acceleration cannot reach in time: v_long >= 12 at knots 1..30 from rest
// with a_long <= 1 (dt = 0.5, so v_long(t) <= 0.5 t: knots 1..23 are out of reach), and a speed
// target that makes the acceleration bound bind first. Phase 1's linearisations cannot take the
// speed rows out of reach; they are excluded one by one.
// - The cap on such exclusions (max_phase1_exclusions) turns that into an early Infeasible that
//   names the option; without the cap the solve does not claim convergence either.
// - After a row is excluded the next batch is one row: each further exclusion costs one LQ
//   solve, not the log2(batch) of halving the whole set of violated rows again.

TEST(Solver, RowsOutOfReachFromTheStartEndPhaseOneAtTheExclusionCap) {
  const GameProblem g = unreachable_speed();
  SolverOptions capped;
  capped.max_phase1_exclusions = 3;
  GameSolver solver(g, capped);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, SolveStatus::Infeasible) << to_string(r.status) << ": " << r.message;
  EXPECT_NE(r.message.find("max_phase1_exclusions"), std::string::npos) << r.message;

  SolverOptions capped13 = capped;
  capped13.max_phase1_exclusions = 13;
  GameSolver solver13(g, capped13);
  const SolveResult r13 = solver13.solve(g);
  EXPECT_EQ(r13.status, SolveStatus::Infeasible) << to_string(r13.status) << ": " << r13.message;
  EXPECT_LE(r13.stats.lq_solves - r.stats.lq_solves, 2 * (13 - 3))
      << "10 more exclusions cost " << r13.stats.lq_solves - r.stats.lq_solves << " LQ solves";

  GameSolver uncapped(g);
  const SolveResult u = uncapped.solve(g);
  EXPECT_NE(u.status, SolveStatus::Converged) << u.message;
}

// Counts a trace's events and checks that each names the outer iteration it happens in.
class CountingTrace : public SolverTrace {
 public:
  Index constraints = 0, lq_solves = 0, primal_dual_solves = 0, excluded = 0, dual_checks = 0;
  Index outer = 0, line_searches = 0;
  bool in_order = true;
  std::vector<RowExcludedTraceEvent> excluded_rows;
  void on_constraint(const ConstraintTraceEvent& e) override {
    in_order = in_order && e.index == constraints && outer == 0 && lq_solves == 0;
    ++constraints;
  }
  void on_lq_solve(const LqSolveTraceEvent& e) override {
    in_order = in_order && e.outer_iteration == outer;
    ++lq_solves;
    primal_dual_solves += e.primal_dual ? 1 : 0;
  }
  void on_row_excluded(const RowExcludedTraceEvent& e) override {
    in_order = in_order && e.outer_iteration == outer;
    ++excluded;
    excluded_rows.push_back(e);
  }
  void on_dual_check(const DualCheckTraceEvent& e) override {
    in_order = in_order && e.outer_iteration == outer;
    ++dual_checks;
  }
  void on_outer_iteration(const OuterIterationTraceEvent& e) override {
    in_order = in_order && e.iteration == outer;
    ++outer;
  }
  void on_line_search(const LineSearchTraceEvent& e) override {
    in_order = in_order && e.outer_iteration + 1 == outer && e.alpha > 0 && e.alpha <= 1;
    ++line_searches;
  }
};

// A trace set on the solver sees every LQ solve (the solve's own count), one summary per outer
// iteration of a converged solve and a line search between consecutive ones, and the problem's
// constraints once; the result is the same as without a trace, bit for bit.
TEST(Solver, ATraceReceivesTheEventsOfASolveAndChangesNothing) {
  const GameProblem g = testing::example_a(0.5);
  GameSolver plain(g);
  const SolveResult r0 = plain.solve(g);
  ASSERT_EQ(r0.status, SolveStatus::Converged) << r0.message;
  ASSERT_GT(r0.stats.outer_iterations, 1);

  GameSolver traced(g);
  CountingTrace trace;
  traced.set_trace(&trace);
  EXPECT_EQ(traced.trace(), &trace);
  const SolveResult r1 = traced.solve(g);
  EXPECT_EQ(r1.status, r0.status);
  EXPECT_EQ(r1.stats.outer_iterations, r0.stats.outer_iterations);
  EXPECT_EQ(r1.stats.lq_solves, r0.stats.lq_solves);
  EXPECT_EQ(r1.stats.lq_stages, r0.stats.lq_stages);
  for (size_t t = 0; t < r0.xs.size(); ++t) EXPECT_EQ(r1.xs[t], r0.xs[t]) << "knot " << t;
  for (size_t t = 0; t < r0.us.size(); ++t) EXPECT_EQ(r1.us[t], r0.us[t]) << "stage " << t;
  for (size_t c = 0; c < r0.multipliers.size(); ++c) {
    EXPECT_EQ(r1.multipliers[c], r0.multipliers[c]) << "constraint " << c;
    EXPECT_EQ(r1.working_set[c], r0.working_set[c]) << "constraint " << c;
  }

  EXPECT_TRUE(trace.in_order);
  EXPECT_EQ(trace.constraints, static_cast<Index>(g.constraints.size()));
  EXPECT_EQ(trace.lq_solves, r1.stats.lq_solves);
  EXPECT_EQ(trace.outer, r1.stats.outer_iterations);
  EXPECT_EQ(trace.line_searches, r1.stats.outer_iterations - 1);  // none after the last
  EXPECT_GE(trace.dual_checks + trace.primal_dual_solves, trace.outer);
  EXPECT_EQ(trace.excluded, 0);

  // Unset again: no events, the same result.
  traced.set_trace(nullptr);
  const Index seen = trace.lq_solves;
  const SolveResult r2 = traced.solve(g);
  EXPECT_EQ(trace.lq_solves, seen);
  EXPECT_EQ(r2.stats.lq_solves, r0.stats.lq_solves);
  EXPECT_EQ(r2.xs.back(), r0.xs.back());
}

// The rows phase 1 excludes are the speed rows out of reach (v_long(t) <= 0.5 t < 12 for
// t <= 23), each linearisation violated where it is excluded; at least as many as the cap on
// exclusions that ended the solve.
TEST(Solver, ATraceSeesTheRowsPhaseOneExcludes) {
  const GameProblem g = unreachable_speed();
  SolverOptions capped;
  capped.max_phase1_exclusions = 3;
  GameSolver solver(g, capped);
  CountingTrace trace;
  solver.set_trace(&trace);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Infeasible) << r.message;
  EXPECT_TRUE(trace.in_order);
  EXPECT_EQ(trace.lq_solves, r.stats.lq_solves);
  EXPECT_GE(trace.excluded, capped.max_phase1_exclusions);
  for (const auto& e : trace.excluded_rows) {
    EXPECT_EQ(e.constraint, 0);
    EXPECT_GE(e.knot, 1);
    EXPECT_LE(e.knot, 23);
    EXPECT_TRUE(e.phase1);
    EXPECT_LT(e.linearised_value, 0.0);
  }
}

// StderrTrace writes one "outer" line per outer-iteration event and one "con" line per
// constraint.
TEST(Solver, StderrTracePrintsOneLinePerOuterIteration) {
  const GameProblem g = testing::example_a(0.99);
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  StderrTrace text(true, out);
  GameSolver solver(g);
  solver.set_trace(&text);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  std::rewind(out);
  Index outer = 0, con = 0, lq = 0;
  char line[4096];
  while (std::fgets(line, sizeof line, out)) {
    const std::string l(line);
    outer += l.rfind("outer ", 0) == 0 ? 1 : 0;
    con += l.rfind("  con ", 0) == 0 ? 1 : 0;
    lq += l.rfind("  pdas it ", 0) == 0 || l.rfind("  as it ", 0) == 0 ? 1 : 0;
  }
  std::fclose(out);
  EXPECT_EQ(outer, r.stats.outer_iterations);
  EXPECT_EQ(con, static_cast<Index>(g.constraints.size()));
  EXPECT_EQ(lq, r.stats.lq_solves);
}

TEST(Solver, BoundsFeasibleCaseConvergesWithKktConditions) {
  // v_long(3) <= 0.5 binds (target speed 2), lower bound inactive.
  GameProblem g = one_player_bounds(-1.0, 0.5);
  GameSolver solver(g);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  EXPECT_NEAR(r.xs[3](3), 0.5, 1e-8);
  EXPECT_GT(r.multipliers[1](3), 0.0);
  EXPECT_EQ(r.multipliers[0](3), 0.0);
  EXPECT_LE(r.stats.kkt_residual, 1e-6);
}

TEST(Solver, IterationCapReportsMaxIterations) {
  GameProblem g = testing::example_a(0.01);
  SolverOptions o;
  o.max_outer_iterations = 1;
  GameSolver solver(g, o);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations) << r.message;
  EXPECT_EQ(r.stats.outer_iterations, 1);
  SolverOptions o2;
  o2.max_lq_solves = 2;
  GameSolver solver2(g, o2);
  const SolveResult r2 = solver2.solve(g);
  EXPECT_EQ(r2.status, SolveStatus::MaxIterations) << r2.message;
  EXPECT_LE(r2.stats.lq_solves, 2);
}

// A caller's cap (SolveControl) stops a solve like the options' cap; one that never binds
// leaves the result as it is without one, bit for bit.
TEST(Solver, ACallersLqSolveCapStopsTheSolveAndOneThatDoesNotBindChangesNothing) {
  GameProblem g = testing::example_a(0.01);
  GameSolver solver(g);
  const SolveResult free_run = solver.solve(g);
  ASSERT_EQ(free_run.status, SolveStatus::Converged) << free_run.message;
  ASSERT_GT(free_run.stats.lq_solves, 3);

  SolveControl loose;
  loose.lower_to(free_run.stats.lq_solves);  // reached only once the solve has converged
  SolveResult r = solver.make_result();
  solver.solve(g, r, {}, &loose);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  EXPECT_EQ(r.stats.lq_solves, free_run.stats.lq_solves);
  for (size_t t = 0; t < r.xs.size(); ++t) EXPECT_EQ(r.xs[t], free_run.xs[t]) << t;
  for (size_t c = 0; c < r.multipliers.size(); ++c)
    EXPECT_EQ(r.multipliers[c], free_run.multipliers[c]) << c;

  SolveControl tight;
  tight.lower_to(3);
  tight.lower_to(5);  // never raised
  EXPECT_EQ(tight.max_lq_solves.load(), 3);
  solver.solve(g, r, {}, &tight);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations);
  EXPECT_EQ(r.stats.lq_solves, 3);
  EXPECT_NE(r.message.find("caller"), std::string::npos) << r.message;

  SolveControl zero;
  zero.lower_to(0);
  solver.solve(g, r, {}, &zero);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations);
  EXPECT_EQ(r.stats.lq_solves, 0);
  // The next solve without a control is not stopped.
  solver.solve(g, r, {});
  EXPECT_EQ(r.status, SolveStatus::Converged);
}

TEST(Solver, TimeBudgetIsOffByDefaultAndHonouredWhenSet) {
  GameProblem g = testing::example_a(0.01);
  SolverOptions o;
  EXPECT_LE(o.time_budget_seconds, 0.0);
  o.time_budget_seconds = 1e-9;
  GameSolver solver(g, o);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, SolveStatus::TimeBudgetExceeded);
}

TEST(Solver, WarmStartFromOwnResultConvergesImmediately) {
  GameProblem g = testing::example_a(0.01);
  GameSolver solver(g);
  const SolveResult cold = solver.solve(g);
  ASSERT_EQ(cold.status, SolveStatus::Converged);
  const SolveResult warm = solver.solve(g, WarmStart{&cold, 0});
  ASSERT_EQ(warm.status, SolveStatus::Converged);
  EXPECT_EQ(warm.stats.outer_iterations, 1);
  EXPECT_LE(warm.stats.lq_solves, 2);
  for (size_t t = 0; t < cold.xs.size(); ++t) EXPECT_LT((cold.xs[t] - warm.xs[t]).norm(), 1e-6);
  // Receding horizon: shift by one stage from the next state.
  GameProblem g1 = g;
  g1.x0 = cold.xs[1];
  g1.guess.kind = InitialGuess::Kind::None;
  const SolveResult shifted = solver.solve(g1, WarmStart{&cold, 1});
  EXPECT_EQ(shifted.status, SolveStatus::Converged) << shifted.message;
  EXPECT_LT(shifted.stats.lq_solves, cold.stats.lq_solves);
}

// At a converged nonlinear game, the LQ game of the final linearisation has the zero step as
// its feedback Nash equilibrium: every player's best response (others' policies fixed) is the
// zero step too, with the same multipliers.
TEST(Solver, ConvergedNonlinearGamePassesBestResponseCheck) {
  for (double p : {0.01, 0.99}) {
    GameProblem g = testing::example_a(p);
    GameSolver solver(g);
    const SolveResult r = solver.solve(g);
    ASSERT_EQ(r.status, SolveStatus::Converged) << p;
    const LqGame& lq = solver.last_lq_game();
    const LqSolution& sol = solver.last_lq_solution();
    for (Index i = 0; i < 4; ++i) {
      testing::BestResponse br;
      ASSERT_TRUE(testing::best_response(lq, sol, i, br));
      double dev = 0;
      for (const auto& x : br.x) dev = std::max(dev, x.cwiseAbs().maxCoeff());
      for (const auto& u : br.ui) dev = std::max(dev, u.cwiseAbs().maxCoeff());
      EXPECT_LT(dev, 1e-6) << "p " << p << " player " << i;
      EXPECT_LT((br.mu - sol.mu[static_cast<size_t>(i)]).cwiseAbs().maxCoeff(),
                1e-6 * (1 + br.mu.cwiseAbs().maxCoeff()));
    }
  }
}

// SolverOptions::constraint_curvature = false (the closed loop's model): Example A at p = 0.01
// still converges honestly with every collision constraint holding and passes the best-response
// check of its own LQ game; at one and the same point the two models' LQ costs differ exactly by
// -mu times the curvature of the active collision constraints (second differences of their
// values, the oracle).
TEST(Solver, WithoutConstraintCurvatureTheLqCostsDifferByTheWeightedCurvature) {
  GameProblem g = testing::example_a(0.01);
  SolverOptions off;
  off.constraint_curvature = false;
  GameSolver solver(g, off);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  expect_honest_status(g, r, off);
  for (size_t c = 0; c < 3; ++c)
    for (Index t = 0; t <= g.horizon; ++t)
      EXPECT_GE(g.constraints[c].function->value(r.xs[static_cast<size_t>(t)], Vector::Zero(8)),
                -1e-6);
  for (Index i = 0; i < 4; ++i) {
    testing::BestResponse br;
    ASSERT_TRUE(testing::best_response(solver.last_lq_game(), solver.last_lq_solution(), i, br));
    double dev = 0;
    for (const auto& x : br.x) dev = std::max(dev, x.cwiseAbs().maxCoeff());
    EXPECT_LT(dev, 1e-6) << "player " << i;
  }
  // One outer iteration from r: the LQ game is the model at r's point and multipliers.
  SolverOptions on1, off1 = off;
  on1.max_outer_iterations = off1.max_outer_iterations = 1;
  GameSolver a(g, on1), b(g, off1);
  a.solve(g, WarmStart{&r, 0});
  b.solve(g, WarmStart{&r, 0});
  const Index nx = 16;
  const double h = 1e-4;
  Index compared = 0;
  for (Index t = 1; t <= g.horizon; ++t) {
    const auto ts = static_cast<size_t>(t);
    for (Index o = 0; o < 4; ++o) {
      Matrix expected = Matrix::Zero(nx, nx);
      for (size_t c = 0; c < g.constraints.size(); ++c) {
        const Constraint& con = g.constraints[c];
        const double mu = r.multipliers[c](t);
        if (con.owner != o || mu == 0.0 || con.function->is_linear()) continue;
        auto val = [&](const Vector& x) { return con.function->value(x, Vector::Zero(8)); };
        for (Index k = 0; k < nx; ++k)
          for (Index l = 0; l < nx; ++l) {
            Vector pp = r.xs[ts], pm = pp, mp = pp, mm = pp;
            pp(k) += h, pp(l) += h;
            pm(k) += h, pm(l) -= h;
            mp(k) -= h, mp(l) += h;
            mm(k) -= h, mm(l) -= h;
            expected(k, l) -= mu * (val(pp) - val(pm) - val(mp) + val(mm)) / (4 * h * h);
          }
        ++compared;
      }
      const auto os = static_cast<size_t>(o);
      const LqGame &la = a.last_lq_game(), &lb = b.last_lq_game();
      const Matrix diff =
          t < g.horizon
              ? Matrix(la.H[os][ts].topLeftCorner(nx, nx) - lb.H[os][ts].topLeftCorner(nx, nx))
              : Matrix(la.HT[os] - lb.HT[os]);
      EXPECT_LT((diff - expected).cwiseAbs().maxCoeff(),
                1e-4 * (1 + expected.cwiseAbs().maxCoeff()))
          << "player " << o << " t " << t;
    }
  }
  EXPECT_GT(compared, 0) << "no active collision constraint: the comparison is empty";
}

// The solver's workspace depends on the shape only through how many constraints each player
// owns: a problem whose constraints change owners with the same counts (here Example A's first
// constraint swapped with one of another owner, which keeps every player's count) is solved by
// a solver built for the original exactly as by a fresh one.
TEST(Solver, ConstraintsThatChangeOwnersWithTheSameCountsReuseTheSolver) {
  const GameProblem g1 = testing::example_a(0.5);
  GameProblem g2 = g1;
  size_t j = 1;
  while (j < g2.constraints.size() && g2.constraints[j].owner == g2.constraints[0].owner) ++j;
  ASSERT_LT(j, g2.constraints.size());
  std::swap(g2.constraints[0], g2.constraints[j]);
  GameSolver reused(g1), fresh(g2);
  (void)reused.solve(g1);  // leave state from the other problem behind
  const SolveResult a = reused.solve(g2), b = fresh.solve(g2);
  EXPECT_EQ(a.status, SolveStatus::Converged) << a.message;
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.stats.lq_solves, b.stats.lq_solves);
  for (size_t t = 0; t < a.xs.size(); ++t) EXPECT_EQ(a.xs[t], b.xs[t]);
  for (size_t c = 0; c < a.multipliers.size(); ++c) EXPECT_EQ(a.multipliers[c], b.multipliers[c]);
}

TEST(Solver, ConcurrentSolvesMatchSequentialOnes) {
  GameProblem g1 = testing::example_a(0.01), g2 = testing::example_a(0.99);
  GameSolver s1(g1), s2(g2);
  const SolveResult a1 = s1.solve(g1), a2 = s2.solve(g2);
  SolveResult b1, b2;
  std::thread t1([&] {
    GameSolver s(g1);
    b1 = s.solve(g1);
  });
  std::thread t2([&] {
    GameSolver s(g2);
    b2 = s.solve(g2);
  });
  t1.join();
  t2.join();
  EXPECT_EQ(a1.status, b1.status);
  EXPECT_EQ(a2.status, b2.status);
  EXPECT_EQ(a1.stats.lq_solves, b1.stats.lq_solves);
  EXPECT_EQ(a2.stats.lq_solves, b2.stats.lq_solves);
  for (size_t t = 0; t < a1.xs.size(); ++t) {
    EXPECT_EQ(a1.xs[t], b1.xs[t]);
    EXPECT_EQ(a2.xs[t], b2.xs[t]);
  }
  for (size_t c = 0; c < a1.multipliers.size(); ++c)
    EXPECT_EQ(a1.multipliers[c], b1.multipliers[c]);
}

TEST(Solver, BadInputIsAClearError) {
  const GameProblem good = testing::example_a(0.5);
  auto expect_invalid = [](const GameProblem& g, const char* what) {
    try {
      GameSolver s(g);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const InvalidProblem& e) {
      EXPECT_FALSE(std::string(e.what()).empty());
    }
  };
  {
    GameProblem g = good;
    g.x0 = Vector::Zero(15);
    expect_invalid(g, "x0 size");
  }
  {
    GameProblem g = good;
    g.x0(3) = std::nan("");
    expect_invalid(g, "NaN x0");
  }
  {
    GameProblem g = good;
    g.x0(0) = INFINITY;
    expect_invalid(g, "inf x0");
  }
  {
    GameProblem g = good;
    g.players[0].cost.running[0].weight = std::nan("");
    expect_invalid(g, "NaN weight");
  }
  {
    GameProblem g = good;
    g.players[1].cost.running[1].weight = INFINITY;
    expect_invalid(g, "inf weight");
  }
  {
    GameProblem g = good;
    g.constraints[0].owner = -1;
    expect_invalid(g, "constraint without player");
  }
  {
    GameProblem g = good;
    g.horizon = -3;
    expect_invalid(g, "negative horizon");
  }
  {
    GameProblem g = good;
    g.horizon = 0;
    expect_invalid(g, "zero horizon");
  }
  {
    GameProblem g = good;
    Constraint c;
    c.function = make_control_upper_bound(0, 1.0);  // player 0's control...
    c.owner = 1;                                    // ...owned by player 1
    c.last_knot = 3;
    g.constraints.push_back(c);
    expect_invalid(g, "constraint on another player's control");
  }
  {
    GameProblem g = good;
    g.players[2].agent = 0;
    expect_invalid(g, "two players on one agent");
  }
  {
    GameProblem g = good;
    g.players[0].cost.add_terminal(1.0, make_control_cost(0, Matrix::Identity(2, 2)));
    expect_invalid(g, "terminal cost on control");
  }
  {
    GameProblem g = good;
    g.players[0].cost.add_running(1.0, make_speed_tracking(99, 1.0));
    expect_invalid(g, "state index out of range");
  }
  EXPECT_THROW(QuadraticControlCost(0, Matrix::Identity(2, 3)), InvalidProblem);
  EXPECT_THROW(CollisionAvoidance(0, 1, 2, 3, std::nan("")), InvalidProblem);
  // A solver built for one shape refuses another.
  GameSolver s(good);
  GameProblem other = good;
  other.constraints.pop_back();
  EXPECT_THROW(s.solve(other), InvalidProblem);
  SolverOptions bad;
  bad.tol_step = -1;
  EXPECT_THROW(GameSolver(good, bad), InvalidProblem);
  SolverOptions shrinking;
  shrinking.max_step_growth = 0.5;  // a cap that shrinks after good steps
  EXPECT_THROW(GameSolver(good, shrinking), InvalidProblem);
  SolverOptions negative_stall;
  negative_stall.max_stalled_iterations = -1;
  EXPECT_THROW(GameSolver(good, negative_stall), InvalidProblem);
}

}  // namespace
}  // namespace mhgame::planner

namespace mhgame::planner {
namespace {

// Two unicycles (nonlinear dynamics: the Lagrangian Hessians carry the costate-weighted
// dynamics curvature) on crossing paths; player 1 owns the collision constraint.
GameProblem unicycle_game() {
  GameProblem g;
  auto uni = std::make_shared<Unicycle>();
  g.dynamics = JointDynamics({uni, uni});
  g.horizon = 30;
  g.dt = 0.2;
  g.x0 = Vector::Zero(8);
  g.x0 << 0.0, 0.0, 0.0, 1.0,              // player 0: along +x at speed 1
      3.0, -2.5, 1.5707963267948966, 1.0;  // player 1: along +y, crossing
  for (Index i = 0; i < 2; ++i) {
    Player pl;
    pl.agent = i;
    pl.cost.add_running(1.0, make_control_cost(2 * i, Matrix::Identity(2, 2)));
    pl.cost.add_running(2.0, make_speed_tracking(4 * i + 3, 1.2));
    g.players.push_back(pl);
  }
  g.players[0].cost.add_running(1.0, make_lane_tracking(1, 0.0));  // keep y = 0
  g.players[1].cost.add_running(1.0, make_lane_tracking(4, 3.0));  // keep x = 3
  Constraint c;
  c.function = std::make_shared<CollisionAvoidance>(4, 5, 0, 1, 1.0);
  c.owner = 1;
  g.constraints.push_back(c);
  return g;
}

TEST(Solver, NonlinearUnicycleGameConvergesToFeedbackNash) {
  GameProblem g = unicycle_game();
  GameSolver solver(g);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  expect_honest_status(g, r, solver.options());
  EXPECT_GE(r.stats.active_constraints, 1);
  for (Index t = 0; t <= g.horizon; ++t)
    EXPECT_GE(g.constraints[0].function->value(r.xs[static_cast<size_t>(t)], Vector::Zero(4)),
              -1e-6);
  // Dynamics hold along the returned trajectory.
  for (Index t = 0; t < g.horizon; ++t) {
    Vector xn(8);
    g.dynamics.step(r.xs[static_cast<size_t>(t)], r.us[static_cast<size_t>(t)], g.dt, xn);
    EXPECT_LT((xn - r.xs[static_cast<size_t>(t + 1)]).norm(), 1e-12);
  }
  const LqGame& lq = solver.last_lq_game();
  const LqSolution& sol = solver.last_lq_solution();
  for (Index i = 0; i < 2; ++i) {
    testing::BestResponse br;
    ASSERT_TRUE(testing::best_response(lq, sol, i, br));
    double dev = 0;
    for (const auto& x : br.x) dev = std::max(dev, x.cwiseAbs().maxCoeff());
    EXPECT_LT(dev, 1e-6) << "player " << i;
  }
}

}  // namespace
}  // namespace mhgame::planner

namespace mhgame::planner {
namespace {

TEST(Solver, ExampleBExtremeProbabilitiesConverge) {
  for (double p : {0.01, 0.99}) {
    GameProblem g = testing::example_b(p);
    GameSolver solver(g);
    const SolveResult r = solver.solve(g);
    EXPECT_EQ(r.status, SolveStatus::Converged) << "p " << p << ": " << r.message;
    expect_honest_status(g, r, solver.options());
    EXPECT_NEAR(r.xs.back()(0), -2.0, 1e-6);  // the ego ends in the left lane
    for (size_t c = 0; c < 3; ++c)
      for (Index t = 0; t <= g.horizon; ++t)
        EXPECT_GE(g.constraints[c].function->value(r.xs[static_cast<size_t>(t)], Vector::Zero(8)),
                  -1e-6);
    std::printf("Example B p=%.2f: %s outer %ld lq %ld active %ld time %.1f ms\n", p,
                to_string(r.status), static_cast<long>(r.stats.outer_iterations),
                static_cast<long>(r.stats.lq_solves), static_cast<long>(r.stats.active_constraints),
                1e3 * r.stats.time_total);
  }
}

}  // namespace
}  // namespace mhgame::planner
