// Tests of the plan verdict (SolveResult::verdict) and of the best iterate that a solve ending
// without convergence returns. The oracles: the constraints evaluated here on the returned
// xs/us, the per-iteration measures a SolverTrace reports, and problems whose violation is
// known by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "planner/solver.hpp"
#include "planner/solver_trace.hpp"
#include "scenarios.hpp"

namespace mhgame::planner {
namespace {

// The largest violation of every constraint at every knot of (xs, us), evaluated here from the
// constraint functions: |c| for equalities, max(0, -c) for inequalities.
struct Violation {
  double max = 0.0;
  Index constraint = -1, knot = -1;
};
Violation evaluate(const GameProblem& g, const std::vector<Vector>& xs,
                   const std::vector<Vector>& us) {
  Violation v;
  const Vector u0 = Vector::Zero(g.dynamics.control_dim());
  for (size_t c = 0; c < g.constraints.size(); ++c) {
    const Constraint& con = g.constraints[c];
    const Index last = con.last_knot < 0 ? g.horizon : con.last_knot;
    for (Index t = con.first_knot; t <= last; ++t) {
      const auto ts = static_cast<size_t>(t);
      double val = con.function->value(xs[ts], t < g.horizon ? us[ts] : u0);
      if (!con.knot_offset.empty()) val += con.knot_offset[ts];
      const double e = con.kind == ConstraintKind::Equality ? std::fabs(val) : -val;
      if (e > v.max) {
        v.max = e;
        v.constraint = static_cast<Index>(c);
        v.knot = t;
      }
    }
  }
  return v;
}

// The verdict says what evaluate() finds, and equilibrium exactly when the status is Converged.
void expect_verdict_matches(const GameProblem& g, const SolveResult& r, const SolverOptions& o) {
  const Violation v = evaluate(g, r.xs, r.us);
  EXPECT_DOUBLE_EQ(r.verdict.max_violation, v.max);
  EXPECT_EQ(r.verdict.worst_constraint, v.constraint);
  EXPECT_EQ(r.verdict.worst_knot, v.knot);
  EXPECT_EQ(r.verdict.primal_feasible, v.max <= o.tol_feasibility);
  EXPECT_EQ(r.verdict.equilibrium, r.status == SolveStatus::Converged);
}

// Records each outer iteration's measures as the trace reports them (the KKT residual with the
// cycling dual violation of an active set that found no dual-feasible working set, as the
// stopping tests count it).
class IterateTrace : public SolverTrace {
 public:
  struct Iterate {
    double feasibility, kkt, stationarity;
  };
  std::vector<Iterate> iterates;
  void on_outer_iteration(const OuterIterationTraceEvent& e) override {
    double kkt = e.stats.kkt_residual;
    if (e.active_set == SolveStatus::DualInfeasible) kkt = std::max(kkt, e.cycling_dual_violation);
    iterates.push_back({e.stats.feasibility, kkt, e.stats.stationarity});
  }
};

// The best of the traced iterates from `first` on in the documented order (docs/solver.md):
// least violation, every violation within tol counting as none, then least KKT residual; the
// first on ties. Only rollouts from x0 count: Example A's first iterate is its initial guess, a
// rollout from another state, so there first = 1.
Index best_of(const std::vector<IterateTrace::Iterate>& its, double tol, size_t first) {
  Index best = -1;
  auto key = [tol](double v) { return v <= tol ? 0.0 : v; };
  for (size_t i = first; i < its.size(); ++i) {
    if (best < 0) {
      best = static_cast<Index>(i);
      continue;
    }
    const auto& a = its[i];
    const auto& b = its[static_cast<size_t>(best)];
    if (key(a.feasibility) < key(b.feasibility) ||
        (key(a.feasibility) == key(b.feasibility) && a.kkt < b.kkt))
      best = static_cast<Index>(i);
  }
  return best;
}

// A converged solve's verdict: feasible and an equilibrium, by the constraints themselves.
TEST(Verdict, AConvergedSolveIsAFeasibleEquilibrium) {
  for (double p : {0.01, 0.5, 0.99}) {
    const GameProblem g = testing::example_a(p);
    GameSolver solver(g);
    const SolveResult r = solver.solve(g);
    ASSERT_EQ(r.status, SolveStatus::Converged) << "p " << p << ": " << r.message;
    expect_verdict_matches(g, r, solver.options());
    EXPECT_TRUE(r.verdict.primal_feasible);
    EXPECT_TRUE(r.verdict.equilibrium);
    EXPECT_LE(r.verdict.max_violation, solver.options().tol_feasibility);
    EXPECT_EQ(r.message.find("best iterate"), std::string::npos) << r.message;
  }
}

// One double integrator at rest at p_long = 0 with a running control cost, and two
// constraints: u_long <= 1 over the horizon (satisfiable) and p_long >= 1 at knot 0, which the
// fixed initial state violates by exactly 1 whatever the solver does.
TEST(Verdict, AnInfeasibleStartReportsItsViolationAndWhere) {
  GameProblem g = testing::integrator_shape(6, 0.5);
  Player pl;
  pl.agent = 0;
  pl.cost.add_running(1.0, make_control_cost(0, Matrix::Identity(2, 2)));
  g.players.push_back(pl);
  Constraint accel;
  accel.function = make_control_upper_bound(1, 1.0);
  accel.owner = 0;
  accel.first_knot = 0;
  accel.last_knot = 5;
  Constraint start;
  start.function = make_state_lower_bound(1, 1.0);
  start.owner = 0;
  start.first_knot = start.last_knot = 0;
  g.constraints = {accel, start};
  GameSolver solver(g);
  const SolveResult r = solver.solve(g);
  EXPECT_NE(r.status, SolveStatus::Converged) << r.message;
  expect_verdict_matches(g, r, solver.options());
  EXPECT_FALSE(r.verdict.primal_feasible);
  EXPECT_FALSE(r.verdict.equilibrium);
  EXPECT_EQ(r.verdict.max_violation, 1.0);  // p_long(0) - 1 = -1
  EXPECT_EQ(r.verdict.worst_constraint, 1);
  EXPECT_EQ(r.verdict.worst_knot, 0);
  EXPECT_EQ(r.xs[0], g.x0);
  EXPECT_EQ(r.verdict.dynamics_violation, 0.0);
}

// A solve stopped before its first step returns its initial guess, which the verdict checks
// against x0 and the dynamics: a guess trajectory that starts 0.5 m off in p_long and has one
// state 0.25 m/s off in v_long, stopped before its first LQ solve by a caller's cap of 0.
TEST(Verdict, AGuessThatMissesX0OrTheDynamicsIsNotPrimalFeasible) {
  GameProblem g = testing::one_integrator(4, 0.5, 2.0, 1.0);
  g.x0(3) = 1.0;  // v_long 1
  Constraint accel;
  accel.function = make_control_upper_bound(1, 1.0);
  accel.owner = 0;
  accel.last_knot = 3;
  g.constraints = {accel};
  // The exact rollout of zero controls from x0: p_long(t) = 0.5 t, v_long = 1.
  g.guess.kind = InitialGuess::Kind::Trajectory;
  for (Index t = 0; t <= g.horizon; ++t) {
    Vector x = g.x0;
    x(1) = 0.5 * static_cast<double>(t);
    g.guess.xs.push_back(x);
  }
  g.guess.us.assign(4, Vector::Zero(2));
  SolveControl none;
  none.lower_to(0);
  GameSolver solver(g);
  SolveResult r = solver.make_result();
  {
    solver.solve(g, r, {}, &none);
    EXPECT_EQ(r.status, SolveStatus::MaxIterations) << r.message;
    EXPECT_EQ(r.verdict.dynamics_violation, 0.0);  // the guess is the rollout from x0
    EXPECT_TRUE(r.verdict.primal_feasible);
    EXPECT_FALSE(r.verdict.equilibrium);
  }
  g.guess.xs[0](1) = 0.5;   // |x0 - xs[0]| = 0.5
  g.guess.xs[2](3) = 1.25;  // f(xs[1], 0) - xs[2] = -0.25 in v_long, and xs[3] misses by 0.125
  solver.solve(g, r, {}, &none);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations) << r.message;
  EXPECT_EQ(r.xs[0], g.guess.xs[0]);
  EXPECT_DOUBLE_EQ(r.verdict.dynamics_violation, 0.5);
  EXPECT_EQ(r.verdict.max_violation, 0.0);
  EXPECT_FALSE(r.verdict.primal_feasible);
}

// A verdict sees every player's constraints (Example A gives each one; the replica's collision
// rows and the terminal lane equalities of all four), equalities by their absolute value: a
// result capped at one outer iteration, against the violation evaluated here.
TEST(Verdict, ACappedSolveVerdictCoversEveryPlayersConstraints) {
  const GameProblem g = testing::example_a(0.5);
  SolverOptions o;
  o.max_outer_iterations = 1;
  GameSolver solver(g, o);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations) << r.message;
  expect_verdict_matches(g, r, o);
  EXPECT_FALSE(r.verdict.equilibrium);
  std::vector<char> owners(static_cast<size_t>(g.num_players()), 0);
  for (const auto& c : g.constraints) owners[static_cast<size_t>(c.owner)] = 1;
  EXPECT_EQ(std::count(owners.begin(), owners.end(), 1), g.num_players())
      << "Example A gives every player a constraint";
}

// A solve capped at n outer iterations (n = 1 .. the converged count) returns the best of the
// iterates it measured: its constraints, evaluated here, and its measures are those the trace
// reported for the best iteration, unless the point the solve stopped at violates the
// constraints strictly less (it was not measured; then it is returned, as before). It is never
// called an equilibrium. A warm start from the capped result starts from exactly its point.
TEST(Verdict, ACappedSolveReturnsTheBestIterateItSaw) {
  Index restored = 0, feasible_not_equilibrium = 0, restored_feasible = 0;
  for (double p : {0.01, 0.5}) {
    const GameProblem g = testing::example_a(p);
    GameSolver full(g);
    const SolveResult conv = full.solve(g);
    ASSERT_EQ(conv.status, SolveStatus::Converged) << conv.message;
    const Index n_conv = conv.stats.outer_iterations;
    for (Index n = 1; n < n_conv; ++n) {
      SolverOptions o;
      o.max_outer_iterations = n;
      GameSolver solver(g, o);
      IterateTrace trace;
      solver.set_trace(&trace);
      const SolveResult r = solver.solve(g);
      SCOPED_TRACE("p " + std::to_string(p) + " cap " + std::to_string(n) + ": " + r.message);
      ASSERT_NE(r.status, SolveStatus::Converged);
      expect_verdict_matches(g, r, o);
      EXPECT_FALSE(r.verdict.equilibrium);
      const double tol = o.tol_feasibility;
      auto key = [tol](double v) { return v <= tol ? 0.0 : v; };
      const Violation v = evaluate(g, r.xs, r.us);
      const Index b = best_of(trace.iterates, tol, 1);
      if (b < 0) {  // one outer iteration: its point was the initial guess
        EXPECT_EQ(r.message.find("best iterate"), std::string::npos);
        continue;
      }
      const auto& best = trace.iterates[static_cast<size_t>(b)];
      if (r.message.find("best iterate") != std::string::npos) {
        ++restored;
        EXPECT_NE(r.message.find("outer iteration " + std::to_string(b) + " "), std::string::npos);
        EXPECT_EQ(v.max, best.feasibility);
        EXPECT_EQ(r.stats.feasibility, best.feasibility);
        EXPECT_EQ(r.stats.stationarity, best.stationarity);
        EXPECT_EQ(r.stats.kkt_residual, best.kkt);
      } else {
        // The point after the last step, strictly less violated than every measured iterate.
        EXPECT_LT(key(v.max), key(best.feasibility));
      }
      EXPECT_LE(key(v.max), key(best.feasibility));
      if (r.verdict.primal_feasible) ++feasible_not_equilibrium;
      if (r.verdict.primal_feasible && r.message.find("best iterate") != std::string::npos)
        ++restored_feasible;

      // The warm start (what the closed loop reads) is consistent with the returned iterate.
      SolverOptions one;
      one.max_outer_iterations = 1;
      GameSolver again(g, one);
      IterateTrace t2;
      again.set_trace(&t2);
      WarmStart warm;
      warm.previous = &r;
      const SolveResult r2 = again.solve(g, warm);
      ASSERT_EQ(t2.iterates.size(), 1u);
      EXPECT_EQ(t2.iterates[0].feasibility, v.max);
    }
  }
  std::printf(
      "capped Example A solves: %ld returned an earlier best iterate (%ld of them "
      "feasible), %ld feasible\n",
      static_cast<long>(restored), static_cast<long>(restored_feasible),
      static_cast<long>(feasible_not_equilibrium));
  EXPECT_GT(restored, 0);
  EXPECT_GT(restored_feasible, 0);
  EXPECT_GT(feasible_not_equilibrium, 0);
}

// The same under a cap on LQ solves: the solve stops inside an active set (no measures at that
// point), and returns the best measured iterate when there is one.
TEST(Verdict, AnLqCappedSolveReturnsTheBestMeasuredIterate) {
  const GameProblem g = testing::example_a(0.5);
  GameSolver full(g);
  const SolveResult conv = full.solve(g);
  ASSERT_EQ(conv.status, SolveStatus::Converged) << conv.message;
  Index restored = 0;
  for (Index n = 1; n < conv.stats.lq_solves; ++n) {
    SolverOptions o;
    o.max_lq_solves = n;
    GameSolver solver(g, o);
    IterateTrace trace;
    solver.set_trace(&trace);
    const SolveResult r = solver.solve(g);
    SCOPED_TRACE("cap " + std::to_string(n) + ": " + r.message);
    ASSERT_EQ(r.status, SolveStatus::MaxIterations);
    expect_verdict_matches(g, r, o);
    const double tol = o.tol_feasibility;
    auto key = [tol](double v) { return v <= tol ? 0.0 : v; };
    const Violation v = evaluate(g, r.xs, r.us);
    const Index b = best_of(trace.iterates, tol, 1);
    if (b < 0) {
      EXPECT_EQ(r.message.find("best iterate"), std::string::npos);
      continue;
    }
    const auto& best = trace.iterates[static_cast<size_t>(b)];
    EXPECT_LE(key(v.max), key(best.feasibility));
    if (r.message.find("best iterate") != std::string::npos) {
      ++restored;
      EXPECT_EQ(v.max, best.feasibility);
      EXPECT_EQ(r.stats.stationarity, best.stationarity);
      EXPECT_EQ(r.stats.lq_solves, n);  // the counts stay the whole solve's
    }
  }
  EXPECT_GT(restored, 0);
}

// For a solve that stops without converging: the returned point is the best traced iterate
// from iteration 1 on (the first is the scenes' initial guess, not a rollout from x0) when the
// message says so, and otherwise no traced iterate is strictly better. Returns whether an
// earlier iterate was returned.
bool expect_best_of_trace(const GameProblem& g, const SolverOptions& o, SolveStatus expected) {
  GameSolver solver(g, o);
  IterateTrace trace;
  solver.set_trace(&trace);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, expected) << to_string(r.status) << ": " << r.message;
  expect_verdict_matches(g, r, o);
  EXPECT_FALSE(r.verdict.equilibrium);
  const double tol = o.tol_feasibility;
  auto key = [tol](double v) { return v <= tol ? 0.0 : v; };
  const Violation v = evaluate(g, r.xs, r.us);
  const Index b = best_of(trace.iterates, tol, 1);
  const bool restored = r.message.find("best iterate") != std::string::npos;
  if (b < 0) {
    EXPECT_FALSE(restored) << r.message;
    return false;
  }
  const auto& best = trace.iterates[static_cast<size_t>(b)];
  if (restored) {
    EXPECT_NE(r.message.find("outer iteration " + std::to_string(b) + " "), std::string::npos)
        << r.message;
    EXPECT_EQ(v.max, best.feasibility);
    EXPECT_EQ(r.stats.stationarity, best.stationarity);
    EXPECT_EQ(r.stats.kkt_residual, best.kkt);
  } else {
    // The last point: the best itself (measured) or strictly less violated (not measured).
    EXPECT_LE(key(v.max), key(best.feasibility));
    if (key(v.max) == key(best.feasibility)) {
      EXPECT_EQ(b + 1, static_cast<Index>(trace.iterates.size()));
      EXPECT_EQ(r.stats.kkt_residual, best.kkt);
    }
  }
  return restored;
}

// Example B at p = 0.66 under constraint_preserving wanders among feasible iterates until the
// stall test stops it with DualInfeasible: the plan returned is the feasible iterate nearest to
// an equilibrium, not the last one.
TEST(Verdict, AStalledSolveReturnsItsBestFeasibleIterate) {
  const GameProblem g = testing::example_b(0.66);
  SolverOptions o;
  o.stage_equilibrium = StageEquilibrium::ConstraintPreserving;
  EXPECT_TRUE(expect_best_of_trace(g, o, SolveStatus::DualInfeasible));
  GameSolver solver(g, o);
  const SolveResult r = solver.solve(g);
  EXPECT_TRUE(r.verdict.primal_feasible);
  EXPECT_FALSE(r.verdict.equilibrium);
}

// A solve that ends Infeasible (phase 1 excluded max_phase1_exclusions rows: a speed that the
// acceleration bound cannot reach in time) returns the least violated iterate it measured.
TEST(Verdict, AnInfeasibleSolveReturnsItsLeastViolatedIterate) {
  const GameProblem g = testing::unreachable_speed();
  for (Index cap : {3, 13}) {
    SolverOptions o;
    o.max_phase1_exclusions = cap;
    expect_best_of_trace(g, o, SolveStatus::Infeasible);
    GameSolver solver(g, o);
    const SolveResult r = solver.solve(g);
    // Whatever point it returns, knot 1 misses the bound by at least 12 - 0.5.
    EXPECT_GE(r.verdict.max_violation, 11.5);
    EXPECT_FALSE(r.verdict.primal_feasible);
  }
}

// A converged solve returns its converged point: the same bit for bit with and without a
// trace, and a warm start from it converges in one outer iteration at that point.
TEST(Verdict, AConvergedSolveReturnsItsConvergedPoint) {
  const GameProblem g = testing::example_a(0.5);
  GameSolver solver(g);
  IterateTrace trace;
  solver.set_trace(&trace);
  const SolveResult r = solver.solve(g);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  ASSERT_FALSE(trace.iterates.empty());
  EXPECT_EQ(r.stats.feasibility, trace.iterates.back().feasibility);
  EXPECT_EQ(r.stats.stationarity, trace.iterates.back().stationarity);
  const Violation v = evaluate(g, r.xs, r.us);
  EXPECT_EQ(v.max, trace.iterates.back().feasibility);
}

}  // namespace
}  // namespace mhgame::planner
