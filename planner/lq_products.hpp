#pragma once
// The products of the LQ backward pass and the multiplier recovery for each problem shape,
// chosen once per solve (LqGameSolver picks an LqProducts value on a full solve):
//   Dense             A, B dense: B_i'P, A + B K and (A + B K)'P (A + B K);
//   AgentBlocks       A, B block-diagonal by agent: P A, P B, B'P A, B'P B per agent block;
//   Blocks4x2         the same with fixed-size 4 x 2 blocks (every agent 4 states, 2 controls);
//   DoubleIntegrator  4-state blocks that are also double integrators, 2 controls each and any
//                     idle ones after them (the zeros of
//                     LqGameSolver::double_integrator_blocks): every entry of those products
//                     is a sum of at most two non-zero terms.
// The backward pass is written once over a path type (DensePath, BlockPath<XD, UD>, DiPath)
// with the same static members; lq_backward.cpp dispatches on LqProducts once per solve.
#include <vector>

#include "planner/lq_game.hpp"

namespace mhgame::planner::lq_detail {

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

// Acl += B K with block-diagonal B.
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

// Double-integrator kernels (lq_products.cpp): the products above without their zero terms.
// Every entry of a product of these blocks is a sum of at most two non-zero terms, which rounds
// the same in any order, so the policies and trajectory are those of the <4, 2> kernels bit
// for bit. (The recovery's use of di_At / di_Bt, Abar' = A' + K_{-i}' B_{-i}', is another
// formula and agrees to rounding only.)
// out = B'V for the n columns of V (nx x n, leading dimension nx; out: leading dimension nu).
void di_Bt(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B, const double* V,
           Index n, double* out);
// out = A'V for the n columns of V (nx x n, leading dimension nx, as out).
void di_At(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B, const double* V,
           Index n, double* out);
// F A and F B for rows F (nf x nx).
void di_rows_times_dynamics(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                            const Eigen::Ref<const Matrix>& F, Eigen::Ref<Matrix> FA,
                            Eigen::Ref<Matrix> FB);
void di_products(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                 const Matrix& P, const Vector& c, const Vector& p, Matrix& PA, Matrix& PB,
                 Matrix& G, Matrix& E, Vector& v, Vector& Btv);
void di_value_terms(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                    const Matrix& PA, const Vector& w, Matrix& Pnew, Vector& pnew,
                    Eigen::Ref<Vector> qu);

// Acl = A + B K by the path's structure (the double-integrator path keeps no closed loop: its
// recovery applies A and B K through their structure).
void closed_loop(LqProducts path, const std::vector<AgentBlock>& agents, const Matrix& A,
                 const Matrix& B, const Matrix& K, Matrix& Acl);

// Rows F composed with the dynamics: FA = F A, FB = F B.
inline void dense_rows_times_dynamics(const Eigen::Ref<const Matrix>& F, const Matrix& A,
                                      const Matrix& B, Eigen::Ref<Matrix> FA,
                                      Eigen::Ref<Matrix> FB) {
  FA.noalias() = F * A;
  FB.noalias() = F * B;
}

// The path types of the backward pass. kBlocks: the value update works on the block products
// (products, value_terms); otherwise on the closed loop A + B K (Dense).
struct DensePath {
  static constexpr bool kBlocks = false;
  static void rows_times_dynamics(const std::vector<AgentBlock>&, const Matrix& A, const Matrix& B,
                                  const Eigen::Ref<const Matrix>& F, Eigen::Ref<Matrix> FA,
                                  Eigen::Ref<Matrix> FB) {
    dense_rows_times_dynamics(F, A, B, FA, FB);
  }
};

template <int XD, int UD>
struct BlockPath {
  static constexpr bool kBlocks = true;
  static void rows_times_dynamics(const std::vector<AgentBlock>&, const Matrix& A, const Matrix& B,
                                  const Eigen::Ref<const Matrix>& F, Eigen::Ref<Matrix> FA,
                                  Eigen::Ref<Matrix> FB) {
    dense_rows_times_dynamics(F, A, B, FA, FB);
  }
  static void products(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                       const Matrix& P, const Vector& c, const Vector& p, Matrix& PA, Matrix& PB,
                       Matrix& G, Matrix& E, Vector& v, Vector& Btv) {
    block_products<XD, UD>(agents, A, B, P, c, p, PA, PB, G, E, v, Btv);
  }
  static void value_terms(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                          const Matrix& PA, const Vector& w, Matrix& Pnew, Vector& pnew,
                          Eigen::Ref<Vector> qu) {
    block_value_terms<XD, UD>(agents, A, B, PA, w, Pnew, pnew, qu);
  }
};

struct DiPath {
  static constexpr bool kBlocks = true;
  static void rows_times_dynamics(const std::vector<AgentBlock>& agents, const Matrix& A,
                                  const Matrix& B, const Eigen::Ref<const Matrix>& F,
                                  Eigen::Ref<Matrix> FA, Eigen::Ref<Matrix> FB) {
    di_rows_times_dynamics(agents, A, B, F, FA, FB);
  }
  static void products(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                       const Matrix& P, const Vector& c, const Vector& p, Matrix& PA, Matrix& PB,
                       Matrix& G, Matrix& E, Vector& v, Vector& Btv) {
    di_products(agents, A, B, P, c, p, PA, PB, G, E, v, Btv);
  }
  static void value_terms(const std::vector<AgentBlock>& agents, const Matrix& A, const Matrix& B,
                          const Matrix& PA, const Vector& w, Matrix& Pnew, Vector& pnew,
                          Eigen::Ref<Vector> qu) {
    di_value_terms(agents, A, B, PA, w, Pnew, pnew, qu);
  }
};

}  // namespace mhgame::planner::lq_detail
