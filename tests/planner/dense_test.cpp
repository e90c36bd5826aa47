// Dense kernels: householder_reduce against a plain textbook loop (same arithmetic in the same
// order, so the same bits) and against what a Householder reduction must preserve (M'M = R'R on
// the reduced columns, the rank of a matrix built with a known rank).
#include "planner/dense.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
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

// The ordered products give the bits of Eigen's products, C = A' B and C += alpha A B, on the
// shapes the LQ solver's value update uses (K'Y: 16 x 8 times 8 x 16; E K: 8 x 8 times 8 x 16;
// those of 3 to 14 double integrators, odd counts included) and on odd ones, with exact zeros
// among the entries (the value update's sparse K and E): every product Eigen sends to its
// blocked kernel (m + k + n at least EIGEN_GEMM_TO_COEFFBASED_THRESHOLD).
TEST(Dense, OrderedProductsGiveTheBitsOfEigensProducts) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unif(-2.0, 2.0);
  auto random = [&](Index r, Index c) {
    Matrix M(r, c);
    for (Index j = 0; j < c; ++j)
      for (Index i = 0; i < r; ++i) M(i, j) = unif(rng) < -1.2 ? 0.0 : unif(rng);
    return M;
  };
  auto same_bits = [](const Matrix& a, const Matrix& b) {
    return a.size() == b.size() &&
           std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
  };
  const std::vector<std::array<Index, 3>> shapes = {
      {16, 8, 16},  {8, 8, 16},   {36, 18, 36}, {18, 18, 36}, {6, 6, 12}, {10, 10, 20},
      {14, 14, 28}, {20, 10, 20}, {24, 12, 24}, {28, 14, 28}, {8, 4, 8},  {7, 13, 2},
      {18, 19, 37}, {2, 17, 4},   {3, 9, 8},    {5, 3, 12}};
  for (const auto& [m, k, n] : shapes) {
    // Smaller products Eigen computes coefficient by coefficient (another order); the solver
    // uses its own expression there.
    ASSERT_GE(m + k + n, EIGEN_GEMM_TO_COEFFBASED_THRESHOLD);
    const std::string tag =
        std::to_string(m) + " x " + std::to_string(k) + " x " + std::to_string(n);
    // C = A' B (At holds A' column-major: the solver passes the stage's K').
    const Matrix A = random(k, m), B = random(k, n);
    const Matrix At = A.transpose();
    Matrix ref(m, n), got(m, n);
    ref.noalias() = A.transpose() * B;
    got.setConstant(std::nan(""));
    dense::ordered_product(At.data(), m, B.data(), k, m, k, n, got.data(), m);
    EXPECT_TRUE(same_bits(ref, got)) << tag << ": max diff " << (ref - got).cwiseAbs().maxCoeff();
    // C += alpha A B.
    const Matrix E = random(m, k), K = random(k, n), C0 = random(m, n);
    Matrix ref2 = C0, got2 = C0;
    ref2.noalias() += 0.5 * E * K;
    dense::ordered_product_add(E.data(), m, K.data(), k, m, k, n, 0.5, got2.data(), m);
    EXPECT_TRUE(same_bits(ref2, got2))
        << tag << ": max diff " << (ref2 - got2).cwiseAbs().maxCoeff();
  }
}

}  // namespace
}  // namespace mhgame::planner
