// Costates and multipliers of an LQ game solution (lq_game.hpp).
//
// With every player's policy fixed, player i's whole-horizon KKT conditions give its costates
// lambda_t affine in its constraint multipliers mu:
//   lambda_{T-1} = grad l_T - C_T' mu_T,
//   lambda_{t-1} = gx_t + Abar_t' lambda_t - C_t' mu_t,   Abar = A + B_{-i} K_{-i},
// with gx_t = grad_x l_t + K_{-i}' grad_{u^-i} l_t (the others' policies depend on x). Its
// control stationarity rows, grad_{u^i} l_t + B_i' lambda_t - D_t' mu_t = 0 for every t, then
// determine mu by a rank-revealing least-squares solve (multiplier_system, solve_multipliers)
// whose residual is reported; the costates follow from mu (costates).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "planner/dense.hpp"
#include "planner/lq_game.hpp"
#include "planner/lq_products.hpp"

namespace mhgame::planner {

namespace {
double seconds_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// out += K_{-i}' X_{-i} for X with nu rows: the rows of K and X before o and after o + mi.
template <class X, class Out>
void add_others_t(const Matrix& K, Index o, Index mi, const X& x, Out&& out) {
  const Index nb = K.rows() - o - mi;  // control rows after player i's
  if (o > 0) out.noalias() += K.topRows(o).transpose() * x.topRows(o);
  if (nb > 0) out.noalias() += K.bottomRows(nb).transpose() * x.bottomRows(nb);
}
}  // namespace

double LqGameSolver::recover(const LqGame& g, LqSolution& sol, const std::vector<char>* players) {
  if (sol.status != LqStatus::Ok) return 0.0;
  const double t0 = seconds_now();
  const Index N = dims_.num_players();
  bool any = false;
  for (Index i = 0; i < N && !any; ++i) {
    const auto s = static_cast<size_t>(i);
    any = !sol.recovered[s] && (!players || (*players)[s]);
  }
  if (!any) return 0.0;
  // The closed loop of this solution's policy: `sol` may be an earlier solution than the last
  // (a later resolve recomputes the closed loops of the stages it reuses).
  if (cache_.products != LqProducts::DoubleIntegrator) {
    for (Index t = 0; t < dims_.horizon; ++t) {
      const auto ts = static_cast<size_t>(t);
      lq_detail::closed_loop(cache_.products, dims_.agents, g.A[ts], g.B[ts], sol.K[ts],
                             cache_.Acl[ts]);
    }
    cache_.acl_stale = true;
  }
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    if (sol.recovered[s] || (players && !(*players)[s])) continue;
    recover_multipliers(g, i, sol);
    sol.recovered[s] = 1;
  }
  return seconds_now() - t0;
}

// grad = q + H_x x + H_u u over H's non-zero columns (HessianPattern): each entry sums the
// terms of its row in column order from zero, as Eigen's matrix-vector product does (the zero
// terms it adds change no partial sum), so the result is the same bits as the dense product's.
// A regularisation of the stage adds its proximal term reg u^i.
void LqGameSolver::stage_gradient(const LqGame& g, Index i, Index t, const LqSolution& sol) {
  const Index nx = dims_.nx, nu = dims_.nu, nz = nx + nu;
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Matrix& H = g.H[s][ts];
  const Index* cols = cache_.hessians.cols[s].data() + t * nz;
  const Index n = cache_.hessians.ncols[s][ts], nxc = cache_.hessians.ncols_x[s][ts];
  const Vector& x = sol.x[ts];
  const Vector& u = sol.u[ts];
  Vector& grad = ws_.grad;
  Vector& acc = ws_.gacc;
  grad = g.q[s][ts];
  acc.setZero();
  for (Index k = 0; k < nxc; ++k) acc.noalias() += H.col(cols[k]) * x(cols[k]);
  grad += acc;
  acc.setZero();
  for (Index k = nxc; k < n; ++k) acc.noalias() += H.col(cols[k]) * u(cols[k] - nx);
  grad += acc;
  const double reg = sol.regularisation[s][ts];
  const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
  if (reg > 0.0) grad.segment(nx + o, mi) += reg * sol.u[ts].segment(o, mi);
}

void LqGameSolver::recover_multipliers(const LqGame& g, Index i, LqSolution& sol) {
  const Index nc_total = multiplier_system(g, i, sol);
  solve_multipliers(i, nc_total, sol);
  // With no constraint rows on the double-integrator path multiplier_system kept the costates.
  if (cache_.products == LqProducts::DoubleIntegrator && nc_total == 0) return;
  costates(g, i, sol);
}

// The least-squares system of player i's multipliers: row block t (m_i rows) of ws_.Wls is the
// control stationarity at stage t, column 0 its constant part, column 1 + j the coefficient of
// multiplier j (knot col_knot[j], row col_row[j]). The costate recursion runs backwards with
// lambda_t = a + Emu mu; ws_.Gx keeps gx_t. Returns the number of multipliers.
Index LqGameSolver::multiplier_system(const LqGame& g, Index i, LqSolution& sol) {
  const Index T = dims_.horizon, nx = dims_.nx;
  const auto s = static_cast<size_t>(i);
  const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
  Index nc_total = 0;
  for (Index t = 0; t <= T; ++t) nc_total += g.nrows[s][static_cast<size_t>(t)];
  auto W = ws_.Wls.topLeftCorner(T * mi, nc_total + 1);
  W.setZero();
  // Abar = A + B_{-i} K_{-i} = Acl - B_i K_i is applied as Abar' v = Acl' v - K_i' (B_i' v),
  // or, on the double-integrator path, as A'v + K_{-i}' (B'v)_{-i}: A' and B' by their
  // structure, and only the other players' rows of K.
  const bool di = cache_.products == LqProducts::DoubleIntegrator;
  // With no constraint rows (mu empty) on that path, the costate recursion of costates() is
  // this one's recursion of a term for term (the same products in the same order): the
  // costates are a, kept as the pass goes, and the second pass is skipped.
  const bool costates_here = di && nc_total == 0;
  Vector& grad = ws_.grad;
  Index nc = 0;
  // Appends the multiplier columns of knot t's rows: Emu gains -C_t'.
  auto add_rows = [&](Index t) {
    const auto ts = static_cast<size_t>(t);
    const Matrix& rows = g.rows[s][ts];
    for (Index r = 0; r < g.nrows[s][ts]; ++r, ++nc) {
      ws_.col_knot[static_cast<size_t>(nc)] = t;
      ws_.col_row[static_cast<size_t>(nc)] = r;
      ws_.Emu.col(nc) = -rows.row(r).head(nx).transpose();
    }
  };
  // lambda_{T-1} = grad l_T - C_T' mu_T.
  const auto Ts = static_cast<size_t>(T);
  ws_.a = g.qT[s];
  ws_.a.noalias() += g.HT[s] * sol.x[Ts];
  if (costates_here) sol.lambda[s][Ts - 1] = ws_.a;
  add_rows(T);
  for (Index t = T - 1; t >= 0; --t) {
    const auto ts = static_cast<size_t>(t);
    const Matrix& A = g.A[ts];
    const Matrix& B = g.B[ts];
    const Index rb = t * mi;
    stage_gradient(g, i, t, sol);
    // Stationarity at t: grad_{u^i} + B_i' (a + Emu mu) - D_t' mu_t.
    W.block(rb, 0, mi, 1) = grad.segment(nx + o, mi);
    if (di) {
      // B'a and B'Emu (every player's rows; player i's go into W, the others' into Abar').
      lq_detail::di_Bt(dims_.agents, A, B, ws_.a.data(), 1, ws_.btv.data());
      W.block(rb, 0, mi, 1) += ws_.btv.segment(o, mi);
      if (nc > 0) {
        lq_detail::di_Bt(dims_.agents, A, B, ws_.Emu.data(), nc, ws_.BtE.data());
        W.block(rb, 1, mi, nc) = ws_.BtE.block(o, 0, mi, nc);
      }
    } else {
      const auto Bi = B.middleCols(o, mi);
      W.block(rb, 0, mi, 1).noalias() += Bi.transpose() * ws_.a;
      if (nc > 0) W.block(rb, 1, mi, nc).noalias() = Bi.transpose() * ws_.Emu.leftCols(nc);
    }
    const Matrix& rows = g.rows[s][ts];
    const Index ns = g.nrows[s][ts];
    for (Index r = 0; r < ns; ++r)
      for (Index a = 0; a < mi; ++a) W(rb + a, 1 + nc + r) = -rows(r, nx + o + a);
    if (t >= 1) {
      costate_step(g, i, t, sol, nc);
      if (costates_here) sol.lambda[s][ts - 1] = ws_.a;
    }
    add_rows(t);
  }
  return nc_total;
}

// One step of the costate recursion with the multipliers' columns: from lambda_t = a + Emu mu
// to lambda_{t-1} = gx_t + Abar_t' lambda_t (its rows' -C_t' columns are added by the caller);
// keeps gx_t in ws_.Gx. Uses the stage gradient (ws_.grad) and, on the double-integrator path,
// B'a and B'Emu (ws_.btv, ws_.BtE) of stage t; otherwise W's row block t (B_i'a, B_i'Emu).
void LqGameSolver::costate_step(const LqGame& g, Index i, Index t, const LqSolution& sol,
                                Index nc) {
  const Index nx = dims_.nx, nu = dims_.nu;
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Index o = dims_.u_off[s], mi = dims_.u_dim[s], rb = t * mi;
  const bool di = cache_.products == LqProducts::DoubleIntegrator;
  const Matrix& A = g.A[ts];
  const Matrix& B = g.B[ts];
  const Vector& grad = ws_.grad;
  const auto W = ws_.Wls.topRows(dims_.horizon * mi);
  // gx_t = grad_x + K_{-i}' grad_{u^-i}, then lambda_{t-1} = gx_t + Abar' lambda_t.
  const Matrix& K = sol.K[ts];
  Vector& gx = ws_.tmpn2;
  gx = grad.head(nx);
  if (di) {
    add_others_t(K, o, mi, grad.tail(nu), gx);
  } else {
    gx.noalias() += K.transpose() * grad.tail(nu);
    gx.noalias() -= K.middleRows(o, mi).transpose() * grad.segment(nx + o, mi);
  }
  ws_.Gx.col(t) = gx;
  if (di) {
    // a_{t-1} = gx + A'a + K_{-i}' (B'a)_{-i}; Emu_{t-1} = A'Emu + K_{-i}' (B'Emu)_{-i}.
    lq_detail::di_At(dims_.agents, A, B, ws_.a.data(), 1, ws_.a2.data());
    ws_.a2 += gx;
    add_others_t(K, o, mi, ws_.btv, ws_.a2);
    if (nc > 0) {
      lq_detail::di_At(dims_.agents, A, B, ws_.Emu.data(), nc, ws_.Emu2.data());
      add_others_t(K, o, mi, ws_.BtE.leftCols(nc), ws_.Emu2.leftCols(nc));
    }
  } else {
    const Matrix& Acl = cache_.Acl[ts];
    const auto Ki = K.middleRows(o, mi);
    ws_.a2 = gx;
    ws_.a2.noalias() += Acl.transpose() * ws_.a;
    auto Bia = ws_.tmpu.head(mi);  // scratch: B_i' a (mi can exceed nx: an elastic player)
    Bia = W.block(rb, 0, mi, 1) - grad.segment(nx + o, mi);
    ws_.a2.noalias() -= Ki.transpose() * Bia;
    if (nc > 0) {
      ws_.Emu2.leftCols(nc).noalias() = Acl.transpose() * ws_.Emu.leftCols(nc);
      ws_.Emu2.leftCols(nc).noalias() -= Ki.transpose() * W.block(rb, 1, mi, nc);
    }
  }
  std::swap(ws_.a, ws_.a2);
  std::swap(ws_.Emu, ws_.Emu2);
}

// Least squares W_mu mu = -w by Householder with column pivoting; the residual goes into the
// solution's stationarity_residual, mu into sol.mu[i].
void LqGameSolver::solve_multipliers(Index i, Index nc_total, LqSolution& sol) {
  const auto s = static_cast<size_t>(i);
  const Index nrow_ls = dims_.horizon * dims_.u_dim[s];
  auto W = ws_.Wls.topLeftCorner(nrow_ls, nc_total + 1);
  double* work = ws_.work.data();
  double* muv = work + ws_.Wls.rows() + 8;
  Index* piv = ws_.iwork.data();
  const double scale = 1.0 + (nc_total > 0 ? W.rightCols(nc_total).cwiseAbs().maxCoeff() : 0.0);
  const Index rank =
      nc_total > 0 ? dense::householder_reduce(W, nrow_ls, 1, nc_total, 1e-10 * scale, piv, work)
                   : 0;
  for (Index j = 0; j < nc_total; ++j) muv[j] = 0.0;
  for (Index kk = rank - 1; kk >= 0; --kk) {
    double v = -W(kk, 0);
    for (Index q = kk + 1; q < rank; ++q) v -= W(kk, piv[q]) * muv[piv[q] - 1];
    muv[piv[kk] - 1] = v / W(kk, piv[kk]);
  }
  double res2 = 0.0;
  for (Index r = rank; r < nrow_ls; ++r) res2 += W(r, 0) * W(r, 0);
  sol.stationarity_residual = std::max(sol.stationarity_residual, std::sqrt(res2));
  Matrix& mu = sol.mu[s];
  mu.setZero();
  for (Index j = 0; j < nc_total; ++j)
    mu(ws_.col_row[static_cast<size_t>(j)], ws_.col_knot[static_cast<size_t>(j)]) = muv[j];
}

// Costates from the multipliers: lambda_{T-1} = grad l_T - C_T' mu_T; lambda_{t-1} = gx_t +
// Abar_t' lambda_t - C_t' mu_t.
void LqGameSolver::costates(const LqGame& g, Index i, LqSolution& sol) {
  const Index T = dims_.horizon, nx = dims_.nx;
  const auto s = static_cast<size_t>(i);
  const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
  const Matrix& mu = sol.mu[s];
  {
    const auto Ts = static_cast<size_t>(T);
    Vector& lam = sol.lambda[s][Ts - 1];
    lam = g.qT[s];
    lam.noalias() += g.HT[s] * sol.x[Ts];
    const Matrix& rows = g.rows[s][Ts];
    for (Index r = 0; r < g.nrows[s][Ts]; ++r) lam -= mu(r, T) * rows.row(r).head(nx).transpose();
  }
  for (Index t = T - 1; t >= 1; --t) {
    const auto ts = static_cast<size_t>(t);
    Vector& lam = sol.lambda[s][ts - 1];
    const Vector& lam_next = sol.lambda[s][ts];
    if (cache_.products == LqProducts::DoubleIntegrator) {
      lq_detail::di_At(dims_.agents, g.A[ts], g.B[ts], lam_next.data(), 1, lam.data());
      lam += ws_.Gx.col(t);
      lq_detail::di_Bt(dims_.agents, g.A[ts], g.B[ts], lam_next.data(), 1, ws_.btv.data());
      add_others_t(sol.K[ts], o, mi, ws_.btv, lam);
    } else {
      lam = ws_.Gx.col(t);
      lam.noalias() += cache_.Acl[ts].transpose() * lam_next;
      auto Bil = ws_.grad.head(mi);  // scratch: B_i' lambda_t
      Bil.noalias() = g.B[ts].middleCols(o, mi).transpose() * lam_next;
      lam.noalias() -= sol.K[ts].middleRows(o, mi).transpose() * Bil;
    }
    const Matrix& rows = g.rows[s][ts];
    for (Index r = 0; r < g.nrows[s][ts]; ++r) lam -= mu(r, t) * rows.row(r).head(nx).transpose();
  }
}

}  // namespace mhgame::planner
