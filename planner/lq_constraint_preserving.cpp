// The constraint-preserving stage system of the LQ backward pass (lq_backward.cpp).
#include "planner/dense.hpp"
#include "planner/lq_game.hpp"

namespace mhgame::planner {

// Constraint-preserving stage system (docs/solver.md, "Stage concepts"): a player's deviation
// at a stage is admissible only if, with the others' controls adjusting along their own
// constraint rows, every player's stage constraints still hold. W stacks every player's
// satisfiable rows (control part), Y their range-space columns (player j's row k acts along
// its own control block), P = I - Y (W Y)^{-1} W. Player i's admissible deviations are
// P E_i N_i (N_i: nullspace of its own satisfiable rows); its stationarity is
// (P E_i N_i)' grad_u Q^i = 0. With all satisfiable rows this is square in u. Writes the
// solution [K | k] into the workspace's R.topRows(nu).
bool LqGameSolver::constraint_preserving_stage(const LqSolverOptions& opt, double* ratio) {
  const Index nx = dims_.nx, nu = dims_.nu, N = dims_.num_players();
  Index rtot = 0;
  for (Index j = 0; j < N; ++j) rtot += ws_.rank[static_cast<size_t>(j)];
  auto S = ws_.S.topLeftCorner(nu, nu);
  auto R = ws_.R.topRows(nu);
  S.setZero();
  R.setZero();
  Index row = 0;
  auto Wm = ws_.Wcp.topRows(rtot);
  auto Ym = ws_.Ycp.leftCols(rtot);
  Ym.setZero();
  for (Index j = 0; j < N; ++j) {
    const auto s = static_cast<size_t>(j);
    const Index o = dims_.u_off[s], mj = dims_.u_dim[s];
    const Matrix& M = ws_.M[s];
    for (Index kk = 0; kk < ws_.rank[s]; ++kk, ++row) {
      Wm.row(row) = M.row(kk).segment(nx, nu);
      Ym.col(row).segment(o, mj) = M.row(kk).segment(nx + o, mj).transpose();
      S.row(row) = M.row(kk).segment(nx, nu);
      R.row(row).head(nx) = -M.row(kk).head(nx);
      R(row, nx) = -M(kk, nx + nu);
    }
  }
  // P = I - Y (W Y)^{-1} W.
  ws_.Pcp.setIdentity();
  if (rtot > 0) {
    auto WY = ws_.WYcp.topLeftCorner(rtot, rtot);
    WY.noalias() = Wm * Ym;
    auto G = ws_.Gcp.topRows(rtot);
    G = Wm;
    double r = 1.0;
    if (!dense::lu_full_solve(WY, G, opt.singular_tol, ws_.iwork.data(), &r)) return false;
    ws_.Pcp.noalias() -= Ym * G;
  }
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    const Index o = dims_.u_off[s], mi = dims_.u_dim[s], nf = ws_.nfree[s];
    if (nf == 0) continue;
    auto D = ws_.Dcp.leftCols(nf);
    D.noalias() = ws_.Pcp.middleCols(o, mi) * Eigen::Map<const Matrix>(ws_.Nn[s].data(), mi, nf);
    const Matrix& Qu = ws_.Qu[s];
    S.middleRows(row, nf).noalias() = D.transpose() * Qu.middleCols(nx, nu);
    R.middleRows(row, nf).leftCols(nx).noalias() -= D.transpose() * Qu.leftCols(nx);  // R = 0 here
    R.middleRows(row, nf).col(nx).noalias() -= D.transpose() * Qu.col(nx + nu);
    row += nf;
  }
  if (row != nu) return false;
  return dense::lu_full_solve(S, R, opt.singular_tol, ws_.iwork.data(), ratio);
}

}  // namespace mhgame::planner
