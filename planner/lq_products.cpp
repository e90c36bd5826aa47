// The double-integrator kernels and the closed loop of each product path (lq_products.hpp).
#include "planner/lq_products.hpp"

namespace mhgame::planner::lq_detail {

namespace {
// Double-integrator agent blocks (LqGameSolver::double_integrator_blocks): per agent, A_jj is
// zero outside its diagonal and (0, 2), (1, 3); B_jj outside (0, 0), (1, 1), (2, 0), (3, 1), and
// in the columns of its idle controls after the first two (an elastic game's slacks, which move
// nothing), whose entries of B'V, F B and B'w are zero.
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

}  // namespace

// out = B'V for the n columns of V (nx x n, column-major with leading dimension nx; out has
// leading dimension nu): rows (u, u + 1) of each agent from its rows (x, x + 1), (x + 2, x + 3);
// the rows of its idle controls (after the first two) zero.
void di_Bt(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B, const double* V,
           Index n, double* out) {
  const Index nx = A.rows(), nu = B.cols();
  for (const auto& a : agents) {
    const DiBlock m(A, B, a);
    const Index x = a.x_off, u = a.u_off, idle = a.u_dim - 2;
    for (Index col = 0; col < n; ++col) {
      const double* v = V + col * nx;
      double* o = out + col * nu + u;
      Pair head(o);
      head = m.b.cwiseProduct(CPair(v + x)) + m.g.cwiseProduct(CPair(v + x + 2));
      for (Index j = 0; j < idle; ++j) o[2 + j] = 0.0;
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
    if (a.u_dim > 2) FB.middleCols(u + 2, a.u_dim - 2).setZero();  // idle controls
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

void closed_loop(LqProducts path, const std::vector<AgentBlock>& agents, const Matrix& A,
                 const Matrix& B, const Matrix& K, Matrix& Acl) {
  Acl = A;
  switch (path) {
    case LqProducts::Dense:
      Acl.noalias() += B * K;
      break;
    case LqProducts::Blocks4x2:
      block_closed_loop<4, 2>(agents, B, K, Acl);
      break;
    case LqProducts::AgentBlocks:
      block_closed_loop<Eigen::Dynamic, Eigen::Dynamic>(agents, B, K, Acl);
      break;
    case LqProducts::DoubleIntegrator:
      break;  // not used: the recovery applies A and B K through their structure
  }
}

}  // namespace mhgame::planner::lq_detail
