// Allocation-free dense kernels (see dense.hpp).
#include "planner/dense.hpp"

#include <cmath>
#include <utility>

namespace mhgame::planner::dense {

Index householder_reduce(Eigen::Ref<Matrix> M, Index rows, Index c0, Index nc, double tol,
                         Index* piv, double* work) {
  const Index ncols = M.cols();
  Index rank = 0;
  const Index max_rank = rows < nc ? rows : nc;
  for (Index k = 0; k < max_rank; ++k) {
    // Choose the candidate column with the largest norm in rows k..rows-1 (not yet a pivot).
    Index best = -1;
    double best_norm = tol;
    for (Index j = c0; j < c0 + nc; ++j) {
      bool used = false;
      for (Index q = 0; q < rank; ++q)
        if (piv[q] == j) used = true;
      if (used) continue;
      double s = 0.0;
      for (Index i = k; i < rows; ++i) s += M(i, j) * M(i, j);
      s = std::sqrt(s);
      if (s > best_norm) {
        best_norm = s;
        best = j;
      }
    }
    if (best < 0) break;
    // Householder vector v (in work[k..rows)) mapping column `best` onto -sign * norm * e_k.
    const double x0 = M(k, best);
    const double alpha = x0 >= 0 ? -best_norm : best_norm;
    double vnorm2 = 0.0;
    for (Index i = k; i < rows; ++i) {
      work[i] = M(i, best);
      if (i == k) work[i] -= alpha;
      vnorm2 += work[i] * work[i];
    }
    if (vnorm2 > 0.0) {
      const double beta = 2.0 / vnorm2;
      for (Index j = 0; j < ncols; ++j) {
        double s = 0.0;
        for (Index i = k; i < rows; ++i) s += work[i] * M(i, j);
        s *= beta;
        if (s == 0.0) continue;
        for (Index i = k; i < rows; ++i) M(i, j) -= s * work[i];
      }
    }
    M(k, best) = alpha;
    for (Index i = k + 1; i < rows; ++i) M(i, best) = 0.0;
    piv[rank++] = best;
  }
  for (Index i = rank; i < rows; ++i)
    for (Index j = c0; j < c0 + nc; ++j) M(i, j) = 0.0;
  return rank;
}

bool lu_full_solve(Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B, double rel_tol, Index* perm,
                   double* pivot_ratio) {
  const Index n = A.rows(), k = B.cols();
  Index* colperm = perm + n;
  for (Index i = 0; i < n; ++i) colperm[i] = i;
  double max_piv = 0.0, min_piv = INFINITY;
  for (Index s = 0; s < n; ++s) {
    Index pr = s, pc = s;
    double best = -1.0;
    for (Index j = s; j < n; ++j)
      for (Index i = s; i < n; ++i) {
        const double a = std::abs(A(i, j));
        if (a > best) {
          best = a;
          pr = i;
          pc = j;
        }
      }
    perm[s] = pr;
    if (pr != s) {
      A.row(s).swap(A.row(pr));
      B.row(s).swap(B.row(pr));
    }
    if (pc != s) {
      A.col(s).swap(A.col(pc));
      std::swap(colperm[s], colperm[pc]);
    }
    max_piv = std::max(max_piv, best);
    min_piv = std::min(min_piv, best);
    if (!(best > 0.0) || !std::isfinite(best)) {
      if (pivot_ratio) *pivot_ratio = 0.0;
      return false;
    }
    // Column-oriented elimination (column-major storage).
    const double inv = 1.0 / A(s, s);
    for (Index i = s + 1; i < n; ++i) A(i, s) *= inv;
    for (Index j = s + 1; j < n; ++j) {
      const double a = A(s, j);
      if (a == 0.0) continue;
      for (Index i = s + 1; i < n; ++i) A(i, j) -= A(i, s) * a;
    }
    for (Index j = 0; j < k; ++j) {
      const double b = B(s, j);
      if (b == 0.0) continue;
      for (Index i = s + 1; i < n; ++i) B(i, j) -= A(i, s) * b;
    }
  }
  const double ratio = n > 0 ? min_piv / max_piv : 1.0;
  if (pivot_ratio) *pivot_ratio = ratio;
  if (ratio <= rel_tol) return false;
  // Back substitution (U y = B), then undo the column permutation: x[colperm[s]] = y[s].
  for (Index j = 0; j < k; ++j) {
    for (Index s = n - 1; s >= 0; --s) {
      const double v = B(s, j) / A(s, s);
      B(s, j) = v;
      if (v == 0.0) continue;
      for (Index q = 0; q < s; ++q) B(q, j) -= A(q, s) * v;
    }
  }
  // Apply the inverse column permutation to the rows of B using A's first column as scratch-free
  // cycle walking: place row s at colperm[s].
  for (Index j = 0; j < k; ++j) {
    for (Index s = 0; s < n; ++s) A(s, 0) = B(s, j);
    for (Index s = 0; s < n; ++s) B(colperm[s], j) = A(s, 0);
  }
  return true;
}

bool is_positive_definite(const Eigen::Ref<const Matrix>& S, double min_pivot, double* work) {
  const Index n = S.rows();
  Eigen::Map<Matrix> L(work, n, n);
  L = S;
  for (Index j = 0; j < n; ++j) {
    double d = L(j, j);
    for (Index q = 0; q < j; ++q) d -= L(j, q) * L(j, q);
    if (!(d >= min_pivot)) return false;
    d = std::sqrt(d);
    L(j, j) = d;
    for (Index i = j + 1; i < n; ++i) {
      double v = L(i, j);
      for (Index q = 0; q < j; ++q) v -= L(i, q) * L(j, q);
      L(i, j) = v / d;
    }
  }
  return true;
}

}  // namespace mhgame::planner::dense
