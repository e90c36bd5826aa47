// Allocation-free dense kernels (see dense.hpp).
#include "planner/dense.hpp"

#include <cmath>
#include <utility>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace mhgame::planner::dense {

Index householder_reduce(Eigen::Ref<Matrix> M, Index rows, Index c0, Index nc, double tol,
                         Index* piv, double* work) {
  // Sums over rows run in row order for every column, as a plain loop would; four columns at
  // a time keep four independent sums in flight (same results, bit for bit).
  const Index ncols = M.cols(), ld = M.outerStride();
  double* const base = M.data();
  auto col = [&](Index j) { return base + j * ld; };
  Index rank = 0;
  const Index max_rank = rows < nc ? rows : nc;
  // work[rows, rows + nc): squared norms of the candidate columns below row k; piv[nc, 2 nc):
  // the candidates not yet pivots, in column order.
  double* const norms = work + rows;
  Index* const cand = piv + nc;
  Index ncand = nc;
  for (Index q = 0; q < nc; ++q) cand[q] = c0 + q;
  for (Index k = 0; k < max_rank; ++k) {
    // Squared norms of the candidates (in column order), four at a time.
    Index q = 0;
    for (; q + 4 <= ncand; q += 4) {
      const double *p0 = col(cand[q]), *p1 = col(cand[q + 1]), *p2 = col(cand[q + 2]),
                   *p3 = col(cand[q + 3]);
      double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
      for (Index i = k; i < rows; ++i) {
        s0 += p0[i] * p0[i];
        s1 += p1[i] * p1[i];
        s2 += p2[i] * p2[i];
        s3 += p3[i] * p3[i];
      }
      norms[q] = s0;
      norms[q + 1] = s1;
      norms[q + 2] = s2;
      norms[q + 3] = s3;
    }
    for (; q < ncand; ++q) {
      const double* p = col(cand[q]);
      double s = 0.0;
      for (Index i = k; i < rows; ++i) s += p[i] * p[i];
      norms[q] = s;
    }
    // The candidate column with the largest norm in rows k..rows-1 (first of equals).
    Index best = -1, best_q = -1;
    double best_norm = tol;
    for (q = 0; q < ncand; ++q) {
      const double s = std::sqrt(norms[q]);
      if (s > best_norm) {
        best_norm = s;
        best = cand[q];
        best_q = q;
      }
    }
    if (best < 0) break;
    for (q = best_q; q + 1 < ncand; ++q) cand[q] = cand[q + 1];  // no longer a candidate
    --ncand;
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
      // Reflect every column but the pivot ones (zero from row k down: their product with v
      // is exactly zero and the plain loop leaves them as they are) and `best` (overwritten
      // below).
      const double beta = 2.0 / vnorm2;
      const double* v = work;
      auto reflect4 = [&](double* p0, double* p1, double* p2, double* p3) {
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (Index i = k; i < rows; ++i) {
          s0 += v[i] * p0[i];
          s1 += v[i] * p1[i];
          s2 += v[i] * p2[i];
          s3 += v[i] * p3[i];
        }
        s0 *= beta;
        s1 *= beta;
        s2 *= beta;
        s3 *= beta;
        if (s0 != 0.0)
          for (Index i = k; i < rows; ++i) p0[i] -= s0 * v[i];
        if (s1 != 0.0)
          for (Index i = k; i < rows; ++i) p1[i] -= s1 * v[i];
        if (s2 != 0.0)
          for (Index i = k; i < rows; ++i) p2[i] -= s2 * v[i];
        if (s3 != 0.0)
          for (Index i = k; i < rows; ++i) p3[i] -= s3 * v[i];
      };
      auto reflect1 = [&](double* p) {
        double s = 0.0;
        for (Index i = k; i < rows; ++i) s += v[i] * p[i];
        s *= beta;
        if (s == 0.0) return;
        for (Index i = k; i < rows; ++i) p[i] -= s * v[i];
      };
      // Columns outside the candidate range, then the other candidates.
      for (const auto& [lo, hi] : {std::pair<Index, Index>{0, c0}, {c0 + nc, ncols}}) {
        Index c = lo;
        for (; c + 4 <= hi; c += 4) reflect4(col(c), col(c + 1), col(c + 2), col(c + 3));
        for (; c < hi; ++c) reflect1(col(c));
      }
      for (q = 0; q + 4 <= ncand; q += 4)
        reflect4(col(cand[q]), col(cand[q + 1]), col(cand[q + 2]), col(cand[q + 3]));
      for (; q < ncand; ++q) reflect1(col(cand[q]));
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

namespace {
// C[i0..i0+R) x [j0..j0+Q) of the product, R <= 8 rows and Q <= 4 columns: one accumulator
// per entry summing p = 0..k-1 in order from +0.
template <bool Add, Index R, Index Q>
inline void tile(const double* A, Index lda, const double* B, Index ldb, Index k, Index i0,
                 Index j0, double alpha, double* C, Index ldc) {
  double acc[Q][R] = {};
  for (Index p = 0; p < k; ++p) {
    const double* a = A + p * lda + i0;
    for (Index q = 0; q < Q; ++q) {
      const double b = B[p + (j0 + q) * ldb];
      for (Index r = 0; r < R; ++r) acc[q][r] += a[r] * b;
    }
  }
  for (Index q = 0; q < Q; ++q) {
    double* c = C + (j0 + q) * ldc + i0;
    for (Index r = 0; r < R; ++r) {
      if (Add)
        c[r] += acc[q][r] * alpha;
      else
        c[r] = acc[q][r];
    }
  }
}

// The same for any rows [i0, i1) and columns [j0, j1), one entry at a time.
template <bool Add>
void entries(const double* A, Index lda, const double* B, Index ldb, Index k, Index i0, Index i1,
             Index j0, Index j1, double alpha, double* C, Index ldc) {
  for (Index j = j0; j < j1; ++j)
    for (Index i = i0; i < i1; ++i) {
      double acc = 0.0;
      for (Index p = 0; p < k; ++p) acc += A[i + p * lda] * B[p + j * ldb];
      if (Add)
        C[i + j * ldc] += acc * alpha;
      else
        C[i + j * ldc] = acc;
    }
}

#ifdef __SSE2__
// tile<Add, 8, 4> in SSE2 registers: 16 accumulators of two rows each, the same sums.
template <bool Add>
inline void tile_sse2(const double* A, Index lda, const double* B, Index ldb, Index k, Index i0,
                      Index j0, double alpha, double* C, Index ldc) {
  __m128d c[4][4];
  for (auto& col : c)
    for (auto& v : col) v = _mm_setzero_pd();
  for (Index p = 0; p < k; ++p) {
    const double* a = A + p * lda + i0;
    const __m128d a0 = _mm_loadu_pd(a), a1 = _mm_loadu_pd(a + 2), a2 = _mm_loadu_pd(a + 4),
                  a3 = _mm_loadu_pd(a + 6);
    for (int q = 0; q < 4; ++q) {
      const __m128d b = _mm_set1_pd(B[p + (j0 + q) * ldb]);
      c[q][0] = _mm_add_pd(c[q][0], _mm_mul_pd(a0, b));
      c[q][1] = _mm_add_pd(c[q][1], _mm_mul_pd(a1, b));
      c[q][2] = _mm_add_pd(c[q][2], _mm_mul_pd(a2, b));
      c[q][3] = _mm_add_pd(c[q][3], _mm_mul_pd(a3, b));
    }
  }
  const __m128d al = _mm_set1_pd(alpha);
  for (int q = 0; q < 4; ++q) {
    double* out = C + (j0 + q) * ldc + i0;
    for (int r = 0; r < 4; ++r) {
      if (Add)
        _mm_storeu_pd(out + 2 * r, _mm_add_pd(_mm_loadu_pd(out + 2 * r), _mm_mul_pd(c[q][r], al)));
      else
        _mm_storeu_pd(out + 2 * r, c[q][r]);
    }
  }
}
#endif

template <bool Add>
void product(const double* A, Index lda, const double* B, Index ldb, Index m, Index k, Index n,
             double alpha, double* C, Index ldc) {
  const Index i8 = m - m % 8, j4 = n - n % 4;
  for (Index j = 0; j < j4; j += 4)
    for (Index i = 0; i < i8; i += 8) {
#ifdef __SSE2__
      tile_sse2<Add>(A, lda, B, ldb, k, i, j, alpha, C, ldc);
#else
      tile<Add, 8, 4>(A, lda, B, ldb, k, i, j, alpha, C, ldc);
#endif
    }
  entries<Add>(A, lda, B, ldb, k, i8, m, 0, n, alpha, C, ldc);   // the last m % 8 rows
  entries<Add>(A, lda, B, ldb, k, 0, i8, j4, n, alpha, C, ldc);  // the last n % 4 columns
}
}  // namespace

void small_product(const double* A, Index lda, const double* B, Index ldb, Index m, Index k,
                   Index n, double* C, Index ldc) {
  product<false>(A, lda, B, ldb, m, k, n, 1.0, C, ldc);
}

void small_product_add(const double* A, Index lda, const double* B, Index ldb, Index m, Index k,
                       Index n, double alpha, double* C, Index ldc) {
  product<true>(A, lda, B, ldb, m, k, n, alpha, C, ldc);
}

namespace {
// Entries [i0, i1) x [j0, j1) of the indexed product, one at a time.
template <bool Add>
void indexed_entries(const double* A, Index lda, const double* B, Index ldb, const Index* idx,
                     Index nk, Index i0, Index i1, Index j0, Index j1, double alpha, double* C,
                     Index ldc) {
  for (Index j = j0; j < j1; ++j)
    for (Index i = i0; i < i1; ++i) {
      double acc = 0.0;
      for (Index q = 0; q < nk; ++q) acc += A[i + idx[q] * lda] * B[idx[q] + j * ldb];
      if (Add)
        C[i + j * ldc] += acc * alpha;
      else
        C[i + j * ldc] = acc;
    }
}

// A 4 x 4 tile at (i0, j0): per inner index, two row pairs of A times four entries of B.
template <bool Add>
void indexed_tile(const double* A, Index lda, const double* B, Index ldb, const Index* idx,
                  Index nk, Index i0, Index j0, double alpha, double* C, Index ldc) {
#ifdef __SSE2__
  __m128d c[4][2];
  for (auto& col : c) col[0] = col[1] = _mm_setzero_pd();
  for (Index q = 0; q < nk; ++q) {
    const Index p = idx[q];
    const double* a = A + p * lda + i0;
    const __m128d a0 = _mm_loadu_pd(a), a1 = _mm_loadu_pd(a + 2);
    for (int r = 0; r < 4; ++r) {
      const __m128d b = _mm_set1_pd(B[p + (j0 + r) * ldb]);
      c[r][0] = _mm_add_pd(c[r][0], _mm_mul_pd(a0, b));
      c[r][1] = _mm_add_pd(c[r][1], _mm_mul_pd(a1, b));
    }
  }
  const __m128d al = _mm_set1_pd(alpha);
  for (int r = 0; r < 4; ++r) {
    double* out = C + (j0 + r) * ldc + i0;
    for (int h = 0; h < 2; ++h) {
      if (Add)
        _mm_storeu_pd(out + 2 * h, _mm_add_pd(_mm_loadu_pd(out + 2 * h), _mm_mul_pd(c[r][h], al)));
      else
        _mm_storeu_pd(out + 2 * h, c[r][h]);
    }
  }
#else
  indexed_entries<Add>(A, lda, B, ldb, idx, nk, i0, i0 + 4, j0, j0 + 4, alpha, C, ldc);
#endif
}

template <bool Add>
void indexed(const double* A, Index lda, const double* B, Index ldb, Index m, const Index* idx,
             Index nk, Index n, double alpha, double* C, Index ldc) {
  const Index i4 = m - m % 4, j4 = n - n % 4;
  for (Index j = 0; j < j4; j += 4)
    for (Index i = 0; i < i4; i += 4)
      indexed_tile<Add>(A, lda, B, ldb, idx, nk, i, j, alpha, C, ldc);
  indexed_entries<Add>(A, lda, B, ldb, idx, nk, i4, m, 0, n, alpha, C, ldc);
  indexed_entries<Add>(A, lda, B, ldb, idx, nk, 0, i4, j4, n, alpha, C, ldc);
}
}  // namespace

void indexed_product(const double* A, Index lda, const double* B, Index ldb, Index m,
                     const Index* idx, Index nk, Index n, double* C, Index ldc) {
  indexed<false>(A, lda, B, ldb, m, idx, nk, n, 1.0, C, ldc);
}

void indexed_product_add(const double* A, Index lda, const double* B, Index ldb, Index m,
                         const Index* idx, Index nk, Index n, double alpha, double* C, Index ldc) {
  indexed<true>(A, lda, B, ldb, m, idx, nk, n, alpha, C, ldc);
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
