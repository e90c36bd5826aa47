// Equality-constrained LQ feedback game solver (see lq_game.hpp for the conventions).
//
// Backward pass, stage t, player i: stack the player's stage rows and its constraint-to-go
// composed with the dynamics; Householder-reduce them on the player's own control columns:
// the first rank_i rows are satisfiable by u^i, the rest do not depend on u^i ("left-over").
// All players' stationarity (in their own control, others' stage controls fixed: Nash) and
// satisfiable rows form one square system, affine in x_t, padded to size 2 nu (unused
// multiplier slots get identity rows). Its solution gives u_t = K_t x_t + k_t. Left-over rows,
// with the policy substituted, become the player's state constraint-to-go at stage t.
// Multipliers: with all policies fixed, player i's whole-horizon KKT conditions give costates
// lambda_t affine in the constraint multipliers; the control stationarity rows then determine
// the multipliers by a (rank-revealing) least-squares solve whose residual is reported.
#include "planner/lq_game.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <utility>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "planner/dense.hpp"

namespace mhgame::planner {

namespace {
constexpr double kZeroRow = 1e-10;
double seconds_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
using AgentBlock = LqGameDims::AgentBlock;

// Block-diagonal A, B (agents' blocks of XD states and UD controls, Eigen::Dynamic for any):
// PA = P A, PB = P B, G = B'P A, E = B'P B, v = P c + p, Btv = B' v.
template <int XD, int UD>
void block_products(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                    const Matrix& P, const Vector& c, const Vector& p, Matrix& PA, Matrix& PB,
                    Matrix& G, Matrix& E, Vector& v, Vector& Btv) {
  for (const auto& a : agents) {
    const auto Ajj = A.block<XD, XD>(a.x_off, a.x_off, a.x_dim, a.x_dim);
    const auto Bjj = B.block<XD, UD>(a.x_off, a.u_off, a.x_dim, a.u_dim);
    const auto Pc = P.middleCols<XD>(a.x_off, a.x_dim);
    PA.middleCols<XD>(a.x_off, a.x_dim).noalias() = Pc.lazyProduct(Ajj);
    PB.middleCols<UD>(a.u_off, a.u_dim).noalias() = Pc.lazyProduct(Bjj);
  }
  v = p;
  if ((c.array() != 0.0).any()) v.noalias() += P * c;  // c = 0 on a dynamically feasible point
  for (const auto& a : agents) {
    const auto Bjj = B.block<XD, UD>(a.x_off, a.u_off, a.x_dim, a.u_dim);
    G.middleRows<UD>(a.u_off, a.u_dim).noalias() =
        Bjj.transpose().lazyProduct(PA.middleRows<XD>(a.x_off, a.x_dim));
    E.middleRows<UD>(a.u_off, a.u_dim).noalias() =
        Bjj.transpose().lazyProduct(PB.middleRows<XD>(a.x_off, a.x_dim));
    Btv.segment<UD>(a.u_off, a.u_dim).noalias() = Bjj.transpose() * v.segment<XD>(a.x_off, a.x_dim);
  }
}

// Acl = A + B K with block-diagonal B.
template <int XD, int UD>
void block_closed_loop(const std::vector<AgentBlock>& agents, const Matrix& B, const Matrix& K,
                       Matrix& Acl) {
  for (const auto& a : agents) {
    const auto Bjj = B.block<XD, UD>(a.x_off, a.u_off, a.x_dim, a.u_dim);
    Acl.middleRows<XD>(a.x_off, a.x_dim).noalias() +=
        Bjj.lazyProduct(K.middleRows<UD>(a.u_off, a.u_dim));
  }
}

// Pnew += A'(PA); pnew += A'w; qu += B'w with block-diagonal A, B.
template <int XD, int UD>
void block_value_terms(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                       const Matrix& PA, const Vector& w, Matrix& Pnew, Vector& pnew,
                       Eigen::Ref<Vector> qu) {
  for (const auto& a : agents) {
    const auto Ajj = A.block<XD, XD>(a.x_off, a.x_off, a.x_dim, a.x_dim);
    const auto Bjj = B.block<XD, UD>(a.x_off, a.u_off, a.x_dim, a.u_dim);
    Pnew.middleRows<XD>(a.x_off, a.x_dim).noalias() +=
        Ajj.transpose().lazyProduct(PA.middleRows<XD>(a.x_off, a.x_dim));
    pnew.segment<XD>(a.x_off, a.x_dim).noalias() +=
        Ajj.transpose() * w.segment<XD>(a.x_off, a.x_dim);
    qu.segment<UD>(a.u_off, a.u_dim).noalias() += Bjj.transpose() * w.segment<XD>(a.x_off, a.x_dim);
  }
}

// Double-integrator agent blocks (LqGameSolver::double_integrator_blocks): per agent, A_jj is
// zero outside its diagonal and (0, 2), (1, 3); B_jj outside (0, 0), (1, 1), (2, 0), (3, 1).
// Then every entry of the products above is a sum of at most two non-zero terms, which rounds
// the same in any order: these kernels give the results of the <4, 2> ones bit for bit, with a
// third of the flops and no zero terms. (The multiplier recovery's use of them, Abar' =
// A' + K_{-i}' B_{-i}', is another formula and agrees to rounding only.)
struct DiBlock {
  // Pairs for rows (0, 1) and (2, 3) of a block: A_jj's diagonal (dA, dB) and (0, 2), (1, 3)
  // (e); B_jj's (0, 0), (1, 1) (b) and (2, 0), (3, 1) (g).
  Eigen::Vector2d dA, dB, e, b, g;
  DiBlock(const Matrix& A, const Matrix& B, const AgentBlock& a) {
    const Index x = a.x_off, u = a.u_off;
    dA << A(x, x), A(x + 1, x + 1);
    dB << A(x + 2, x + 2), A(x + 3, x + 3);
    e << A(x, x + 2), A(x + 1, x + 3);
    b << B(x, u), B(x + 1, u + 1);
    g << B(x + 2, u), B(x + 3, u + 1);
  }
};
// Two consecutive entries of a column (column-major storage).
using Pair = Eigen::Map<Eigen::Vector2d, Eigen::Unaligned>;
using CPair = Eigen::Map<const Eigen::Vector2d, Eigen::Unaligned>;

// out = B'V for the n columns of V (nx x n, column-major with leading dimension nx; out has
// leading dimension nu): rows (u, u + 1) of each agent from its rows (x, x + 1), (x + 2, x + 3).
void di_Bt(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B, const double* V,
           Index n, double* out) {
  const Index nx = A.rows(), nu = B.cols();
  for (const auto& a : agents) {
    const DiBlock m(A, B, a);
    const Index x = a.x_off, u = a.u_off;
    for (Index col = 0; col < n; ++col) {
      const double* v = V + col * nx;
      Pair(out + col * nu + u) =
          m.b.cwiseProduct(CPair(v + x)) + m.g.cwiseProduct(CPair(v + x + 2));
    }
  }
}

// F A and F B for rows F (nf x nx): a constraint-to-go composed with the dynamics, or P A
// and P B.
void di_rows_times_dynamics(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                            const Eigen::Ref<const Matrix>& F, Eigen::Ref<Matrix> FA,
                            Eigen::Ref<Matrix> FB) {
  for (const auto& a : agents) {
    const DiBlock m(A, B, a);
    const Index x = a.x_off, u = a.u_off;
    FA.col(x) = m.dA(0) * F.col(x);
    FA.col(x + 1) = m.dA(1) * F.col(x + 1);
    FA.col(x + 2) = m.e(0) * F.col(x) + m.dB(0) * F.col(x + 2);
    FA.col(x + 3) = m.e(1) * F.col(x + 1) + m.dB(1) * F.col(x + 3);
    FB.col(u) = m.b(0) * F.col(x) + m.g(0) * F.col(x + 2);
    FB.col(u + 1) = m.b(1) * F.col(x + 1) + m.g(1) * F.col(x + 3);
  }
}

void di_products(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                 const Matrix& P, const Vector& c, const Vector& p, Matrix& PA, Matrix& PB,
                 Matrix& G, Matrix& E, Vector& v, Vector& Btv) {
  const Index nx = P.rows(), nu = G.rows();
  di_rows_times_dynamics(agents, A, B, P, PA, PB);
  v = p;
  if ((c.array() != 0.0).any()) v.noalias() += P * c;
  // G = B'(P A), E = B'(P B), Btv = B'v.
  di_Bt(agents, A, B, PA.data(), nx, G.data());
  di_Bt(agents, A, B, PB.data(), nu, E.data());
  di_Bt(agents, A, B, v.data(), 1, Btv.data());
}

void di_value_terms(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                    const Matrix& PA, const Vector& w, Matrix& Pnew, Vector& pnew,
                    Eigen::Ref<Vector> qu) {
  const Index nx = Pnew.rows();
  for (const auto& a : agents) {
    const DiBlock m(A, B, a);
    const Index x = a.x_off, u = a.u_off;
    for (Index col = 0; col < nx; ++col) {
      const double* pa = PA.data() + col * nx;
      double* pn = Pnew.data() + col * nx;
      Pair(pn + x) += m.dA.cwiseProduct(CPair(pa + x));
      Pair(pn + x + 2) += m.e.cwiseProduct(CPair(pa + x)) + m.dB.cwiseProduct(CPair(pa + x + 2));
    }
    const CPair w0(w.data() + x), w2(w.data() + x + 2);
    Pair(pnew.data() + x) += m.dA.cwiseProduct(w0);
    Pair(pnew.data() + x + 2) += m.e.cwiseProduct(w0) + m.dB.cwiseProduct(w2);
    Pair(qu.data() + u) += m.b.cwiseProduct(w0) + m.g.cwiseProduct(w2);
  }
}

// out = A'V for the n columns of V (nx x n, column-major with leading dimension nx, as out):
// the costate recursion's product.
void di_At(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B, const double* V,
           Index n, double* out) {
  const Index nx = A.rows();
  for (const auto& a : agents) {
    const DiBlock m(A, B, a);
    const Index x = a.x_off;
    for (Index col = 0; col < n; ++col) {
      const double* v = V + col * nx;
      double* o = out + col * nx;
      Pair(o + x) = m.dA.cwiseProduct(CPair(v + x));
      Pair(o + x + 2) = m.e.cwiseProduct(CPair(v + x)) + m.dB.cwiseProduct(CPair(v + x + 2));
    }
  }
}

}  // namespace

LqGame::LqGame(const LqGameDims& d) : dims(d) {
  const Index T = d.horizon, nx = d.nx, nu = d.nu, N = d.num_players();
  A.assign(static_cast<size_t>(T), Matrix::Zero(nx, nx));
  B.assign(static_cast<size_t>(T), Matrix::Zero(nx, nu));
  c.assign(static_cast<size_t>(T), Vector::Zero(nx));
  H.assign(static_cast<size_t>(N),
           std::vector<Matrix>(static_cast<size_t>(T), Matrix::Zero(nx + nu, nx + nu)));
  q.assign(static_cast<size_t>(N),
           std::vector<Vector>(static_cast<size_t>(T), Vector::Zero(nx + nu)));
  HT.assign(static_cast<size_t>(N), Matrix::Zero(nx, nx));
  qT.assign(static_cast<size_t>(N), Vector::Zero(nx));
  rows.resize(static_cast<size_t>(N));
  nrows.resize(static_cast<size_t>(N));
  for (Index i = 0; i < N; ++i) {
    rows[static_cast<size_t>(i)].assign(
        static_cast<size_t>(T + 1), Matrix::Zero(d.row_cap[static_cast<size_t>(i)], nx + nu + 1));
    nrows[static_cast<size_t>(i)].assign(static_cast<size_t>(T + 1), 0);
  }
  x0 = Vector::Zero(nx);
}

void LqGame::clear_rows() {
  for (auto& v : nrows) std::fill(v.begin(), v.end(), 0);
}

LqSolution::LqSolution(const LqGameDims& d) {
  const auto T = static_cast<size_t>(d.horizon);
  const auto N = static_cast<size_t>(d.num_players());
  K.assign(T, Matrix::Zero(d.nu, d.nx));
  k.assign(T, Vector::Zero(d.nu));
  x.assign(T + 1, Vector::Zero(d.nx));
  u.assign(T, Vector::Zero(d.nu));
  lambda.assign(N, std::vector<Vector>(T, Vector::Zero(d.nx)));
  mu.resize(N);
  for (size_t i = 0; i < N; ++i) mu[i] = Matrix::Zero(d.row_cap[i], d.horizon + 1);
  regularisation.assign(N, std::vector<double>(T, 0.0));
  recovered.assign(N, 0);
}

LqGameSolver::LqGameSolver(const LqGameDims& d) : dims_(d) {
  const Index T = d.horizon, nx = d.nx, nu = d.nu, N = d.num_players();
  if (static_cast<Index>(d.u_dim.size()) != N || static_cast<Index>(d.row_cap.size()) != N)
    throw InvalidProblem("LqGameDims: per-player vectors of different lengths");
  Index cap_max = 0, mi_max = 0, nc_max = 0;
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    cap_max = std::max(cap_max, d.row_cap[s]);
    mi_max = std::max(mi_max, d.u_dim[s]);
    nc_max = std::max(nc_max, d.row_cap[s] * (T + 1));
    F_.push_back(Matrix::Zero(d.row_cap[s] + nx, nx + 1));
    M_.push_back(Matrix::Zero(d.row_cap[s] + nx, nx + nu + 1));
    BiP_.push_back(Matrix::Zero(d.u_dim[s], nx));
  }
  nF_.assign(static_cast<size_t>(N), 0);
  nM_.assign(static_cast<size_t>(N), 0);
  rank_.assign(static_cast<size_t>(N), 0);
  Acl_.assign(static_cast<size_t>(T), Matrix::Zero(nx, nx));
  ccl_.assign(static_cast<size_t>(T), Vector::Zero(nx));
  BtE_ = Matrix::Zero(nu, std::max<Index>(nc_max, 1));
  btv_ = Vector::Zero(nu);
  S_ = Matrix::Zero(2 * nu, 2 * nu);
  R_ = Matrix::Zero(2 * nu, nx + 1);
  Hreg_ = Matrix::Zero(nx + nu, nx + nu);
  W1_ = Matrix::Zero(nu, nx);
  Kt_ = Matrix::Zero(nx, nu);
  tmpnn_ = Matrix::Zero(nx, nx);
  Pnew_ = Matrix::Zero(nx, nx);
  pnew_ = Vector::Zero(nx);
  tmpn_ = Vector::Zero(nx);
  tmpn2_ = Vector::Zero(nx);
  grad_ = Vector::Zero(nx + nu);
  const Index work = std::max(
      {cap_max + nx, T * mi_max + 1, (nx + nu) * (nx + nu), nc_max + 1, mi_max * mi_max * 4});
  // householder_reduce needs rows + candidates doubles and twice the candidates as indices.
  work_.assign(static_cast<size_t>(2 * work + 16), 0.0);
  iwork_.assign(
      static_cast<size_t>(std::max({4 * nu + 2 * nx, 2 * (nc_max + 1), 2 * (nx + nu + 1)}) + 16),
      0);
  E_ = Matrix::Zero(nx, std::max<Index>(nc_max, 1));
  E2_ = E_;
  Wls_ = Matrix::Zero(std::max<Index>(T * mi_max, 1), nc_max + 1);
  G_ = Matrix::Zero(nx, std::max<Index>(T, 1));
  for (Index i = 0; i < N; ++i) {
    Qu_.push_back(Matrix::Zero(nu, nx + nu + 1));
    Nn_.push_back(Matrix::Zero(d.u_dim[static_cast<size_t>(i)], d.u_dim[static_cast<size_t>(i)]));
  }
  nfree_.assign(static_cast<size_t>(N), 0);
  if (!d.agents.empty()) {
    Index xo = 0, uo = 0;
    for (const auto& a : d.agents) {
      if (a.x_off != xo || a.u_off != uo || a.x_dim < 0 || a.u_dim < 0)
        throw InvalidProblem("LqGameDims: agent blocks must partition x and u in order");
      xo += a.x_dim;
      uo += a.u_dim;
    }
    if (xo != nx || uo != nu)
      throw InvalidProblem("LqGameDims: agent blocks must partition x and u in order");
    for (Index i = 0; i < N; ++i) {
      PA_.push_back(Matrix::Zero(nx, nx));
      PB_.push_back(Matrix::Zero(nx, nu));
      Gb_.push_back(Matrix::Zero(nu, nx));
      Eb_.push_back(Matrix::Zero(nu, nu));
      vb_.push_back(Vector::Zero(nx));
    }
    Btv_ = Vector::Zero(nu);
    uniform42_ = std::all_of(d.agents.begin(), d.agents.end(),
                             [](const auto& a) { return a.x_dim == 4 && a.u_dim == 2; });
  }
  BP_ = Matrix::Zero(nu, nx);
  Wcp_ = Matrix::Zero(nu, nu);
  Ycp_ = Matrix::Zero(nu, nu);
  WYcp_ = Matrix::Zero(nu, nu);
  Gcp_ = Matrix::Zero(nu, nu);
  Pcp_ = Matrix::Zero(nu, nu);
  Dcp_ = Matrix::Zero(nu, std::max<Index>(mi_max, 1));
  a_ = Vector::Zero(nx);
  a2_ = Vector::Zero(nx);
  col_knot_.assign(static_cast<size_t>(nc_max + 1), 0);
  col_row_.assign(static_cast<size_t>(nc_max + 1), 0);
  // resolve() cache. A compressed constraint-to-go has at most nx rows.
  const auto T1 = static_cast<size_t>(T + 1);
  Ps_.assign(static_cast<size_t>(N), std::vector<Matrix>(T1, Matrix::Zero(nx, nx)));
  ps_.assign(static_cast<size_t>(N), std::vector<Vector>(T1, Vector::Zero(nx)));
  Fs_.assign(static_cast<size_t>(N), std::vector<Matrix>(T1, Matrix::Zero(nx, nx + 1)));
  nFs_.assign(static_cast<size_t>(N), std::vector<Index>(T1, 0));
  Ks_.assign(static_cast<size_t>(T), Matrix::Zero(nu, nx));
  ks_.assign(static_cast<size_t>(T), Vector::Zero(nu));
  ratio_.assign(static_cast<size_t>(T), 1.0);
  regs_.assign(static_cast<size_t>(N), std::vector<double>(static_cast<size_t>(T), 0.0));
  rows_seen_.resize(static_cast<size_t>(N));
  nrows_seen_.resize(static_cast<size_t>(N));
  for (Index i = 0; i < N; ++i) {
    rows_seen_[static_cast<size_t>(i)].assign(
        T1, Matrix::Zero(d.row_cap[static_cast<size_t>(i)], nx + nu + 1));
    nrows_seen_[static_cast<size_t>(i)].assign(T1, 0);
  }
  cached_low_ = T + 1;
  hcols_.assign(static_cast<size_t>(N),
                std::vector<Index>(static_cast<size_t>(std::max<Index>(T, 1) * (nx + nu)), 0));
  hncols_.assign(static_cast<size_t>(N), std::vector<Index>(static_cast<size_t>(T), 0));
  hncols_x_ = hncols_;
  hcross_.assign(static_cast<size_t>(N), std::vector<char>(static_cast<size_t>(T), 1));
  hlocal_.assign(static_cast<size_t>(N), std::vector<char>(static_cast<size_t>(T), 0));
  own_agent_.assign(static_cast<size_t>(N), -1);
  local_.assign(static_cast<size_t>(N), 0);
  for (Index i = 0; i < N; ++i)
    for (size_t a = 0; a < d.agents.size(); ++a)
      if (d.agents[a].u_off == d.u_off[static_cast<size_t>(i)] &&
          d.agents[a].u_dim == d.u_dim[static_cast<size_t>(i)] && d.agents[a].u_dim > 0)
        own_agent_[static_cast<size_t>(i)] = static_cast<Index>(a);
  gacc_ = Vector::Zero(nx + nu);
}

namespace {
// Whether any of h[0..n) is non-zero: NaN counts as non-zero (it compares unequal to 0), +0 and
// -0 do not. With SSE2 two compares of two doubles per step OR-ed into masks, a few
// instructions per four entries (a sum of |h| would be one long dependency chain).
inline bool any_nonzero(const double* h, Index n) {
  Index r = 0;
#ifdef __SSE2__
  const __m128d zero = _mm_setzero_pd();
  __m128d m0 = zero, m1 = zero;
  for (; r + 4 <= n; r += 4) {
    m0 = _mm_or_pd(m0, _mm_cmpneq_pd(_mm_loadu_pd(h + r), zero));
    m1 = _mm_or_pd(m1, _mm_cmpneq_pd(_mm_loadu_pd(h + r + 2), zero));
  }
  if (_mm_movemask_pd(_mm_or_pd(m0, m1)) != 0) return true;
#endif
  for (; r < n; ++r)
    if (h[r] != 0.0) return true;
  return false;
}
}  // namespace

void LqGameSolver::scan_hessians(const LqGame& g) {
  const Index T = dims_.horizon, nx = dims_.nx, nu = dims_.nu, nz = nx + nu;
  for (size_t s = 0; s < hcols_.size(); ++s)
    for (Index t = 0; t < T; ++t) {
      const auto ts = static_cast<size_t>(t);
      const Matrix& H = g.H[s][ts];
      Index* cols = hcols_[s].data() + t * nz;
      Index n = 0, nxc = 0;
      // Zero columns (+0 or -0 entries only) are skipped; NaN and infinities count as
      // non-zero.
      bool cross = false;  // H_ux (the control rows of the state columns) is not zero
      for (Index j = 0; j < nz; ++j) {
        const double* h = H.data() + j * nz;
        if (!any_nonzero(h, nz)) continue;
        cols[n++] = j;
        if (j < nx) {
          ++nxc;
          cross = cross || any_nonzero(h + nx, nu);
        }
      }
      hncols_[s][ts] = n;
      hncols_x_[s][ts] = nxc;
      hcross_[s][ts] = cross;
      bool local = own_agent_[s] >= 0;
      if (local) {
        const auto& a = dims_.agents[static_cast<size_t>(own_agent_[s])];
        for (Index k = 0; k < n && local; ++k) {
          const Index j = cols[k];
          local = (j >= a.x_off && j < a.x_off + a.x_dim) ||
                  (j >= nx + a.u_off && j < nx + a.u_off + a.u_dim);
        }
      }
      hlocal_[s][ts] = local ? 1 : 0;
    }
}

// grad_ = q + H_x x + H_u u over H's non-zero columns (hcols_): each entry sums the terms of
// its row in column order from zero, as Eigen's matrix-vector product does (the zero terms it
// adds change no partial sum), so the result is the same bits as the dense product's.
void LqGameSolver::stage_gradient(const LqGame& g, Index i, Index t, const LqSolution& sol) {
  const Index nx = dims_.nx, nu = dims_.nu, nz = nx + nu;
  const auto s = static_cast<size_t>(i);
  const auto ts = static_cast<size_t>(t);
  const Matrix& H = g.H[s][ts];
  const Index* cols = hcols_[s].data() + t * nz;
  const Index n = hncols_[s][ts], nxc = hncols_x_[s][ts];
  const Vector& x = sol.x[ts];
  const Vector& u = sol.u[ts];
  grad_ = g.q[s][ts];
  gacc_.setZero();
  for (Index k = 0; k < nxc; ++k) gacc_.noalias() += H.col(cols[k]) * x(cols[k]);
  grad_ += gacc_;
  gacc_.setZero();
  for (Index k = nxc; k < n; ++k) gacc_.noalias() += H.col(cols[k]) * u(cols[k] - nx);
  grad_ += gacc_;
}

bool LqGameSolver::zero_outside_block(const Matrix& P, Index x0, Index n) {
  const Index nx = P.rows();
  for (Index c = 0; c < nx; ++c) {
    const double* pc = P.data() + c * nx;
    if (c >= x0 && c < x0 + n) {
      if (any_nonzero(pc, x0) || any_nonzero(pc + x0 + n, nx - x0 - n)) return false;
    } else if (any_nonzero(pc, nx)) {
      return false;
    }
  }
  return true;
}

// With P_{t+1}, H_t and the player's policy rows K_i local to its agent block (state columns
// [x0, x0 + xd), controls [o, o + mi)), Y = G + H_ux + 1/2 E K is zero outside rows o..o+mi and
// the block's columns, and K'Y outside the block's rows and columns is a sum of zero terms
// (exactly +0 from Eigen's products, which sum each entry in order from +0). Inside, each
// entry sums its non-zero terms in the same order as Eigen's GEMM (k ascending, from +0), so
// this is the full update's result bit for bit at a fraction of its flops.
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
  const Matrix& G = Gb_[s];
  const Matrix& E = Eb_[s];  // B'P B + H_uu
  // Y rows o..o+mi over the block's columns (in W1_'s storage).
  for (Index c = x0; c < x0 + xd; ++c)
    for (Index r = o; r < o + mi; ++r) {
      double acc = 0.0;
      for (Index k = o; k < o + mi; ++k) acc += E(r, k) * K(k, c);
      W1_(r, c) = cross ? (G(r, c) + Hs(nx + r, c)) + acc * 0.5 : G(r, c) + acc * 0.5;
    }
  Pt.setZero();
  for (Index c = x0; c < x0 + xd; ++c)
    for (Index r = x0; r < x0 + xd; ++r) {
      double acc = 0.0;
      for (Index k = o; k < o + mi; ++k) acc += K(k, r) * W1_(k, c);
      tmpnn_(r, c) = acc;
    }
  for (Index c = x0; c < x0 + xd; ++c)
    for (Index r = c; r < x0 + xd; ++r) Pt(r, c) = (Hs(r, c) + tmpnn_(r, c)) + tmpnn_(c, r);
  return true;
}

namespace {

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

bool LqGameSolver::blocks_valid(const LqGame& g) const {
  if (dims_.agents.empty()) return false;
  const Index nx = dims_.nx;
  // Every column of agent a's blocks of A and B is zero outside the agent's state rows.
  auto local_columns = [nx](const Matrix& X, Index c0, Index nc, Index r0, Index nr) {
    for (Index c = c0; c < c0 + nc; ++c) {
      const double* x = X.data() + c * nx;
      if (any_nonzero(x, r0) || any_nonzero(x + r0 + nr, nx - r0 - nr)) return false;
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
  if (!uniform42_) return false;
  // Per agent, A_jj may be non-zero only on its diagonal and at (0, 2), (1, 3); B_jj only at
  // (0, 0), (1, 1), (2, 0), (3, 1). The entries that must be zero, column by column.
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
    }
  return true;
}

void LqGameSolver::save_rows(const LqGame& g) {
  for (size_t i = 0; i < rows_seen_.size(); ++i)
    for (size_t t = 0; t < rows_seen_[i].size(); ++t) {
      const Index n = g.nrows[i][t];
      nrows_seen_[i][t] = n;
      if (n > 0) rows_seen_[i][t].topRows(n) = g.rows[i][t].topRows(n);
    }
}

LqStatus LqGameSolver::run(const LqGame& g, StageEquilibrium concept_kind,
                           const LqSolverOptions& opt, LqSolution& sol, Index start,
                           LqRecovery recovery) {
  const LqStatus st = solve_from(g, concept_kind, opt, sol, start, recovery);
  save_rows(g);
  have_cache_ = true;
  cached_concept_ = concept_kind;
  cached_opt_ = opt;
  return st;
}

LqStatus LqGameSolver::solve(const LqGame& g, StageEquilibrium concept_kind,
                             const LqSolverOptions& opt, LqSolution& sol, LqRecovery recovery) {
  return run(g, concept_kind, opt, sol, dims_.horizon, recovery);
}

LqStatus LqGameSolver::resolve(const LqGame& g, StageEquilibrium concept_kind,
                               const LqSolverOptions& opt, LqSolution& sol, LqRecovery recovery) {
  const Index T = dims_.horizon;
  Index start = T;
  if (have_cache_ && concept_kind == cached_concept_ && opt == cached_opt_) {
    // The last knot whose rows differ from the previous solve's (-1: none).
    Index changed = -1;
    for (Index t = T; t >= 0 && changed < 0; --t) {
      const auto ts = static_cast<size_t>(t);
      for (size_t i = 0; i < rows_seen_.size(); ++i) {
        const Index n = g.nrows[i][ts];
        if (n != nrows_seen_[i][ts] ||
            (n > 0 && g.rows[i][ts].topRows(n) != rows_seen_[i][ts].topRows(n))) {
          changed = t;
          break;
        }
      }
    }
    // Restart at that stage, from V_{changed+1} if the previous solve computed it.
    start = std::max(changed, cached_low_ - 1);
  }
  return run(g, concept_kind, opt, sol, std::min(start, T), recovery);
}

void LqGameSolver::closed_loop(const LqGame& g, Index t, const Matrix& K) {
  const auto ts = static_cast<size_t>(t);
  Matrix& Acl = Acl_[ts];
  Acl = g.A[ts];
  if (!blk_)
    Acl.noalias() += g.B[ts] * K;
  else if (uniform42_)
    block_closed_loop<4, 2>(dims_.agents, g.B[ts], K, Acl);
  else
    block_closed_loop<Eigen::Dynamic, Eigen::Dynamic>(dims_.agents, g.B[ts], K, Acl);
}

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
  if (!di_) {
    for (Index t = 0; t < dims_.horizon; ++t) closed_loop(g, t, sol.K[static_cast<size_t>(t)]);
    acl_stale_ = true;
  }
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    if (sol.recovered[s] || (players && !(*players)[s])) continue;
    recover_multipliers(g, i, sol);
    sol.recovered[s] = 1;
  }
  return seconds_now() - t0;
}

// Backward pass from stage `start` (T: the terminal stage, a full solve; below T the value
// functions after stage start + 1 come from the cache), forward rollout, multipliers.
LqStatus LqGameSolver::solve_from(const LqGame& g, StageEquilibrium concept_kind,
                                  const LqSolverOptions& opt, LqSolution& sol, Index start,
                                  LqRecovery recovery) {
  const bool cp = concept_kind == StageEquilibrium::ConstraintPreserving;
  const Index T = dims_.horizon, nx = dims_.nx, nu = dims_.nu, N = dims_.num_players();
  sol.status = LqStatus::Ok;
  sol.failed_stage = sol.failed_player = -1;
  sol.max_regularisation = 0.0;
  sol.regularised_stages = 0;
  sol.stationarity_residual = 0.0;
  sol.min_pivot_ratio = 1.0;
  sol.recovered.assign(static_cast<size_t>(N), 0);
  const double t_begin = seconds_now();
  phase_times_ = PhaseTimes{};
  // A failed solve ends in the backward pass: its time is all backward.
  auto fail = [&](LqStatus s, Index t, Index i) {
    phase_times_.backward = seconds_now() - t_begin;
    sol.status = s;
    sol.failed_stage = t;
    sol.failed_player = i;
    return s;
  };
  double* work = work_.data();
  Index* iwork = iwork_.data();
  if (start >= T) {
    blk_ = opt.exploit_block_structure && blocks_valid(g);
    di_ = blk_ && opt.exploit_block_sparsity && double_integrator_blocks(g);
    scan_hessians(g);
  }
  const bool blk = blk_, di = di_;
  // K'Y of the value update by dense::ordered_product: where Eigen's blocked kernel would run.
  const bool ordered_kty = nu + 2 * nx >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD;
  last_stages_computed_ = 0;
  last_local_updates_ = 0;
  // Keeps V_t (every player's value function and constraint-to-go after stage t).
  auto save_stage = [&](Index t) {
    const auto ts = static_cast<size_t>(t);
    for (Index i = 0; i < N; ++i) {
      const auto s = static_cast<size_t>(i);
      nFs_[s][ts] = nF_[s];
      if (nF_[s] > 0) Fs_[s][ts].topRows(nF_[s]) = F_[s].topRows(nF_[s]);
    }
    cached_low_ = t;
  };

  // Compresses player i's constraint-to-go F (nF x (nx+1)); false if inconsistent.
  auto compress_ctg = [&](Index i) {
    const auto s = static_cast<size_t>(i);
    Matrix& F = F_[s];
    Index nf = nF_[s];
    if (nf == 0) return true;
    nf = normalise_rows(F.topRows(nf), nf, nx, opt.feasibility_tol);
    if (nf < 0) return false;
    const Index r = dense::householder_reduce(F.topRows(nf), nf, 0, nx, opt.rank_tol, iwork, work);
    for (Index row = r; row < nf; ++row)
      if (std::abs(F(row, nx)) > opt.feasibility_tol) return false;
    nF_[s] = r;
    return true;
  };

  if (start >= T) {
    // Terminal value functions and constraint-to-go.
    cached_low_ = T + 1;
    for (Index i = 0; i < N; ++i) {
      const auto s = static_cast<size_t>(i);
      Ps_[s][static_cast<size_t>(T)] = g.HT[s];
      ps_[s][static_cast<size_t>(T)] = g.qT[s];
      const Index nr = g.nrows[s][static_cast<size_t>(T)];
      const Matrix& rows = g.rows[s][static_cast<size_t>(T)];
      for (Index r = 0; r < nr; ++r) {
        F_[s].row(r).head(nx) = rows.row(r).head(nx);
        F_[s](r, nx) = rows(r, nx + nu);
      }
      nF_[s] = nr;
      if (!compress_ctg(i)) return fail(LqStatus::Infeasible, T, i);
    }
    save_stage(T);
    start = T - 1;
  } else {
    // Stages after `start` are the previous solve's: their value functions, policies and
    // statistics (accumulated as the full backward pass would: counts, max and min).
    const auto s1 = static_cast<size_t>(start + 1);
    for (Index i = 0; i < N; ++i) {
      const auto s = static_cast<size_t>(i);
      nF_[s] = nFs_[s][s1];
      if (nF_[s] > 0) F_[s].topRows(nF_[s]) = Fs_[s][s1].topRows(nF_[s]);
    }
    for (Index t = start + 1; t < T; ++t) {
      const auto ts = static_cast<size_t>(t);
      sol.K[ts] = Ks_[ts];
      sol.k[ts] = ks_[ts];
      if (!di_ && acl_stale_) closed_loop(g, t, sol.K[ts]);  // recover() used Acl_
      sol.min_pivot_ratio = std::min(sol.min_pivot_ratio, ratio_[ts]);
      for (Index i = 0; i < N; ++i) {
        const double reg = regs_[static_cast<size_t>(i)][ts];
        sol.regularisation[static_cast<size_t>(i)][ts] = reg;
        if (reg > 0.0) {
          ++sol.regularised_stages;
          sol.max_regularisation = std::max(sol.max_regularisation, reg);
        }
      }
    }
    cached_low_ = start + 1;
  }

  for (Index t = start; t >= 0; --t) {
    const auto ts = static_cast<size_t>(t);
    ++last_stages_computed_;
    const Matrix& A = g.A[ts];
    const Matrix& B = g.B[ts];
    const Vector& c = g.c[ts];
    S_.setZero();
    R_.setZero();
    Index nmu = 0;
    for (Index i = 0; i < N; ++i) {
      const auto s = static_cast<size_t>(i);
      const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
      Matrix& M = M_[s];
      const Matrix& F = F_[s];
      Index nr = 0;
      const Index ns = g.nrows[s][ts];
      // Whether the value update may stay in the player's agent block (local_value_update).
      local_[s] = 0;
      if (blk && opt.exploit_local_players && hlocal_[s][ts]) {
        const auto& a = dims_.agents[static_cast<size_t>(own_agent_[s])];
        local_[s] = zero_outside_block(Ps_[s][ts + 1], a.x_off, a.x_dim) ? 1 : 0;
      }
      if (ns > 0) M.topRows(ns) = g.rows[s][ts].topRows(ns);
      nr = ns;
      const Index nf = nF_[s];
      if (nf > 0) {
        if (di) {
          di_rows_times_dynamics(dims_.agents, A, B, F.topLeftCorner(nf, nx),
                                 M.block(nr, 0, nf, nx), M.block(nr, nx, nf, nu));
        } else {
          M.block(nr, 0, nf, nx).noalias() = F.topLeftCorner(nf, nx) * A;
          M.block(nr, nx, nf, nu).noalias() = F.topLeftCorner(nf, nx) * B;
        }
        M.col(nx + nu).segment(nr, nf) = F.col(nx).head(nf);
        M.col(nx + nu).segment(nr, nf).noalias() += F.topLeftCorner(nf, nx) * c;
        nr += nf;
      }
      nr = normalise_rows(M.topRows(nr), nr, nx + nu, opt.feasibility_tol);
      if (nr < 0) return fail(LqStatus::Infeasible, t, i);
      Index* piv = iwork + 2 * nu + 2;  // after the LU permutation storage
      const Index rank =
          nr > 0 ? dense::householder_reduce(M.topRows(nr), nr, nx + o, mi, opt.rank_tol, piv, work)
                 : 0;
      nM_[s] = nr;
      rank_[s] = rank;

      // Player i's stationarity rows: Q^i_{u^i, .} = H_{u^i, .} + B_i' P (A, B, c) + B_i' p.
      const Matrix& H = g.H[s][ts];
      if (blk) {
        // Block-diagonal A and B: P A, P B, B'P A, B'P B and B'(P c + p) for every control
        // row at once (the value update below reuses them), agent block by agent block.
        Matrix &PA = PA_[s], &PB = PB_[s], &G = Gb_[s], &E = Eb_[s];
        Vector& v = vb_[s];
        const Matrix& P = Ps_[s][ts + 1];
        if (di)
          di_products(dims_.agents, A, B, P, c, ps_[s][ts + 1], PA, PB, G, E, v, Btv_);
        else if (uniform42_)
          block_products<4, 2>(dims_.agents, A, B, P, c, ps_[s][ts + 1], PA, PB, G, E, v, Btv_);
        else
          block_products<Eigen::Dynamic, Eigen::Dynamic>(dims_.agents, A, B, P, c, ps_[s][ts + 1],
                                                         PA, PB, G, E, v, Btv_);
        S_.block(o, 0, mi, nu) = H.block(nx + o, nx, mi, nu) + E.middleRows(o, mi);
        R_.block(o, 0, mi, nx) = -H.block(nx + o, 0, mi, nx) - G.middleRows(o, mi);
        R_.col(nx).segment(o, mi) = -g.q[s][ts].segment(nx + o, mi) - Btv_.segment(o, mi);
        if (cp) {
          Matrix& Qu = Qu_[s];
          Qu.leftCols(nx) = H.block(nx, 0, nu, nx) + G;
          Qu.middleCols(nx, nu) = H.block(nx, nx, nu, nu) + E;
          Qu.col(nx + nu) = g.q[s][ts].tail(nu) + Btv_;
        }
      } else {
        Matrix& BiP = BiP_[s];
        BiP.noalias() = B.middleCols(o, mi).transpose() * Ps_[s][ts + 1];
        S_.block(o, 0, mi, nu) = H.block(nx + o, nx, mi, nu);
        S_.block(o, 0, mi, nu).noalias() += BiP * B;
        R_.block(o, 0, mi, nx) = -H.block(nx + o, 0, mi, nx);
        R_.block(o, 0, mi, nx).noalias() -= BiP * A;
        R_.col(nx).segment(o, mi) = -g.q[s][ts].segment(nx + o, mi);
        R_.col(nx).segment(o, mi).noalias() -= BiP * c;
        R_.col(nx).segment(o, mi).noalias() -= B.middleCols(o, mi).transpose() * ps_[s][ts + 1];
      }

      if (cp && !blk) {
        // Constraint-preserving: every player's full control rows of its Q-function.
        Matrix& Qu = Qu_[s];
        BP_.noalias() = B.transpose() * Ps_[s][ts + 1];
        Qu.leftCols(nx) = H.block(nx, 0, nu, nx);
        Qu.leftCols(nx).noalias() += BP_ * A;
        Qu.middleCols(nx, nu) = H.block(nx, nx, nu, nu);
        Qu.middleCols(nx, nu).noalias() += BP_ * B;
        Qu.col(nx + nu) = g.q[s][ts].tail(nu);
        Qu.col(nx + nu).noalias() += BP_ * c;
        Qu.col(nx + nu).noalias() += B.transpose() * ps_[s][ts + 1];
      }
      // Regularise the player's own control Hessian only if its reduced Hessian is not PD.
      double reg = 0.0;
      if (rank < mi) {
        const double scale = 1.0 + S_.block(o, o, mi, mi).cwiseAbs().maxCoeff();
        double delta = 0.0;
        for (int attempt = 0; attempt < 40; ++attempt) {
          if (attempt > 0) {
            delta = delta == 0.0 ? 1e-8 * scale : 4.0 * delta;
            S_.block(o, o, mi, mi).diagonal().array() += delta - reg;
            reg = delta;
          }
          if (reduced_hessian_pd(S_.block(o, o, mi, mi), M.topRows(std::max<Index>(rank, 1)), rank,
                                 nx + o, piv, opt.min_hessian_eig * scale, work))
            break;
          if (attempt == 39) return fail(LqStatus::Singular, t, i);
        }
      }
      sol.regularisation[s][ts] = reg;
      regs_[s][ts] = reg;
      if (cp) {
        if (reg > 0.0) Qu_[s].block(o, nx + o, mi, mi).diagonal().array() += reg;
        nfree_[s] = own_nullspace(M.topRows(std::max<Index>(rank, 1)), rank, nx + o, mi, piv,
                                  Nn_[s].data());
      }
      if (reg > 0.0) {
        ++sol.regularised_stages;
        sol.max_regularisation = std::max(sol.max_regularisation, reg);
      }

      // Satisfiable rows and their multipliers (Lagrangian J - mu' row), packed after the
      // controls: the stage system has size nu + sum_i rank_i.
      for (Index kk = 0; kk < rank; ++kk) {
        const Index row = nu + nmu + kk;
        S_.row(row).head(nu) = M.row(kk).segment(nx, nu);
        R_.row(row).head(nx) = -M.row(kk).head(nx);
        R_(row, nx) = -M(kk, nx + nu);
        for (Index a = 0; a < mi; ++a) S_(o + a, row) = -M(kk, nx + o + a);
      }
      nmu += rank;
    }
    const Index nsys = nu + nmu;
    double ratio = 1.0;
    if (cp) {
      if (!constraint_preserving_stage(opt, &ratio)) return fail(LqStatus::Singular, t, -1);
    } else if (!dense::lu_full_solve(S_.topLeftCorner(nsys, nsys), R_.topRows(nsys),
                                     opt.singular_tol, iwork, &ratio)) {
      return fail(LqStatus::Singular, t, -1);
    }
    sol.min_pivot_ratio = std::min(sol.min_pivot_ratio, ratio);
    ratio_[ts] = ratio;
    Matrix& K = sol.K[ts];
    Vector& k = sol.k[ts];
    K = R_.topLeftCorner(nu, nx);
    k = R_.col(nx).head(nu);
    Ks_[ts] = K;
    ks_[ts] = k;
    if (blk && ordered_kty) Kt_ = K.transpose();  // for the value updates' K'Y
    // The closed-loop matrix for the multiplier recovery (which, with double-integrator
    // blocks, applies A and B K through their structure instead).
    if (!di) {
      closed_loop(g, t, K);
      if (!blk) {
        ccl_[ts] = c;
        ccl_[ts].noalias() += B * k;  // c + B k, for the dense value update
      }
    }

    for (Index i = 0; i < N; ++i) {
      const auto s = static_cast<size_t>(i);
      const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
      // Left-over rows with the policy substituted -> constraint-to-go at stage t.
      const Matrix& M = M_[s];
      Matrix& F = F_[s];
      const Index r0 = rank_[s], nl = nM_[s] - rank_[s];
      if (nl > 0) {
        F.topLeftCorner(nl, nx) = M.block(r0, 0, nl, nx);
        F.topLeftCorner(nl, nx).noalias() += M.block(r0, nx, nl, nu) * K;
        F.col(nx).head(nl) = M.col(nx + nu).segment(r0, nl);
        F.col(nx).head(nl).noalias() += M.block(r0, nx, nl, nu) * k;
      }
      nF_[s] = nl;
      if (!compress_ctg(i)) return fail(LqStatus::Infeasible, t, i);

      // Value function: V_t(x) = Q^i(x, K x + k).
      // With a regularisation the player's own control block of H gets it (in a copy).
      const double reg = sol.regularisation[s][ts];
      if (reg > 0.0) {
        Hreg_ = g.H[s][ts];
        Hreg_.block(nx + o, nx + o, mi, mi).diagonal().array() += reg;
      }
      const Matrix& Hs = reg > 0.0 ? Hreg_ : g.H[s][ts];
      const auto Hxx = Hs.topLeftCorner(nx, nx);
      const auto Hux = Hs.block(nx, 0, nu, nx);
      const auto Huu = Hs.block(nx, nx, nu, nu);
      const Vector& qv = g.q[s][ts];
      // Cross terms are skipped when H_ux = 0 (costs separable in x and u, the usual case; a
      // regularisation changes only H_uu).
      const bool cross = hcross_[s][ts] != 0;
      auto qu = grad_.head(nu);
      qu = qv.tail(nu);
      qu.noalias() += Huu * k;
      pnew_ = qv.head(nx);
      if (blk) {
        // P_t = Hxx + A'P A + K'Y + Y'K with Y = B'P A + Hux + 1/2 (B'P B + Huu) K, and
        // p_t = qx + Hux'k + K'(qu + Huu k) + Acl'(P c + p + P B k) (P, p of stage t+1).
        Matrix &PA = PA_[s], &PB = PB_[s], &E = Eb_[s];
        E += Huu;
        // Straight into V_t's storage: the lower triangle of Hxx + K'Y + Y'K (one pass), then
        // A'PA on whole rows (the upper triangle is overwritten by the mirror below).
        Matrix& Pt = Ps_[s][ts];
        if (local_[s] && local_value_update(i, cross, Hs, K, Pt)) {
          ++last_local_updates_;
        } else {
          // W1 = G + Hux + 1/2 E K, tmpnn = K'W1 (Kt_: K' of this stage). Products that
          // Eigen's blocked kernel would compute go to the ordered kernels (its bits without its
          // packing, dense.hpp); smaller ones Eigen computes coefficient-wise, so it does here.
          W1_ = Gb_[s];
          if (cross) W1_ += Hux;
          if (2 * nu + nx >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD)
            dense::ordered_product_add(E.data(), nu, K.data(), nu, nu, nu, nx, 0.5, W1_.data(), nu);
          else
            W1_.noalias() += 0.5 * E * K;
          if (ordered_kty)
            dense::ordered_product(Kt_.data(), nx, W1_.data(), nu, nx, nu, nx, tmpnn_.data(), nx);
          else
            tmpnn_.noalias() = K.transpose() * W1_;
          for (Index col = 0; col < nx; ++col)
            for (Index r = col; r < nx; ++r)
              Pt(r, col) = (Hxx(r, col) + tmpnn_(r, col)) + tmpnn_(col, r);
        }
        Vector& w = vb_[s];
        w.noalias() += PB * k;
        if (cross) pnew_.noalias() += Hux.transpose() * k;
        if (di)
          di_value_terms(dims_.agents, A, B, PA, w, Pt, pnew_, qu);
        else if (uniform42_)
          block_value_terms<4, 2>(dims_.agents, A, B, PA, w, Pt, pnew_, qu);
        else
          block_value_terms<Eigen::Dynamic, Eigen::Dynamic>(dims_.agents, A, B, PA, w, Pt, pnew_,
                                                            qu);
        pnew_.noalias() += K.transpose() * qu;
        for (Index col = 1; col < nx; ++col)
          for (Index r = 0; r < col; ++r) Pt(r, col) = Pt(col, r);
      } else {
        const Matrix& Acl = Acl_[ts];
        const Vector& ccl = ccl_[ts];
        tmpnn_.noalias() = Ps_[s][ts + 1] * Acl;
        tmpn_ = ps_[s][ts + 1];
        tmpn_.noalias() += Ps_[s][ts + 1] * ccl;
        // P_t = Hxx + Hux'K + K'(Hux + Huu K) + Acl' P_{t+1} Acl is symmetric: accumulate its
        // lower triangle only (triangular products), then mirror.
        W1_.noalias() = Huu * K;
        if (cross) W1_ += Hux;
        Pnew_ = Hxx;
        if (cross) Pnew_.noalias() += Hux.transpose() * K;
        Pnew_.triangularView<Eigen::Lower>() += K.transpose() * W1_;
        Pnew_.triangularView<Eigen::Lower>() += Acl.transpose() * tmpnn_;
        pnew_.noalias() += K.transpose() * qu;
        if (cross) pnew_.noalias() += Hux.transpose() * k;
        pnew_.noalias() += Acl.transpose() * tmpn_;
        Ps_[s][ts] = Pnew_.selfadjointView<Eigen::Lower>();
      }
      ps_[s][ts] = pnew_;
    }
    save_stage(t);
  }

  // Stage-0 left-over rows must hold at x0.
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    for (Index r = 0; r < nF_[s]; ++r) {
      const double v = F_[s].row(r).head(nx).dot(g.x0) + F_[s](r, nx);
      if (std::abs(v) > opt.feasibility_tol * (1.0 + g.x0.cwiseAbs().maxCoeff()))
        return fail(LqStatus::Infeasible, 0, i);
    }
  }

  acl_stale_ = false;  // every stage's closed loop is this policy's

  // Forward rollout.
  const double t_backward = seconds_now();
  phase_times_.backward = t_backward - t_begin;
  sol.x[0] = g.x0;
  for (Index t = 0; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    sol.u[ts] = sol.k[ts];
    sol.u[ts].noalias() += sol.K[ts] * sol.x[ts];
    sol.x[ts + 1] = g.c[ts];
    sol.x[ts + 1].noalias() += g.A[ts] * sol.x[ts];
    sol.x[ts + 1].noalias() += g.B[ts] * sol.u[ts];
  }
  const double t_rollout = seconds_now();
  phase_times_.rollout = t_rollout - t_backward;
  if (recovery == LqRecovery::All) {
    for (Index i = 0; i < N; ++i) {
      recover_multipliers(g, i, sol);
      sol.recovered[static_cast<size_t>(i)] = 1;
    }
  }
  phase_times_.multipliers = seconds_now() - t_rollout;
  return sol.status;
}

// Constraint-preserving stage system (solver-notes section 6). W stacks every player's
// satisfiable rows (control part), Y their range-space columns (player j's row k acts along
// its own control block), P = I - Y (W Y)^{-1} W. Player i's admissible deviations are
// P E_i N_i (N_i: nullspace of its own satisfiable rows); its stationarity is
// (P E_i N_i)' grad_u Q^i = 0. With all satisfiable rows this is square in u. Writes the
// solution [K | k] into R_.topRows(nu).
bool LqGameSolver::constraint_preserving_stage(const LqSolverOptions& opt, double* ratio) {
  const Index nx = dims_.nx, nu = dims_.nu, N = dims_.num_players();
  Index rtot = 0;
  for (Index j = 0; j < N; ++j) rtot += rank_[static_cast<size_t>(j)];
  auto S = S_.topLeftCorner(nu, nu);
  auto R = R_.topRows(nu);
  S.setZero();
  R.setZero();
  Index row = 0;
  auto Wm = Wcp_.topRows(rtot);
  auto Ym = Ycp_.leftCols(rtot);
  Ym.setZero();
  for (Index j = 0; j < N; ++j) {
    const auto s = static_cast<size_t>(j);
    const Index o = dims_.u_off[s], mj = dims_.u_dim[s];
    const Matrix& M = M_[s];
    for (Index kk = 0; kk < rank_[s]; ++kk, ++row) {
      Wm.row(row) = M.row(kk).segment(nx, nu);
      Ym.col(row).segment(o, mj) = M.row(kk).segment(nx + o, mj).transpose();
      S.row(row) = M.row(kk).segment(nx, nu);
      R.row(row).head(nx) = -M.row(kk).head(nx);
      R(row, nx) = -M(kk, nx + nu);
    }
  }
  // P = I - Y (W Y)^{-1} W.
  Pcp_.setIdentity();
  if (rtot > 0) {
    auto WY = WYcp_.topLeftCorner(rtot, rtot);
    WY.noalias() = Wm * Ym;
    auto G = Gcp_.topRows(rtot);
    G = Wm;
    double r = 1.0;
    if (!dense::lu_full_solve(WY, G, opt.singular_tol, iwork_.data(), &r)) return false;
    Pcp_.noalias() -= Ym * G;
  }
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    const Index o = dims_.u_off[s], mi = dims_.u_dim[s], nf = nfree_[s];
    if (nf == 0) continue;
    auto D = Dcp_.leftCols(nf);
    D.noalias() = Pcp_.middleCols(o, mi) * Eigen::Map<const Matrix>(Nn_[s].data(), mi, nf);
    const Matrix& Qu = Qu_[s];
    S.middleRows(row, nf).noalias() = D.transpose() * Qu.middleCols(nx, nu);
    R.middleRows(row, nf).leftCols(nx).noalias() -= D.transpose() * Qu.leftCols(nx);  // R = 0 here
    R.middleRows(row, nf).col(nx).noalias() -= D.transpose() * Qu.col(nx + nu);
    row += nf;
  }
  if (row != nu) return false;
  return dense::lu_full_solve(S, R, opt.singular_tol, iwork_.data(), ratio);
}

void LqGameSolver::recover_multipliers(const LqGame& g, Index i, LqSolution& sol) {
  const Index T = dims_.horizon, nx = dims_.nx, nu = dims_.nu;
  const auto s = static_cast<size_t>(i);
  const Index o = dims_.u_off[s], mi = dims_.u_dim[s];
  Index nc_total = 0;
  for (Index t = 0; t <= T; ++t) nc_total += g.nrows[s][static_cast<size_t>(t)];
  const Index nrow_ls = T * mi;
  auto W = Wls_.topLeftCorner(nrow_ls, nc_total + 1);  // column 0: right-hand side
  W.setZero();

  // Gradient of player i's LQ cost at the solution, and x-gradient through others' policies.
  auto stage_gradient = [&](Index t) {
    const auto ts = static_cast<size_t>(t);
    this->stage_gradient(g, i, t, sol);
    const double reg = sol.regularisation[s][ts];
    if (reg > 0.0) grad_.segment(nx + o, mi) += reg * sol.u[ts].segment(o, mi);
  };
  // Abar = A + B_{-i} K_{-i} = Acl - B_i K_i is applied as Abar' v = Acl' v - K_i' (B_i' v),
  // or, with double-integrator blocks (di_), as A'v + K_{-i}' (B'v)_{-i}: A' and B' by their
  // structure, and only the other players' rows of K.
  const bool di = di_;
  const Index nb = nu - o - mi;  // control rows after player i's
  // out += K_{-i}' X_{-i} for X with nu rows.
  auto add_others_t = [&](const Matrix& K, const auto& X, auto&& out) {
    if (o > 0) out.noalias() += K.topRows(o).transpose() * X.topRows(o);
    if (nb > 0) out.noalias() += K.bottomRows(nb).transpose() * X.bottomRows(nb);
  };
  auto x_gradient_others = [&](Index t) {  // gx = grad_x + K_{-i}' grad_{u^-i} -> tmpn2_
    const auto ts = static_cast<size_t>(t);
    tmpn2_ = grad_.head(nx);
    if (di) {
      add_others_t(sol.K[ts], grad_.tail(nu), tmpn2_);
      return;
    }
    tmpn2_.noalias() += sol.K[ts].transpose() * grad_.tail(nu);
    tmpn2_.noalias() -= sol.K[ts].middleRows(o, mi).transpose() * grad_.segment(nx + o, mi);
  };

  // With no constraint rows (mu empty) and double-integrator blocks, the costate recursion
  // below is this pass's recursion of a_ term for term (the same products in the same order):
  // the costates are a_, kept as the pass goes, and the second pass is skipped.
  const bool costates_here = di && nc_total == 0;
  // lambda_{T-1} = grad l_T - C_T' mu_T.
  Index nc = 0;
  {
    const auto Ts = static_cast<size_t>(T);
    a_ = g.qT[s];
    a_.noalias() += g.HT[s] * sol.x[Ts];
    if (costates_here) sol.lambda[s][Ts - 1] = a_;
    const Matrix& rows = g.rows[s][Ts];
    for (Index r = 0; r < g.nrows[s][Ts]; ++r, ++nc) {
      col_knot_[static_cast<size_t>(nc)] = T;
      col_row_[static_cast<size_t>(nc)] = r;
      E_.col(nc) = -rows.row(r).head(nx).transpose();
    }
  }
  for (Index t = T - 1; t >= 0; --t) {
    const auto ts = static_cast<size_t>(t);
    const Index rb = t * mi;
    stage_gradient(t);
    W.block(rb, 0, mi, 1) = grad_.segment(nx + o, mi);
    if (di) {
      // B'a and B'E (every player's rows; player i's go into W, the others' into Abar').
      di_Bt(dims_.agents, g.A[ts], g.B[ts], a_.data(), 1, btv_.data());
      W.block(rb, 0, mi, 1) += btv_.segment(o, mi);
      if (nc > 0) {
        di_Bt(dims_.agents, g.A[ts], g.B[ts], E_.data(), nc, BtE_.data());
        W.block(rb, 1, mi, nc) = BtE_.block(o, 0, mi, nc);
      }
    } else {
      const auto Bi = g.B[ts].middleCols(o, mi);
      W.block(rb, 0, mi, 1).noalias() += Bi.transpose() * a_;
      if (nc > 0) W.block(rb, 1, mi, nc).noalias() = Bi.transpose() * E_.leftCols(nc);
    }
    const Matrix& rows = g.rows[s][ts];
    const Index ns = g.nrows[s][ts];
    for (Index r = 0; r < ns; ++r)
      for (Index a = 0; a < mi; ++a) W(rb + a, 1 + nc + r) = -rows(r, nx + o + a);
    if (t >= 1) {
      x_gradient_others(t);
      G_.col(t) = tmpn2_;
      if (di) {
        // a_{t-1} = gx + A'a + K_{-i}' (B'a)_{-i}; E_{t-1} = A'E + K_{-i}' (B'E)_{-i}.
        di_At(dims_.agents, g.A[ts], g.B[ts], a_.data(), 1, a2_.data());
        a2_ += tmpn2_;
        add_others_t(sol.K[ts], btv_, a2_);
        if (nc > 0) {
          di_At(dims_.agents, g.A[ts], g.B[ts], E_.data(), nc, E2_.data());
          add_others_t(sol.K[ts], BtE_.leftCols(nc), E2_.leftCols(nc));
        }
      } else {
        const Matrix& Acl = Acl_[ts];
        const auto Ki = sol.K[ts].middleRows(o, mi);
        a2_ = tmpn2_;
        a2_.noalias() += Acl.transpose() * a_;
        auto Bia = tmpn_.head(mi);  // scratch: B_i' a
        Bia = W.block(rb, 0, mi, 1) - grad_.segment(nx + o, mi);
        a2_.noalias() -= Ki.transpose() * Bia;
        if (nc > 0) {
          E2_.leftCols(nc).noalias() = Acl.transpose() * E_.leftCols(nc);
          E2_.leftCols(nc).noalias() -= Ki.transpose() * W.block(rb, 1, mi, nc);
        }
      }
      std::swap(a_, a2_);
      std::swap(E_, E2_);
      if (costates_here) sol.lambda[s][ts - 1] = a_;
    }
    for (Index r = 0; r < ns; ++r) {
      col_knot_[static_cast<size_t>(nc + r)] = t;
      col_row_[static_cast<size_t>(nc + r)] = r;
      E_.col(nc + r) = -rows.row(r).head(nx).transpose();
    }
    nc += ns;
  }

  // Least squares W_mu mu = -w by Householder with column pivoting.
  double* work = work_.data();
  double* muv = work + Wls_.rows() + 8;
  Index* piv = iwork_.data();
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
    mu(col_row_[static_cast<size_t>(j)], col_knot_[static_cast<size_t>(j)]) = muv[j];

  if (costates_here) return;
  // Costates: lambda_{T-1} = grad l_T - C_T' mu_T; lambda_{t-1} = gx_t + Abar_t' lambda_t - C_t'
  // mu_t.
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
    if (di) {
      di_At(dims_.agents, g.A[ts], g.B[ts], lam_next.data(), 1, lam.data());
      lam += G_.col(t);
      di_Bt(dims_.agents, g.A[ts], g.B[ts], lam_next.data(), 1, btv_.data());
      add_others_t(sol.K[ts], btv_, lam);
    } else {
      lam = G_.col(t);
      lam.noalias() += Acl_[ts].transpose() * lam_next;
      auto Bil = grad_.head(mi);  // scratch: B_i' lambda_t
      Bil.noalias() = g.B[ts].middleCols(o, mi).transpose() * lam_next;
      lam.noalias() -= sol.K[ts].middleRows(o, mi).transpose() * Bil;
    }
    const Matrix& rows = g.rows[s][ts];
    for (Index r = 0; r < g.nrows[s][ts]; ++r) lam -= mu(r, t) * rows.row(r).head(nx).transpose();
  }
}

}  // namespace mhgame::planner
