// Dense kernels: householder_reduce against a plain textbook loop (same arithmetic in the same
// order, so the same bits) and against what a Householder reduction must preserve (M'M = R'R on
// the reduced columns, the rank of a matrix built with a known rank); the small products
// against a triple loop and the LU solve against Eigen's full-pivoting LU, to tolerances; the
// zero scan against the plain loop.
#include "planner/dense.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace mhgame::planner {
namespace {

// Column-pivoted Householder reduction written as plainly as possible: one column at a time,
// every column reflected.
Index plain_householder(Eigen::Ref<Matrix> M, Index rows, Index c0, Index nc, double tol,
                        Index* piv, double* work) {
  Index rank = 0;
  const Index max_rank = std::min(rows, nc);
  for (Index k = 0; k < max_rank; ++k) {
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
    const double alpha = M(k, best) >= 0 ? -best_norm : best_norm;
    double vnorm2 = 0.0;
    for (Index i = k; i < rows; ++i) {
      work[i] = M(i, best);
      if (i == k) work[i] -= alpha;
      vnorm2 += work[i] * work[i];
    }
    if (vnorm2 > 0.0) {
      const double beta = 2.0 / vnorm2;
      for (Index j = 0; j < M.cols(); ++j) {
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

TEST(Dense, HouseholderReduceMatchesThePlainLoopBitForBit) {
  std::mt19937 rng(11);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 3000; ++trial) {
    const Index rows = 1 + static_cast<Index>(rng() % 110);
    const Index cols = 1 + static_cast<Index>(rng() % 45);
    const Index c0 = static_cast<Index>(rng() % static_cast<unsigned>(cols));
    const Index nc = 1 + static_cast<Index>(rng() % static_cast<unsigned>(cols - c0));
    Matrix M(rows + 2, cols);  // reduced as a topRows view, like the solver's callers
    for (Index i = 0; i < M.size(); ++i) M.data()[i] = nd(rng);
    if (trial % 3 == 0 && nc > 2) {  // dependent and zero candidate columns
      M.col(c0 + 1) = 2.0 * M.col(c0);
      M.col(c0 + nc - 1).setZero();
    }
    if (trial % 5 == 0)
      for (Index i = 0; i < M.size(); ++i)
        if (rng() % 3 == 0) M.data()[i] = 0.0;
    const double tol = trial % 2 ? 1e-9 : 1e-2;
    Matrix A = M, B = M;
    std::vector<Index> pa(static_cast<size_t>(2 * nc)), pb(static_cast<size_t>(2 * nc));
    std::vector<double> wa(static_cast<size_t>(rows + nc)), wb(static_cast<size_t>(rows + nc));
    const Index ra =
        dense::householder_reduce(A.topRows(rows), rows, c0, nc, tol, pa.data(), wa.data());
    const Index rb = plain_householder(B.topRows(rows), rows, c0, nc, tol, pb.data(), wb.data());
    ASSERT_EQ(ra, rb) << "trial " << trial;
    for (Index q = 0; q < ra; ++q)
      ASSERT_EQ(pa[static_cast<size_t>(q)], pb[static_cast<size_t>(q)]);
    ASSERT_EQ(std::memcmp(A.data(), B.data(), sizeof(double) * static_cast<size_t>(A.size())), 0)
        << "trial " << trial;
  }
}

TEST(Dense, HouseholderReducePreservesGramMatrixAndFindsTheRank) {
  std::mt19937 rng(12);
  std::normal_distribution<double> nd;
  for (Index rank : {0, 1, 3, 7}) {
    const Index rows = 30, cols = 12;
    Matrix L(rows, 8), Rt(8, cols);
    for (Index i = 0; i < L.size(); ++i) L.data()[i] = nd(rng);
    for (Index i = 0; i < Rt.size(); ++i) Rt.data()[i] = nd(rng);
    const Matrix M = L.leftCols(rank) * Rt.topRows(rank);  // rank `rank`
    Matrix R = M;
    std::vector<Index> piv(2 * cols);
    std::vector<double> work(rows + cols);
    const Index r = dense::householder_reduce(R, rows, 0, cols, 1e-9, piv.data(), work.data());
    EXPECT_EQ(r, rank);
    // An orthogonal transformation of the rows: M'M is unchanged, and rows r.. are zero.
    EXPECT_LT((R.transpose() * R - M.transpose() * M).norm(), 1e-9 * (1.0 + M.squaredNorm()));
    EXPECT_EQ(R.bottomRows(rows - r).norm(), 0.0);
  }
}

// The small products against a plain triple loop (long double accumulation, an independent
// reference) to a tolerance: C = A B and C += alpha A B on the value update's shapes (16 x 8 x 16,
// 8 x 8 x 16, those of 3 to 9 agents) and on odd ones (remainder rows and columns, k = 1),
// with leading dimensions larger than the rows and exact zeros among the entries; entries of C
// outside the product are left alone.
TEST(Dense, SmallProductsMatchATripleLoop) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unif(-2.0, 2.0);
  const std::vector<std::array<Index, 3>> shapes = {
      {16, 8, 16}, {8, 8, 16}, {12, 6, 12}, {36, 18, 36}, {18, 18, 36}, {7, 13, 2},
      {2, 17, 4},  {3, 9, 8},  {5, 3, 12},  {9, 1, 5},    {1, 1, 1},    {8, 4, 4}};
  for (const auto& [m, k, n] : shapes) {
    const Index lda = m + 3, ldb = k + 1, ldc = m + 2;
    std::vector<double> A(static_cast<size_t>(lda * k)), B(static_cast<size_t>(ldb * n));
    for (double& a : A) a = unif(rng) < -1.2 ? 0.0 : unif(rng);
    for (double& b : B) b = unif(rng) < -1.2 ? 0.0 : unif(rng);
    std::vector<double> C0(static_cast<size_t>(ldc * n));
    for (double& c : C0) c = unif(rng);
    std::vector<double> got = C0, got_add = C0;
    dense::small_product(A.data(), lda, B.data(), ldb, m, k, n, got.data(), ldc);
    dense::small_product_add(A.data(), lda, B.data(), ldb, m, k, n, 0.5, got_add.data(), ldc);
    const std::string tag =
        std::to_string(m) + " x " + std::to_string(k) + " x " + std::to_string(n);
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < ldc; ++i) {
        const auto c = static_cast<size_t>(i + j * ldc);
        if (i >= m) {  // padding rows: untouched
          EXPECT_EQ(got[c], C0[c]) << tag;
          EXPECT_EQ(got_add[c], C0[c]) << tag;
          continue;
        }
        long double ref = 0.0L, mag = 0.0L;
        for (Index p = 0; p < k; ++p) {
          const long double term = static_cast<long double>(A[static_cast<size_t>(i + p * lda)]) *
                                   B[static_cast<size_t>(p + j * ldb)];
          ref += term;
          mag += term < 0 ? -term : term;
        }
        const double tol = 4.0 * k * 1.1e-16 * static_cast<double>(mag) + 1e-300;
        EXPECT_NEAR(got[c], static_cast<double>(ref), tol) << tag << " (" << i << ", " << j << ")";
        EXPECT_NEAR(got_add[c], static_cast<double>(C0[c] + 0.5L * ref),
                    tol + 4e-16 * std::abs(C0[c]))
            << tag << " add (" << i << ", " << j << ")";
      }
  }
}

// The indexed products against small_product on the same A with the columns outside idx set
// to zero: bit for bit (assign and add), on tile-sized, odd and empty index sets; entries of C
// outside the product are left alone.
TEST(Dense, IndexedProductsAreTheSmallProductWithoutItsZeroTerms) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unif(-2.0, 2.0);
  const std::vector<std::array<Index, 3>> shapes = {{4, 20, 24}, {18, 18, 4}, {7, 9, 5},
                                                    {4, 16, 32}, {3, 5, 3},   {9, 1, 6}};
  for (const auto& [m, k, n] : shapes) {
    const Index lda = m + 2, ldb = k + 3, ldc = m + 1;
    std::vector<double> A(static_cast<size_t>(lda * k)), B(static_cast<size_t>(ldb * n));
    for (double& a : A) a = unif(rng);
    for (double& b : B) b = unif(rng);
    for (int variant = 0; variant < 3; ++variant) {
      std::vector<Index> idx;
      for (Index p = 0; p < k; ++p)
        if (variant == 1 || (variant == 0 && unif(rng) > 0.0)) idx.push_back(p);
      std::vector<double> Az = A;  // A without the columns idx leaves out
      for (Index p = 0; p < k; ++p)
        if (std::find(idx.begin(), idx.end(), p) == idx.end())
          for (Index i = 0; i < lda; ++i) Az[static_cast<size_t>(i + p * lda)] = 0.0;
      std::vector<double> C0(static_cast<size_t>(ldc * n));
      for (double& c : C0) c = unif(rng);
      std::vector<double> ref = C0, ref_add = C0, got = C0, got_add = C0;
      dense::small_product(Az.data(), lda, B.data(), ldb, m, k, n, ref.data(), ldc);
      dense::small_product_add(Az.data(), lda, B.data(), ldb, m, k, n, 0.5, ref_add.data(), ldc);
      const auto nk = static_cast<Index>(idx.size());
      dense::indexed_product(A.data(), lda, B.data(), ldb, m, idx.data(), nk, n, got.data(), ldc);
      dense::indexed_product_add(A.data(), lda, B.data(), ldb, m, idx.data(), nk, n, 0.5,
                                 got_add.data(), ldc);
      const std::string tag = std::to_string(m) + " x " + std::to_string(k) + " x " +
                              std::to_string(n) + " with " + std::to_string(nk);
      for (size_t c = 0; c < got.size(); ++c) {
        EXPECT_EQ(got[c] + 0.0, ref[c] + 0.0) << tag << " entry " << c;  // +0.0: -0 == +0
        EXPECT_EQ(got_add[c], ref_add[c]) << tag << " add entry " << c;
      }
    }
  }
}

// The zero scan against the plain loop: every length up to 13 (the vector body and the tail),
// a single non-zero at every position, and the special values (-0 is zero; NaN and infinities
// are not).
TEST(Dense, AnyNonzeroMatchesThePlainLoop) {
  const std::array<double, 5> specials = {-0.0, 1e-300, std::nan(""), -INFINITY, 3.0};
  for (Index n = 0; n <= 13; ++n) {
    std::vector<double> h(static_cast<size_t>(n) + 1, 0.0);
    EXPECT_FALSE(dense::any_nonzero(h.data(), n)) << n;
    h[static_cast<size_t>(n)] = 1.0;  // just past the end: never read as part of the range
    EXPECT_FALSE(dense::any_nonzero(h.data(), n)) << n;
    for (Index pos = 0; pos < n; ++pos)
      for (double v : specials) {
        std::fill(h.begin(), h.begin() + n, 0.0);
        h[static_cast<size_t>(pos)] = v;
        bool plain = false;
        for (Index r = 0; r < n; ++r) plain = plain || h[static_cast<size_t>(r)] != 0.0;
        EXPECT_EQ(dense::any_nonzero(h.data(), n), plain) << n << " " << pos << " " << v;
      }
  }
}

// The LU solve with full pivoting against Eigen's own full-pivoting LU (an independent
// implementation) to a tolerance, on random well-conditioned systems of several sizes and
// right-hand-side counts; a rank-deficient system is reported singular.
TEST(Dense, LuFullSolveMatchesEigensFullPivLu) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unif(-1.0, 1.0);
  std::vector<Index> perm(64);
  for (const auto& [n, k] : std::vector<std::array<Index, 2>>{{1, 1}, {3, 2}, {8, 17}, {16, 5}}) {
    Matrix A(n, n), B(n, k);
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < n; ++i) A(i, j) = unif(rng) + (i == j ? 2.0 * n : 0.0);
    for (Index j = 0; j < k; ++j)
      for (Index i = 0; i < n; ++i) B(i, j) = unif(rng);
    const Matrix ref = A.fullPivLu().solve(B);
    Matrix LU = A, X = B;
    double ratio = 0.0;
    ASSERT_TRUE(dense::lu_full_solve(LU, X, 1e-12, perm.data(), &ratio)) << n;
    EXPECT_GT(ratio, 0.0);
    EXPECT_LT((X - ref).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + ref.cwiseAbs().maxCoeff())) << n;
    EXPECT_LT((A * X - B).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + B.cwiseAbs().maxCoeff())) << n;
  }
  Matrix S(3, 3), rhs = Matrix::Ones(3, 1);
  S << 1, 2, 3, 2, 4, 6, 0, 1, 1;  // second row twice the first
  double ratio = 1.0;
  EXPECT_FALSE(dense::lu_full_solve(S, rhs, 1e-12, perm.data(), &ratio));
  EXPECT_LE(ratio, 1e-12);
}

}  // namespace
}  // namespace mhgame::planner
