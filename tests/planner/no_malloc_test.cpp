// Checks that GameSolver::solve(problem, result) does not touch the heap once the solver and
// the result are constructed. Counts calls to malloc/calloc/realloc (operator new and Eigen go
// through malloc) on the calling thread only, by interposing the C allocation functions.
#include <gtest/gtest.h>

#include <cstddef>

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

}  // namespace
}  // namespace mhgame::planner
