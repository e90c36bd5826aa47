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
//
// The solver's code: lq_game.cpp (construction, solve / resolve), lq_backward.cpp (the backward
// pass in stages and the rollout), lq_value_update.cpp (the value updates that do not depend on
// the product path), lq_products.* (the products per problem shape),
// lq_constraint_preserving.cpp, lq_recovery.cpp (costates and multipliers); its state in
// lq_workspace.hpp (scratch, the resolve cache).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "planner/lq_workspace.hpp"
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
  // Whoever changes the data other than the rows (A, B, c, H, q, HT, qT, x0) of a game that
  // was solved calls data_changed(): LqGameSolver::resolve() reuses a previous solve only for
  // the same game object at the same revision (and can verify that the data is unchanged,
  // LqGameSolver::check_resolve). Assigning a game counts as a change.
  void data_changed() { revision_.bump(); }
  std::uint64_t revision() const { return revision_.value(); }

 private:
  class Revision {
   public:
    Revision() = default;
    Revision(const Revision&) = default;
    Revision& operator=(const Revision& o) {
      value_ = std::max(value_, o.value_) + 1;
      return *this;
    }
    void bump() { ++value_; }
    std::uint64_t value() const { return value_; }

   private:
    std::uint64_t value_ = 0;
  };
  Revision revision_;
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
  // With block structure, the value updates' K'Y and E K sums run only over the controls whose
  // policy row is not zero (an elastic game's slack whose row is not in the working set at a
  // knot is a constant there) and, where fewer than half of K's (control, agent) blocks are not
  // zero, block by block over those. Bit-identical to the full update (the skipped terms are
  // exact zeros); off: the full update (the reference in tests).
  bool exploit_idle_controls = true;
};

// Every field (resolve() reuses a previous solve only under equal options): keep in step.
inline bool operator==(const LqSolverOptions& a, const LqSolverOptions& b) {
  return a.rank_tol == b.rank_tol && a.feasibility_tol == b.feasibility_tol &&
         a.singular_tol == b.singular_tol && a.min_hessian_eig == b.min_hessian_eig &&
         a.exploit_block_structure == b.exploit_block_structure &&
         a.exploit_block_sparsity == b.exploit_block_sparsity &&
         a.exploit_local_players == b.exploit_local_players &&
         a.exploit_idle_controls == b.exploit_idle_controls;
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
  // set changes. The backward pass restarts at the last knot whose rows changed, from the value
  // functions kept from the previous solve; the result is bit-identical to solve(). Anything
  // else is a full solve: no usable previous solve (none, another concept or other options),
  // another game object, or the same one after LqGame::data_changed(). With check_resolve on
  // (the default in builds without NDEBUG), a game whose data changed without data_changed()
  // throws std::logic_error.
  LqStatus resolve(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
                   LqSolution& sol, LqRecovery recovery = LqRecovery::All);
  // Whether solve() fingerprints the game's data (other than the rows) and resolve() verifies
  // it: a pass over every matrix of the game, off by default in release builds.
  void set_check_resolve(bool on) { check_resolve_ = on; }
  bool check_resolve() const { return check_resolve_; }
  // Recovers the costates and multipliers of the players of a successful solution that are not
  // yet (those with players[i] != 0; nullptr: every player): the values solve() would have
  // given, bit for bit. `sol` must come from a solve or resolve of `game` by this solver, in
  // this solver's current problem shape, with the same rows (it may be an earlier solution
  // than the last, of another working set, if `game` has its rows again). Returns the seconds
  // it took.
  double recover(const LqGame& game, LqSolution& sol, const std::vector<char>* players = nullptr);
  // Backward-pass stages the last solve or resolve computed (the rest were reused).
  Index last_stages_computed() const { return stats_.stages_computed; }
  // Player-stages of the last solve or resolve whose value update stayed in the player's agent
  // block (LqSolverOptions::exploit_local_players).
  Index last_local_updates() const { return stats_.local_updates; }
  // Player-stages of the last solve or resolve whose value update ran over the live controls
  // only (LqSolverOptions::exploit_idle_controls).
  Index last_live_updates() const { return stats_.live_updates; }
  // Wall-clock seconds of the last solve or resolve by phase (reported, never used).
  struct PhaseTimes {
    double backward = 0.0;     // value functions, constraint-to-go, policies
    double rollout = 0.0;      // forward pass
    double multipliers = 0.0;  // costates and multipliers (least squares per player)
  };
  const PhaseTimes& last_phase_times() const { return stats_.times; }
  const LqGameDims& dims() const { return dims_; }
  // The products the last full solve chose for this problem shape.
  LqProducts products() const { return cache_.products; }

 private:
  struct Stats {
    Index stages_computed = 0, local_updates = 0, live_updates = 0;
    PhaseTimes times;
  };
  // A backward-pass failure: its status, stage and player (-1: the stage system).
  struct Failure {
    LqStatus status = LqStatus::Ok;
    Index stage = -1, player = -1;
  };

  // lq_game.cpp: solve_from, then keeps the rows, concept and options for the next resolve().
  LqStatus run(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
               LqSolution& sol, Index start, LqRecovery recovery);
  void save_rows(const LqGame& game);
  Index first_changed_knot(const LqGame& game) const;  // the last knot whose rows changed
  std::uint64_t fingerprint(const LqGame& game) const;

  // lq_backward.cpp: the backward pass from stage `start` in stages, the rollout, then the
  // recovery (LqRecovery::All).
  LqStatus solve_from(const LqGame& game, StageEquilibrium concept_kind, const LqSolverOptions& opt,
                      LqSolution& sol, Index start, LqRecovery recovery);
  LqProducts choose_products(const LqGame& g, const LqSolverOptions& opt) const;
  bool blocks_valid(const LqGame& g) const;
  bool double_integrator_blocks(const LqGame& g) const;  // every agent block, every stage
  void scan_hessians(const LqGame& g);                   // cache_.hessians
  template <class Path>
  Failure backward_pass(const LqGame& g, bool cp, const LqSolverOptions& opt, LqSolution& sol,
                        Index start);
  Failure terminal_stage(const LqGame& g, const LqSolverOptions& opt);
  void restore_cached_stages(const LqGame& g, LqSolution& sol, Index start);
  template <class Path>
  Failure backward_stage(const LqGame& g, bool cp, const LqSolverOptions& opt, LqSolution& sol,
                         Index t);
  template <class Path>
  bool stage_rows(const LqGame& g, const LqSolverOptions& opt, Index t, Index i);
  template <class Path>
  void stationarity_rows(const LqGame& g, bool cp, Index t, Index i);
  bool regularise(const LqSolverOptions& opt, Index i, double* reg);
  void add_multiplier_rows(Index i, Index nmu);
  bool compress_constraint_to_go(const LqSolverOptions& opt, Index i);
  bool constraint_to_go(const LqSolverOptions& opt, Index i, const Matrix& K, const Vector& k);
  template <class Path>
  void value_update(const LqGame& g, Index t, Index i, const LqSolution& sol);
  template <class Path>
  void block_value_update(const LqGame& g, Index t, Index i, bool cross, const Matrix& Hs,
                          const Matrix& K, const Vector& k);
  void dense_value_update(Index t, Index i, bool cross, const Matrix& Hs, const Matrix& K,
                          const Vector& k);
  // The value update's P_t = Hxx + K'Y + Y'K (lower triangle, before A'PA) for a player whose
  // P_{t+1} and H_t are local to its own agent block and whose policy rows are too: only the
  // block is computed.
  bool local_value_update(Index i, bool cross, const Matrix& Hs, const Matrix& K, Matrix& Pt);
  void policy_pattern(const Matrix& K, bool exploit);
  void sparse_products();
  void live_value_update(Index i, bool cross, const Matrix& Hs, Matrix& Pt);
  // True if P (nx x nx) is zero outside the square block [x0, x0 + n).
  static bool zero_outside_block(const Matrix& P, Index x0, Index n);
  void save_stage(Index t);
  Failure initial_rows_hold(const LqGame& g, const LqSolverOptions& opt) const;
  void rollout(const LqGame& g, LqSolution& sol) const;
  // The current player's pivots of its stage rows (after the LU permutation storage).
  Index* own_pivots() { return ws_.iwork.data() + 2 * dims_.nu + 2; }

  // lq_constraint_preserving.cpp: the constraint-preserving stage system.
  bool constraint_preserving_stage(const LqSolverOptions& opt, double* ratio);

  // lq_recovery.cpp: costates and multipliers.
  void recover_multipliers(const LqGame& game, Index player, LqSolution& sol);
  Index multiplier_system(const LqGame& g, Index player, LqSolution& sol);
  void costate_step(const LqGame& g, Index player, Index t, const LqSolution& sol, Index nc);
  void solve_multipliers(Index player, Index nc_total, LqSolution& sol);
  void costates(const LqGame& g, Index player, LqSolution& sol);
  void stage_gradient(const LqGame& g, Index player, Index t, const LqSolution& sol);

  LqGameDims dims_;
  bool uniform42_ = false;  // every agent block 4 states x 2 controls (fixed-size kernels)
  // Every agent block 4 states x at least 2 controls: the double-integrator kernels' shape, the
  // controls after an agent's first two idle (zero columns of B: an elastic game's slacks).
  bool di_shape_ = false;
  // Player i's own agent block (its control block is that agent's; -1: none).
  std::vector<Index> own_agent_;
  lq_detail::LqWorkspace ws_;
  lq_detail::LqResolveCache cache_;
  LqSolverOptions cached_opt_;  // the options of cache_
#ifdef NDEBUG
  bool check_resolve_ = false;
#else
  bool check_resolve_ = true;
#endif
  Stats stats_;
};

}  // namespace mhgame::planner
