// The LQ backward pass's value updates that do not depend on the product path
// (lq_backward.cpp has the pass and the path-generic update): the block-only update of a local
// player, the update over the live controls and the policy's block pattern, and the dense
// update.
#include "planner/dense.hpp"
#include "planner/lq_game.hpp"

namespace mhgame::planner {

// With P_{t+1}, H_t and the player's policy rows K_i local to its agent block (state columns
// [x0, x0 + xd), controls [o, o + mi)), Y = G + H_ux + 1/2 E K is zero outside rows o..o+mi and
// the block's columns, and K'Y outside the block's rows and columns is a sum of zero terms.
// Inside, each entry sums its non-zero terms in order (k ascending, from +0), as
// dense::small_product does in the full update: the full update's result bit for bit, at a
// fraction of its flops.
bool LqGameSolver::local_value_update(Index i, bool cross, const Matrix& Hs, const Matrix& K,
                                      Matrix& Pt) {
  const auto s = static_cast<size_t>(i);
  const auto& a = dims_.agents[static_cast<size_t>(own_agent_[s])];
  const Index nx = dims_.nx, x0 = a.x_off, xd = a.x_dim, o = a.u_off, mi = a.u_dim;
  for (Index c = 0; c < nx; ++c) {
    if (c >= x0 && c < x0 + xd) continue;
    for (Index k = o; k < o + mi; ++k)
      if (K(k, c) != 0.0) return false;
  }
  const Matrix& G = ws_.G[s];
  const Matrix& E = ws_.E[s];  // B'P B + H_uu
  // Y rows o..o+mi over the block's columns (in ws_.W1's storage).
  for (Index c = x0; c < x0 + xd; ++c)
    for (Index r = o; r < o + mi; ++r) {
      double acc = 0.0;
      for (Index k = o; k < o + mi; ++k) acc += E(r, k) * K(k, c);
      ws_.W1(r, c) = cross ? (G(r, c) + Hs(nx + r, c)) + acc * 0.5 : G(r, c) + acc * 0.5;
    }
  Pt.setZero();
  for (Index c = x0; c < x0 + xd; ++c)
    for (Index r = x0; r < x0 + xd; ++r) {
      double acc = 0.0;
      for (Index k = o; k < o + mi; ++k) acc += K(k, r) * ws_.W1(k, c);
      ws_.tmpnn(r, c) = acc;
    }
  for (Index c = x0; c < x0 + xd; ++c)
    for (Index r = c; r < x0 + xd; ++r) Pt(r, c) = (Hs(r, c) + ws_.tmpnn(r, c)) + ws_.tmpnn(c, r);
  return true;
}

// The stage's live controls: those whose policy row K_j is not zero. An elastic game's slack
// whose row is not in the working set at this knot moves nothing and costs only itself, so its
// gain row is zero (its control a constant): it adds nothing to K'Y, and Y's row of it is not
// needed. Then the policy's block pattern: a replica's row is zero outside the agents it is
// coupled to (on the highway's recorded scenes 15 % of the (row, agent) blocks of K are not
// zero). ws_.nlive = nu and !ws_.sparse: the full update (nothing compacted).
void LqGameSolver::policy_pattern(const Matrix& K, bool exploit) {
  const Index nu = dims_.nu;
  ws_.nlive = nu;
  ws_.sparse = false;
  if (!exploit) return;
  Index n = 0;
  for (Index j = 0; j < nu; ++j)
    if ((K.row(j).array() != 0.0).any()) ws_.live[static_cast<size_t>(n++)] = j;
  ws_.nlive = n;
  Index nnz = 0;
  for (size_t b = 0; b < dims_.agents.size(); ++b) {
    const auto& a = dims_.agents[b];
    Index* rows = ws_.pattern.data() + b * static_cast<size_t>(nu);
    Index m = 0;
    for (Index l = 0; l < n; ++l) {
      const Index j = ws_.live[static_cast<size_t>(l)];
      if ((K.block(j, a.x_off, 1, a.x_dim).array() != 0.0).any()) rows[m++] = l;
    }
    ws_.npattern[b] = m;
    nnz += m;
  }
  // The indexed 4 x 4 tiles are slower per flop than small_product's 8 x 4 ones: measured on
  // recorded highway and on-ramp scenes they pay below half the blocks (a threshold of three
  // quarters was slower, one of a third no faster).
  ws_.sparse = 2 * nnz < n * static_cast<Index>(dims_.agents.size());
  if (n == nu && !ws_.sparse) return;  // the full update: nothing to compact
  for (Index l = 0; l < n; ++l) {
    const Index j = ws_.live[static_cast<size_t>(l)];
    ws_.Kc.row(l) = K.row(j);
    ws_.Ktc.col(l) = ws_.Kt.col(j);
  }
}

// The lower triangle of Hxx + K'Y + Y'K (into Pt) with the sums over the live controls only:
// W1 = Y's live rows = G + Hux + 1/2 E K on them, tmpnn = K'W1. With the block pattern
// (ws_.sparse) each sum runs over the controls whose K is not zero on the block it reads.
// Every product skips terms that are exactly zero and keeps the others' order, so P is the
// full update's bit for bit.
void LqGameSolver::live_value_update(Index i, bool cross, const Matrix& Hs, Matrix& Pt) {
  const auto s = static_cast<size_t>(i);
  const Index nx = dims_.nx, nu = dims_.nu, n = ws_.nlive;
  const Matrix& E = ws_.E[s];
  const Matrix& G = ws_.G[s];
  for (Index l = 0; l < n; ++l) {
    const Index j = ws_.live[static_cast<size_t>(l)];
    for (Index m = 0; m < n; ++m) ws_.Ec(m, l) = E(ws_.live[static_cast<size_t>(m)], j);
    ws_.W1.row(l) = G.row(j);
    if (cross) ws_.W1.row(l) += Hs.block(nx + j, 0, 1, nx);
  }
  if (ws_.sparse) {
    sparse_products();
  } else {
    dense::small_product_add(ws_.Ec.data(), nu, ws_.Kc.data(), nu, n, n, nx, 0.5, ws_.W1.data(),
                             nu);
    dense::small_product(ws_.Ktc.data(), nx, ws_.W1.data(), nu, nx, n, nx, ws_.tmpnn.data(), nx);
  }
  const auto Hxx = Hs.topLeftCorner(nx, nx);
  for (Index col = 0; col < nx; ++col)
    for (Index r = col; r < nx; ++r)
      Pt(r, col) = (Hxx(r, col) + ws_.tmpnn(r, col)) + ws_.tmpnn(col, r);
}

// W1 += 1/2 Ec Kc and tmpnn = Ktc' W1 over the policy's block pattern: the columns of agent
// block b of E K sum over pattern b only, and so do the rows of b of K'W1.
void LqGameSolver::sparse_products() {
  const Index nx = dims_.nx, nu = dims_.nu, n = ws_.nlive;
  for (size_t b = 0; b < dims_.agents.size(); ++b) {
    const auto& a = dims_.agents[b];
    const Index* rows = ws_.pattern.data() + b * static_cast<size_t>(nu);
    const Index m = ws_.npattern[b];
    if (m == 0) continue;  // K is zero on b's columns: so is E K
    dense::indexed_product_add(ws_.Ec.data(), nu, ws_.Kc.data() + a.x_off * nu, nu, n, rows, m,
                               a.x_dim, 0.5, ws_.W1.data() + a.x_off * nu, nu);
  }
  for (size_t b = 0; b < dims_.agents.size(); ++b) {
    const auto& a = dims_.agents[b];
    const Index m = ws_.npattern[b];
    if (m == 0) {  // K is zero on b's columns: so are b's rows of K'W1
      ws_.tmpnn.middleRows(a.x_off, a.x_dim).setZero();
      continue;
    }
    dense::indexed_product(ws_.Ktc.data() + a.x_off, nx, ws_.W1.data(), nu, a.x_dim,
                           ws_.pattern.data() + b * static_cast<size_t>(nu), m, nx,
                           ws_.tmpnn.data() + a.x_off, nx);
  }
}

// P_t = Hxx + Hux'K + K'(Hux + Huu K) + Acl' P_{t+1} Acl (symmetric: its lower triangle by
// triangular products, then mirrored), p_t = qx + K'(qu + Huu k) + Hux'k + Acl'(P ccl + p)
// with Acl = A + B K, ccl = c + B k.
void LqGameSolver::dense_value_update(Index t, Index i, bool cross, const Matrix& Hs,
                                      const Matrix& K, const Vector& k) {
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Index nx = dims_.nx, nu = dims_.nu;
  const auto Hxx = Hs.topLeftCorner(nx, nx);
  const auto Hux = Hs.block(nx, 0, nu, nx);
  const auto Huu = Hs.block(nx, nx, nu, nu);
  const Matrix& Acl = cache_.Acl[ts];
  const Matrix& P = cache_.P[s][ts + 1];
  ws_.tmpnn.noalias() = P * Acl;
  ws_.tmpn = cache_.p[s][ts + 1];
  ws_.tmpn.noalias() += P * ws_.ccl[ts];
  ws_.W1.noalias() = Huu * K;
  if (cross) ws_.W1 += Hux;
  ws_.Pnew = Hxx;
  if (cross) ws_.Pnew.noalias() += Hux.transpose() * K;
  ws_.Pnew.triangularView<Eigen::Lower>() += K.transpose() * ws_.W1;
  ws_.Pnew.triangularView<Eigen::Lower>() += Acl.transpose() * ws_.tmpnn;
  ws_.pnew.noalias() += K.transpose() * ws_.grad.head(nu);
  if (cross) ws_.pnew.noalias() += Hux.transpose() * k;
  ws_.pnew.noalias() += Acl.transpose() * ws_.tmpn;
  cache_.P[s][ts] = ws_.Pnew.selfadjointView<Eigen::Lower>();
}

}  // namespace mhgame::planner
