// Benchmarks of the planner: one equality-constrained LQ feedback game solve with 4 players,
// joint state 16, joint control 8, 50 stages and several active collision constraints (the
// linearisation of the paper's Example A at its converged solution, with its working set), and
// full SQP solves of Example A.
#include <benchmark/benchmark.h>

#include <memory>

#include "planner/paper_examples.hpp"
#include "planner/solver.hpp"

namespace mhgame::planner {
namespace {

// Example A of the paper (planner/paper_examples.hpp), T = 50, dt = 0.5, explicit Euler.
GameProblem example_a(double p) {
  return paper_example_a(p);
}

void BM_LqGameSolve(benchmark::State& state) {
  const double p = 0.99;
  GameProblem g = example_a(p);
  GameSolver solver(g);
  SolveResult res = solver.solve(g);
  // Re-solve warm from the converged result: the last LQ game is the linearisation at the
  // solution with the final working set.
  res = solver.solve(g, WarmStart{&res, 0});
  // Widen the working set: the linearised collision rows of the red lane-change replica
  // (player 2, vs the ego) and the green car (player 3, vs the ego) at several knots become
  // active equality rows, as in a working set with several active collision constraints.
  LqGameDims dims = solver.last_lq_game().dims;
  for (Index i = 2; i <= 3; ++i) dims.row_cap[static_cast<size_t>(i)] += 1;
  LqGame lq(dims);
  {
    const LqGame& src = solver.last_lq_game();
    lq.A = src.A;
    lq.B = src.B;
    lq.c = src.c;
    lq.H = src.H;
    lq.q = src.q;
    lq.HT = src.HT;
    lq.qT = src.qT;
    lq.x0 = src.x0;
    for (size_t i = 0; i < src.rows.size(); ++i)
      for (size_t t = 0; t < src.rows[i].size(); ++t) {
        lq.nrows[i][t] = src.nrows[i][t];
        lq.rows[i][t].topRows(src.nrows[i][t]) = src.rows[i][t].topRows(src.nrows[i][t]);
      }
  }
  const Index nx = 16, nu = 8;
  Index collision_rows = 0;
  for (Index owner : {2, 3}) {
    CollisionAvoidance coll(4 * owner, 4 * owner + 1, 0, 1, 3.354102);
    for (Index t : {10, 14, 18, 22, 26, 30}) {
      const auto s = static_cast<size_t>(owner);
      const auto ts = static_cast<size_t>(t);
      Vector gx(nx), gu(nu);
      coll.gradient(res.xs[ts], res.us[ts], gx, gu);
      Index& r = lq.nrows[s][ts];
      lq.rows[s][ts].row(r).setZero();
      lq.rows[s][ts].row(r).head(nx) = gx.transpose();
      // Active at the current point + 0.1 (so the solve moves the trajectory).
      lq.rows[s][ts](r, nx + nu) = coll.value(res.xs[ts], res.us[ts]) - 0.1;
      ++r;
      ++collision_rows;
    }
  }
  LqGameSolver lqs(lq.dims);
  LqSolution sol(lq.dims);
  Index active = 0;
  for (const auto& pl : lq.nrows)
    for (Index n : pl) active += n;
  // Arg 1: block products on the agents' block-diagonal dynamics (the default); 0: dense;
  // 2: an active-set step, resolve() after the collision row at knot 26 is dropped or taken
  // back (the backward pass restarts at knot 26 of 50).
  LqSolverOptions lqo;
  lqo.exploit_block_structure = state.range(0) != 0;
  const bool resolve = state.range(0) == 2;
  lqs.solve(lq, StageEquilibrium::Nash, lqo, sol);
  Index stages = 0;
  double backward = 0.0, rollout = 0.0, multipliers = 0.0;  // phase seconds, summed
  const Index n_with = lq.nrows[3][26];                     // the collision row is the last one
  for (auto _ : state) {
    if (resolve) {
      Index& n = lq.nrows[3][26];
      n = n == n_with ? n_with - 1 : n_with;  // the row stays in the buffer
      lqs.resolve(lq, StageEquilibrium::Nash, lqo, sol);
    } else {
      lqs.solve(lq, StageEquilibrium::Nash, lqo, sol);
    }
    stages = lqs.last_stages_computed();
    backward += lqs.last_phase_times().backward;
    rollout += lqs.last_phase_times().rollout;
    multipliers += lqs.last_phase_times().multipliers;
    benchmark::DoNotOptimize(sol.x.back().data());
  }
  // Mean time per solve of each phase (us): backward pass, rollout, multiplier recovery.
  const double iters = static_cast<double>(state.iterations());
  state.counters["backward_us"] = 1e6 * backward / iters;
  state.counters["rollout_us"] = 1e6 * rollout / iters;
  state.counters["multipliers_us"] = 1e6 * multipliers / iters;
  state.counters["stages_computed"] = static_cast<double>(stages);
  state.counters["active_rows"] = static_cast<double>(active);
  state.counters["collision_rows"] = static_cast<double>(collision_rows);
  state.counters["lq_residual"] = sol.stationarity_residual;
  state.counters["status_ok"] = sol.status == LqStatus::Ok ? 1 : 0;
}
BENCHMARK(BM_LqGameSolve)->Arg(1)->Arg(0)->Arg(2)->Unit(benchmark::kMicrosecond);

void BM_SolveExampleA(benchmark::State& state) {
  const double p = static_cast<double>(state.range(0)) / 100.0;
  GameProblem g = example_a(p);
  GameSolver solver(g);
  SolveResult res = solver.make_result();
  for (auto _ : state) {
    solver.solve(g, res);
    benchmark::DoNotOptimize(res.xs.back().data());
  }
  state.counters["lq_solves"] = static_cast<double>(res.stats.lq_solves);
  state.counters["outer"] = static_cast<double>(res.stats.outer_iterations);
  state.counters["converged"] = res.status == SolveStatus::Converged ? 1 : 0;
}
BENCHMARK(BM_SolveExampleA)->Arg(1)->Arg(99)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mhgame::planner
