#pragma once
// Small allocation-free dense kernels on caller-owned storage: Householder row reduction with
// column pivoting restricted to a candidate column range (rank decisions, constraint
// compression, least squares), an LU solve with full pivoting, a Cholesky test and a zero scan.
// Used inside the solve loop, where Eigen's decompositions would allocate when problem sizes
// vary; and a small product without packing for the LQ value update. The LQ solver relies on
// no particular order of summation in any of them (tests compare to tolerances).
#include "planner/types.hpp"

#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace mhgame::planner::dense {

// Householder-reduces the first `rows` rows of M (all M.cols() columns are transformed).
// Pivot columns are chosen greedily among [c0, c0 + nc) by the largest remaining norm (rows
// k..rows-1) until that norm is <= tol. Returns the rank r; piv[0..r) are the pivot columns.
// Afterwards rows r..rows-1 have (numerically) zero entries in the candidate columns; those
// entries are set exactly to zero. `work` must hold at least rows + nc doubles, `piv` 2 nc
// Index values (the second half is scratch).
Index householder_reduce(Eigen::Ref<Matrix> M, Index rows, Index c0, Index nc, double tol,
                         Index* piv, double* work);

// Solves A X = B in place (A is n x n, B is n x k, both overwritten; X returned in B) by LU with
// full pivoting. `perm` must hold 2n Index values. Returns false if the system is singular,
// i.e. min |pivot| <= rel_tol * max |pivot|. pivot_ratio receives min|pivot| / max|pivot|.
bool lu_full_solve(Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B, double rel_tol, Index* perm,
                   double* pivot_ratio);

// Whether any of h[0..n) is non-zero: NaN counts as non-zero (it compares unequal to 0), +0 and
// -0 do not. With SSE2, two compares of two doubles per step OR-ed into masks (a few
// instructions per four entries); elsewhere the plain loop. Inline: it runs per column.
inline bool any_nonzero(const double* h, Index n) {
  Index r = 0;
#ifdef __SSE2__
  const __m128d zero = _mm_setzero_pd();
  __m128d m0 = zero, m1 = zero;
  for (; r + 4 <= n; r += 4) {
    m0 = _mm_or_pd(m0, _mm_cmpneq_pd(_mm_loadu_pd(h + r), zero));
    m1 = _mm_or_pd(m1, _mm_cmpneq_pd(_mm_loadu_pd(h + r + 2), zero));
  }
  if (_mm_movemask_pd(_mm_or_pd(m0, m1)) != 0) return true;
#endif
  for (; r < n; ++r)
    if (h[r] != 0.0) return true;
  return false;
}

// C = A B (assign) or C += alpha (A B) for small column-major A (m x k, leading dimension
// lda), B (k x n, ldb), C (m x n, ldc): 8 x 4 tiles of accumulators (in SSE2 registers where
// available, plain loops otherwise), no packing. Each entry sums its k terms in order from +0, then
// is stored or added times alpha. On the LQ value update's products (16 x 8 x 16 for four
// agents) this saves about 6 % of an LQ solve over Eigen's blocked product
// (bench/planner_bench.cpp, BM_LqGameSolve/1); nothing relies on its bits being Eigen's.
void small_product(const double* A, Index lda, const double* B, Index ldb, Index m, Index k,
                   Index n, double* C, Index ldc);
void small_product_add(const double* A, Index lda, const double* B, Index ldb, Index m, Index k,
                       Index n, double alpha, double* C, Index ldc);

// The same products over the inner indices idx[0..nk) only (increasing): C = sum_q A(:, idx[q])
// B(idx[q], :), assigned or added times alpha. Each entry sums its terms in the order of idx
// from +0 (4 x 4 tiles, two SSE2 registers a column where available): where the skipped terms
// are exact zeros, the result of small_product bit for bit, with the flops of the others only.
void indexed_product(const double* A, Index lda, const double* B, Index ldb, Index m,
                     const Index* idx, Index nk, Index n, double* C, Index ldc);
void indexed_product_add(const double* A, Index lda, const double* B, Index ldb, Index m,
                         const Index* idx, Index nk, Index n, double alpha, double* C, Index ldc);

// Cholesky test of a symmetric n x n matrix (copy made in `work`, n*n doubles): true if PD with
// every pivot >= min_pivot.
bool is_positive_definite(const Eigen::Ref<const Matrix>& S, double min_pivot, double* work);

}  // namespace mhgame::planner::dense
