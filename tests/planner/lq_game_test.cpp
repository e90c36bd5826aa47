// Tests of the equality-constrained LQ feedback game solver against independent oracles:
// coupled Riccati recursion (Basar & Olsder), value iteration, dense whole-trajectory KKT
// solves (one player; best response of every player), and the open-loop Nash equilibrium.
#include "planner/lq_game.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "lq_test_util.hpp"

namespace mhgame::planner {
namespace {

using testing::best_response;
using testing::BestResponse;
using testing::make_dims;
using testing::RandomGameSpec;

// Classical game: g^i = 1/2 (x'Q^i x + sum_j u^j' R^ij u^j), x+ = A x + sum_j B_j u^j.
struct ClassicalGame {
  Matrix A;
  std::vector<Matrix> Bj;              // per player
  std::vector<Matrix> Q;               // per player
  std::vector<std::vector<Matrix>> R;  // R[i][j]
  std::vector<Matrix> QT;
};

// Basar & Olsder Cor. 6.1 style recursion: returns gains P*_j (u^j = -P*_j x) at stage 0.
std::vector<Matrix> coupled_riccati(const ClassicalGame& cg, Index T,
                                    std::vector<std::vector<Matrix>>* gains_all = nullptr) {
  const size_t N = cg.Bj.size();
  const Index nx = cg.A.rows();
  std::vector<Matrix> Z = cg.QT;
  std::vector<Matrix> Pstar(N);
  if (gains_all) gains_all->assign(static_cast<size_t>(T), {});
  for (Index t = T - 1; t >= 0; --t) {
    // Block system: row i: (R^ii + B_i'Z^i B_i) P_i + B_i'Z^i sum_{j!=i} B_j P_j = B_i'Z^i A.
    std::vector<Index> off(N + 1, 0);
    for (size_t i = 0; i < N; ++i) off[i + 1] = off[i] + cg.Bj[i].cols();
    Matrix L = Matrix::Zero(off[N], off[N]);
    Matrix Rhs = Matrix::Zero(off[N], nx);
    for (size_t i = 0; i < N; ++i) {
      for (size_t j = 0; j < N; ++j) {
        Matrix blk = cg.Bj[i].transpose() * Z[i] * cg.Bj[j];
        if (i == j) blk += cg.R[i][i];
        L.block(off[i], off[j], cg.Bj[i].cols(), cg.Bj[j].cols()) = blk;
      }
      Rhs.middleRows(off[i], cg.Bj[i].cols()) = cg.Bj[i].transpose() * Z[i] * cg.A;
    }
    const Matrix Pall = L.fullPivLu().solve(Rhs);
    Matrix F = cg.A;
    for (size_t j = 0; j < N; ++j) {
      Pstar[j] = Pall.middleRows(off[j], cg.Bj[j].cols());
      F -= cg.Bj[j] * Pstar[j];
    }
    for (size_t i = 0; i < N; ++i) {
      Matrix Zn = F.transpose() * Z[i] * F + cg.Q[i];
      for (size_t j = 0; j < N; ++j) Zn += Pstar[j].transpose() * cg.R[i][j] * Pstar[j];
      Z[i] = Zn;
    }
    if (gains_all) (*gains_all)[static_cast<size_t>(t)] = Pstar;
  }
  return Pstar;
}

ClassicalGame random_classical(std::mt19937& rng, Index nx, const std::vector<Index>& m) {
  ClassicalGame cg;
  cg.A = Matrix::Identity(nx, nx) + testing::random_matrix(rng, nx, nx, 0.2);
  const size_t N = m.size();
  cg.R.assign(N, std::vector<Matrix>(N));
  for (size_t i = 0; i < N; ++i) {
    cg.Bj.push_back(testing::random_matrix(rng, nx, m[i], 0.7));
    cg.Q.push_back(testing::random_spd(rng, nx, 0.2));
    cg.QT.push_back(testing::random_spd(rng, nx, 0.2));
  }
  for (size_t i = 0; i < N; ++i)
    for (size_t j = 0; j < N; ++j)
      cg.R[i][j] = i == j ? testing::random_spd(rng, m[j], 1.0)
                          : Matrix(0.3 * testing::random_spd(rng, m[j], 0.0));
  return cg;
}

LqGame to_lq(const ClassicalGame& cg, const LqGameDims& d) {
  LqGame g(d);
  const Index nx = d.nx;
  for (Index t = 0; t < d.horizon; ++t) {
    const auto ts = static_cast<size_t>(t);
    g.A[ts] = cg.A;
    for (size_t j = 0; j < cg.Bj.size(); ++j) g.B[ts].middleCols(d.u_off[j], d.u_dim[j]) = cg.Bj[j];
    for (size_t i = 0; i < cg.Bj.size(); ++i) {
      Matrix& H = g.H[i][ts];
      H.setZero();
      H.topLeftCorner(nx, nx) = cg.Q[i];
      for (size_t j = 0; j < cg.Bj.size(); ++j)
        H.block(nx + d.u_off[j], nx + d.u_off[j], d.u_dim[j], d.u_dim[j]) = cg.R[i][j];
    }
  }
  for (size_t i = 0; i < cg.Bj.size(); ++i) g.HT[i] = cg.QT[i];
  return g;
}

TEST(LqGame, UnconstrainedMatchesCoupledRiccati) {
  std::mt19937 rng(7);
  for (const std::vector<Index>& m : {std::vector<Index>{1, 2}, std::vector<Index>{2, 1, 2}}) {
    RandomGameSpec sp;
    sp.nx = 5;
    sp.m = m;
    sp.horizon = 12;
    const LqGameDims d = make_dims(sp, std::vector<Index>(m.size(), 1));
    const ClassicalGame cg = random_classical(rng, sp.nx, m);
    LqGame g = to_lq(cg, d);
    g.x0 = testing::random_matrix(rng, sp.nx, 1);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
    std::vector<std::vector<Matrix>> gains;
    coupled_riccati(cg, sp.horizon, &gains);
    for (Index t = 0; t < sp.horizon; ++t)
      for (size_t j = 0; j < m.size(); ++j) {
        const Matrix Kj = sol.K[static_cast<size_t>(t)].middleRows(d.u_off[j], d.u_dim[j]);
        EXPECT_LT((Kj + gains[static_cast<size_t>(t)][j]).norm(), 1e-9 * (1 + Kj.norm()))
            << "stage " << t << " player " << j;
        EXPECT_LT(sol.k[static_cast<size_t>(t)].norm(), 1e-12);
      }
    EXPECT_EQ(sol.regularised_stages, 0);
    EXPECT_LT(sol.stationarity_residual, 1e-9);
  }
}

TEST(LqGame, StationaryGameMatchesValueIteration) {
  std::mt19937 rng(11);
  RandomGameSpec sp;
  sp.nx = 3;
  sp.m = {1, 1};
  sp.horizon = 400;
  ClassicalGame cg = random_classical(rng, sp.nx, sp.m);
  cg.A *= 0.8;  // stable enough for the value iteration to converge
  const LqGameDims d = make_dims(sp, {1, 1});
  LqGame g = to_lq(cg, d);
  LqGameSolver solver(d);
  LqSolution sol(d);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  // Value iteration to the fixed point of the coupled algebraic Riccati equations.
  std::vector<Matrix> prev = coupled_riccati(cg, 1);
  std::vector<Matrix> cur;
  Index iters = 2;
  for (; iters < 5000; iters *= 2) {
    cur = coupled_riccati(cg, iters);
    double diff = 0;
    for (size_t j = 0; j < cur.size(); ++j) diff = std::max(diff, (cur[j] - prev[j]).norm());
    prev = cur;
    if (diff < 1e-13) break;
  }
  for (size_t j = 0; j < cur.size(); ++j) {
    const Matrix Kj = sol.K[0].middleRows(d.u_off[j], d.u_dim[j]);
    EXPECT_LT((Kj + cur[j]).norm(), 1e-8);
  }
  // The algebraic fixed point: one more Riccati step does not change the gains.
  const std::vector<Matrix> more = coupled_riccati(cg, 2 * iters);
  for (size_t j = 0; j < cur.size(); ++j) EXPECT_LT((more[j] - cur[j]).norm(), 1e-10);
}

TEST(LqGame, OnePlayerEqualityConstrainedMatchesDenseKkt) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 4;
    sp.m = {2};
    sp.horizon = 8;
    const LqGameDims d = make_dims(sp, {2});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    // Rows at stage 2 (two rows, more than the control can satisfy at once with the terminal
    // row two stages later), stage 5 and the terminal knot.
    testing::add_random_row(rng, g, 0, 2);
    testing::add_random_row(rng, g, 0, 5);
    testing::add_random_row(rng, g, 0, 6);
    testing::add_random_row(rng, g, 0, 8);
    testing::add_random_row(rng, g, 0, 8);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok) << seed;
    BestResponse br;
    ASSERT_TRUE(best_response(g, sol, 0, br));
    for (Index t = 0; t <= sp.horizon; ++t)
      EXPECT_LT((sol.x[static_cast<size_t>(t)] - br.x[static_cast<size_t>(t)]).norm(), 1e-8)
          << "seed " << seed << " t " << t;
    for (Index t = 0; t < sp.horizon; ++t)
      EXPECT_LT((sol.u[static_cast<size_t>(t)] - br.ui[static_cast<size_t>(t)]).norm(), 1e-8);
    EXPECT_LT((sol.mu[0] - br.mu).norm(), 1e-7 * (1 + br.mu.norm())) << sol.mu[0] << "\n" << br.mu;
    EXPECT_LT(sol.stationarity_residual, 1e-8);
    // Constraints hold.
    for (Index t = 0; t <= sp.horizon; ++t) {
      const auto ts = static_cast<size_t>(t);
      for (Index r = 0; r < g.nrows[0][ts]; ++r) {
        const auto row = g.rows[0][ts].row(r);
        double v = row.head(sp.nx).dot(sol.x[ts]) + row(sp.nx + 2);
        if (t < sp.horizon) v += row.segment(sp.nx, 2).dot(sol.u[ts]);
        EXPECT_NEAR(v, 0.0, 1e-9);
      }
    }
  }
}

// For every player: fix the others' policies and solve the player's own constrained LQR over
// the whole horizon (dense KKT). The equilibrium trajectory, controls and multipliers must
// be the best response.
void expect_best_responses(const LqGame& g, const LqSolution& sol, double tol) {
  for (Index i = 0; i < g.dims.num_players(); ++i) {
    BestResponse br;
    ASSERT_TRUE(best_response(g, sol, i, br));
    const auto s = static_cast<size_t>(i);
    const Index o = g.dims.u_off[s], mi = g.dims.u_dim[s];
    for (Index t = 0; t <= g.dims.horizon; ++t)
      EXPECT_LT((sol.x[static_cast<size_t>(t)] - br.x[static_cast<size_t>(t)]).norm(), tol)
          << "player " << i << " t " << t;
    for (Index t = 0; t < g.dims.horizon; ++t)
      EXPECT_LT(
          (sol.u[static_cast<size_t>(t)].segment(o, mi) - br.ui[static_cast<size_t>(t)]).norm(),
          tol);
    EXPECT_LT((sol.mu[s] - br.mu).norm(), 1e2 * tol * (1 + br.mu.norm())) << "player " << i;
  }
}

TEST(LqGame, FeedbackNashIsBestResponseOnRandomConstrainedGames) {
  int solved = 0;
  for (unsigned seed = 100; seed < 112; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 6;
    sp.m = {2, 1, 2};
    sp.horizon = 7;
    const LqGameDims d = make_dims(sp, {2, 2, 2});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::add_random_row(rng, g, 0, 3);
    testing::add_random_row(rng, g, 0, 7);
    testing::add_random_row(rng, g, 1, 4);
    testing::add_random_row(rng, g, 2, 2);
    testing::add_random_row(rng, g, 2, 6);
    testing::add_random_row(rng, g, 2, 7);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok) << seed;
    EXPECT_LT(sol.stationarity_residual, 1e-7);
    expect_best_responses(g, sol, 1e-6);
    ++solved;
  }
  EXPECT_EQ(solved, 12);
}

// Stage Hessians with zero rows and columns (a player's cost that touches only some states
// and controls, as a replica's does): the solver skips those columns in the multiplier
// recovery's gradient, and the H_ux = 0 test decides the value update's cross terms. The
// best-response oracle (multipliers included) holds, and a resolve() after a row change, which
// reuses the zero pattern, is bit-identical to a full solve.
TEST(LqGame, SparseStageHessiansGiveTheBestResponse) {
  for (unsigned seed = 300; seed < 308; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 6;
    sp.m = {2, 1, 2};
    sp.horizon = 7;
    sp.coupled_costs = true;  // H_ux != 0 before the zeros below
    const LqGameDims d = make_dims(sp, {2, 2, 2});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    const Index nx = d.nx, nu = d.nu;
    std::bernoulli_distribution drop(0.4);
    Index zero_cols = 0, separable = 0;
    for (Index i = 0; i < d.num_players(); ++i) {
      const auto s = static_cast<size_t>(i);
      const Index o = d.u_off[s], mi = d.u_dim[s];
      for (Index t = 0; t < sp.horizon; ++t) {
        Matrix& H = g.H[s][static_cast<size_t>(t)];
        // A principal submatrix of a PSD matrix stays PSD; the own control block is kept.
        for (Index j = 0; j < nx + nu; ++j) {
          if (j >= nx + o && j < nx + o + mi) continue;
          if (!drop(rng)) continue;
          H.row(j).setZero();
          H.col(j).setZero();
          ++zero_cols;
        }
        if ((t + i) % 3 == 0) {  // separable in x and u at some stages
          H.block(nx, 0, nu, nx).setZero();
          H.block(0, nx, nx, nu).setZero();
          ++separable;
        }
      }
    }
    ASSERT_GT(zero_cols, 0);
    ASSERT_GT(separable, 0);
    testing::add_random_row(rng, g, 0, 3);
    testing::add_random_row(rng, g, 1, 4);
    testing::add_random_row(rng, g, 2, 6);
    testing::add_random_row(rng, g, 2, 7);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok) << seed;
    EXPECT_LT(sol.stationarity_residual, 1e-7);
    expect_best_responses(g, sol, 1e-6);
    // Drop player 0's row at knot 3 and resolve (stages 3 to 0); compare with a fresh full solve.
    --g.nrows[0][3];
    LqSolution resolved(d), full(d);
    ASSERT_EQ(solver.resolve(g, StageEquilibrium::Nash, {}, resolved), LqStatus::Ok);
    EXPECT_EQ(solver.last_stages_computed(), 4);
    LqGameSolver fresh(d);
    ASSERT_EQ(fresh.solve(g, StageEquilibrium::Nash, {}, full), LqStatus::Ok);
    for (Index i = 0; i < d.num_players(); ++i)
      EXPECT_TRUE(resolved.mu[static_cast<size_t>(i)] == full.mu[static_cast<size_t>(i)]);
    for (Index t = 0; t <= sp.horizon; ++t)
      EXPECT_TRUE(resolved.x[static_cast<size_t>(t)] == full.x[static_cast<size_t>(t)]);
    expect_best_responses(g, full, 1e-6);
  }
}

// Open-loop Nash equilibrium by one dense solve of all players' trajectory KKT conditions.
std::vector<Vector> open_loop_nash(const LqGame& g) {
  const Index nx = g.dims.nx, nu = g.dims.nu, T = g.dims.horizon, N = g.dims.num_players();
  // Unknowns: x_1..x_T, u_0..u_{T-1}, lambda^i_0..lambda^i_{T-1} for each i.
  const Index nX = T * nx, nU = T * nu, nL = N * T * nx, n = nX + nU + nL;
  auto xc = [&](Index t) { return (t - 1) * nx; };
  auto uc = [&](Index t) { return nX + t * nu; };
  auto lc = [&](Index i, Index t) { return nX + nU + (i * T + t) * nx; };
  Matrix M = Matrix::Zero(n, n);
  Vector b = Vector::Zero(n);
  Index row = 0;
  for (Index t = 0; t < T; ++t) {  // dynamics
    const auto ts = static_cast<size_t>(t);
    M.block(row, xc(t + 1), nx, nx) = Matrix::Identity(nx, nx);
    M.block(row, uc(t), nx, nu) = -g.B[ts];
    if (t >= 1) M.block(row, xc(t), nx, nx) = -g.A[ts];
    b.segment(row, nx) = g.c[ts] + (t == 0 ? Vector(g.A[ts] * g.x0) : Vector::Zero(nx));
    row += nx;
  }
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    const Index o = g.dims.u_off[s], mi = g.dims.u_dim[s];
    for (Index t = 0; t < T; ++t) {
      const auto ts = static_cast<size_t>(t);
      const Matrix& H = g.H[s][ts];
      // d/du^i_t: H_{u^i,x} x_t + H_{u^i,u} u_t + q + B_i' lambda_t = 0.
      M.block(row, uc(t), mi, nu) = H.block(nx + o, nx, mi, nu);
      if (t >= 1) M.block(row, xc(t), mi, nx) = H.block(nx + o, 0, mi, nx);
      M.block(row, lc(i, t), mi, nx) = g.B[ts].middleCols(o, mi).transpose();
      b.segment(row, mi) = -g.q[s][ts].segment(nx + o, mi);
      if (t == 0) b.segment(row, mi) -= H.block(nx + o, 0, mi, nx) * g.x0;
      row += mi;
      // d/dx_t (t >= 1): H_xx x + H_xu u + q_x + A' lambda_t - lambda_{t-1} = 0.
      if (t >= 1) {
        M.block(row, xc(t), nx, nx) = H.topLeftCorner(nx, nx);
        M.block(row, uc(t), nx, nu) = H.block(0, nx, nx, nu);
        M.block(row, lc(i, t), nx, nx) = g.A[ts].transpose();
        M.block(row, lc(i, t - 1), nx, nx) = -Matrix::Identity(nx, nx);
        b.segment(row, nx) = -g.q[s][ts].head(nx);
        row += nx;
      }
    }
    M.block(row, xc(T), nx, nx) = g.HT[s];
    M.block(row, lc(i, T - 1), nx, nx) = -Matrix::Identity(nx, nx);
    b.segment(row, nx) = -g.qT[s];
    row += nx;
  }
  EXPECT_EQ(row, n);
  const Vector z = M.fullPivLu().solve(b);
  std::vector<Vector> xs(static_cast<size_t>(T + 1));
  xs[0] = g.x0;
  for (Index t = 1; t <= T; ++t) xs[static_cast<size_t>(t)] = z.segment(xc(t), nx);
  return xs;
}

TEST(LqGame, FeedbackAndOpenLoopDifferForTwoCoupledPlayersCoincideForOne) {
  std::mt19937 rng(5);
  {
    RandomGameSpec sp;
    sp.nx = 4;
    sp.m = {1, 1};
    sp.horizon = 10;
    const LqGameDims d = make_dims(sp, {1, 1});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
    const auto ol = open_loop_nash(g);
    double diff = 0;
    for (size_t t = 0; t < ol.size(); ++t) diff = std::max(diff, (ol[t] - sol.x[t]).norm());
    EXPECT_GT(diff, 1e-3);
  }
  {
    RandomGameSpec sp;
    sp.nx = 4;
    sp.m = {2};
    sp.horizon = 10;
    const LqGameDims d = make_dims(sp, {1});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
    const auto ol = open_loop_nash(g);
    for (size_t t = 0; t < ol.size(); ++t) EXPECT_LT((ol[t] - sol.x[t]).norm(), 1e-9);
  }
}

TEST(LqGame, InconsistentRowsReportInfeasible) {
  std::mt19937 rng(3);
  RandomGameSpec sp;
  sp.nx = 3;
  sp.m = {1};
  sp.horizon = 4;
  const LqGameDims d = make_dims(sp, {2});
  LqGame g(d);
  testing::fill_random_game(rng, sp, g);
  // Two contradictory terminal rows: x_T[0] = 1 and x_T[0] = 2.
  g.rows[0][4].row(0).setZero();
  g.rows[0][4](0, 0) = 1.0;
  g.rows[0][4](0, sp.nx + 1) = -1.0;
  g.rows[0][4].row(1).setZero();
  g.rows[0][4](1, 0) = 1.0;
  g.rows[0][4](1, sp.nx + 1) = -2.0;
  g.nrows[0][4] = 2;
  LqGameSolver solver(d);
  LqSolution sol(d);
  EXPECT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Infeasible);
  // A row on the initial state only that x0 violates.
  g.nrows[0][4] = 0;
  g.rows[0][0].row(0).setZero();
  g.rows[0][0](0, 1) = 1.0;
  g.rows[0][0](0, sp.nx + 1) = -(g.x0(1) + 1.0);
  g.nrows[0][0] = 1;
  EXPECT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Infeasible);
}

}  // namespace
}  // namespace mhgame::planner

namespace mhgame::planner {
namespace {

// No player's control enters another player's constraint rows: every row is on the player's
// own control directly (no constraint-to-go). The two stage concepts must agree.
TEST(LqGame, StageConceptsAgreeWithoutCrossPlayerRows) {
  for (unsigned seed = 40; seed < 46; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 5;
    sp.m = {2, 2, 1};
    sp.horizon = 6;
    const LqGameDims d = make_dims(sp, {1, 1, 1});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::add_random_row(rng, g, 0, 1);
    testing::add_random_row(rng, g, 0, 4);
    testing::add_random_row(rng, g, 1, 2);
    testing::add_random_row(rng, g, 2, 3);
    LqGameSolver solver(d);
    LqSolution a(d), b(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, a), LqStatus::Ok);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::ConstraintPreserving, {}, b), LqStatus::Ok);
    for (Index t = 0; t < sp.horizon; ++t) {
      const auto ts = static_cast<size_t>(t);
      EXPECT_LT((a.K[ts] - b.K[ts]).norm(), 1e-8 * (1 + a.K[ts].norm())) << seed << " " << t;
      EXPECT_LT((a.k[ts] - b.k[ts]).norm(), 1e-8 * (1 + a.k[ts].norm()));
    }
    for (size_t i = 0; i < 3; ++i)
      EXPECT_LT((a.mu[i] - b.mu[i]).norm(), 1e-8 * (1 + a.mu[i].norm()));
    EXPECT_LT(b.stationarity_residual, 1e-7);
  }
}

// A player's state row two stages ahead becomes a constraint-to-go row that every player's
// control reaches through B: the concepts differ, and only Nash passes the best-response check.
TEST(LqGame, StageConceptsDifferWithCrossPlayerRows) {
  std::mt19937 rng(77);
  RandomGameSpec sp;
  sp.nx = 4;
  sp.m = {2, 2};
  sp.horizon = 6;
  const LqGameDims d = make_dims(sp, {1, 1});
  LqGame g(d);
  testing::fill_random_game(rng, sp, g);
  testing::add_random_row(rng, g, 0, 6);  // terminal state rows
  testing::add_random_row(rng, g, 1, 6);
  LqGameSolver solver(d);
  LqSolution a(d), b(d);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, a), LqStatus::Ok);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::ConstraintPreserving, {}, b), LqStatus::Ok);
  double diff = 0;
  for (size_t t = 0; t < a.x.size(); ++t) diff = std::max(diff, (a.x[t] - b.x[t]).norm());
  EXPECT_GT(diff, 1e-4);
  // Both satisfy every row.
  for (const LqSolution* s : {&a, &b})
    for (size_t i = 0; i < 2; ++i) {
      const auto row = g.rows[i][6].row(0);
      EXPECT_NEAR(row.head(sp.nx).dot(s->x[6]) + row(sp.nx + 4), 0.0, 1e-9);
    }
  expect_best_responses(g, a, 1e-6);
  // The constraint-preserving solution is not a best response for at least one player.
  double worst = 0;
  for (Index i = 0; i < 2; ++i) {
    BestResponse br;
    ASSERT_TRUE(best_response(g, b, i, br));
    for (size_t t = 0; t < br.x.size(); ++t) worst = std::max(worst, (br.x[t] - b.x[t]).norm());
  }
  EXPECT_GT(worst, 1e-4);
}

}  // namespace
}  // namespace mhgame::planner

// Product dynamics (A, B block-diagonal by agent): the block products of the value update give
// the dense products' equilibrium (both stage concepts) and pass the best-response check. A
// game whose A couples two agents, with the same agent blocks declared, is detected and solved
// with dense products.
namespace mhgame::planner {
namespace {
using testing::make_dims;
using testing::RandomGameSpec;
void make_block_diagonal(LqGame& g, const std::vector<LqGameDims::AgentBlock>& agents) {
  for (size_t t = 0; t < g.A.size(); ++t) {
    Matrix A = Matrix::Zero(g.dims.nx, g.dims.nx), B = Matrix::Zero(g.dims.nx, g.dims.nu);
    for (const auto& a : agents) {
      A.block(a.x_off, a.x_off, a.x_dim, a.x_dim) =
          g.A[t].block(a.x_off, a.x_off, a.x_dim, a.x_dim);
      B.block(a.x_off, a.u_off, a.x_dim, a.u_dim) =
          g.B[t].block(a.x_off, a.u_off, a.x_dim, a.u_dim);
    }
    g.A[t] = A;
    g.B[t] = B;
  }
}

double rel(const Matrix& a, const Matrix& b) {
  return (a - b).norm() / (1.0 + b.norm());
}
}  // namespace

TEST(LqGame, BlockDiagonalDynamicsMatchDenseProducts) {
  // Agents of 4 states x 2 controls (the fixed-size kernels) and of mixed sizes (dynamic ones).
  const std::vector<std::vector<std::pair<Index, Index>>> layouts = {{{4, 2}, {4, 2}, {4, 2}},
                                                                     {{3, 1}, {2, 2}, {4, 1}}};
  for (const auto& layout : layouts) {
    for (unsigned seed = 300; seed < 306; ++seed) {
      std::mt19937 rng(seed);
      RandomGameSpec sp;
      sp.m.clear();
      sp.nx = 0;
      for (const auto& [xd, ud] : layout) {
        sp.nx += xd;
        sp.m.push_back(ud);
      }
      sp.horizon = 8;
      LqGameDims d = make_dims(sp, {2, 2, 2});
      Index xo = 0, uo = 0;
      for (const auto& [xd, ud] : layout) {
        d.agents.push_back({xo, xd, uo, ud});
        xo += xd;
        uo += ud;
      }
      LqGame g(d);
      testing::fill_random_game(rng, sp, g);
      make_block_diagonal(g, d.agents);
      testing::add_random_row(rng, g, 0, 3);
      testing::add_random_row(rng, g, 0, 8);
      testing::add_random_row(rng, g, 1, 5);
      testing::add_random_row(rng, g, 2, 2);
      testing::add_random_row(rng, g, 2, 6);
      LqGameSolver solver(d);
      LqSolverOptions dense_opt;
      dense_opt.exploit_block_structure = false;
      for (StageEquilibrium concept_kind :
           {StageEquilibrium::Nash, StageEquilibrium::ConstraintPreserving}) {
        LqSolution blk(d), dense(d);
        ASSERT_EQ(solver.solve(g, concept_kind, {}, blk), LqStatus::Ok) << seed;
        ASSERT_EQ(solver.solve(g, concept_kind, dense_opt, dense), LqStatus::Ok) << seed;
        for (Index t = 0; t < sp.horizon; ++t) {
          const auto ts = static_cast<size_t>(t);
          EXPECT_LT(rel(blk.K[ts], dense.K[ts]), 1e-10) << seed << " t " << t;
          EXPECT_LT(rel(blk.k[ts], dense.k[ts]), 1e-10) << seed << " t " << t;
        }
        for (Index t = 0; t <= sp.horizon; ++t)
          EXPECT_LT(rel(blk.x[static_cast<size_t>(t)], dense.x[static_cast<size_t>(t)]), 1e-10);
        for (size_t i = 0; i < 3; ++i) EXPECT_LT(rel(blk.mu[i], dense.mu[i]), 1e-8) << seed;
        if (concept_kind == StageEquilibrium::Nash) expect_best_responses(g, blk, 1e-6);
      }
    }
  }
}

TEST(LqGame, CoupledDynamicsWithDeclaredAgentBlocksUseDenseProducts) {
  std::mt19937 rng(321);
  RandomGameSpec sp;
  sp.nx = 8;
  sp.m = {2, 2};
  sp.horizon = 6;
  LqGameDims d = make_dims(sp, {1, 1});
  d.agents = {{0, 4, 0, 2}, {4, 4, 2, 2}};
  LqGame g(d);
  testing::fill_random_game(rng, sp, g);
  make_block_diagonal(g, d.agents);
  g.A[3](1, 6) = 0.4;  // agent 0's state depends on agent 1's at one stage
  testing::add_random_row(rng, g, 0, 4);
  testing::add_random_row(rng, g, 1, 6);
  LqGameSolver solver(d);
  LqSolverOptions dense_opt;
  dense_opt.exploit_block_structure = false;
  LqSolution a(d), b(d);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, a), LqStatus::Ok);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, dense_opt, b), LqStatus::Ok);
  for (size_t t = 0; t < a.K.size(); ++t) EXPECT_EQ(a.K[t], b.K[t]) << "t " << t;  // same path
  expect_best_responses(g, a, 1e-6);
}

TEST(LqGame, AgentBlocksThatDoNotPartitionTheStateAreRejected) {
  RandomGameSpec sp;
  sp.nx = 8;
  sp.m = {2, 2};
  LqGameDims d = make_dims(sp, {1, 1});
  d.agents = {{0, 4, 0, 2}, {4, 3, 2, 2}};  // 7 of 8 states
  EXPECT_THROW(LqGameSolver{d}, InvalidProblem);
  d.agents = {{0, 4, 0, 2}, {3, 5, 2, 2}};  // overlapping
  EXPECT_THROW(LqGameSolver{d}, InvalidProblem);
}

}  // namespace mhgame::planner

namespace mhgame::planner {
namespace {

// Policies, controls and states, bit for bit.
void expect_same_policy_bits(const LqSolution& a, const LqSolution& b, const std::string& where) {
  for (size_t t = 0; t < a.K.size(); ++t) {
    EXPECT_TRUE(a.K[t] == b.K[t]) << where << " K t " << t;
    EXPECT_TRUE(a.k[t] == b.k[t]) << where << " k t " << t;
    EXPECT_TRUE(a.u[t] == b.u[t]) << where << " u t " << t;
  }
  for (size_t t = 0; t < a.x.size(); ++t) EXPECT_TRUE(a.x[t] == b.x[t]) << where << " x t " << t;
}

// Everything a solve returns, compared bit for bit.
void expect_identical(const LqSolution& a, const LqSolution& b, const std::string& where) {
  ASSERT_EQ(a.status, b.status) << where;
  EXPECT_EQ(a.failed_stage, b.failed_stage) << where;
  EXPECT_EQ(a.failed_player, b.failed_player) << where;
  if (a.status != LqStatus::Ok) return;
  expect_same_policy_bits(a, b, where);
  for (size_t i = 0; i < a.mu.size(); ++i) {
    EXPECT_TRUE(a.mu[i] == b.mu[i]) << where << " mu player " << i;
    for (size_t t = 0; t < a.lambda[i].size(); ++t)
      EXPECT_TRUE(a.lambda[i][t] == b.lambda[i][t]) << where << " lambda player " << i;
    EXPECT_EQ(a.regularisation[i], b.regularisation[i]) << where;
  }
  EXPECT_EQ(a.regularised_stages, b.regularised_stages) << where;
  EXPECT_EQ(a.max_regularisation, b.max_regularisation) << where;
  EXPECT_EQ(a.min_pivot_ratio, b.min_pivot_ratio) << where;
  EXPECT_EQ(a.stationarity_residual, b.stationarity_residual) << where;
}

// resolve() after working-set changes (rows added and dropped at one knot, the terminal knot,
// no change, a failed solve and the step after it, another concept) against a full solve of
// the same game by a second solver instance: bit-identical results, and only the stages up to
// the last changed knot recomputed. A third instance resolves with LqRecovery::Deferred and
// recovers afterwards, players 0 and 2 first, then the rest: the same bits; so does an earlier
// solution recovered after a later resolve (its game's rows restored), and the resolves after
// that (the random dynamics are not double-integrator blocks: the recovery uses A + B K).
TEST(LqGame, ResolveAfterRowChangesIsBitIdenticalToAFullSolve) {
  for (bool block : {true, false}) {
    for (StageEquilibrium concept_kind :
         {StageEquilibrium::Nash, StageEquilibrium::ConstraintPreserving}) {
      for (unsigned seed = 400; seed < 404; ++seed) {
        std::mt19937 rng(seed);
        RandomGameSpec sp;
        sp.nx = 12;
        sp.m = {2, 2, 2};
        sp.horizon = 10;
        const Index T = sp.horizon;
        LqGameDims d = make_dims(sp, {3, 3, 3});
        for (Index a = 0; a < 3; ++a) d.agents.push_back({4 * a, 4, 2 * a, 2});
        LqGame g(d);
        testing::fill_random_game(rng, sp, g);
        make_block_diagonal(g, d.agents);
        testing::add_random_row(rng, g, 0, 3);
        testing::add_random_row(rng, g, 2, 6);
        LqSolverOptions opt;
        opt.exploit_block_structure = block;
        LqGameSolver inc(d), full(d), lazy(d);
        LqSolution si(d), sf(d), sl(d);
        const std::string tag = std::string(block ? "block " : "dense ") + to_string(concept_kind) +
                                " seed " + std::to_string(seed);
        const std::vector<char> first_two = {1, 0, 1};
        auto deferred = [&](const std::string& what) {
          lazy.resolve(g, concept_kind, opt, sl, LqRecovery::Deferred);
          if (sl.status != LqStatus::Ok) return;
          EXPECT_EQ(sl.recovered, (std::vector<char>{0, 0, 0})) << tag << " " << what;
          lazy.recover(g, sl, &first_two);
          EXPECT_EQ(sl.recovered, first_two) << tag << " " << what;
          for (size_t i : {size_t{0}, size_t{2}})
            EXPECT_TRUE(sl.mu[i] == sf.mu[i]) << tag << " " << what << " player " << i;
          lazy.recover(g, sl);
          expect_identical(sl, sf, tag + " " + what + " (deferred)");
        };
        // A first resolve has nothing to reuse: a full solve.
        inc.resolve(g, concept_kind, opt, si);
        full.solve(g, concept_kind, opt, sf);
        expect_identical(si, sf, tag + " first");
        EXPECT_EQ(inc.last_stages_computed(), T);

        // The first resolve must also be complete before the deferred twin starts.
        deferred("first");
        auto step = [&](const std::string& what, Index expect_stages) {
          inc.resolve(g, concept_kind, opt, si);
          full.solve(g, concept_kind, opt, sf);
          expect_identical(si, sf, tag + " " + what);
          EXPECT_EQ(inc.last_stages_computed(), expect_stages) << tag << " " << what;
          deferred(what);
        };
        testing::add_random_row(rng, g, 1, 5);  // a row added at knot 5: stages 5..0
        step("add at 5", 6);
        testing::add_random_row(rng, g, 0, 8);
        testing::add_random_row(rng, g, 2, 2);  // the last change is at knot 8
        step("add at 8 and 2", 9);
        // An earlier solution, left unrecovered, recovered after a later resolve.
        const LqGame g_kept = g;
        lazy.resolve(g, concept_kind, opt, sl, LqRecovery::Deferred);
        const LqSolution kept_full = sf;
        LqSolution kept = sl;
        --g.nrows[1][5];  // dropped again
        step("drop at 5", 6);
        lazy.recover(g_kept, kept);
        expect_identical(kept, kept_full, tag + " earlier solution recovered later");
        // A resolve that reuses every stage, recovering at once, after that recovery.
        lazy.resolve(g, concept_kind, opt, sl);
        expect_identical(sl, sf, tag + " resolve after recovering an earlier solution");
        step("no change", 0);
        testing::add_random_row(rng, g, 1, T);  // terminal row: the whole pass
        step("add at T", T);
        // An inconsistent pair at knot 4 (same gradient, other constant): the solve fails there
        // and the stages above it stay usable.
        {
          Index& n = g.nrows[0][4];
          testing::add_random_row(rng, g, 0, 4);
          g.rows[0][4].row(n) = g.rows[0][4].row(n - 1);
          g.rows[0][4](n, d.nx + d.nu) += 1.0;
          ++n;
        }
        step("inconsistent at 4", 1);
        EXPECT_EQ(si.status, LqStatus::Infeasible) << tag;
        g.nrows[0][4] -= 2;
        step("after the failure", 5);
        EXPECT_EQ(si.status, LqStatus::Ok) << tag;
        // Another concept or other options: nothing is reused.
        const StageEquilibrium other = concept_kind == StageEquilibrium::Nash
                                           ? StageEquilibrium::ConstraintPreserving
                                           : StageEquilibrium::Nash;
        inc.resolve(g, other, opt, si);
        full.solve(g, other, opt, sf);
        expect_identical(si, sf, tag + " other concept");
        EXPECT_EQ(inc.last_stages_computed(), T);
        LqSolverOptions tighter = opt;
        tighter.feasibility_tol *= 0.5;
        inc.resolve(g, other, tighter, si);
        full.solve(g, other, tighter, sf);
        expect_identical(si, sf, tag + " other options");
        EXPECT_EQ(inc.last_stages_computed(), T);
      }
    }
  }
}

// A game with block-diagonal 4 x 2 agents, a few rows, for the resolve() API tests.
LqGame resolve_test_game(std::mt19937& rng, LqGameDims& d) {
  RandomGameSpec sp;
  sp.nx = 12;
  sp.m = {2, 2, 2};
  sp.horizon = 10;
  d = make_dims(sp, {3, 3, 3});
  for (Index a = 0; a < 3; ++a) d.agents.push_back({4 * a, 4, 2 * a, 2});
  LqGame g(d);
  testing::fill_random_game(rng, sp, g);
  make_block_diagonal(g, d.agents);
  testing::add_random_row(rng, g, 0, 3);
  testing::add_random_row(rng, g, 2, 6);
  return g;
}

// resolve() reuses a previous solve only for the same game object at the same data revision:
// after LqGame::data_changed() (here a changed cost and initial state), for another game object
// with the same rows, and after an assignment of the game, it is a full solve, equal to a fresh
// solver's solve of the changed game (the reuse would have given the old game's policies).
TEST(LqGame, ResolveAfterDataChangedIsAFullSolve) {
  for (StageEquilibrium concept_kind :
       {StageEquilibrium::Nash, StageEquilibrium::ConstraintPreserving}) {
    std::mt19937 rng(410);
    LqGameDims d;
    LqGame g = resolve_test_game(rng, d);
    const Index T = d.horizon;
    const std::string tag = to_string(concept_kind);
    LqGameSolver inc(d);
    LqSolution si(d), sf(d);
    ASSERT_EQ(inc.solve(g, concept_kind, {}, si), LqStatus::Ok) << tag;
    // Only a row at knot 4 changes: the pass restarts there.
    testing::add_random_row(rng, g, 1, 4);
    ASSERT_EQ(inc.resolve(g, concept_kind, {}, si), LqStatus::Ok) << tag;
    EXPECT_EQ(inc.last_stages_computed(), 5) << tag;
    // A cost at stage 7 and x0 change, announced: every stage again.
    g.H[1][7].diagonal().array() += 0.5;
    g.x0(0) += 0.25;
    g.data_changed();
    ASSERT_EQ(inc.resolve(g, concept_kind, {}, si), LqStatus::Ok) << tag;
    EXPECT_EQ(inc.last_stages_computed(), T) << tag;
    LqGameSolver fresh(d);
    ASSERT_EQ(fresh.solve(g, concept_kind, {}, sf), LqStatus::Ok) << tag;
    expect_identical(si, sf, tag + " after data_changed");
    // Another game object (a copy with the same data and rows): a full solve.
    const LqGame copy = g;
    ASSERT_EQ(inc.resolve(copy, concept_kind, {}, si), LqStatus::Ok) << tag;
    EXPECT_EQ(inc.last_stages_computed(), T) << tag;
    expect_identical(si, sf, tag + " another object");
    // Back to g: another object than the last solve's, so again a full solve; then a resolve
    // without changes reuses everything.
    ASSERT_EQ(inc.resolve(g, concept_kind, {}, si), LqStatus::Ok) << tag;
    EXPECT_EQ(inc.last_stages_computed(), T) << tag;
    ASSERT_EQ(inc.resolve(g, concept_kind, {}, si), LqStatus::Ok) << tag;
    EXPECT_EQ(inc.last_stages_computed(), 0) << tag;
    // Assigning another game's data to g is a change of g's data.
    const std::uint64_t before = g.revision();
    LqGame other = g;
    other.A[2](0, 0) += 0.1;
    g = other;
    EXPECT_NE(g.revision(), before) << tag;
    ASSERT_EQ(inc.resolve(g, concept_kind, {}, si), LqStatus::Ok) << tag;
    EXPECT_EQ(inc.last_stages_computed(), T) << tag;
    ASSERT_EQ(fresh.solve(g, concept_kind, {}, sf), LqStatus::Ok) << tag;
    expect_identical(si, sf, tag + " after an assignment");
  }
}

// With check_resolve on, a resolve() of a game whose data changed without data_changed()
// throws instead of reusing value functions of other data; rows-only changes and announced
// changes pass. Off (the release default) the check costs nothing and is not made.
TEST(LqGame, ResolveChecksThatOnlyTheRowsChanged) {
  std::mt19937 rng(420);
  LqGameDims d;
  LqGame g = resolve_test_game(rng, d);
  LqGameSolver solver(d);
  solver.set_check_resolve(true);
  EXPECT_TRUE(solver.check_resolve());
  LqSolution sol(d);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  testing::add_random_row(rng, g, 0, 5);
  ASSERT_EQ(solver.resolve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  // Each kind of data, changed silently, is caught (and the same change announced is not).
  const std::vector<std::function<void(LqGame&)>> edits = {
      [](LqGame& h) { h.A[3](1, 1) += 1e-3; }, [](LqGame& h) { h.B[0](2, 0) += 1e-3; },
      [](LqGame& h) { h.c[9](0) += 1e-3; },    [](LqGame& h) { h.H[2][4](0, 0) += 1e-3; },
      [](LqGame& h) { h.q[1][0](5) += 1e-3; }, [](LqGame& h) { h.HT[0](3, 3) += 1e-3; },
      [](LqGame& h) { h.qT[2](1) += 1e-3; },   [](LqGame& h) { h.x0(7) += 1e-3; }};
  for (size_t e = 0; e < edits.size(); ++e) {
    edits[e](g);
    EXPECT_THROW(solver.resolve(g, StageEquilibrium::Nash, {}, sol), std::logic_error) << e;
    g.data_changed();
    EXPECT_EQ(solver.resolve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok) << e;
    EXPECT_EQ(solver.last_stages_computed(), d.horizon) << e;
  }
  // Turned on after a solve that kept no fingerprint: nothing to compare, no false alarm.
  LqGameSolver late(d);
  late.set_check_resolve(false);
  ASSERT_EQ(late.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  late.set_check_resolve(true);
  EXPECT_EQ(late.resolve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  EXPECT_EQ(late.last_stages_computed(), 0);
}

// The product path is chosen per problem shape (and options): dense dynamics or the option off
// -> Dense; block-diagonal agents of mixed sizes -> AgentBlocks; 4 x 2 agents -> Blocks4x2,
// and DoubleIntegrator when every block has the double-integrator zeros (unless
// exploit_block_sparsity is off). Every path gives the dense products' policies to rounding.
TEST(LqGame, ProductPathFollowsTheProblemShape) {
  std::mt19937 rng(430);
  LqGameDims d;
  LqGame g = resolve_test_game(rng, d);
  LqGameSolver solver(d);
  LqSolution ref(d), sol(d);
  LqSolverOptions dense_opt, no_sparsity;
  dense_opt.exploit_block_structure = false;
  no_sparsity.exploit_block_sparsity = false;
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, dense_opt, ref), LqStatus::Ok);
  EXPECT_EQ(solver.products(), LqProducts::Dense);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  EXPECT_EQ(solver.products(), LqProducts::Blocks4x2);
  for (size_t t = 0; t < sol.K.size(); ++t) EXPECT_LT(rel(sol.K[t], ref.K[t]), 1e-10) << t;
  testing::fill_double_integrator_dynamics(rng, g, /*euler=*/false, /*perturb=*/true);
  g.data_changed();
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, dense_opt, ref), LqStatus::Ok);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  EXPECT_EQ(solver.products(), LqProducts::DoubleIntegrator);
  for (size_t t = 0; t < sol.K.size(); ++t) EXPECT_LT(rel(sol.K[t], ref.K[t]), 1e-10) << t;
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, no_sparsity, sol), LqStatus::Ok);
  EXPECT_EQ(solver.products(), LqProducts::Blocks4x2);
  // Mixed agent sizes: the dynamic-size block kernels.
  RandomGameSpec sp;
  sp.nx = 9;
  sp.m = {1, 2};
  sp.horizon = 5;
  LqGameDims dm = make_dims(sp, {1, 1});
  dm.agents = {{0, 4, 0, 1}, {4, 5, 1, 2}};
  LqGame gm(dm);
  testing::fill_random_game(rng, sp, gm);
  make_block_diagonal(gm, dm.agents);
  LqGameSolver mixed(dm);
  LqSolution a(dm), b(dm);
  ASSERT_EQ(mixed.solve(gm, StageEquilibrium::Nash, dense_opt, b), LqStatus::Ok);
  ASSERT_EQ(mixed.solve(gm, StageEquilibrium::Nash, {}, a), LqStatus::Ok);
  EXPECT_EQ(mixed.products(), LqProducts::AgentBlocks);
  for (size_t t = 0; t < a.K.size(); ++t) EXPECT_LT(rel(a.K[t], b.K[t]), 1e-10) << t;
  // Coupled dynamics despite declared agents: dense.
  gm.A[2](0, 6) = 0.3;
  gm.data_changed();
  ASSERT_EQ(mixed.solve(gm, StageEquilibrium::Nash, {}, a), LqStatus::Ok);
  EXPECT_EQ(mixed.products(), LqProducts::Dense);
}

// The backward pass and rollout bit for bit; costates and multipliers to rounding (the
// recovery applies Abar' = A' + K_{-i}' B_{-i}' instead of (A + B K)' - K_i' B_i').
void expect_same_policy(const LqSolution& a, const LqSolution& b, const std::string& where) {
  ASSERT_EQ(a.status, b.status) << where;
  if (a.status != LqStatus::Ok) return;
  expect_same_policy_bits(a, b, where);
  for (size_t i = 0; i < a.mu.size(); ++i) {
    EXPECT_LT(rel(a.mu[i], b.mu[i]), 1e-10) << where << " mu player " << i;
    for (size_t t = 0; t < a.lambda[i].size(); ++t)
      EXPECT_LT(rel(a.lambda[i][t], b.lambda[i][t]), 1e-10) << where << " lambda player " << i;
  }
  EXPECT_NEAR(a.stationarity_residual, b.stationarity_residual, 1e-10) << where;
}

// A game whose agents are double-integrator blocks (3 players, rows of player 1 free at knot 6),
// under both concepts: the double-integrator path is taken and gives the block kernels'
// (`block_path`) policies and trajectory bit for bit, their multipliers to rounding, the dense
// products' results and the best responses; so does resolve() after a row change.
void expect_double_integrator_path(std::mt19937& rng, LqGame& g, LqProducts block_path,
                                   const std::string& what) {
  const LqGameDims& d = g.dims;
  LqSolverOptions blocks, dense;
  blocks.exploit_block_sparsity = false;
  dense.exploit_block_structure = false;
  for (StageEquilibrium concept_kind :
       {StageEquilibrium::Nash, StageEquilibrium::ConstraintPreserving}) {
    const std::string tag = std::string(to_string(concept_kind)) + " " + what;
    LqGameSolver solver(d), inc(d);
    LqSolution sparse(d), blk(d), ref(d), si(d);
    ASSERT_EQ(solver.solve(g, concept_kind, {}, sparse), LqStatus::Ok) << tag;
    EXPECT_EQ(solver.products(), LqProducts::DoubleIntegrator) << tag;
    ASSERT_EQ(solver.solve(g, concept_kind, blocks, blk), LqStatus::Ok) << tag;
    EXPECT_EQ(solver.products(), block_path) << tag;
    ASSERT_EQ(solver.solve(g, concept_kind, dense, ref), LqStatus::Ok) << tag;
    expect_same_policy(sparse, blk, tag + " sparse vs block kernels");
    for (Index t = 0; t <= d.horizon; ++t)
      EXPECT_LT(rel(sparse.x[static_cast<size_t>(t)], ref.x[static_cast<size_t>(t)]), 1e-10) << tag;
    for (size_t i = 0; i < sparse.mu.size(); ++i)
      EXPECT_LT(rel(sparse.mu[i], ref.mu[i]), 1e-8) << tag;
    if (concept_kind == StageEquilibrium::Nash) expect_best_responses(g, sparse, 1e-6);
    // resolve() on the sparse path after a row change: still the block kernels' result.
    inc.solve(g, concept_kind, {}, si);
    testing::add_random_row(rng, g, 1, 6);
    inc.resolve(g, concept_kind, {}, si);
    ASSERT_EQ(solver.solve(g, concept_kind, blocks, blk), LqStatus::Ok) << tag;
    expect_same_policy(si, blk, tag + " resolve");
    --g.nrows[1][6];
  }
}

// Double-integrator agent blocks (exploit_block_sparsity): random values in the pattern's
// positions, zero-order hold and explicit Euler (B_jj(0, 0) = B_jj(1, 1) = 0). The sparse
// kernels must give the dense 4 x 2 block kernels' policies and trajectory bit for bit (they
// add the same non-zero terms) and their multipliers to rounding, agree with the dense
// products and pass the best-response check. A block that leaves the pattern at one stage
// sends the whole solve to the block kernels (bit for bit, multipliers included).
TEST(LqGame, DoubleIntegratorBlocksMatchTheBlockKernels) {
  for (unsigned seed = 500; seed < 506; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 12;
    sp.m = {2, 2, 2};
    sp.horizon = 10;
    LqGameDims d = make_dims(sp, {3, 3, 3});
    for (Index a = 0; a < 3; ++a) d.agents.push_back({4 * a, 4, 2 * a, 2});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::fill_double_integrator_dynamics(rng, g, /*euler=*/seed % 2 == 1, /*perturb=*/true);
    testing::add_random_row(rng, g, 0, 3);
    testing::add_random_row(rng, g, 0, 8);
    testing::add_random_row(rng, g, 1, 5);
    // Seeds 503-505: player 1 without rows (its costates come from the recovery's first pass).
    if (seed >= 503) --g.nrows[1][5];
    testing::add_random_row(rng, g, 2, 2);
    testing::add_random_row(rng, g, 2, sp.horizon);
    LqSolverOptions blocks;
    blocks.exploit_block_sparsity = false;
    expect_double_integrator_path(rng, g, LqProducts::Blocks4x2, "seed " + std::to_string(seed));
    // One entry outside the pattern (each of the 10 of agent 1's A_jj and the 4 of its B_jj,
    // at stage 4): block kernels throughout (the double-integrator kernels would ignore it).
    const std::vector<std::pair<Index, Index>> off_a = {{0, 1}, {0, 3}, {1, 0}, {1, 2}, {2, 0},
                                                        {2, 1}, {2, 3}, {3, 0}, {3, 1}, {3, 2}};
    const std::vector<std::pair<Index, Index>> off_b = {{0, 1}, {1, 0}, {2, 1}, {3, 0}};
    for (size_t e = 0; e < off_a.size() + off_b.size(); ++e) {
      LqGame h = g;
      const bool in_a = e < off_a.size();
      const auto [r, c] = in_a ? off_a[e] : off_b[e - off_a.size()];
      if (in_a)
        h.A[4](4 + r, 4 + c) = 0.05;
      else
        h.B[4](4 + r, 2 + c) = 0.05;
      const std::string where = std::string(in_a ? "A" : "B") + "(" + std::to_string(r) + ", " +
                                std::to_string(c) + ") seed " + std::to_string(seed);
      LqGameSolver solver(d);
      LqSolution a(d), b(d);
      ASSERT_EQ(solver.solve(h, StageEquilibrium::Nash, {}, a), LqStatus::Ok) << where;
      ASSERT_EQ(solver.solve(h, StageEquilibrium::Nash, blocks, b), LqStatus::Ok) << where;
      expect_identical(a, b, "outside the pattern at " + where);
      expect_best_responses(h, a, 1e-6);
    }
  }
}

// Double-integrator agents with idle controls after their first two (an elastic game's slacks:
// zero columns of B, costs and rows on them like any control's): the double-integrator path is
// taken and gives the block kernels' policies and trajectory bit for bit, their multipliers to
// rounding, the dense products' results and the best responses; through resolve() too. One
// non-zero entry in an idle column sends the solve to the block kernels.
TEST(LqGame, DoubleIntegratorBlocksWithIdleControls) {
  for (unsigned seed = 700; seed < 704; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 12;
    sp.m = {3, 2, 4};  // idle controls: 1, 0, 2
    sp.horizon = 10;
    LqGameDims d = make_dims(sp, {3, 3, 3});
    for (Index a = 0, u = 0; a < 3; u += sp.m[static_cast<size_t>(a)], ++a)
      d.agents.push_back({4 * a, 4, u, sp.m[static_cast<size_t>(a)]});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::fill_double_integrator_dynamics(rng, g, /*euler=*/seed % 2 == 1, /*perturb=*/true);
    testing::add_random_row(rng, g, 0, 3);
    testing::add_random_row(rng, g, 0, 8);
    testing::add_random_row(rng, g, 2, 2);
    testing::add_random_row(rng, g, 2, 5);
    testing::add_random_row(rng, g, 1, sp.horizon);
    LqSolverOptions blocks;
    blocks.exploit_block_sparsity = false;
    expect_double_integrator_path(rng, g, LqProducts::AgentBlocks, "seed " + std::to_string(seed));
    // An idle column that moves a state (agent 2's last control, at stage 4, each row of the
    // agent): block kernels throughout.
    for (Index r = 0; r < 4; ++r) {
      LqGame h = g;
      h.B[4](8 + r, 8) = 0.05;
      const std::string where = "B(" + std::to_string(8 + r) + ", 8) seed " + std::to_string(seed);
      LqGameSolver solver(d);
      LqSolution a(d), b(d);
      ASSERT_EQ(solver.solve(h, StageEquilibrium::Nash, {}, a), LqStatus::Ok) << where;
      EXPECT_EQ(solver.products(), LqProducts::AgentBlocks) << where;
      ASSERT_EQ(solver.solve(h, StageEquilibrium::Nash, blocks, b), LqStatus::Ok) << where;
      expect_identical(a, b, "idle column used at " + where);
      expect_best_responses(h, a, 1e-6);
    }
  }
}

// The value updates over the live controls and the policy's block pattern against the full
// update (exploit_idle_controls off): bit for bit under both concepts and through resolve()
// (a row of player 0 added at knot `knot`), the pattern used in at least `min_live`
// player-stages, and the best responses.
void expect_live_updates_are_the_full_ones(std::mt19937& rng, LqGame& g, Index min_live, Index knot,
                                           const std::string& what) {
  const LqGameDims& d = g.dims;
  LqSolverOptions full;
  full.exploit_idle_controls = false;
  for (StageEquilibrium concept_kind :
       {StageEquilibrium::Nash, StageEquilibrium::ConstraintPreserving}) {
    const std::string tag = std::string(to_string(concept_kind)) + " " + what;
    LqGameSolver solver(d), ref_solver(d);
    LqSolution live(d), ref(d);
    ASSERT_EQ(solver.solve(g, concept_kind, {}, live), LqStatus::Ok) << tag;
    EXPECT_EQ(solver.products(), LqProducts::DoubleIntegrator) << tag;
    ASSERT_EQ(ref_solver.solve(g, concept_kind, full, ref), LqStatus::Ok) << tag;
    EXPECT_GE(solver.last_live_updates(), min_live) << tag;
    EXPECT_EQ(ref_solver.last_live_updates(), 0) << tag;
    expect_identical(live, ref, tag);
    if (concept_kind == StageEquilibrium::Nash) expect_best_responses(g, live, 1e-6);
    testing::add_random_row(rng, g, 0, knot);  // resolve() from the stages after `knot`
    ASSERT_EQ(solver.resolve(g, concept_kind, {}, live), LqStatus::Ok) << tag;
    EXPECT_EQ(solver.last_stages_computed(), knot + 1) << tag;
    ASSERT_EQ(ref_solver.solve(g, concept_kind, full, ref), LqStatus::Ok) << tag;
    expect_identical(live, ref, tag + " resolve");
    --g.nrows[0][static_cast<size_t>(knot)];
  }
}

// Zeroes player i's stage and terminal costs outside agent i's block (4 states from 4 i, its
// controls from u0): a replica's cost.
void make_cost_local(LqGame& g, Index i, Index u0, Index mi) {
  const Index nx = g.dims.nx, nu = g.dims.nu;
  const auto s = static_cast<size_t>(i);
  auto outside = [&](Index j) {
    const bool xs = j >= 4 * i && j < 4 * i + 4, us = j >= nx + u0 && j < nx + u0 + mi;
    return !(xs || us);
  };
  for (size_t t = 0; t < g.H[s].size(); ++t)
    for (Index j = 0; j < nx + nu; ++j)
      if (outside(j)) {
        g.H[s][t].row(j).setZero();
        g.H[s][t].col(j).setZero();
        g.q[s][t](j) = 0.0;
      }
  for (Index j = 0; j < nx; ++j)
    if (outside(j)) {
      g.HT[s].row(j).setZero();
      g.HT[s].col(j).setZero();
      g.qT[s](j) = 0.0;
    }
}

// Idle controls (zero columns of B) whose cost is their own diagonal entry in their owner's H
// and nothing else (an elastic game's slacks): their policy rows are zero except at the knots
// where a row of their owner involves them (a soft row in the working set), and the value
// updates leave them out.
TEST(LqGame, ValueUpdatesLeaveOutIdleControlsWithZeroPolicyRows) {
  for (unsigned seed = 720; seed < 724; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 12;
    sp.m = {3, 2, 4};
    sp.horizon = 10;
    LqGameDims d = make_dims(sp, {3, 3, 3});
    for (Index a = 0, u = 0; a < 3; u += sp.m[static_cast<size_t>(a)], ++a)
      d.agents.push_back({4 * a, 4, u, sp.m[static_cast<size_t>(a)]});
    const Index nx = d.nx;
    const std::vector<std::pair<Index, Index>> idle{{2, 0}, {7, 2}, {8, 2}};  // control, owner
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::fill_double_integrator_dynamics(rng, g, /*euler=*/seed % 2 == 1, /*perturb=*/true);
    for (Index i = 0; i < 3; ++i)
      for (Index t = 0; t < sp.horizon; ++t) {
        Matrix& H = g.H[static_cast<size_t>(i)][static_cast<size_t>(t)];
        for (const auto& [j, owner] : idle) {
          const double h = std::abs(H(nx + j, nx + j)) + 0.5;
          H.row(nx + j).setZero();
          H.col(nx + j).setZero();
          if (owner == i) H(nx + j, nx + j) = h;
        }
      }
    testing::add_random_row(rng, g, 0, 3);  // involves idle control 2 at knot 3
    testing::add_random_row(rng, g, 2, 5);  // 7 and 8 at knot 5
    testing::add_random_row(rng, g, 1, 7);
    testing::add_random_row(rng, g, 2, 8);
    g.rows[2][8].block(0, nx + 7, 1, 2).setZero();  // a row of agent 2 that leaves them idle
    testing::add_random_row(rng, g, 0, sp.horizon);
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
    for (Index t = 0; t < sp.horizon; ++t) {  // zero away from knots 3 and 5, not at them
      const auto& K = sol.K[static_cast<size_t>(t)];
      EXPECT_EQ(K.row(2).isZero(0.0), t != 3) << seed << " t " << t;
      EXPECT_EQ(K.row(7).isZero(0.0) && K.row(8).isZero(0.0), t != 5) << seed << " t " << t;
    }
    expect_live_updates_are_the_full_ones(rng, g, 3 * (sp.horizon - 2), 6,
                                          "seed " + std::to_string(seed));
  }
}

// Replicas whose costs read only their own agent and no row couples them to the others: their
// policy rows are zero outside their own block, the ego's are not, and the value updates
// follow that block pattern (an ego and five replicas, one of them coupled from knot 4 back).
TEST(LqGame, ValueUpdatesFollowThePolicysBlockPattern) {
  for (unsigned seed = 740; seed < 744; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 24;
    sp.m = {2, 2, 2, 2, 2, 2};
    sp.horizon = 9;
    LqGameDims d = make_dims(sp, {3, 3, 3, 3, 3, 3});
    for (Index a = 0; a < 6; ++a) d.agents.push_back({4 * a, 4, 2 * a, 2});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    testing::fill_double_integrator_dynamics(rng, g, /*euler=*/seed % 2 == 0, /*perturb=*/true);
    for (Index i = 1; i < 6; ++i) make_cost_local(g, i, 2 * i, 2);
    testing::add_random_row(rng, g, 0, 2);
    testing::add_random_row(rng, g, 1, 4);  // couples replica 1 to every state
    LqGameSolver solver(d);
    LqSolution sol(d);
    ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
    const Matrix& K = sol.K[7];  // after the coupling row: replica 3 reads only its own block
    EXPECT_TRUE(K.block(6, 0, 2, 12).isZero(0.0) && K.block(6, 16, 2, 8).isZero(0.0)) << seed;
    EXPECT_FALSE(K.block(6, 12, 2, 4).isZero(0.0)) << seed;
    expect_live_updates_are_the_full_ones(rng, g, sp.horizon - 5, 5,
                                          "seed " + std::to_string(seed));
  }
}

// Replica-like players: H^i and the terminal cost zero outside the player's own agent block
// (player 0, the "ego", keeps a dense cost). Player 2 has no rows, so its value function stays
// in its block over the whole horizon; player 1 has a row coupling it to the others at knot 4
// (its value function is dense from there back); player 3 a row on its own state only. The
// block-only value update gives the full update's results bit for bit, under both concepts and
// through resolve(), and the equilibrium is the best response.
TEST(LqGame, LocalPlayersValueUpdateMatchesTheFullUpdate) {
  for (unsigned seed = 600; seed < 606; ++seed) {
    std::mt19937 rng(seed);
    RandomGameSpec sp;
    sp.nx = 16;
    sp.m = {2, 2, 2, 2};
    sp.horizon = 10;
    sp.coupled_costs = true;
    LqGameDims d = make_dims(sp, {3, 3, 3, 3});
    for (Index a = 0; a < 4; ++a) d.agents.push_back({4 * a, 4, 2 * a, 2});
    LqGame g(d);
    testing::fill_random_game(rng, sp, g);
    const Index nx = d.nx, nu = d.nu;
    testing::fill_double_integrator_dynamics(rng, g, /*euler=*/false, /*perturb=*/false);
    // Players 1-3: costs local to their own agent (state 4i..4i+3, control 2i, 2i+1).
    for (Index i = 1; i < 4; ++i) make_cost_local(g, i, 2 * i, 2);
    testing::add_random_row(rng, g, 0, 3);
    testing::add_random_row(rng, g, 1, 4);  // couples player 1 to every state
    {
      Index& nr = g.nrows[3][6];
      Matrix& rows = g.rows[3][6];
      rows.row(nr).setZero();
      rows(nr, 12) = 1.0;        // player 3's own lateral position ...
      rows(nr, nx + 6) = 0.5;    // ... and control
      rows(nr, nx + nu) = -0.2;  // = 0.2
      ++nr;
    }
    LqSolverOptions full;
    full.exploit_local_players = false;
    for (StageEquilibrium concept_kind :
         {StageEquilibrium::Nash, StageEquilibrium::ConstraintPreserving}) {
      const std::string tag =
          std::string(to_string(concept_kind)) + " seed " + std::to_string(seed);
      LqGameSolver solver(d), ref_solver(d);
      LqSolution loc(d), ref(d);
      ASSERT_EQ(solver.solve(g, concept_kind, {}, loc), LqStatus::Ok) << tag;
      ASSERT_EQ(ref_solver.solve(g, concept_kind, full, ref), LqStatus::Ok) << tag;
      // Player 2 at every stage, player 1 after its row, player 3 after its own row at least.
      EXPECT_GE(solver.last_local_updates(), sp.horizon + (sp.horizon - 5) + (sp.horizon - 7))
          << tag;
      EXPECT_EQ(ref_solver.last_local_updates(), 0) << tag;
      expect_identical(loc, ref, tag);
      if (concept_kind == StageEquilibrium::Nash) expect_best_responses(g, loc, 1e-6);
      // resolve() after a row change (player 2 gets one at knot 7: local again before it).
      testing::add_random_row(rng, g, 2, 7);
      ASSERT_EQ(solver.resolve(g, concept_kind, {}, loc), LqStatus::Ok) << tag;
      ASSERT_EQ(ref_solver.solve(g, concept_kind, full, ref), LqStatus::Ok) << tag;
      expect_identical(loc, ref, tag + " resolve");
      --g.nrows[2][7];
    }
  }
}

// Phase times are bookkeeping (never asserted against a speed): each phase of a successful
// solve is counted, and a solve that fails in the backward pass has no rollout or multipliers.
TEST(LqGame, PhaseTimesCoverTheSolveAndAFailureEndsInTheBackwardPass) {
  std::mt19937 rng(77);
  RandomGameSpec sp;
  sp.nx = 8;
  sp.m = {2, 2};
  sp.horizon = 6;
  LqGameDims d = make_dims(sp, {2, 2});
  LqGame g(d);
  testing::fill_random_game(rng, sp, g);
  testing::add_random_row(rng, g, 0, 3);
  LqGameSolver solver(d);
  LqSolution sol(d);
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Ok);
  const auto ok = solver.last_phase_times();
  EXPECT_GT(ok.backward, 0.0);
  EXPECT_GE(ok.rollout, 0.0);
  EXPECT_GT(ok.multipliers, 0.0);
  // The same row twice with another constant: inconsistent at knot 3.
  Index& n = g.nrows[0][3];
  g.rows[0][3].row(n) = g.rows[0][3].row(n - 1);
  g.rows[0][3](n, d.nx + d.nu) += 1.0;
  ++n;
  ASSERT_EQ(solver.solve(g, StageEquilibrium::Nash, {}, sol), LqStatus::Infeasible);
  const auto failed = solver.last_phase_times();
  EXPECT_GT(failed.backward, 0.0);
  EXPECT_EQ(failed.rollout, 0.0);
  EXPECT_EQ(failed.multipliers, 0.0);
}

}  // namespace
}  // namespace mhgame::planner
