#pragma once
// Test helpers: random LQ games and independent dense oracles (whole-trajectory KKT solves).
#include <Eigen/Dense>
#include <random>
#include <vector>

#include "planner/lq_game.hpp"

namespace mhgame::planner::testing {

inline Matrix random_matrix(std::mt19937& rng, Index r, Index c, double scale = 1.0) {
  std::normal_distribution<double> nd(0.0, scale);
  Matrix M(r, c);
  for (Index i = 0; i < r; ++i)
    for (Index j = 0; j < c; ++j) M(i, j) = nd(rng);
  return M;
}

inline Matrix random_spd(std::mt19937& rng, Index n, double min_eig) {
  Matrix G = random_matrix(rng, n, n, 0.5);
  return G * G.transpose() + min_eig * Matrix::Identity(n, n);
}

// A random LQ game: N players with m_i controls each, joint nx.
struct RandomGameSpec {
  Index nx = 4;
  std::vector<Index> m = {1, 1};
  Index horizon = 6;
  bool coupled_costs = true;  // players' costs depend on others' controls / shared state
  double dyn_scale = 0.3;
};

inline LqGameDims make_dims(const RandomGameSpec& sp, const std::vector<Index>& caps) {
  LqGameDims d;
  d.nx = sp.nx;
  d.horizon = sp.horizon;
  Index off = 0;
  for (Index mi : sp.m) {
    d.u_off.push_back(off);
    d.u_dim.push_back(mi);
    off += mi;
  }
  d.nu = off;
  d.row_cap = caps;
  return d;
}

inline void fill_random_game(std::mt19937& rng, const RandomGameSpec& sp, LqGame& g) {
  const Index nx = g.dims.nx, nu = g.dims.nu, T = g.dims.horizon, N = g.dims.num_players();
  for (Index t = 0; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    g.A[ts] = Matrix::Identity(nx, nx) + random_matrix(rng, nx, nx, sp.dyn_scale);
    g.B[ts] = random_matrix(rng, nx, nu, 0.7);
    g.c[ts] = random_matrix(rng, nx, 1, 0.2);
    for (Index i = 0; i < N; ++i) {
      const auto s = static_cast<size_t>(i);
      Matrix H = Matrix::Zero(nx + nu, nx + nu);
      // PSD state part, PD own-control part, optional coupling.
      H.topLeftCorner(nx, nx) = random_spd(rng, nx, 0.1);
      const Index o = g.dims.u_off[s], mi = g.dims.u_dim[s];
      if (sp.coupled_costs) {
        Matrix Z = random_matrix(rng, nx + nu, nx + nu, 0.3);
        H += Z * Z.transpose();
      }
      H.block(nx + o, nx + o, mi, mi) += random_spd(rng, mi, 1.0);
      g.H[s][ts] = H;
      g.q[s][ts] = random_matrix(rng, nx + nu, 1, 1.0);
    }
  }
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    g.HT[s] = random_spd(rng, nx, 0.1);
    g.qT[s] = random_matrix(rng, nx, 1, 1.0);
  }
  g.x0 = random_matrix(rng, nx, 1, 1.0);
}

// Double-integrator dynamics for every agent block of g.dims.agents (4 states, 2 controls): a
// random step dt per agent and stage, the diagonal of A_jj near 1; zero-order hold, or explicit
// Euler (B_jj's position rows zero). `perturb` adds small noise to some entries (the pattern,
// not the values, is what the solver's double-integrator kernels rely on).
inline void fill_double_integrator_dynamics(std::mt19937& rng, LqGame& g, bool euler,
                                            bool perturb) {
  std::uniform_real_distribution<double> unif(-0.2, 0.2);
  for (size_t t = 0; t < g.A.size(); ++t) {
    g.A[t].setZero();
    g.B[t].setZero();
    for (const auto& a : g.dims.agents) {
      const Index x = a.x_off, u = a.u_off;
      const double dt = 0.3 + unif(rng);
      for (Index r = 0; r < 4; ++r) g.A[t](x + r, x + r) = 1.0 + 0.1 * unif(rng);
      g.A[t](x, x + 2) = dt;
      g.A[t](x + 1, x + 3) = dt + (perturb ? 0.1 * unif(rng) : 0.0);
      g.B[t](x, u) = euler ? 0.0 : 0.5 * dt * dt;
      if (!euler) g.B[t](x + 1, u + 1) = 0.5 * dt * dt + (perturb ? 0.01 * unif(rng) : 0.0);
      g.B[t](x + 2, u) = dt;
      g.B[t](x + 3, u + 1) = dt + (perturb ? 0.1 * unif(rng) : 0.0);
    }
  }
}

// Adds a random row for player i at knot t (uses only player i's control, none at t = T).
inline void add_random_row(std::mt19937& rng, LqGame& g, Index i, Index t) {
  const Index nx = g.dims.nx, nu = g.dims.nu, T = g.dims.horizon;
  const auto s = static_cast<size_t>(i);
  Index& nr = g.nrows[s][static_cast<size_t>(t)];
  Matrix& rows = g.rows[s][static_cast<size_t>(t)];
  rows.row(nr).setZero();
  rows.row(nr).head(nx) = random_matrix(rng, 1, nx, 1.0);
  if (t < T) {
    const Index o = g.dims.u_off[s], mi = g.dims.u_dim[s];
    rows.row(nr).segment(nx + o, mi) = random_matrix(rng, 1, mi, 1.0);
  }
  rows(nr, nx + nu) = random_matrix(rng, 1, 1, 1.0)(0, 0);
  ++nr;
}

// Best response of player i to the others' affine policies (K, k from `sol`), by a dense KKT
// solve of player i's whole-trajectory equality-constrained QP from x0. Returns false if
// the KKT matrix is singular. Outputs x (T+1), u^i (T), and the multipliers of player i's rows.
struct BestResponse {
  std::vector<Vector> x, ui;
  Matrix mu;  // row_cap x (T+1)
};

inline bool best_response(const LqGame& g, const LqSolution& sol, Index i, BestResponse& br) {
  const Index nx = g.dims.nx, nu = g.dims.nu, T = g.dims.horizon;
  const auto s = static_cast<size_t>(i);
  const Index o = g.dims.u_off[s], mi = g.dims.u_dim[s];
  // Variables: x_1..x_T (T nx), u^i_0..u^i_{T-1} (T mi). Equalities: dynamics (T nx), rows.
  Index nrow_total = 0;
  for (Index t = 0; t <= T; ++t) nrow_total += g.nrows[s][static_cast<size_t>(t)];
  const Index nv = T * nx + T * mi, ne = T * nx + nrow_total;
  Matrix Hq = Matrix::Zero(nv, nv);
  Vector gq = Vector::Zero(nv);
  Matrix Ae = Matrix::Zero(ne, nv);
  Vector be = Vector::Zero(ne);
  auto xcol = [&](Index t) { return (t - 1) * nx; };  // t >= 1
  auto ucol = [&](Index t) { return T * nx + t * mi; };
  // Maps z_t = [x_t; u_t] = Sx x_t + Su u^i_t + z0 with u^{-i} = K_{-i} x + k_{-i}.
  Index erow = 0;
  for (Index t = 0; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    Matrix Sx = Matrix::Zero(nx + nu, nx), Su = Matrix::Zero(nx + nu, mi);
    Vector z0 = Vector::Zero(nx + nu);
    Sx.topRows(nx).setIdentity();
    Sx.bottomRows(nu) = sol.K[ts];
    Sx.block(nx + o, 0, mi, nx).setZero();
    z0.tail(nu) = sol.k[ts];
    z0.segment(nx + o, mi).setZero();
    Su.block(nx + o, 0, mi, mi).setIdentity();
    const Matrix& H = g.H[s][ts];
    const Vector& q = g.q[s][ts];
    // Cost 1/2 z'Hz + q'z in terms of (x_t, u_t^i); x_0 fixed.
    const Matrix Hxx = Sx.transpose() * H * Sx, Hxu = Sx.transpose() * H * Su,
                 Huu = Su.transpose() * H * Su;
    const Vector gx = Sx.transpose() * (H * z0 + q), gu = Su.transpose() * (H * z0 + q);
    if (t >= 1) {
      Hq.block(xcol(t), xcol(t), nx, nx) += Hxx;
      Hq.block(xcol(t), ucol(t), nx, mi) += Hxu;
      Hq.block(ucol(t), xcol(t), mi, nx) += Hxu.transpose();
      gq.segment(xcol(t), nx) += gx;
    } else {
      gq.segment(ucol(t), mi) += gu + Hxu.transpose() * g.x0;
    }
    Hq.block(ucol(t), ucol(t), mi, mi) += Huu;
    if (t >= 1) gq.segment(ucol(t), mi) += gu;
    // Dynamics: x_{t+1} = A x_t + B (Sx_u x_t + Su_u u + z0_u) + c.
    const Matrix Acl = g.A[ts] + g.B[ts] * Sx.bottomRows(nu);
    const Matrix Bi = g.B[ts] * Su.bottomRows(nu);
    const Vector ccl = g.c[ts] + g.B[ts] * z0.tail(nu);
    Ae.block(erow, xcol(t + 1), nx, nx) = Matrix::Identity(nx, nx);
    Ae.block(erow, ucol(t), nx, mi) = -Bi;
    if (t >= 1)
      Ae.block(erow, xcol(t), nx, nx) = -Acl;
    else
      be.segment(erow, nx) += Acl * g.x0;
    be.segment(erow, nx) += ccl;
    erow += nx;
  }
  {
    Hq.block(xcol(T), xcol(T), nx, nx) += g.HT[s];
    gq.segment(xcol(T), nx) += g.qT[s];
  }
  std::vector<std::pair<Index, Index>> rowid;
  for (Index t = 0; t <= T; ++t) {
    const auto ts = static_cast<size_t>(t);
    for (Index r = 0; r < g.nrows[s][ts]; ++r) {
      const auto row = g.rows[s][ts].row(r);
      // C x_t + D u^i_t + e = 0.
      if (t >= 1)
        Ae.block(erow, xcol(t), 1, nx) = row.head(nx);
      else
        be(erow) -= row.head(nx).dot(g.x0);
      if (t < T) Ae.block(erow, ucol(t), 1, mi) = row.segment(nx + o, mi);
      be(erow) -= row(nx + nu);
      rowid.push_back({r, t});
      ++erow;
    }
  }
  // KKT: [Hq Ae'; Ae 0] [z; -nu] = [-gq; be]: stationarity Hq z + gq - Ae' nu = 0.
  Matrix KKT = Matrix::Zero(nv + ne, nv + ne);
  KKT.topLeftCorner(nv, nv) = Hq;
  KKT.topRightCorner(nv, ne) = -Ae.transpose();
  KKT.bottomLeftCorner(ne, nv) = Ae;
  Vector rhs(nv + ne);
  rhs.head(nv) = -gq;
  rhs.tail(ne) = be;
  Eigen::PartialPivLU<Matrix> lu(KKT);
  const Vector sln = lu.solve(rhs);
  // Singular (or badly conditioned) KKT: the oracle has no unique answer.
  if (!sln.allFinite() || (KKT * sln - rhs).norm() > 1e-8 * (1.0 + rhs.norm())) return false;
  br.x.assign(static_cast<size_t>(T + 1), Vector::Zero(nx));
  br.ui.assign(static_cast<size_t>(T), Vector::Zero(mi));
  br.x[0] = g.x0;
  for (Index t = 1; t <= T; ++t) br.x[static_cast<size_t>(t)] = sln.segment(xcol(t), nx);
  for (Index t = 0; t < T; ++t) br.ui[static_cast<size_t>(t)] = sln.segment(ucol(t), mi);
  br.mu = Matrix::Zero(g.dims.row_cap[s], T + 1);
  // Multipliers nu on the rows correspond to our mu on rows C x + D u + e = 0 with the sign of
  // the Lagrangian J - mu' row: stationarity grad J - A_e' nu = 0 with A_e z = b_e <=> row = 0.
  for (size_t j = 0; j < rowid.size(); ++j)
    br.mu(rowid[j].first, rowid[j].second) = sln(nv + T * nx + static_cast<Index>(j));
  return true;
}

}  // namespace mhgame::planner::testing
