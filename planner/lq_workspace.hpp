#pragma once
// The LQ game solver's state, in three parts with three lifetimes (lq_game.hpp):
//   LqWorkspace      scratch of one solve, sized once by the constructor; nothing in it is
//                    read before it is written in the same solve;
//   LqResolveCache   what a solve leaves for resolve() and recover(): every stage's value
//                    functions, constraint-to-go, policy and statistics, the rows it saw, the
//                    product path and Hessian pattern it chose, and which game data it was for;
//   LqSolveStats     counts and phase times of the last solve (reported, never used).
#include <cstdint>
#include <vector>

#include "planner/types.hpp"

namespace mhgame::planner {

// The products the backward pass uses, chosen on every full solve (lq_products.hpp).
enum class LqProducts { Dense, AgentBlocks, Blocks4x2, DoubleIntegrator };

namespace lq_detail {

struct LqWorkspace {
  // Per player: constraint-to-go F (up to nx + cap rows before compression, columns [x | 1])
  // and its row count; the stacked stage rows M ([x | u | 1]), their count and the rank on the
  // player's own controls.
  std::vector<Matrix> F, M;
  std::vector<Index> nF, nM, rank;
  // Dense path: B_i'P (m_i x nx). Block paths, per player: PA = P A, PB = P B, G = B'P A,
  // E = B'P B (+ H_uu after the stage system), v = P c + p (P, p of stage t+1); Btv = B'v.
  std::vector<Matrix> BiP, PA, PB, G, E;
  std::vector<Vector> v;
  Vector Btv;
  // Per player, this stage: the block-only value update may apply (local_value_update).
  std::vector<char> local;
  // The stage system [S | R] (size nu + satisfiable rows, padded to 2 nu) and value update
  // (Kt: the stage's K').
  Matrix S, R, Hreg, W1, tmpnn, Pnew, Kt;
  // The stage's live controls (non-zero policy rows; an idle slack's row is zero) when some
  // are not: their indices and count, the policy rows compacted (Kc, nlive x nx, leading
  // dimension nu), K' on their columns (Ktc) and each E restricted to them (Ec, leading
  // dimension nu).
  std::vector<Index> live;
  Index nlive = 0;
  Matrix Kc, Ktc, Ec;
  // The policy's block pattern (block paths): per agent block b of the state, the live
  // controls (positions in `live`) whose row of K is not zero on b's columns,
  // pattern[b * nu + k] for k < npattern[b]; sparse: the value updates use it.
  std::vector<Index> pattern, npattern;
  bool sparse = false;
  Vector pnew, tmpn, tmpn2, grad, gacc;
  Vector tmpu;              ///< nu: scratch of one player's controls (its dimension can exceed nx)
  std::vector<Vector> ccl;  // [t] c + B k (dense value update)
  // Constraint-preserving stage system: every player's control rows of its Q-function, the
  // nullspace bases of its own satisfiable rows and their sizes, and the system's scratch.
  std::vector<Matrix> Qu, Nn;
  std::vector<Index> nfree;
  Matrix BP, Wcp, Ycp, WYcp, Gcp, Pcp, Dcp;
  // Multiplier recovery: the least-squares system, the costates' affine dependence on the
  // multipliers (a + E mu) and the per-stage x-gradients through the others' policies.
  Matrix Wls, Emu, Emu2, Gx, BtE;
  Vector a, a2, btv;
  std::vector<Index> col_knot, col_row;  // least-squares column -> (knot, row)
  std::vector<double> work;
  std::vector<Index> iwork;
};

// Which columns of each player's stage Hessian H are not all zero (a cost touches only some
// agents): the multiplier recovery's gradient H [x; u] runs over them only. Per player, stage
// t's columns are cols[i][t * (nx + nu) + k] for k < ncols[i][t], the first ncols_x[i][t] of
// them state columns; cross[i][t]: H_ux != 0 (the value update's cross terms); local[i][t]:
// H zero outside the player's own agent block.
struct HessianPattern {
  std::vector<std::vector<Index>> cols, ncols, ncols_x;
  std::vector<std::vector<char>> cross, local;
};

struct LqResolveCache {
  // V_t of every player (value function and constraint-to-go after stage t; t = T: terminal),
  // the policy, regularisation and pivot ratio of stage t, and the rows the solve saw. Stages
  // >= low hold results of the last solve (T + 1: none).
  std::vector<std::vector<Matrix>> P, F;  // [i][t]
  std::vector<std::vector<Vector>> p;
  std::vector<std::vector<Index>> nF;
  std::vector<Matrix> K;
  std::vector<Vector> k;
  std::vector<double> ratio;
  std::vector<std::vector<double>> reg;   // [i][t]
  std::vector<std::vector<Matrix>> rows;  // [i][t]
  std::vector<std::vector<Index>> nrows;
  Index low = 0;
  // Per stage, the closed loop A + B K (not on the double-integrator path); stale: recover()
  // set it from another solution's K, not the cached stages'.
  std::vector<Matrix> Acl;
  bool acl_stale = false;
  // Chosen by the last full solve from A, B, H (unchanged within one data revision).
  LqProducts products = LqProducts::Dense;
  HessianPattern hessians;
  // What the cache was computed for: the game object and its data revision (LqGame::
  // data_changed) and the concept (the options: LqGameSolver::cached_opt_); fingerprint: a hash of
  // the data other than the rows (computed only when the solver checks resolve(),
  // LqGameSolver::check_resolve).
  bool valid = false, fingerprinted = false;
  const void* game = nullptr;
  std::uint64_t revision = 0, fingerprint = 0;
  StageEquilibrium concept_kind = StageEquilibrium::Nash;
};

}  // namespace lq_detail
}  // namespace mhgame::planner
