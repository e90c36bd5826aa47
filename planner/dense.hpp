#pragma once
// Small allocation-free dense kernels on caller-owned storage: Householder row reduction with
// column pivoting restricted to a candidate column range (rank decisions, constraint
// compression, least squares), an LU solve with full pivoting, a Cholesky test and a zero scan.
// Used inside the solve loop, where Eigen's decompositions would allocate when problem sizes
// vary. Products are Eigen's: the LQ solver relies on no particular order of summation.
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

// Whether any of h[0..n) is non-zero: NaN counts as non-zero (it compares unequal to 0), +0 and
// -0 do not. With SSE2, two compares of two doubles per step OR-ed into masks (a few
// instructions per four entries); elsewhere the plain loop.
bool any_nonzero(const double* h, Index n);

// Cholesky test of a symmetric n x n matrix (copy made in `work`, n*n doubles): true if PD with
// every pivot >= min_pivot.
bool is_positive_definite(const Eigen::Ref<const Matrix>& S, double min_pivot, double* work);

}  // namespace mhgame::planner::dense
