// The active-set method of GameSolver for one linearisation of the SQP (solver.hpp). Every
// iteration is one equality-constrained LQ game solve with the working set's inequality rows:
//  1. Start: no row blocked, step zero; is step zero feasible for the linearised rows?
//  2. Primal-dual updates (optional, SolverOptions::primal_dual_iterations): the working set
//     becomes {its rows with mu >= 0} U {violated rows (primal_dual_adds)}, until it is a
//     fixed point (done) or repeats (on to the primal method).
//  3. The primal method, from a feasible step: a ratio test toward the LQ solution adds the
//     blocking row; a whole step checks the multipliers and drops the most negative one (all
//     of them with batch_drops), and a working set seen before means cycling (DualInfeasible,
//     with the best working set found). From an infeasible step (phase 1): every violated row
//     is added at once, most violated first, in batches that halve when the rows they add are
//     inconsistent.
//  4. A failed LQ solve: halve the phase-1 batch, exclude the row that was added, keep the row
//     that was dropped, or stop (Infeasible, NumericalFailure).
//  Caps: the LQ-solve caps, the time budget and max_active_set_iterations (MaxIterations).
#include <algorithm>
#include <limits>
#include <utility>

#include "planner/solver.hpp"
#include "planner/solver_trace.hpp"

namespace mhgame::planner {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Phase-1 batch size: all violated rows.
constexpr Index kAllRows = std::numeric_limits<Index>::max();
// While a batch is being halved because it made the stage system singular, a part whose pivot
// ratio is below this counts as singular too.
constexpr double kBisectPivot = 1e-10;
// The ratio test's blocking rows: those the LQ solution violates by more than this.
constexpr double kBlockingTol = 1e-10;
}  // namespace

double GameSolver::lin_value(Index c, Index t, const std::vector<Vector>& dx,
                             const std::vector<Vector>& du) const {
  const auto cs = static_cast<size_t>(c);
  const auto ts = static_cast<size_t>(t);
  double v = gval_[cs](t) + Gx_[cs].col(t).dot(dx[ts]);
  if (t < T_) v += Gu_[cs].col(t).dot(du[ts]);
  return v;
}

std::uint64_t GameSolver::working_set_hash() const {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto& w : W_)
    for (char b : w) {
      h ^= static_cast<std::uint64_t>(b + 1);
      h *= 1099511628211ull;
    }
  return h;
}

template <class F>
void GameSolver::for_each_free_inequality(const GameProblem& p, F&& f) const {
  for (Index c = 0; c < C_; ++c) {
    const auto cs = static_cast<size_t>(c);
    const Constraint& con = p.constraints[cs];
    if (con.kind != ConstraintKind::Inequality) continue;
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const auto ts = static_cast<size_t>(t);
      if (!W_[cs][ts] && !blocked_[cs][ts]) f(c, t);
    }
  }
}

template <class F>
void GameSolver::for_each_working_inequality(const GameProblem& p, const LqSolution& s,
                                             F&& f) const {
  for (Index i = 0; i < N_; ++i) {
    const auto is = static_cast<size_t>(i);
    for (Index t = 0; t <= T_; ++t) {
      const auto ts = static_cast<size_t>(t);
      for (Index r = 0; r < lq_.nrows[is][ts]; ++r) {
        const Index c = row_con_[is][ts][static_cast<size_t>(r)];
        if (p.constraints[static_cast<size_t>(c)].kind == ConstraintKind::Inequality)
          f(c, t, s.mu[is](r, t));
      }
    }
  }
}

// Returns max(0, -min mu) over working-set inequalities of an LQ solution; (worst_c, worst_t)
// is the most negative one that may still be dropped (not marked "kept"), or -1.
double GameSolver::dual_violation(const GameProblem& p, const LqSolution& s, Index* worst_c,
                                  Index* worst_t) const {
  double worst = 0.0, worst_droppable = 0.0;
  if (worst_c) *worst_c = -1;
  for_each_working_inequality(p, s, [&](Index c, Index t, double m) {
    worst = std::max(worst, -m);
    if (W_[static_cast<size_t>(c)][static_cast<size_t>(t)] == 1 && -m > worst_droppable) {
      worst_droppable = -m;
      if (worst_c) *worst_c = c;
      if (worst_t) *worst_t = t;
    }
  });
  return worst;
}

template <class F>
void GameSolver::for_each_violated_row(const GameProblem& p, PrimalDualAdds rule, F&& f) const {
  const double tol = opt_.lq.feasibility_tol;
  if (rule == PrimalDualAdds::AllViolated) {
    for_each_free_inequality(p, [&](Index c, Index t) {
      if (lin_value(c, t, sol_.x, sol_.u) < -tol) f(c, t);
    });
    return;
  }
  for (Index c = 0; c < C_; ++c) {
    const auto cs = static_cast<size_t>(c);
    const Constraint& con = p.constraints[cs];
    if (con.kind != ConstraintKind::Inequality) continue;
    Index worst_t = -1;  // the most violated knot of the current run
    double worst_v = 0.0;
    auto end_run = [&]() {
      if (worst_t >= 0) f(c, worst_t);
      worst_t = -1;
    };
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const auto ts = static_cast<size_t>(t);
      const double v = W_[cs][ts] || blocked_[cs][ts] ? 0.0 : lin_value(c, t, sol_.x, sol_.u);
      if (v >= -tol) {
        end_run();
      } else if (Gx_[cs].col(t).cwiseAbs().maxCoeff() == 0.0) {
        end_run();
        f(c, t);  // no state part: its knots are not coupled
      } else if (worst_t < 0 || v < worst_v) {
        worst_t = t;
        worst_v = v;
      }
    }
    end_run();
  }
}

void GameSolver::recover_working_owners(const GameProblem& p) {
  // The owners of the inequality rows build_rows put in the LQ game: those in the working set.
  std::fill(recover_mask_.begin(), recover_mask_.end(), 0);
  for (Index c = 0; c < C_; ++c) {
    const auto cs = static_cast<size_t>(c);
    const Constraint& con = p.constraints[cs];
    if (con.kind != ConstraintKind::Inequality) continue;
    char& owns = recover_mask_[static_cast<size_t>(con.owner)];
    for (Index t = con.first_knot; t <= con.last(T_) && !owns; ++t)
      owns = W_[cs][static_cast<size_t>(t)] ? 1 : 0;
  }
  add_recovery_time(lqs_.recover(lq_, sol_, &recover_mask_));
}

void GameSolver::add_recovery_time(double seconds) {
  stats_.time_lq += seconds;
  stats_.time_lq_multipliers += seconds;
}

SolveStatus GameSolver::active_set(const GameProblem& p, std::string& msg) {
  const SolveStatus st = active_set_steps(p, msg);
  // Every player's multipliers for the outer iteration (a no-op for a failed LQ solution).
  add_recovery_time(lqs_.recover(lq_, sol_));
  return st;
}

SolveStatus GameSolver::active_set_steps(const GameProblem& p, std::string& msg) {
  start_active_set(p);
  SolveStatus status = SolveStatus::MaxIterations;
  if (opt_.primal_dual_iterations > 0 && primal_dual_updates(p, msg, status)) return status;
  for (Index it = 0; it < opt_.max_active_set_iterations; ++it) {
    if (lq_cap_reached(msg)) return SolveStatus::MaxIterations;
    if (time_exceeded()) {
      msg = "time budget exceeded in the active set";
      return SolveStatus::TimeBudgetExceeded;
    }
    const LqStatus st = primal_lq_solve(p, it);
    if (st != LqStatus::Ok) {
      const AfterFailure next = after_failed_solve(p, st, it, msg, status);
      if (next == AfterFailure::Retry) continue;
      if (next == AfterFailure::Stop) return status;
    } else {
      accept_solution();
    }
    if (as_.cur_feasible) {
      if (step_to_blocking_row(p)) continue;
    } else {
      if (add_phase1_batch(p)) continue;
      as_.cur_feasible = true;
    }
    // A whole step taken with no blocking row: check the multipliers, drop a negative one.
    if (check_multipliers(p, msg, status)) return status;
  }
  msg = "active-set iteration cap reached";
  return SolveStatus::MaxIterations;
}

void GameSolver::start_active_set(const GameProblem& p) {
  for (auto& b : blocked_) std::fill(b.begin(), b.end(), 0);
  hashes_.clear();
  added_.clear();
  for (auto& v : dx_) v.setZero();
  for (auto& v : du_) v.setZero();
  as_ = ActiveSetRun{};
  as_.cur_feasible = linearised_start_feasible(p);
  as_.best_dual = kInf;
  as_.batch = opt_.batch_drops;
  // Phase-1 batch size: all violated rows until a batch has to be halved; then twice the part
  // that was taken (1 after a row is excluded), doubling after each batch taken whole. Rows
  // that one batch could not take usually cannot be taken by the next one either (the same
  // constraint at the next knots), and halving from the full set each time costs log2(batch)
  // LQ solves per row taken or excluded.
  as_.phase1_batch = kAllRows;
}

// Is the current point (step zero) feasible for the linearised problem?
bool GameSolver::linearised_start_feasible(const GameProblem& p) const {
  bool feasible = lq_.x0.cwiseAbs().maxCoeff() == 0.0;
  for (Index t = 0; feasible && t < T_; ++t)
    feasible = lq_.c[static_cast<size_t>(t)].cwiseAbs().maxCoeff() <= 1e-12;
  for (Index c = 0; feasible && c < C_; ++c) {
    const Constraint& con = p.constraints[static_cast<size_t>(c)];
    if (con.kind != ConstraintKind::Inequality) continue;
    for (Index t = con.first_knot; t <= con.last(T_); ++t)
      if (gval_[static_cast<size_t>(c)](t) < -opt_.lq.feasibility_tol) feasible = false;
  }
  return feasible;
}

LqStatus GameSolver::solve_lq() {
  // Within one active-set run the LQ game changes only in its working-set rows: after the
  // first LQ solve, the backward pass restarts at the last knot whose rows changed. The
  // multipliers are recovered only where they are used (LqRecovery::Deferred): those of the
  // players with working-set inequality rows after a primal-dual update's solve or a full
  // step, every player's when the active set ends (active_set).
  const LqStatus st =
      as_.lq_fresh ? lqs_.solve(lq_, opt_.stage_equilibrium, opt_.lq, sol_, LqRecovery::Deferred)
                   : lqs_.resolve(lq_, opt_.stage_equilibrium, opt_.lq, sol_, LqRecovery::Deferred);
  as_.lq_fresh = false;
  stats_.lq_stages += lqs_.last_stages_computed();
  stats_.time_lq_multipliers += lqs_.last_phase_times().multipliers;
  return st;
}

LqStatus GameSolver::counted_lq_solve() {
  const double t0 = now_seconds();
  const LqStatus st = solve_lq();
  stats_.time_lq += now_seconds() - t0;
  ++stats_.lq_solves;
  stats_.regularised_stages += sol_.regularised_stages;
  stats_.max_regularisation = std::max(stats_.max_regularisation, sol_.max_regularisation);
  return st;
}

void GameSolver::trace_lq_solve(bool primal_dual, Index it, LqStatus st) const {
  trace_->on_lq_solve({outer_.iteration, primal_dual, it, st, sol_.failed_stage, sol_.failed_player,
                       sol_.min_pivot_ratio, !as_.cur_feasible, W_});
}

void GameSolver::take_whole_step() {
  for (Index t = 0; t <= T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    dx_[ts] = sol_.x[ts];
    if (t < T_) du_[ts] = sol_.u[ts];
  }
}

// W <- {working inequalities with mu >= 0} U {violated ones}, until the working set repeats;
// a repeat that is not a fixed point hands over to the primal (ratio-test) method.
bool GameSolver::primal_dual_updates(const GameProblem& p, std::string& msg, SolveStatus& status) {
  for (Index it = 0; it < opt_.primal_dual_iterations; ++it) {
    if (lq_cap_reached(msg)) {
      status = SolveStatus::MaxIterations;
      return true;
    }
    if (time_exceeded()) {  // up to primal_dual_iterations LQ solves: the budget holds here too
      msg = "time budget exceeded in the active set's primal-dual updates";
      status = SolveStatus::TimeBudgetExceeded;
      return true;
    }
    build_rows(p);
    const LqStatus st = counted_lq_solve();
    if (trace_) trace_lq_solve(true, it, st);
    if (st != LqStatus::Ok) break;
    recover_working_owners(p);
    if (primal_dual_update(p) == 0) {
      take_whole_step();
      status = SolveStatus::Converged;
      return true;
    }
    const std::uint64_t h = working_set_hash();
    if (std::find(hashes_.begin(), hashes_.end(), h) != hashes_.end()) break;
    if (hashes_.size() < hashes_.capacity()) hashes_.push_back(h);
  }
  hashes_.clear();
  return false;
}

// One primal-dual working-set update from the last LQ solution; returns the rows it changed.
Index GameSolver::primal_dual_update(const GameProblem& p) {
  Index changes = 0;
  for_each_working_inequality(p, sol_, [&](Index c, Index t, double mu) {
    if (mu < -opt_.tol_dual) {
      W_[static_cast<size_t>(c)][static_cast<size_t>(t)] = 0;
      ++changes;
    }
  });
  for_each_violated_row(p, opt_.primal_dual_adds, [&](Index c, Index t) {
    W_[static_cast<size_t>(c)][static_cast<size_t>(t)] = 1;
    ++changes;
  });
  return changes;
}

LqStatus GameSolver::primal_lq_solve(const GameProblem& p, Index it) {
  build_rows(p);
  LqStatus st = counted_lq_solve();
  // While a batch is being halved because it made the stage system singular, a part that
  // is barely regular (pivot ratio below kBisectPivot) counts as singular too: accepting it
  // would accept a near-singular working set with huge multipliers.
  if (st == LqStatus::Ok && as_.singular_bisect && !added_.empty() &&
      sol_.min_pivot_ratio < kBisectPivot)
    st = LqStatus::Singular;
  if (trace_) trace_lq_solve(false, it, st);
  return st;
}

GameSolver::AfterFailure GameSolver::after_failed_solve(const GameProblem& p, LqStatus st, Index it,
                                                        std::string& msg, SolveStatus& status) {
  if (added_.size() > 1 && as_.have_prev &&
      (st == LqStatus::Infeasible || (opt_.bisect_singular_batches && st == LqStatus::Singular))) {
    if (st == LqStatus::Singular) as_.singular_bisect = true;
    // A batch of violated rows (phase 1, most violated first) made the linearised
    // constraints inconsistent (or, with bisect_singular_batches, the stage system
    // singular): retry with its more violated half; the rest may come back in a later
    // batch. A single row that fails, or a singular batch without the option, is excluded.
    const size_t keep = added_.size() / 2;
    as_.phase1_halved = !as_.cur_feasible;
    for (size_t j = keep; j < added_.size(); ++j)
      W_[static_cast<size_t>(added_[j].first)][static_cast<size_t>(added_[j].second)] = 0;
    added_.resize(keep);
    return AfterFailure::Retry;
  }
  if (!added_.empty() && as_.have_prev) {
    if (!exclude_added_rows(p, msg)) return AfterFailure::Proceed;
    status = SolveStatus::Infeasible;
    return AfterFailure::Stop;
  }
  if (as_.last_drop_c >= 0 && as_.have_prev) {
    // Dropping that constraint made the working set singular / inconsistent: keep it
    // (it will not be dropped again in this outer iteration) and restore the solution.
    W_[static_cast<size_t>(as_.last_drop_c)][static_cast<size_t>(as_.last_drop_t)] = 2;
    as_.last_drop_c = -1;
    sol_ = prev_sol_;
    build_rows(p);
    return AfterFailure::Proceed;
  }
  bool any = false;
  for (auto& w : W_)
    for (char& b : w) {
      any = any || b;
      b = 0;
    }
  if (it == 0 && any) return AfterFailure::Retry;  // a stale warm working set: start from empty
  msg = st == LqStatus::Infeasible ? "linearised constraints of the working set are inconsistent"
                                   : "singular stage system";
  status = st == LqStatus::Infeasible ? SolveStatus::Infeasible : SolveStatus::NumericalFailure;
  return AfterFailure::Stop;
}

// The rows just added made the working set infeasible / singular: exclude them for this outer
// iteration and continue from the previous LQ solution. True when phase 1 has reached
// max_phase1_exclusions (msg set).
bool GameSolver::exclude_added_rows(const GameProblem& p, std::string& msg) {
  for (const auto& a : added_) {
    W_[static_cast<size_t>(a.first)][static_cast<size_t>(a.second)] = 0;
    blocked_[static_cast<size_t>(a.first)][static_cast<size_t>(a.second)] = 1;
    if (trace_)
      trace_->on_row_excluded({outer_.iteration, a.first, a.second, !as_.cur_feasible,
                               lin_value(a.first, a.second, dx_, du_)});
  }
  added_.clear();
  as_.singular_bisect = false;
  sol_ = prev_sol_;  // back to the last good solution, which stays the one to restore
  build_rows(p);     // row maps of the restored working set
  if (as_.cur_feasible) return false;
  as_.phase1_batch = 1;
  as_.phase1_halved = false;
  if (opt_.max_phase1_exclusions > 0 && ++as_.phase1_exclusions >= opt_.max_phase1_exclusions) {
    msg = "phase 1 excluded " + std::to_string(as_.phase1_exclusions) +
          " violated rows the linearised constraints cannot take (max_phase1_exclusions)";
    return true;
  }
  return false;
}

// A good LQ solution: the rows added are taken (the phase-1 batch grows), and it is the one
// to restore after a failure.
void GameSolver::accept_solution() {
  if (!as_.cur_feasible && !added_.empty()) {
    const Index taken = static_cast<Index>(added_.size());
    if (as_.phase1_halved)
      as_.phase1_batch = 2 * taken;
    else if (as_.phase1_batch != kAllRows)
      as_.phase1_batch = std::min(2 * as_.phase1_batch, kAllRows / 4);
    as_.phase1_halved = false;
  }
  added_.clear();
  as_.singular_bisect = false;
  prev_sol_ = sol_;
  as_.have_prev = true;
}

// Ratio test from the current step toward the LQ solution: steps to the first row that
// blocks and adds it (true), or takes the whole step (false).
bool GameSolver::step_to_blocking_row(const GameProblem& p) {
  double alpha = 1.0;
  Index bc = -1, bt = -1;
  for_each_free_inequality(p, [&](Index c, Index t) {
    const double vn = lin_value(c, t, sol_.x, sol_.u);
    if (vn >= -kBlockingTol) return;
    const double vc = std::max(0.0, lin_value(c, t, dx_, du_));
    const double a = vc / (vc - vn);
    if (a < alpha) {
      alpha = a;
      bc = c;
      bt = t;
    }
  });
  for (Index t = 0; t <= T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    dx_[ts] += alpha * (sol_.x[ts] - dx_[ts]);
    if (t < T_) du_[ts] += alpha * (sol_.u[ts] - du_[ts]);
  }
  const bool blocked = bc >= 0;
  if (blocked) {
    // Re-blocked at once by the constraint just dropped: keep it in the working set.
    const bool keep = bc == as_.last_drop_c && bt == as_.last_drop_t && alpha <= 1e-12;
    W_[static_cast<size_t>(bc)][static_cast<size_t>(bt)] = keep ? 2 : 1;
    added_.push_back({bc, bt});
  }
  as_.last_drop_c = -1;
  return blocked;
}

// Phase 1: takes the whole step and adds every violated inequality at once, most violated
// first, up to the batch size (true); false when none is violated (the step is feasible).
// The worst knot per run instead: 159 failed solves against 132 on highway seeds 1-20's
// recorded scenes.
bool GameSolver::add_phase1_batch(const GameProblem& p) {
  take_whole_step();
  for_each_violated_row(p, PrimalDualAdds::AllViolated, [&](Index c, Index t) {
    W_[static_cast<size_t>(c)][static_cast<size_t>(t)] = 1;
    added_.push_back({c, t});
  });
  if (added_.empty()) return false;
  std::sort(added_.begin(), added_.end(), [&](const auto& a, const auto& b) {
    return lin_value(a.first, a.second, dx_, du_) < lin_value(b.first, b.second, dx_, du_);
  });
  if (static_cast<Index>(added_.size()) > as_.phase1_batch) {
    for (size_t j = static_cast<size_t>(as_.phase1_batch); j < added_.size(); ++j)
      W_[static_cast<size_t>(added_[j].first)][static_cast<size_t>(added_[j].second)] = 0;
    added_.resize(static_cast<size_t>(as_.phase1_batch));
  }
  return true;
}

// After a whole step: true when the multipliers are dual feasible (Converged) or the working
// sets cycle (DualInfeasible, the best one restored); else drops negative multipliers.
bool GameSolver::check_multipliers(const GameProblem& p, std::string& msg, SolveStatus& status) {
  recover_working_owners(p);
  Index wc = -1, wt = -1;
  const double dv = dual_violation(p, sol_, &wc, &wt);
  if (trace_) trace_->on_dual_check({outer_.iteration, dv, wc, wt});
  if (dv <= opt_.tol_dual) {
    status = SolveStatus::Converged;
    return true;
  }
  if (dv < as_.best_dual) {
    as_.best_dual = dv;
    best_sol_ = sol_;
    for (size_t c = 0; c < W_.size(); ++c) W_best_[c] = W_[c];
  }
  const std::uint64_t h = working_set_hash();
  const bool seen = std::find(hashes_.begin(), hashes_.end(), h) != hashes_.end();
  if (seen && as_.batch) {
    as_.batch = false;  // batch drops cycled: continue with single drops
    hashes_.clear();
  }
  if ((seen && !as_.batch && !hashes_.empty()) || wc < 0) {
    std::swap(sol_, best_sol_);
    for (size_t c = 0; c < W_.size(); ++c) W_[c] = W_best_[c];
    build_rows(p);
    stats_.dual_violation = as_.best_dual;
    msg = "active set cycles: no working set with non-negative multipliers";
    status = SolveStatus::DualInfeasible;
    return true;
  }
  if (hashes_.size() < hashes_.capacity()) hashes_.push_back(h);
  if (as_.batch) {
    // Drop every (droppable) working-set inequality with a negative multiplier.
    for_each_working_inequality(p, sol_, [&](Index c, Index t, double mu) {
      char& w = W_[static_cast<size_t>(c)][static_cast<size_t>(t)];
      if (w == 1 && mu < -opt_.tol_dual) w = 0;
    });
  } else {
    W_[static_cast<size_t>(wc)][static_cast<size_t>(wt)] = 0;
  }
  as_.last_drop_c = as_.batch ? -1 : wc;
  as_.last_drop_t = wt;
  return false;
}

}  // namespace mhgame::planner
