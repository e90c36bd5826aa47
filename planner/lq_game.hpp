#pragma once
// Equality-constrained LQ feedback game: data (HPIPM style: sizes first, allocate once),
// solution, and the solver (backward pass with constraint-to-go -> affine policies
// u_t = K_t x_t + k_t for all players, forward rollout, whole-horizon multiplier recovery).
//
// Player i at stage t: cost 1/2 z'H z + q'z with z = [x_t; u_t] (joint u), terminal
// 1/2 x'H_T x + q_T'x; constraints rows [C D e] meaning C x_t + D u_t + e = 0, where D may only
// be non-zero on player i's control columns. Dynamics x_{t+1} = A x_t + B u_t + c.
// Lagrangian of player i: J^i + sum_t lambda_t'(f_t - x_{t+1}) - sum mu'(constraint rows);
// inequality multipliers (when the row is an active c >= 0) must be >= 0.
#include <vector>

#include "planner/types.hpp"

namespace mhgame::planner {

struct LqGameDims {
  Index nx = 0, nu = 0, horizon = 0;
  std::vector<Index> u_off, u_dim;  // per player control block
  std::vector<Index> row_cap;       // per player: max constraint rows at one knot
  // Optional dynamics structure: agents whose state and control blocks partition x and u (in
  // order), with A and B block-diagonal by agent (product dynamics). The solver checks the
  // zeros of A and B on every solve and uses block products only when they hold (and the
  // option exploit_block_structure is on); empty: dense products.
  struct AgentBlock {
    Index x_off = 0, x_dim = 0, u_off = 0, u_dim = 0;
  };
  std::vector<AgentBlock> agents;
  Index num_players() const { return static_cast<Index>(u_off.size()); }
};

struct LqGame {
  LqGame() = default;
  explicit LqGame(const LqGameDims& dims);
  LqGameDims dims;
  std::vector<Matrix> A, B;  // [t], t < T
  std::vector<Vector> c;
  std::vector<std::vector<Matrix>> H;  // [i][t], (nx+nu)^2, t < T
  std::vector<std::vector<Vector>> q;
  std::vector<Matrix> HT;  // [i], nx x nx
  std::vector<Vector> qT;
  // rows[i][t]: row_cap[i] x (nx + nu + 1) buffer, first nrows[i][t] rows used (t = 0..T;
  // at t = T the control columns must be zero).
  std::vector<std::vector<Matrix>> rows;
  std::vector<std::vector<Index>> nrows;
  Vector x0;
  void clear_rows();
};

enum class LqStatus { Ok, Infeasible, Singular };

struct LqSolution {
  LqSolution() = default;
  explicit LqSolution(const LqGameDims& dims);
  LqStatus status = LqStatus::Ok;
  Index failed_stage = -1, failed_player = -1;
  std::vector<Matrix> K;                    // [t] nu x nx
  std::vector<Vector> k;                    // [t] nu
  std::vector<Vector> x;                    // [t] t = 0..T
  std::vector<Vector> u;                    // [t] t < T
  std::vector<std::vector<Vector>> lambda;  // [i][t] costate of stage-t dynamics, t < T
  std::vector<Matrix> mu;  // [i] row_cap x (T+1): multiplier of row r at knot t = mu[i](r, t)
  // Regularisation added to player i's own control Hessian at stage t ("proximal" term).
  std::vector<std::vector<double>> regularisation;  // [i][t]
  double max_regularisation = 0.0;
  Index regularised_stages = 0;
  // Max over the recovered players of the KKT least-squares residual.
  double stationarity_residual = 0.0;
  // [i]: player i's costates and multipliers are recovered (LqRecovery::Deferred leaves them to
  // LqGameSolver::recover).
  std::vector<char> recovered;
  double min_pivot_ratio = 1.0;  // worst stage-system conditioning indicator
};

struct LqSolverOptions {
  double rank_tol = 1e-9;         // on normalised constraint rows
  double feasibility_tol = 1e-8;  // left-over rows with no gradient must vanish to this
  // Stage system: a pivot ratio below this counts as singular. 1e-13 accepted near-singular
  // working sets (duplicate collision rows of replicas that start from the same state) whose
  // LQ steps were wild: on 3660 recorded closed-loop scenes 1e-11 fails 267 solves instead of
  // 286; on the paper's cases it changes no converged result and saves LQ solves.
  double singular_tol = 1e-11;
  double min_hessian_eig = 1e-9;  // player's own control Hessian: regularise below this
  // Use the agents' block-diagonal dynamics (LqGameDims::agents) in the value-function
  // products. Same equilibrium up to rounding; off: dense products (the reference in tests).
  bool exploit_block_structure = true;
  // With block structure, also use the zeros inside double-integrator agent blocks (4 states,
  // 2 controls; A_jj zero outside its diagonal and (0, 2), (1, 3), B_jj outside (0, 0),
  // (1, 1), (2, 0), (3, 1), at every stage). Policies and trajectory bit-identical, costates
  // and multipliers to rounding (another formula for the recovery); off: the dense 4 x 2
  // block kernels (the reference in tests).
  bool exploit_block_sparsity = true;
  // With block structure, a player whose value function and stage Hessian are zero outside its
  // own agent's block, and whose policy rows are too (a replica with no constraint coupling it
  // to the others since the horizon's end), gets its value update computed on that block only.
  // Bit-identical to the full update (the products outside the block are sums of zeros); off:
  // the full update (the reference in tests).
  bool exploit_local_players = true;
};

// Every field (resolve() reuses a previous solve only under equal options): keep in step.
inline bool operator==(const LqSolverOptions& a, const LqSolverOptions& b) {
  return a.rank_tol == b.rank_tol && a.feasibility_tol == b.feasibility_tol &&
         a.singular_tol == b.singular_tol && a.min_hessian_eig == b.min_hessian_eig &&
         a.exploit_block_structure == b.exploit_block_structure &&
         a.exploit_block_sparsity == b.exploit_block_sparsity &&
         a.exploit_local_players == b.exploit_local_players;
}

// Whether a solve recovers the players' costates and multipliers (the least squares of each
// player's whole-horizon KKT conditions, often the larger part of a solve with many rows) or
// leaves them to LqGameSolver::recover, for a caller that needs them only for some solutions
// (an active set: only after a full step) or some players (those with inequality rows).
enum class LqRecovery { All, Deferred };

class LqGameSolver {
 public:
  LqGameSolver() = default;
  explicit LqGameSolver(const LqGameDims& dims);
  // Solves the game; returns sol.status. Allocation-free once constructed. With
  // ConstraintPreserving the multipliers are still the least-squares fit of each player's
  // whole-horizon KKT conditions (others' policies fixed); the fit's residual is reported.
  LqStatus solve(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
                 LqSolution& sol, LqRecovery recovery = LqRecovery::All);
  // The same solve, for a game that differs from the one of this solver's previous solve (or
  // resolve) only in its constraint rows (rows, nrows), as in an active-set method's working
  // set changes; A, B, c, H, q, HT, qT and x0 must be unchanged (the caller's promise: they
  // are not compared). The backward pass restarts at the last knot whose rows changed, from
  // the value functions kept from the previous solve; the result is bit-identical to solve().
  // Without a usable previous solve (none, another concept or other options) it is solve().
  LqStatus resolve(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
                   LqSolution& sol, LqRecovery recovery = LqRecovery::All);
  // Recovers the costates and multipliers of the players of a successful solution that are not
  // yet (those with players[i] != 0; nullptr: every player): the values solve() would have
  // given, bit for bit. `sol` must come from a solve or resolve of `game` by this solver, in
  // this solver's current problem shape, with the same rows (it may be an earlier solution
  // than the last, of another working set, if `game` has its rows again). Returns the seconds
  // it took.
  double recover(const LqGame& game, LqSolution& sol, const std::vector<char>* players = nullptr);
  // Backward-pass stages the last solve or resolve computed (the rest were reused).
  Index last_stages_computed() const { return last_stages_computed_; }
  // Player-stages of the last solve or resolve whose value update stayed in the player's agent
  // block (LqSolverOptions::exploit_local_players).
  Index last_local_updates() const { return last_local_updates_; }
  // Wall-clock seconds of the last solve or resolve by phase (reported, never used).
  struct PhaseTimes {
    double backward = 0.0;     // value functions, constraint-to-go, policies
    double rollout = 0.0;      // forward pass
    double multipliers = 0.0;  // costates and multipliers (least squares per player)
  };
  const PhaseTimes& last_phase_times() const { return phase_times_; }
  const LqGameDims& dims() const { return dims_; }

 private:
  // solve_from, then keeps the rows, concept and options for the next resolve().
  LqStatus run(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
               LqSolution& sol, Index start, LqRecovery recovery);
  LqStatus solve_from(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
                      LqSolution& sol, Index start, LqRecovery recovery);
  // Acl_[t] = A + B K (the recovery's closed loop without double-integrator blocks).
  void closed_loop(const LqGame& game, Index t, const Matrix& K);
  void save_rows(const LqGame& game);
  void recover_multipliers(const LqGame& game, Index player, LqSolution& sol);
  bool constraint_preserving_stage(const LqSolverOptions& opt, double* ratio);

  LqGameDims dims_;
  // Per player: constraint-to-go (up to nx + cap rows before compression); the value
  // functions of every stage are Ps_, ps_ below.
  std::vector<Matrix> F_;
  std::vector<Index> nF_;
  std::vector<Matrix> M_;  // per player, (cap + nx) x (nx + nu + 1)
  std::vector<Index> nM_, rank_;
  std::vector<Matrix> BiP_;  // per player m_i x nx
  // Block path, per player: PB = P B, G = B'P A, E = B'P B, v = P c + p (P, p of stage t+1).
  std::vector<Matrix> PA_, PB_, Gb_, Eb_;
  std::vector<Vector> vb_;
  Vector Btv_;
  bool uniform42_ = false;  // every agent block 4 states x 2 controls (fixed-size kernels)
  bool blocks_valid(const LqGame& g) const;
  bool double_integrator_blocks(const LqGame& g) const;  // every agent block, every stage
  // Which columns of each player's stage Hessian H are not all zero (a cost touches only some
  // agents), found by a full solve and reused by resolve() (H is unchanged there): the
  // multiplier recovery's gradient H [x; u] runs over them only. Per player, stage t's
  // columns are hcols_[i][t * (nx + nu) + k] for k < hncols_[i][t], the first hncols_x_[i][t]
  // of them state columns; hcross_[i][t]: H_ux != 0 (the value update's cross terms).
  void scan_hessians(const LqGame& g);
  void stage_gradient(const LqGame& g, Index player, Index t, const LqSolution& sol);
  std::vector<std::vector<Index>> hcols_, hncols_, hncols_x_;
  std::vector<std::vector<char>> hcross_;
  // Player i's own agent block (its control block is that agent's; -1: none) and, per stage,
  // whether H_t^i is zero outside that agent's state and control blocks (hlocal_).
  std::vector<Index> own_agent_;
  std::vector<std::vector<char>> hlocal_;
  // True if P (nx x nx) is zero outside the square block [x0, x0 + n).
  static bool zero_outside_block(const Matrix& P, Index x0, Index n);
  // The value update's P_t = Hxx + K'Y + Y'K (lower triangle, before A'PA) for a player whose
  // P_{t+1} and H_t are local to its own agent block a and whose policy rows are too: every
  // product outside the block is a sum of zeros, so only the block is computed (the same bits).
  bool local_value_update(Index i, bool cross, const Matrix& Hs, const Matrix& K, Matrix& Pt);
  std::vector<char> local_;  // per player, this stage: local_value_update may apply
  Vector gacc_;              // scratch of stage_gradient (nx + nu)
  // Per stage, the closed loop A + B K (not with double-integrator blocks, whose multiplier
  // recovery uses B'E and B'v instead: BtE_, btv_).
  std::vector<Matrix> Acl_;
  bool acl_stale_ = false;   // recover() set Acl_ from a solution's K: not the cached stages'
  std::vector<Vector> ccl_;  // c + B k (dense products only)
  Matrix BtE_;
  Vector btv_;
  Matrix S_, R_, Hreg_, W1_, Kt_, tmpnn_, Pnew_;  // Kt_: the stage's K' (block value update)
  Vector pnew_, tmpn_, tmpn2_, grad_;
  std::vector<double> work_;
  std::vector<Index> iwork_;
  // Multiplier recovery workspace.
  Matrix E_, E2_, Wls_, G_;
  // Constraint-preserving concept workspace.
  std::vector<Matrix> Qu_, Nn_;
  std::vector<Index> nfree_;
  Matrix BP_, Wcp_, Ycp_, WYcp_, Gcp_, Pcp_, Dcp_;
  Vector a_, a2_;
  std::vector<Index> col_knot_, col_row_;
  // Every player's value function and constraint-to-go after stage t (V_t; t = T: terminal),
  // the policy, regularisation and pivot ratio of stage t, and the constraint rows the solve
  // saw: the backward pass works in them, and resolve() reuses them. Stages >= cached_low_
  // hold results of the previous solve (T + 1: none).
  std::vector<std::vector<Matrix>> Ps_, Fs_;  // [i][t]
  std::vector<std::vector<Vector>> ps_;
  std::vector<std::vector<Index>> nFs_;
  std::vector<Matrix> Ks_;
  std::vector<Vector> ks_;
  std::vector<double> ratio_;
  std::vector<std::vector<double>> regs_;       // [i][t]
  std::vector<std::vector<Matrix>> rows_seen_;  // [i][t]
  std::vector<std::vector<Index>> nrows_seen_;
  Index cached_low_ = 0;
  bool have_cache_ = false, blk_ = false, di_ = false;
  StageEquilibrium cached_concept_ = StageEquilibrium::Nash;
  LqSolverOptions cached_opt_;
  Index last_stages_computed_ = 0, last_local_updates_ = 0;
  PhaseTimes phase_times_;
};

}  // namespace mhgame::planner
