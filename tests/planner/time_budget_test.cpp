// The wall-clock budget (SolverOptions::time_budget_seconds) holds in every phase that runs LQ
// solves: a solve stops at the first check after the budget ran out, and reports how far past
// it it went. Deterministic: a trace that sleeps on the first LQ solve makes the budget run out
// at a known point (during the primal-dual working-set updates), so the test counts LQ solves,
// never times.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "planner/solver.hpp"
#include "planner/solver_trace.hpp"
#include "scenarios.hpp"

namespace mhgame::planner {
namespace {

// Sleeps once, on the first LQ solve, for longer than the budget; counts the solves by phase.
class SlowFirstSolve : public SolverTrace {
 public:
  explicit SlowFirstSolve(double sleep_s) : sleep_s_(sleep_s) {}
  void on_lq_solve(const LqSolveTraceEvent& e) override {
    if (solves_++ == 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s_));
    if (e.primal_dual && e.outer_iteration == 0) ++primal_dual_;
  }
  int solves() const { return solves_; }
  // Primal-dual updates of the first outer iteration.
  int primal_dual() const { return primal_dual_; }

 private:
  double sleep_s_;
  int solves_ = 0, primal_dual_ = 0;
};

TEST(TimeBudget, HoldsInThePrimalDualUpdates) {
  const GameProblem g = testing::example_a(0.5);
  // Without a budget the first outer iteration's active set makes several primal-dual updates
  // in a row (else a stop after one solve would not show that the phase checks the budget).
  {
    SlowFirstSolve count(0.0);
    GameSolver solver(g);
    solver.set_trace(&count);
    const SolveResult r = solver.solve(g);
    ASSERT_GE(count.primal_dual(), 2) << "Example A needs no second primal-dual update";
    EXPECT_EQ(r.stats.time_over_budget, 0.0);
  }
  SolverOptions o;
  o.time_budget_seconds = 0.02;
  SlowFirstSolve slow(0.05);
  GameSolver solver(g, o);
  solver.set_trace(&slow);
  const SolveResult r = solver.solve(g);
  EXPECT_EQ(r.status, SolveStatus::TimeBudgetExceeded) << r.message;
  // The first solve overran the budget; the next primal-dual update checks it and stops.
  EXPECT_EQ(slow.solves(), 1);
  EXPECT_EQ(r.stats.lq_solves, 1);
  EXPECT_NE(r.message.find("time budget exceeded"), std::string::npos) << r.message;
  EXPECT_GE(r.stats.time_over_budget, 0.05 - 0.02 - 1e-3);
  EXPECT_LE(r.stats.time_over_budget, r.stats.time_total);
}

}  // namespace
}  // namespace mhgame::planner
