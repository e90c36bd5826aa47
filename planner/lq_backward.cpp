// LQ game backward pass (see lq_game.hpp for the conventions).
//
// Stage t, player i (backward_stage):
//   stage rows          stack the player's stage rows [C D e] and its constraint-to-go F_{t+1}
//                       composed with the dynamics (F A, F B, F c + f); normalise them and
//                       Householder-reduce them on the player's own control columns: the first
//                       rank_i rows are satisfiable by u^i, the rest do not depend on u^i
//                       ("left-over");
//   stationarity rows   the player's own-control rows of its Q-function,
//                       Q_{u^i .} = H_{u^i .} + B_i'P (A, B, c) + B_i'p (P, p of stage t+1);
//   regularisation      of its own control Hessian, only where the reduced Hessian (on the
//                       nullspace of the satisfiable rows) is not positive definite;
// then for all players at once
//   gains               the stage system: every player's stationarity (Nash: others' stage
//                       controls fixed; or the constraint-preserving system,
//                       lq_constraint_preserving.cpp) and satisfiable rows with their
//                       multipliers, square in u and affine in x_t, gives u_t = K_t x_t + k_t;
// and again per player
//   constraint-to-go    the left-over rows with the policy substituted, compressed: F_t;
//   value update        V_t(x) = Q^i(x, K x + k): P_t, p_t.
// The products are those of the path chosen for the problem shape (lq_products.hpp): the pass
// is instantiated once per path and dispatched once per solve.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <type_traits>

#include "planner/dense.hpp"
#include "planner/lq_game.hpp"
#include "planner/lq_products.hpp"

namespace mhgame::planner {

using lq_detail::BlockPath;
using lq_detail::DensePath;
using lq_detail::DiPath;

namespace {
constexpr double kZeroRow = 1e-10;
double seconds_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Normalises rows [0, nr) of M by the norm of their first `ng` (gradient) entries; drops rows
// with zero gradient (compacting). Returns the new row count, or -1 if a dropped row has a
// non-zero constant (last column), i.e. the rows are inconsistent.
Index normalise_rows(Eigen::Ref<Matrix> M, Index nr, Index ng, double feas_tol) {
  const Index last = M.cols() - 1;
  Index out = 0;
  for (Index r = 0; r < nr; ++r) {
    const double s = M.row(r).head(ng).norm();
    if (s <= kZeroRow) {
      if (std::abs(M(r, last)) > feas_tol) return -1;
      continue;
    }
    if (out != r) M.row(out) = M.row(r);
    M.row(out) /= s;
    ++out;
  }
  return out;
}

// Basis Z (mi x (mi - rank), column-major into `out`) of the nullspace of the satisfiable
// rows' own-control part: rows [0, rank) of W at columns [c0, c0+mi), upper-trapezoidal in
// pivot order after householder_reduce. Returns mi - rank.
Index own_nullspace(const Eigen::Ref<const Matrix>& W, Index rank, Index c0, Index mi,
                    const Index* piv, double* out) {
  const Index nfree = mi - rank;
  if (nfree <= 0) return 0;
  Eigen::Map<Matrix> Z(out, mi, nfree);
  Index f = 0;
  for (Index j = 0; j < mi; ++j) {
    bool is_piv = false;
    for (Index q = 0; q < rank; ++q)
      if (piv[q] == c0 + j) is_piv = true;
    if (is_piv) continue;
    Z.col(f).setZero();
    Z(j, f) = 1.0;
    for (Index kk = rank - 1; kk >= 0; --kk) {
      double v = -W(kk, c0 + j);
      for (Index q = kk + 1; q < rank; ++q) v -= W(kk, piv[q]) * Z(piv[q] - c0, f);
      Z(piv[kk] - c0, f) = v / W(kk, piv[kk]);
    }
    Z.col(f).normalize();
    ++f;
  }
  return nfree;
}

// Is the player's own control Hessian Q (mi x mi) positive definite on that nullspace?
bool reduced_hessian_pd(const Eigen::Ref<const Matrix>& Q, const Eigen::Ref<const Matrix>& W,
                        Index rank, Index c0, const Index* piv, double min_eig, double* work) {
  const Index mi = Q.rows();
  // No satisfiable row: the nullspace basis is the identity, and Z'QZ is Q itself.
  if (rank == 0) return dense::is_positive_definite(Q, min_eig, work);
  const Index nfree = own_nullspace(W, rank, c0, mi, piv, work);
  if (nfree <= 0) return true;
  Eigen::Map<Matrix> Z(work, mi, nfree);
  Eigen::Map<Matrix> QZ(work + mi * nfree, mi, nfree);
  Eigen::Map<Matrix> ZQZ(work + 2 * mi * nfree, nfree, nfree);
  double* chol = work + 2 * mi * nfree + nfree * nfree;
  QZ.noalias() = Q * Z;
  ZQZ.noalias() = Z.transpose() * QZ;
  return dense::is_positive_definite(ZQZ, min_eig, chol);
}

}  // namespace

LqProducts LqGameSolver::choose_products(const LqGame& g, const LqSolverOptions& opt) const {
  if (!opt.exploit_block_structure || !blocks_valid(g)) return LqProducts::Dense;
  if (opt.exploit_block_sparsity && double_integrator_blocks(g))
    return LqProducts::DoubleIntegrator;
  return uniform42_ ? LqProducts::Blocks4x2 : LqProducts::AgentBlocks;
}

bool LqGameSolver::blocks_valid(const LqGame& g) const {
  if (dims_.agents.empty()) return false;
  const Index nx = dims_.nx;
  // Every column of agent a's blocks of A and B is zero outside the agent's state rows.
  auto local_columns = [nx](const Matrix& X, Index c0, Index nc, Index r0, Index nr) {
    for (Index c = c0; c < c0 + nc; ++c) {
      const double* x = X.data() + c * nx;
      if (dense::any_nonzero(x, r0) || dense::any_nonzero(x + r0 + nr, nx - r0 - nr)) return false;
    }
    return true;
  };
  for (size_t t = 0; t < g.A.size(); ++t)
    for (const auto& a : dims_.agents)
      if (!local_columns(g.A[t], a.x_off, a.x_dim, a.x_off, a.x_dim) ||
          !local_columns(g.B[t], a.u_off, a.u_dim, a.x_off, a.x_dim))
        return false;
  return true;
}

bool LqGameSolver::double_integrator_blocks(const LqGame& g) const {
  if (!di_shape_) return false;
  // Per agent, A_jj may be non-zero only on its diagonal and at (0, 2), (1, 3); B_jj only at
  // (0, 0), (1, 1), (2, 0), (3, 1), and its columns after the first two (idle controls: an
  // elastic game's slacks) not at all. The entries that must be zero, column by column (outside
  // the agent's rows blocks_valid has checked them).
  const Index nx = dims_.nx;
  for (size_t t = 0; t < g.A.size(); ++t)
    for (const auto& a : dims_.agents) {
      const double* A = g.A[t].data() + a.x_off * nx + a.x_off;  // A_jj(0, 0); column stride nx
      const double* B = g.B[t].data() + a.u_off * nx + a.x_off;
      const double* a0 = A;
      const double* a1 = A + nx;
      const double* a2 = A + 2 * nx;
      const double* a3 = A + 3 * nx;
      const double* b0 = B;
      const double* b1 = B + nx;
      if (a0[1] != 0.0 || a0[2] != 0.0 || a0[3] != 0.0 || a1[0] != 0.0 || a1[2] != 0.0 ||
          a1[3] != 0.0 || a2[1] != 0.0 || a2[3] != 0.0 || a3[0] != 0.0 || a3[2] != 0.0 ||
          b0[1] != 0.0 || b0[3] != 0.0 || b1[0] != 0.0 || b1[2] != 0.0)
        return false;
      for (Index j = 2; j < a.u_dim; ++j)
        if (dense::any_nonzero(B + j * nx, 4)) return false;
    }
  return true;
}

void LqGameSolver::scan_hessians(const LqGame& g) {
  const Index T = dims_.horizon, nx = dims_.nx, nu = dims_.nu, nz = nx + nu;
  for (size_t s = 0; s < cache_.hessians.cols.size(); ++s)
    for (Index t = 0; t < T; ++t) {
      const auto ts = static_cast<size_t>(t);
      const Matrix& H = g.H[s][ts];
      Index* cols = cache_.hessians.cols[s].data() + t * nz;
      Index n = 0, nxc = 0;
      // Zero columns (+0 or -0 entries only) are skipped; NaN and infinities count as
      // non-zero.
      bool cross = false;  // H_ux (the control rows of the state columns) is not zero
      for (Index j = 0; j < nz; ++j) {
        const double* h = H.data() + j * nz;
        if (!dense::any_nonzero(h, nz)) continue;
        cols[n++] = j;
        if (j < nx) {
          ++nxc;
          cross = cross || dense::any_nonzero(h + nx, nu);
        }
      }
      cache_.hessians.ncols[s][ts] = n;
      cache_.hessians.ncols_x[s][ts] = nxc;
      cache_.hessians.cross[s][ts] = cross;
      bool local = own_agent_[s] >= 0;
      if (local) {
        const auto& a = dims_.agents[static_cast<size_t>(own_agent_[s])];
        for (Index k = 0; k < n && local; ++k) {
          const Index j = cols[k];
          local = (j >= a.x_off && j < a.x_off + a.x_dim) ||
                  (j >= nx + a.u_off && j < nx + a.u_off + a.u_dim);
        }
      }
      cache_.hessians.local[s][ts] = local ? 1 : 0;
    }
}

bool LqGameSolver::zero_outside_block(const Matrix& P, Index x0, Index n) {
  const Index nx = P.rows();
  for (Index c = 0; c < nx; ++c) {
    const double* pc = P.data() + c * nx;
    if (c >= x0 && c < x0 + n) {
      if (dense::any_nonzero(pc, x0) || dense::any_nonzero(pc + x0 + n, nx - x0 - n)) return false;
    } else if (dense::any_nonzero(pc, nx)) {
      return false;
    }
  }
  return true;
}

// Backward pass from stage `start` (T: the terminal stage, a full solve; below T the value
// functions after stage start + 1 come from the cache), forward rollout, multipliers.
LqStatus LqGameSolver::solve_from(const LqGame& g, StageEquilibrium concept_kind,
                                  const LqSolverOptions& opt, LqSolution& sol, Index start,
                                  LqRecovery recovery) {
  const bool cp = concept_kind == StageEquilibrium::ConstraintPreserving;
  const Index T = dims_.horizon, N = dims_.num_players();
  sol.status = LqStatus::Ok;
  sol.failed_stage = sol.failed_player = -1;
  sol.max_regularisation = 0.0;
  sol.regularised_stages = 0;
  sol.stationarity_residual = 0.0;
  sol.min_pivot_ratio = 1.0;
  sol.recovered.assign(static_cast<size_t>(N), 0);
  const double t_begin = seconds_now();
  stats_ = Stats{};
  if (start >= T) {
    cache_.products = choose_products(g, opt);
    scan_hessians(g);
  }
  Failure f;
  switch (cache_.products) {
    case LqProducts::Dense:
      f = backward_pass<DensePath>(g, cp, opt, sol, start);
      break;
    case LqProducts::AgentBlocks:
      f = backward_pass<BlockPath<Eigen::Dynamic, Eigen::Dynamic>>(g, cp, opt, sol, start);
      break;
    case LqProducts::Blocks4x2:
      f = backward_pass<BlockPath<4, 2>>(g, cp, opt, sol, start);
      break;
    case LqProducts::DoubleIntegrator:
      f = backward_pass<DiPath>(g, cp, opt, sol, start);
      break;
  }
  const double t_backward = seconds_now();
  stats_.times.backward = t_backward - t_begin;
  if (f.status != LqStatus::Ok) {  // a failed solve ends in the backward pass
    sol.status = f.status;
    sol.failed_stage = f.stage;
    sol.failed_player = f.player;
    return f.status;
  }
  cache_.acl_stale = false;  // every stage's closed loop is this policy's
  rollout(g, sol);
  const double t_rollout = seconds_now();
  stats_.times.rollout = t_rollout - t_backward;
  if (recovery == LqRecovery::All) {
    for (Index i = 0; i < N; ++i) {
      recover_multipliers(g, i, sol);
      sol.recovered[static_cast<size_t>(i)] = 1;
    }
  }
  stats_.times.multipliers = seconds_now() - t_rollout;
  return sol.status;
}

template <class Path>
LqGameSolver::Failure LqGameSolver::backward_pass(const LqGame& g, bool cp,
                                                  const LqSolverOptions& opt, LqSolution& sol,
                                                  Index start) {
  const Index T = dims_.horizon;
  if (start >= T) {
    const Failure f = terminal_stage(g, opt);
    if (f.status != LqStatus::Ok) return f;
    start = T - 1;
  } else {
    restore_cached_stages(g, sol, start);
  }
  for (Index t = start; t >= 0; --t) {
    const Failure f = backward_stage<Path>(g, cp, opt, sol, t);
    if (f.status != LqStatus::Ok) return f;
  }
  return initial_rows_hold(g, opt);
}

// Terminal value functions and constraint-to-go.
LqGameSolver::Failure LqGameSolver::terminal_stage(const LqGame& g, const LqSolverOptions& opt) {
  const Index T = dims_.horizon, nx = dims_.nx, nu = dims_.nu, N = dims_.num_players();
  const auto Ts = static_cast<size_t>(T);
  cache_.low = T + 1;
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    cache_.P[s][Ts] = g.HT[s];
    cache_.p[s][Ts] = g.qT[s];
    const Index nr = g.nrows[s][Ts];
    const Matrix& rows = g.rows[s][Ts];
    Matrix& F = ws_.F[s];
    for (Index r = 0; r < nr; ++r) {
      F.row(r).head(nx) = rows.row(r).head(nx);
      F(r, nx) = rows(r, nx + nu);
    }
    ws_.nF[s] = nr;
    if (!compress_constraint_to_go(opt, i)) return {LqStatus::Infeasible, T, i};
  }
  save_stage(T);
  return {};
}

// Stages after `start` are the previous solve's: their value functions, policies and
// statistics (accumulated as the full backward pass would: counts, max and min).
void LqGameSolver::restore_cached_stages(const LqGame& g, LqSolution& sol, Index start) {
  const Index T = dims_.horizon, N = dims_.num_players();
  const auto s1 = static_cast<size_t>(start + 1);
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    ws_.nF[s] = cache_.nF[s][s1];
    if (ws_.nF[s] > 0) ws_.F[s].topRows(ws_.nF[s]) = cache_.F[s][s1].topRows(ws_.nF[s]);
  }
  const bool refresh_acl = cache_.products != LqProducts::DoubleIntegrator && cache_.acl_stale;
  for (Index t = start + 1; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    sol.K[ts] = cache_.K[ts];
    sol.k[ts] = cache_.k[ts];
    if (refresh_acl)  // recover() used the closed loops for another solution
      lq_detail::closed_loop(cache_.products, dims_.agents, g.A[ts], g.B[ts], sol.K[ts],
                             cache_.Acl[ts]);
    sol.min_pivot_ratio = std::min(sol.min_pivot_ratio, cache_.ratio[ts]);
    for (Index i = 0; i < N; ++i) {
      const double reg = cache_.reg[static_cast<size_t>(i)][ts];
      sol.regularisation[static_cast<size_t>(i)][ts] = reg;
      if (reg > 0.0) {
        ++sol.regularised_stages;
        sol.max_regularisation = std::max(sol.max_regularisation, reg);
      }
    }
  }
  cache_.low = start + 1;
}

// Keeps V_t (every player's value function and constraint-to-go after stage t).
void LqGameSolver::save_stage(Index t) {
  const auto ts = static_cast<size_t>(t);
  for (size_t s = 0; s < ws_.nF.size(); ++s) {
    cache_.nF[s][ts] = ws_.nF[s];
    if (ws_.nF[s] > 0) cache_.F[s][ts].topRows(ws_.nF[s]) = ws_.F[s].topRows(ws_.nF[s]);
  }
  cache_.low = t;
}

template <class Path>
LqGameSolver::Failure LqGameSolver::backward_stage(const LqGame& g, bool cp,
                                                   const LqSolverOptions& opt, LqSolution& sol,
                                                   Index t) {
  const auto ts = static_cast<size_t>(t);
  const Index nx = dims_.nx, nu = dims_.nu, N = dims_.num_players();
  ++stats_.stages_computed;
  ws_.S.setZero();
  ws_.R.setZero();
  Index nmu = 0;  // satisfiable rows so far (multiplier slots of the stage system)
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    // Whether the value update may stay in the player's agent block (local_value_update).
    ws_.local[s] = 0;
    if (Path::kBlocks && opt.exploit_local_players && cache_.hessians.local[s][ts]) {
      const auto& a = dims_.agents[static_cast<size_t>(own_agent_[s])];
      ws_.local[s] = zero_outside_block(cache_.P[s][ts + 1], a.x_off, a.x_dim) ? 1 : 0;
    }
    if (!stage_rows<Path>(g, opt, t, i)) return {LqStatus::Infeasible, t, i};
    stationarity_rows<Path>(g, cp, t, i);
    double reg = 0.0;
    if (!regularise(opt, i, &reg)) return {LqStatus::Singular, t, i};
    sol.regularisation[s][ts] = reg;
    cache_.reg[s][ts] = reg;
    const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
    if (cp) {
      if (reg > 0.0) ws_.Qu[s].block(o, nx + o, mi, mi).diagonal().array() += reg;
      ws_.nfree[s] = own_nullspace(ws_.M[s].topRows(std::max<Index>(ws_.rank[s], 1)), ws_.rank[s],
                                   nx + o, mi, own_pivots(), ws_.Nn[s].data());
    }
    if (reg > 0.0) {
      ++sol.regularised_stages;
      sol.max_regularisation = std::max(sol.max_regularisation, reg);
    }
    add_multiplier_rows(i, nmu);
    nmu += ws_.rank[s];
  }

  // Gains: the stage system's solution [K | k].
  const Index nsys = nu + nmu;
  double ratio = 1.0;
  if (cp) {
    if (!constraint_preserving_stage(opt, &ratio)) return {LqStatus::Singular, t, -1};
  } else if (!dense::lu_full_solve(ws_.S.topLeftCorner(nsys, nsys), ws_.R.topRows(nsys),
                                   opt.singular_tol, ws_.iwork.data(), &ratio)) {
    return {LqStatus::Singular, t, -1};
  }
  sol.min_pivot_ratio = std::min(sol.min_pivot_ratio, ratio);
  cache_.ratio[ts] = ratio;
  Matrix& K = sol.K[ts];
  Vector& k = sol.k[ts];
  K = ws_.R.topLeftCorner(nu, nx);
  k = ws_.R.col(nx).head(nu);
  cache_.K[ts] = K;
  cache_.k[ts] = k;
  if (Path::kBlocks) {  // for the block value updates' K'Y
    ws_.Kt = K.transpose();
    policy_pattern(K, opt.exploit_idle_controls);
  }
  // The closed loop for the multiplier recovery (and the dense value update).
  if (!std::is_same_v<Path, DiPath>)
    lq_detail::closed_loop(cache_.products, dims_.agents, g.A[ts], g.B[ts], K, cache_.Acl[ts]);
  if (!Path::kBlocks) {
    ws_.ccl[ts] = g.c[ts];
    ws_.ccl[ts].noalias() += g.B[ts] * k;  // c + B k, for the dense value update
  }

  for (Index i = 0; i < N; ++i) {
    if (!constraint_to_go(opt, i, K, k)) return {LqStatus::Infeasible, t, i};
    value_update<Path>(g, t, i, sol);
  }
  save_stage(t);
  return {};
}

// Player i's stage rows and constraint-to-go composed with the dynamics, normalised, reduced
// on its own control columns (pivots in own_pivots()); false if they are inconsistent.
template <class Path>
bool LqGameSolver::stage_rows(const LqGame& g, const LqSolverOptions& opt, Index t, Index i) {
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Index nx = dims_.nx, nu = dims_.nu, o = dims_.u_off[s], mi = dims_.u_dim[s];
  Matrix& M = ws_.M[s];
  const Matrix& F = ws_.F[s];
  const Index ns = g.nrows[s][ts];
  if (ns > 0) M.topRows(ns) = g.rows[s][ts].topRows(ns);
  Index nr = ns;
  const Index nf = ws_.nF[s];
  if (nf > 0) {
    Path::rows_times_dynamics(dims_.agents, g.A[ts], g.B[ts], F.topLeftCorner(nf, nx),
                              M.block(nr, 0, nf, nx), M.block(nr, nx, nf, nu));
    M.col(nx + nu).segment(nr, nf) = F.col(nx).head(nf);
    M.col(nx + nu).segment(nr, nf).noalias() += F.topLeftCorner(nf, nx) * g.c[ts];
    nr += nf;
  }
  nr = normalise_rows(M.topRows(nr), nr, nx + nu, opt.feasibility_tol);
  if (nr < 0) return false;
  ws_.nM[s] = nr;
  ws_.rank[s] = nr > 0 ? dense::householder_reduce(M.topRows(nr), nr, nx + o, mi, opt.rank_tol,
                                                   own_pivots(), ws_.work.data())
                       : 0;
  return true;
}

// Player i's stationarity rows of the stage system (S, R rows u_off..u_off + m_i) and, for the
// constraint-preserving concept, every control row of its Q-function (Qu).
template <class Path>
void LqGameSolver::stationarity_rows(const LqGame& g, bool cp, Index t, Index i) {
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Index nx = dims_.nx, nu = dims_.nu, o = dims_.u_off[s], mi = dims_.u_dim[s];
  const Matrix& A = g.A[ts];
  const Matrix& B = g.B[ts];
  const Vector& c = g.c[ts];
  const Matrix& H = g.H[s][ts];
  const Vector& q = g.q[s][ts];
  const Matrix& P = cache_.P[s][ts + 1];
  const Vector& p = cache_.p[s][ts + 1];
  Matrix& S = ws_.S;
  Matrix& R = ws_.R;
  Matrix& Qu = ws_.Qu[s];
  if constexpr (Path::kBlocks) {
    // P A, P B, B'P A, B'P B and B'(P c + p) for every control row at once (the value update
    // reuses them), agent block by agent block.
    Matrix& G = ws_.G[s];
    Matrix& E = ws_.E[s];
    Path::products(dims_.agents, A, B, P, c, p, ws_.PA[s], ws_.PB[s], G, E, ws_.v[s], ws_.Btv);
    S.block(o, 0, mi, nu) = H.block(nx + o, nx, mi, nu) + E.middleRows(o, mi);
    R.block(o, 0, mi, nx) = -H.block(nx + o, 0, mi, nx) - G.middleRows(o, mi);
    R.col(nx).segment(o, mi) = -q.segment(nx + o, mi) - ws_.Btv.segment(o, mi);
    if (cp) {
      Qu.leftCols(nx) = H.block(nx, 0, nu, nx) + G;
      Qu.middleCols(nx, nu) = H.block(nx, nx, nu, nu) + E;
      Qu.col(nx + nu) = q.tail(nu) + ws_.Btv;
    }
  } else {
    Matrix& BiP = ws_.BiP[s];
    BiP.noalias() = B.middleCols(o, mi).transpose() * P;
    S.block(o, 0, mi, nu) = H.block(nx + o, nx, mi, nu);
    S.block(o, 0, mi, nu).noalias() += BiP * B;
    R.block(o, 0, mi, nx) = -H.block(nx + o, 0, mi, nx);
    R.block(o, 0, mi, nx).noalias() -= BiP * A;
    R.col(nx).segment(o, mi) = -q.segment(nx + o, mi);
    R.col(nx).segment(o, mi).noalias() -= BiP * c;
    R.col(nx).segment(o, mi).noalias() -= B.middleCols(o, mi).transpose() * p;
    if (cp) {
      ws_.BP.noalias() = B.transpose() * P;
      Qu.leftCols(nx) = H.block(nx, 0, nu, nx);
      Qu.leftCols(nx).noalias() += ws_.BP * A;
      Qu.middleCols(nx, nu) = H.block(nx, nx, nu, nu);
      Qu.middleCols(nx, nu).noalias() += ws_.BP * B;
      Qu.col(nx + nu) = q.tail(nu);
      Qu.col(nx + nu).noalias() += ws_.BP * c;
      Qu.col(nx + nu).noalias() += B.transpose() * p;
    }
  }
}

// Regularises player i's own control Hessian (in S) only if its reduced Hessian is not PD:
// delta = 1e-8 scale, then 4 times more per attempt, at most 40. False: still not PD.
bool LqGameSolver::regularise(const LqSolverOptions& opt, Index i, double* reg) {
  const auto s = static_cast<size_t>(i);
  const Index nx = dims_.nx, o = dims_.u_off[s], mi = dims_.u_dim[s], rank = ws_.rank[s];
  *reg = 0.0;
  if (rank >= mi) return true;
  auto Sii = ws_.S.block(o, o, mi, mi);
  const double scale = 1.0 + Sii.cwiseAbs().maxCoeff();
  double delta = 0.0;
  for (int attempt = 0; attempt < 40; ++attempt) {
    if (attempt > 0) {
      delta = delta == 0.0 ? 1e-8 * scale : 4.0 * delta;
      Sii.diagonal().array() += delta - *reg;
      *reg = delta;
    }
    if (reduced_hessian_pd(Sii, ws_.M[s].topRows(std::max<Index>(rank, 1)), rank, nx + o,
                           own_pivots(), opt.min_hessian_eig * scale, ws_.work.data()))
      return true;
  }
  return false;
}

// Player i's satisfiable rows and their multipliers (Lagrangian J - mu' row), packed after the
// controls from slot nu + nmu: the stage system has size nu + sum_i rank_i.
void LqGameSolver::add_multiplier_rows(Index i, Index nmu) {
  const auto s = static_cast<size_t>(i);
  const Index nx = dims_.nx, nu = dims_.nu, o = dims_.u_off[s], mi = dims_.u_dim[s];
  const Matrix& M = ws_.M[s];
  for (Index kk = 0; kk < ws_.rank[s]; ++kk) {
    const Index row = nu + nmu + kk;
    ws_.S.row(row).head(nu) = M.row(kk).segment(nx, nu);
    ws_.R.row(row).head(nx) = -M.row(kk).head(nx);
    ws_.R(row, nx) = -M(kk, nx + nu);
    for (Index a = 0; a < mi; ++a) ws_.S(o + a, row) = -M(kk, nx + o + a);
  }
}

// Compresses player i's constraint-to-go F (nF x (nx+1)); false if inconsistent.
bool LqGameSolver::compress_constraint_to_go(const LqSolverOptions& opt, Index i) {
  const auto s = static_cast<size_t>(i);
  const Index nx = dims_.nx;
  Matrix& F = ws_.F[s];
  Index nf = ws_.nF[s];
  if (nf == 0) return true;
  nf = normalise_rows(F.topRows(nf), nf, nx, opt.feasibility_tol);
  if (nf < 0) return false;
  const Index r = dense::householder_reduce(F.topRows(nf), nf, 0, nx, opt.rank_tol,
                                            ws_.iwork.data(), ws_.work.data());
  for (Index row = r; row < nf; ++row)
    if (std::abs(F(row, nx)) > opt.feasibility_tol) return false;
  ws_.nF[s] = r;
  return true;
}

// Left-over rows with the policy substituted -> player i's constraint-to-go at stage t.
bool LqGameSolver::constraint_to_go(const LqSolverOptions& opt, Index i, const Matrix& K,
                                    const Vector& k) {
  const auto s = static_cast<size_t>(i);
  const Index nx = dims_.nx, nu = dims_.nu;
  const Matrix& M = ws_.M[s];
  Matrix& F = ws_.F[s];
  const Index r0 = ws_.rank[s], nl = ws_.nM[s] - ws_.rank[s];
  if (nl > 0) {
    F.topLeftCorner(nl, nx) = M.block(r0, 0, nl, nx);
    F.topLeftCorner(nl, nx).noalias() += M.block(r0, nx, nl, nu) * K;
    F.col(nx).head(nl) = M.col(nx + nu).segment(r0, nl);
    F.col(nx).head(nl).noalias() += M.block(r0, nx, nl, nu) * k;
  }
  ws_.nF[s] = nl;
  return compress_constraint_to_go(opt, i);
}

// Value function: V_t(x) = Q^i(x, K x + k), into the cache's P_t, p_t. With a regularisation
// the player's own control block of H gets it (in a copy). Cross terms are skipped when
// H_ux = 0 (costs separable in x and u, the usual case; a regularisation changes only H_uu).
template <class Path>
void LqGameSolver::value_update(const LqGame& g, Index t, Index i, const LqSolution& sol) {
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Index nx = dims_.nx, nu = dims_.nu, o = dims_.u_off[s], mi = dims_.u_dim[s];
  const double reg = sol.regularisation[s][ts];
  if (reg > 0.0) {
    ws_.Hreg = g.H[s][ts];
    ws_.Hreg.block(nx + o, nx + o, mi, mi).diagonal().array() += reg;
  }
  const Matrix& Hs = reg > 0.0 ? ws_.Hreg : g.H[s][ts];
  const Vector& qv = g.q[s][ts];
  const Matrix& K = sol.K[ts];
  const Vector& k = sol.k[ts];
  const bool cross = cache_.hessians.cross[s][ts] != 0;
  auto qu = ws_.grad.head(nu);
  qu = qv.tail(nu);
  qu.noalias() += Hs.block(nx, nx, nu, nu) * k;
  ws_.pnew = qv.head(nx);
  if constexpr (Path::kBlocks)
    block_value_update<Path>(g, t, i, cross, Hs, K, k);
  else
    dense_value_update(t, i, cross, Hs, K, k);
  cache_.p[s][ts] = ws_.pnew;
}

// P_t = Hxx + A'P A + K'Y + Y'K with Y = B'P A + Hux + 1/2 (B'P B + Huu) K, and
// p_t = qx + Hux'k + K'(qu + Huu k) + Acl'(P c + p + P B k) (P, p of stage t+1), from the
// block products of stationarity_rows.
template <class Path>
void LqGameSolver::block_value_update(const LqGame& g, Index t, Index i, bool cross,
                                      const Matrix& Hs, const Matrix& K, const Vector& k) {
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Index nx = dims_.nx, nu = dims_.nu;
  const auto Hxx = Hs.topLeftCorner(nx, nx);
  const auto Hux = Hs.block(nx, 0, nu, nx);
  Matrix& E = ws_.E[s];
  E += Hs.block(nx, nx, nu, nu);
  // Straight into V_t's storage: the lower triangle of Hxx + K'Y + Y'K (one pass), then A'PA
  // on whole rows (the upper triangle is overwritten by the mirror below).
  Matrix& Pt = cache_.P[s][ts];
  if (ws_.local[s] && local_value_update(i, cross, Hs, K, Pt)) {
    ++stats_.local_updates;
  } else if (ws_.nlive < nu || ws_.sparse) {
    live_value_update(i, cross, Hs, Pt);
    ++stats_.live_updates;
  } else {
    // W1 = G + Hux + 1/2 E K, tmpnn = K'W1 (Kt: this stage's K', backward_stage).
    ws_.W1 = ws_.G[s];
    if (cross) ws_.W1 += Hux;
    dense::small_product_add(E.data(), nu, K.data(), nu, nu, nu, nx, 0.5, ws_.W1.data(), nu);
    dense::small_product(ws_.Kt.data(), nx, ws_.W1.data(), nu, nx, nu, nx, ws_.tmpnn.data(), nx);
    for (Index col = 0; col < nx; ++col)
      for (Index r = col; r < nx; ++r)
        Pt(r, col) = (Hxx(r, col) + ws_.tmpnn(r, col)) + ws_.tmpnn(col, r);
  }
  Vector& w = ws_.v[s];
  w.noalias() += ws_.PB[s] * k;
  if (cross) ws_.pnew.noalias() += Hux.transpose() * k;
  auto qu = ws_.grad.head(nu);
  Path::value_terms(dims_.agents, g.A[ts], g.B[ts], ws_.PA[s], w, Pt, ws_.pnew, qu);
  ws_.pnew.noalias() += K.transpose() * qu;
  for (Index col = 1; col < nx; ++col)
    for (Index r = 0; r < col; ++r) Pt(r, col) = Pt(col, r);
}

// Stage-0 left-over rows must hold at x0.
LqGameSolver::Failure LqGameSolver::initial_rows_hold(const LqGame& g,
                                                      const LqSolverOptions& opt) const {
  const Index nx = dims_.nx;
  const double tol = opt.feasibility_tol * (1.0 + g.x0.cwiseAbs().maxCoeff());
  for (size_t s = 0; s < ws_.nF.size(); ++s)
    for (Index r = 0; r < ws_.nF[s]; ++r) {
      const double v = ws_.F[s].row(r).head(nx).dot(g.x0) + ws_.F[s](r, nx);
      if (std::abs(v) > tol) return {LqStatus::Infeasible, 0, static_cast<Index>(s)};
    }
  return {};
}

// Forward rollout: u_t = K_t x_t + k_t, x_{t+1} = A x_t + B u_t + c.
void LqGameSolver::rollout(const LqGame& g, LqSolution& sol) const {
  sol.x[0] = g.x0;
  for (Index t = 0; t < dims_.horizon; ++t) {
    const auto ts = static_cast<size_t>(t);
    sol.u[ts] = sol.k[ts];
    sol.u[ts].noalias() += sol.K[ts] * sol.x[ts];
    sol.x[ts + 1] = g.c[ts];
    sol.x[ts + 1].noalias() += g.A[ts] * sol.x[ts];
    sol.x[ts + 1].noalias() += g.B[ts] * sol.u[ts];
  }
}

}  // namespace mhgame::planner
