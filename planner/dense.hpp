#pragma once
// Small allocation-free dense kernels on caller-owned storage: Householder row reduction with
// column pivoting restricted to a candidate column range (rank decisions, constraint
// compression, least squares) and an LU solve with full pivoting. Used inside the solve loop,
// where Eigen's decompositions would allocate when problem sizes vary.
#include "planner/types.hpp"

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

// C = A B (assign) or C += alpha (A B) for column-major A (m x k, leading dimension lda), B
// (k x n, ldb), C (m x n, ldc), in the order of summation of Eigen 3.4's blocked product
// (SSE2): every entry sums its k terms in order from +0, except, when m % 4 >= 2, rows m - m % 4
// and the next over the first n - n % 4 columns, which sum even and odd terms apart over the
// first k - k % 8 and then the rest. C.noalias() = A * B and C.noalias() += alpha * A * B give
// the same bits whenever Eigen uses that kernel (m + k + n >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD;
// tested), without its packing: for the small products of the LQ value update.
void ordered_product(const double* A, Index lda, const double* B, Index ldb, Index m, Index k,
                     Index n, double* C, Index ldc);
void ordered_product_add(const double* A, Index lda, const double* B, Index ldb, Index m, Index k,
                         Index n, double alpha, double* C, Index ldc);

// Cholesky test of a symmetric n x n matrix (copy made in `work`, n*n doubles): true if PD with
// every pivot >= min_pivot.
bool is_positive_definite(const Eigen::Ref<const Matrix>& S, double min_pivot, double* work);

}  // namespace mhgame::planner::dense
