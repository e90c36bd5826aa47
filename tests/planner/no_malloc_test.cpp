// Checks that GameSolver::solve(problem, result) does not touch the heap once the solver and
// the result are constructed, nor LqGameSolver's solve, resolve and recover. Counts calls to
// malloc/calloc/realloc (operator new and Eigen go through malloc) on the calling thread only, by
// interposing the C allocation functions.
#include <gtest/gtest.h>

#include <cstddef>
#include <random>
#include <vector>

#include "lq_test_util.hpp"
#include "planner/solver.hpp"
#include "scenarios.hpp"

namespace {
thread_local bool g_counting = false;
thread_local long g_allocs = 0;
}  // namespace

// AddressSanitizer owns malloc itself: interposing it too crashes the binary at start-up, so the
// sanitizer build skips these tests (the release build runs them).
#if defined(__SANITIZE_ADDRESS__)
#define MHGAME_SKIP_WITHOUT_INTERPOSER() \
  GTEST_SKIP() << "malloc interposer disabled under AddressSanitizer"
#else
#define MHGAME_SKIP_WITHOUT_INTERPOSER() (void)0

extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);

extern "C" void* malloc(size_t n) {
  if (g_counting) ++g_allocs;
  return __libc_malloc(n);
}
extern "C" void* calloc(size_t a, size_t b) {
  if (g_counting) ++g_allocs;
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, size_t n) {
  if (g_counting) ++g_allocs;
  return __libc_realloc(p, n);
}
#endif

namespace mhgame::planner {
namespace {

struct CountAllocations {
  CountAllocations() {
    g_allocs = 0;
    g_counting = true;
  }
  ~CountAllocations() { g_counting = false; }
  long count() const { return g_allocs; }
};

TEST(NoMalloc, CounterSeesAllocations) {
  MHGAME_SKIP_WITHOUT_INTERPOSER();
  long n = 0;
  {
    CountAllocations c;
    Matrix M(7, 9);  // must be counted, or the test below proves nothing
    M.setZero();
    n = c.count();
  }
  EXPECT_GE(n, 1);
}

TEST(NoMalloc, SolveLoopDoesNotAllocate) {
  MHGAME_SKIP_WITHOUT_INTERPOSER();
  for (double p : {0.01, 0.99}) {
    GameProblem g = testing::example_a(p);
    GameSolver solver(g);
    SolveResult result = solver.make_result();
    long n = -1;
    {
      CountAllocations c;
      solver.solve(g, result);
      n = c.count();
    }
    EXPECT_EQ(result.status, SolveStatus::Converged);
    EXPECT_EQ(n, 0) << "heap allocations in solve(), p = " << p;
    // Warm-started re-solve, too.
    SolveResult again = solver.make_result();
    {
      CountAllocations c;
      solver.solve(g, again, WarmStart{&result, 0});
      n = c.count();
    }
    EXPECT_EQ(n, 0) << "heap allocations in warm-started solve(), p = " << p;
  }
}

}  // namespace
}  // namespace mhgame::planner

namespace mhgame::planner {
namespace {

TEST(NoMalloc, ConstraintPreservingSolveDoesNotAllocate) {
  MHGAME_SKIP_WITHOUT_INTERPOSER();
  GameProblem g = testing::example_a(0.01);
  SolverOptions o;
  o.stage_equilibrium = StageEquilibrium::ConstraintPreserving;
  GameSolver solver(g, o);
  SolveResult result = solver.make_result();
  long n = -1;
  {
    CountAllocations c;
    solver.solve(g, result);
    n = c.count();
  }
  EXPECT_GT(result.stats.lq_solves, 1);
  EXPECT_EQ(n, 0);
}

// The LQ solver on its own, on every product path (dense, 4 x 2 blocks, double integrators):
// solve, resolve after a row change, deferred recovery of some players then the rest, with the
// resolve check on (its fingerprint allocates nothing either).
TEST(NoMalloc, LqSolveResolveAndRecoverDoNotAllocate) {
  MHGAME_SKIP_WITHOUT_INTERPOSER();
  testing::RandomGameSpec sp;
  sp.nx = 12;
  sp.m = {2, 2, 2};
  sp.horizon = 10;
  LqGameDims d = testing::make_dims(sp, {3, 3, 3});
  for (Index a = 0; a < 3; ++a) d.agents.push_back({4 * a, 4, 2 * a, 2});
  for (int path = 0; path < 3; ++path) {
    std::mt19937 rng(900 + static_cast<unsigned>(path));
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::fill_double_integrator_dynamics(rng, g, /*euler=*/false, /*perturb=*/true);
    testing::add_random_row(rng, g, 0, 3);
    testing::add_random_row(rng, g, 2, 7);
    testing::add_random_row(rng, g, 1, 5);
    --g.nrows[1][5];  // the row stays in the buffer; the count below adds it back
    LqSolverOptions opt;
    opt.exploit_block_structure = path != 0;
    opt.exploit_block_sparsity = path == 2;
    const LqProducts expected[] = {LqProducts::Dense, LqProducts::Blocks4x2,
                                   LqProducts::DoubleIntegrator};
    LqGameSolver solver(d);
    solver.set_check_resolve(true);
    LqSolution sol(d);
    const std::vector<char> some = {1, 0, 1};
    long n = -1;
    {
      CountAllocations c;
      solver.solve(g, StageEquilibrium::Nash, opt, sol);
      ++g.nrows[1][5];
      solver.resolve(g, StageEquilibrium::Nash, opt, sol, LqRecovery::Deferred);
      solver.recover(g, sol, &some);
      solver.recover(g, sol);
      --g.nrows[1][5];
      solver.resolve(g, StageEquilibrium::ConstraintPreserving, opt, sol);
      n = c.count();
    }
    EXPECT_EQ(sol.status, LqStatus::Ok) << path;
    EXPECT_EQ(solver.products(), expected[path]);
    EXPECT_EQ(n, 0) << "heap allocations in the LQ solver, path " << path;
  }
}

}  // namespace
}  // namespace mhgame::planner
