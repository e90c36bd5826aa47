// SQP + active-set solver for constrained feedback Nash games (see solver.hpp).
#include "planner/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>
#ifdef MHGAME_SOLVER_TRACE
#include <cstdio>
#include <cstdlib>
#include <typeinfo>
#endif

namespace mhgame::planner {

namespace {
double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
constexpr double kInf = std::numeric_limits<double>::infinity();
#ifdef MHGAME_SOLVER_TRACE
// With MHGAME_TRACE_W set: the knots of each constraint in the working set, one line each.
void trace_working_set(const std::vector<std::vector<char>>& W) {
  for (size_t c = 0; c < W.size(); ++c) {
    std::fprintf(stderr, "    W c%zu:", c);
    for (size_t t = 0; t < W[c].size(); ++t)
      if (W[c][t]) std::fprintf(stderr, " %zu", t);
    std::fprintf(stderr, "\n");
  }
}
#endif
}  // namespace

void SolverOptions::validate() const {
  auto bad = [](const char* what) { throw InvalidProblem(std::string("SolverOptions: ") + what); };
  if (max_outer_iterations < 1) bad("max_outer_iterations must be >= 1");
  if (max_lq_solves < 1) bad("max_lq_solves must be >= 1");
  if (max_active_set_iterations < 1) bad("max_active_set_iterations must be >= 1");
  if (max_phase1_exclusions < 0) bad("max_phase1_exclusions must be >= 0 (0: no cap)");
  if (max_line_search_steps < 1) bad("max_line_search_steps must be >= 1");
  if (!std::isfinite(time_budget_seconds)) bad("time_budget_seconds must be finite");
  if (!std::isfinite(max_step)) bad("max_step must be finite");
  if (!(max_step_growth >= 1.0) || !std::isfinite(max_step_growth))
    bad("max_step_growth must be finite and >= 1 (1: a fixed cap)");
  if (primal_dual_iterations < 0) bad("primal_dual_iterations must be >= 0");
  if (max_dual_infeasible_iterations < 1) bad("max_dual_infeasible_iterations must be >= 1");
  if (max_stalled_iterations < 0) bad("max_stalled_iterations must be >= 0 (0: off)");
  for (double tol : {tol_step, tol_feasibility, tol_complementarity, tol_dual})
    if (!(tol > 0) || !std::isfinite(tol)) bad("tolerances must be positive and finite");
}

Matrix SolveResult::player_gain(const GameProblem& p, Index player, Index t) const {
  return K.at(static_cast<size_t>(t)).middleRows(p.control_offset(player), p.control_dim(player));
}
Vector SolveResult::player_offset(const GameProblem& p, Index player, Index t) const {
  return k.at(static_cast<size_t>(t)).segment(p.control_offset(player), p.control_dim(player));
}

GameSolver::GameSolver(const GameProblem& shape, SolverOptions options) : opt_(options) {
  opt_.validate();
  shape.validate();
  nx_ = shape.dynamics.state_dim();
  nu_ = shape.dynamics.control_dim();
  T_ = shape.horizon;
  N_ = shape.num_players();
  C_ = static_cast<Index>(shape.constraints.size());
  dims_.nx = nx_;
  dims_.nu = nu_;
  dims_.horizon = T_;
  dims_.row_cap.assign(static_cast<size_t>(N_), 0);
  for (Index i = 0; i < N_; ++i) {
    dims_.u_off.push_back(shape.control_offset(i));
    dims_.u_dim.push_back(shape.control_dim(i));
  }
  for (const auto& c : shape.constraints) ++dims_.row_cap[static_cast<size_t>(c.owner)];
  // Product dynamics: A and B are block-diagonal by agent (the LQ solver checks the zeros).
  for (Index a = 0; a < shape.dynamics.num_agents(); ++a)
    dims_.agents.push_back({shape.dynamics.state_offset(a), shape.dynamics.agent_state_dim(a),
                            shape.dynamics.control_offset(a), shape.dynamics.agent_control_dim(a)});
  lq_ = LqGame(dims_);
  lqs_ = LqGameSolver(dims_);
  sol_ = LqSolution(dims_);
  prev_sol_ = sol_;
  best_sol_ = sol_;
  const auto T = static_cast<size_t>(T_);
  xbar_.assign(T + 1, Vector::Zero(nx_));
  xtrial_ = xbar_;
  ubar_.assign(T, Vector::Zero(nu_));
  utrial_ = ubar_;
  dx_ = xbar_;
  du_ = ubar_;
  uzero_ = Vector::Zero(nu_);
  gx_ = Vector::Zero(nx_);
  gu_ = Vector::Zero(nu_);
  tmpx_ = Vector::Zero(nx_);
  dummy_ux_ = Matrix::Zero(nu_, nx_);
  dummy_uu_ = Matrix::Zero(nu_, nu_);
  mu_.assign(static_cast<size_t>(C_), Vector::Zero(T_ + 1));
  lambda_.assign(static_cast<size_t>(N_), std::vector<Vector>(T, Vector::Zero(nx_)));
  W_.assign(static_cast<size_t>(C_), std::vector<char>(T + 1, 0));
  blocked_ = W_;
  W_best_ = W_;
  row_con_.resize(static_cast<size_t>(N_));
  for (Index i = 0; i < N_; ++i)
    row_con_[static_cast<size_t>(i)].assign(
        T + 1, std::vector<Index>(static_cast<size_t>(dims_.row_cap[static_cast<size_t>(i)]), -1));
  Gx_.assign(static_cast<size_t>(C_), Matrix::Zero(nx_, T_ + 1));
  Gu_.assign(static_cast<size_t>(C_), Matrix::Zero(nu_, T_ + 1));
  gval_.assign(static_cast<size_t>(C_), Vector::Zero(T_ + 1));
  recover_mask_.assign(static_cast<size_t>(N_), 0);
  hashes_.reserve(static_cast<size_t>(opt_.max_active_set_iterations + 2));
  added_.reserve(static_cast<size_t>(C_ * (T_ + 1) + 1));
}

void GameSolver::set_options(const SolverOptions& o) {
  o.validate();
  opt_ = o;
  hashes_.reserve(static_cast<size_t>(opt_.max_active_set_iterations + 2));
}

SolveResult GameSolver::make_result() const {
  SolveResult r;
  const auto T = static_cast<size_t>(T_);
  r.xs.assign(T + 1, Vector::Zero(nx_));
  r.us.assign(T, Vector::Zero(nu_));
  r.K.assign(T, Matrix::Zero(nu_, nx_));
  r.k.assign(T, Vector::Zero(nu_));
  r.multipliers.assign(static_cast<size_t>(C_), Vector::Zero(T_ + 1));
  r.working_set.assign(static_cast<size_t>(C_), std::vector<char>(T + 1, 0));
  r.costates.assign(static_cast<size_t>(N_), std::vector<Vector>(T, Vector::Zero(nx_)));
  r.message.reserve(256);
  return r;
}

void GameSolver::check_shape(const GameProblem& p) const {
  p.validate();
  bool ok = p.dynamics.state_dim() == nx_ && p.dynamics.control_dim() == nu_ && p.horizon == T_ &&
            p.num_players() == N_ && static_cast<Index>(p.constraints.size()) == C_;
  for (Index i = 0; ok && i < N_; ++i)
    ok = p.control_offset(i) == dims_.u_off[static_cast<size_t>(i)] &&
         p.control_dim(i) == dims_.u_dim[static_cast<size_t>(i)];
  for (Index c = 0; ok && c < C_; ++c) ok = p.constraints[static_cast<size_t>(c)].owner >= 0;
  if (ok) {
    // Row capacity per player must match (constraint ownership counts).
    for (Index i = 0; ok && i < N_; ++i) {
      Index n = 0;
      for (const auto& c : p.constraints) n += c.owner == i ? 1 : 0;
      ok = n == dims_.row_cap[static_cast<size_t>(i)];
    }
  }
  if (!ok)
    throw InvalidProblem("GameSolver: problem shape differs from the one the solver was built for");
}

bool GameSolver::time_exceeded() const {
  return opt_.time_budget_seconds > 0 && now_seconds() - t_start_ > opt_.time_budget_seconds;
}

bool GameSolver::lq_cap_reached(std::string& msg) const {
  if (stats_.lq_solves >= opt_.max_lq_solves) {
    msg = "LQ-solve cap reached in the active set";
    return true;
  }
  if (control_ && stats_.lq_solves >= control_->max_lq_solves.load(std::memory_order_relaxed)) {
    msg = "stopped by the caller's LQ-solve cap";
    return true;
  }
  return false;
}

void GameSolver::initialise(const GameProblem& p, const WarmStart& warm) {
  const double dt = p.dt;
  for (auto& v : mu_) v.setZero();
  for (auto& pl : lambda_)
    for (auto& v : pl) v.setZero();
  for (auto& w : W_) std::fill(w.begin(), w.end(), 0);
  if (warm.previous != nullptr) {
    const SolveResult& prev = *warm.previous;
    const Index s = warm.shift;
    if (s < 0 || static_cast<Index>(prev.xs.size()) != T_ + 1 ||
        static_cast<Index>(prev.us.size()) != T_ ||
        static_cast<Index>(prev.multipliers.size()) != C_ ||
        static_cast<Index>(prev.costates.size()) != N_ || static_cast<Index>(prev.K.size()) != T_)
      throw InvalidProblem("GameSolver: warm start from a result of a different shape");
    // Shifted controls with the previous feedback, rolled out from the new x0.
    xbar_[0] = p.x0;
    for (Index t = 0; t < T_; ++t) {
      const auto ts = static_cast<size_t>(t);
      const Index src = t + s;
      if (src < T_) {
        const auto ss = static_cast<size_t>(src);
        ubar_[ts] = prev.us[ss];
        tmpx_ = xbar_[ts] - prev.xs[ss];
        ubar_[ts].noalias() += prev.K[ss] * tmpx_;
      } else {
        ubar_[ts] = prev.us[static_cast<size_t>(T_ - 1)];
      }
      p.dynamics.step(xbar_[ts], ubar_[ts], dt, xbar_[ts + 1]);
    }
    for (Index c = 0; c < C_; ++c)
      for (Index t = 0; t + s <= T_; ++t) {
        W_[static_cast<size_t>(c)][static_cast<size_t>(t)] =
            prev.working_set[static_cast<size_t>(c)][static_cast<size_t>(t + s)];
        mu_[static_cast<size_t>(c)](t) = prev.multipliers[static_cast<size_t>(c)](t + s);
      }
    for (Index i = 0; i < N_; ++i)
      for (Index t = 0; t + s < T_; ++t)
        lambda_[static_cast<size_t>(i)][static_cast<size_t>(t)] =
            prev.costates[static_cast<size_t>(i)][static_cast<size_t>(t + s)];
    return;
  }
  switch (p.guess.kind) {
    case InitialGuess::Kind::Trajectory:
      for (Index t = 0; t <= T_; ++t)
        xbar_[static_cast<size_t>(t)] = p.guess.xs[static_cast<size_t>(t)];
      for (Index t = 0; t < T_; ++t)
        ubar_[static_cast<size_t>(t)] = p.guess.us[static_cast<size_t>(t)];
      return;
    case InitialGuess::Kind::RolloutState:
      xbar_[0] = p.guess.state;
      break;
    case InitialGuess::Kind::None:
      xbar_[0] = p.x0;
      break;
  }
  for (Index t = 0; t < T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    ubar_[ts].setZero();
    p.dynamics.step(xbar_[ts], ubar_[ts], dt, xbar_[ts + 1]);
  }
}

void GameSolver::evaluate_derivatives(const GameProblem& p) {
  const Index nx = nx_, nu = nu_;
  const bool linear = p.dynamics.is_linear();
  for (Index t = 0; t < T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    const Vector& x = xbar_[ts];
    const Vector& u = ubar_[ts];
    p.dynamics.jacobians(x, u, p.dt, lq_.A[ts], lq_.B[ts]);
    p.dynamics.step(x, u, p.dt, lq_.c[ts]);
    lq_.c[ts] -= xbar_[ts + 1];
    for (Index i = 0; i < N_; ++i) {
      const auto s = static_cast<size_t>(i);
      Matrix& H = lq_.H[s][ts];
      Vector& q = lq_.q[s][ts];
      H.setZero();
      q.setZero();
      for (const auto& term : p.players[s].cost.running)
        if (term.active(t, T_))
          term.term->add_derivatives(x, u, term.weight, q.head(nx), q.tail(nu),
                                     H.topLeftCorner(nx, nx), H.block(nx, 0, nu, nx),
                                     H.bottomRightCorner(nu, nu));
      if (!linear)
        p.dynamics.add_weighted_hessian(x, u, p.dt, lambda_[s][ts], H.topLeftCorner(nx, nx),
                                        H.block(nx, 0, nu, nx), H.bottomRightCorner(nu, nu));
    }
  }
  for (Index i = 0; i < N_; ++i) {
    const auto s = static_cast<size_t>(i);
    lq_.HT[s].setZero();
    lq_.qT[s].setZero();
    for (const auto& term : p.players[s].cost.terminal)
      term.term->add_derivatives(xbar_[static_cast<size_t>(T_)], uzero_, term.weight, lq_.qT[s],
                                 gu_, lq_.HT[s], dummy_ux_, dummy_uu_);
  }
  // Constraints: values, gradients, and curvature with the Lagrangian sign (J - mu c).
  for (Index c = 0; c < C_; ++c) {
    const auto cs = static_cast<size_t>(c);
    const Constraint& con = p.constraints[cs];
    const auto s = static_cast<size_t>(con.owner);
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const auto ts = static_cast<size_t>(t);
      const Vector& x = xbar_[ts];
      const Vector& u = t < T_ ? ubar_[ts] : uzero_;
      gval_[cs](t) = con.function->value(x, u) + con.offset(t);
      con.function->gradient(x, u, gx_, gu_);
      Gx_[cs].col(t) = gx_;
      Gu_[cs].col(t) = gu_;
      const double m = mu_[cs](t);
      if (m != 0.0 && opt_.constraint_curvature && !con.function->is_linear()) {
        if (t < T_) {
          Matrix& H = lq_.H[s][ts];
          con.function->add_weighted_hessian(x, u, -m, H.topLeftCorner(nx, nx),
                                             H.block(nx, 0, nu, nx), H.bottomRightCorner(nu, nu));
        } else {
          con.function->add_weighted_hessian(x, u, -m, lq_.HT[s], dummy_ux_, dummy_uu_);
        }
      }
    }
  }
  for (Index i = 0; i < N_; ++i)
    for (Index t = 0; t < T_; ++t) {
      Matrix& H = lq_.H[static_cast<size_t>(i)][static_cast<size_t>(t)];
      H.block(0, nx, nx, nu) = H.block(nx, 0, nu, nx).transpose();
    }
  lq_.x0 = p.x0 - xbar_[0];
  lq_.data_changed();  // a new linearisation: resolve() may not reuse the last solve's stages
}

void GameSolver::build_rows(const GameProblem& p) {
  lq_.clear_rows();
  for (Index c = 0; c < C_; ++c) {
    const auto cs = static_cast<size_t>(c);
    const Constraint& con = p.constraints[cs];
    const auto s = static_cast<size_t>(con.owner);
    const bool eq = con.kind == ConstraintKind::Equality;
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const auto ts = static_cast<size_t>(t);
      if (!eq && !W_[cs][ts]) continue;
      Index& r = lq_.nrows[s][ts];
      Matrix& rows = lq_.rows[s][ts];
      rows.row(r).head(nx_) = Gx_[cs].col(t).transpose();
      rows.row(r).segment(nx_, nu_) = Gu_[cs].col(t).transpose();
      rows(r, nx_ + nu_) = gval_[cs](t);
      row_con_[s][ts][static_cast<size_t>(r)] = c;
      ++r;
    }
  }
}

double GameSolver::lin_value(Index c, Index t, const std::vector<Vector>& dx,
                             const std::vector<Vector>& du) const {
  const auto cs = static_cast<size_t>(c);
  const auto ts = static_cast<size_t>(t);
  double v = gval_[cs](t) + Gx_[cs].col(t).dot(dx[ts]);
  if (t < T_) v += Gu_[cs].col(t).dot(du[ts]);
  return v;
}

double GameSolver::violation(const GameProblem& p, const std::vector<Vector>& xs,
                             const std::vector<Vector>& us, double* l1) const {
  double vmax = 0.0, vsum = 0.0;
  for (Index c = 0; c < C_; ++c) {
    const Constraint& con = p.constraints[static_cast<size_t>(c)];
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const auto ts = static_cast<size_t>(t);
      const double g = con.function->value(xs[ts], t < T_ ? us[ts] : uzero_) + con.offset(t);
      const double v = con.kind == ConstraintKind::Equality ? std::abs(g) : std::max(0.0, -g);
      vmax = std::max(vmax, v);
      vsum += v;
    }
  }
  if (l1) *l1 = vsum;
  return vmax;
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
  // Within one active-set run the LQ game changes only in its working-set rows: after the
  // first LQ solve, the backward pass restarts at the last knot whose rows changed.
  bool lq_fresh = true;
  // The multipliers are recovered only where they are used (LqRecovery::Deferred): those of
  // the players with working-set inequality rows after a primal-dual update's solve or a full
  // step, every player's when the active set ends (active_set).
  auto solve_lq = [&]() {
    const LqStatus st =
        lq_fresh ? lqs_.solve(lq_, opt_.stage_equilibrium, opt_.lq, sol_, LqRecovery::Deferred)
                 : lqs_.resolve(lq_, opt_.stage_equilibrium, opt_.lq, sol_, LqRecovery::Deferred);
    lq_fresh = false;
    stats_.lq_stages += lqs_.last_stages_computed();
    stats_.time_lq_multipliers += lqs_.last_phase_times().multipliers;
    return st;
  };
  for (auto& b : blocked_) std::fill(b.begin(), b.end(), 0);
  hashes_.clear();
  added_.clear();
  for (auto& v : dx_) v.setZero();
  for (auto& v : du_) v.setZero();
  // Is the current point (step zero) feasible for the linearised problem?
  bool cur_feasible = lq_.x0.cwiseAbs().maxCoeff() == 0.0;
  for (Index t = 0; cur_feasible && t < T_; ++t)
    cur_feasible = lq_.c[static_cast<size_t>(t)].cwiseAbs().maxCoeff() <= 1e-12;
  for (Index c = 0; cur_feasible && c < C_; ++c) {
    const Constraint& con = p.constraints[static_cast<size_t>(c)];
    if (con.kind != ConstraintKind::Inequality) continue;
    for (Index t = con.first_knot; t <= con.last(T_); ++t)
      if (gval_[static_cast<size_t>(c)](t) < -opt_.lq.feasibility_tol) cur_feasible = false;
  }
  double best_dual = kInf;
  bool have_prev = false;
  bool batch = opt_.batch_drops;
  Index last_drop_c = -1, last_drop_t = -1;
  const double tol_lin = 1e-10;
  bool singular_bisect = false;  // halving a phase-1 batch that made the stage system singular
  Index phase1_exclusions = 0;
  // Phase-1 batch size: all violated rows until a batch has to be halved; then twice the part
  // that was taken (1 after a row is excluded), doubling after each batch taken whole. Rows
  // that one batch could not take usually cannot be taken by the next one either (the same
  // constraint at the next knots), and halving from the full set each time costs log2(batch)
  // LQ solves per row taken or excluded.
  constexpr Index kAllRows = std::numeric_limits<Index>::max();
  Index phase1_batch = kAllRows;
  bool phase1_halved = false;
  constexpr double kBisectPivot = 1e-10;
  // Primal-dual phase (optional): W <- {working inequalities with mu >= 0} U {violated ones},
  // until the working set repeats; a repeat that is not a fixed point hands over to the
  // primal (ratio-test) method below.
  if (opt_.primal_dual_iterations > 0) {
    for (Index it = 0; it < opt_.primal_dual_iterations; ++it) {
      if (lq_cap_reached(msg)) return SolveStatus::MaxIterations;
      build_rows(p);
      const double t0 = now_seconds();
      const LqStatus st = solve_lq();
      stats_.time_lq += now_seconds() - t0;
      ++stats_.lq_solves;
      stats_.regularised_stages += sol_.regularised_stages;
      stats_.max_regularisation = std::max(stats_.max_regularisation, sol_.max_regularisation);
#ifdef MHGAME_SOLVER_TRACE
      {
        Index nw = 0;
        for (auto& w : W_)
          for (char b : w) nw += b ? 1 : 0;
        std::fprintf(stderr, "  pdas it %ld: |W| %ld status %d pivot %.1e\n", static_cast<long>(it),
                     static_cast<long>(nw), static_cast<int>(st), sol_.min_pivot_ratio);
        if (std::getenv("MHGAME_TRACE_W")) trace_working_set(W_);
      }
#endif
      if (st != LqStatus::Ok) break;
      recover_working_owners(p);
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
      if (changes == 0) {
        for (Index t = 0; t <= T_; ++t) {
          dx_[static_cast<size_t>(t)] = sol_.x[static_cast<size_t>(t)];
          if (t < T_) du_[static_cast<size_t>(t)] = sol_.u[static_cast<size_t>(t)];
        }
        return SolveStatus::Converged;
      }
      const std::uint64_t h = working_set_hash();
      if (std::find(hashes_.begin(), hashes_.end(), h) != hashes_.end()) break;
      if (hashes_.size() < hashes_.capacity()) hashes_.push_back(h);
    }
    hashes_.clear();
  }
  for (Index it = 0; it < opt_.max_active_set_iterations; ++it) {
    if (lq_cap_reached(msg)) return SolveStatus::MaxIterations;
    if (time_exceeded()) {
      msg = "time budget exceeded in the active set";
      return SolveStatus::TimeBudgetExceeded;
    }
    build_rows(p);
    const double t0 = now_seconds();
    LqStatus st = solve_lq();
    // While a batch is being halved because it made the stage system singular, a part that
    // is barely regular (pivot ratio below kBisectPivot) counts as singular too: accepting it
    // would accept a near-singular working set with huge multipliers.
    if (st == LqStatus::Ok && singular_bisect && !added_.empty() &&
        sol_.min_pivot_ratio < kBisectPivot)
      st = LqStatus::Singular;
#ifdef MHGAME_SOLVER_TRACE
    {
      Index nw = 0;
      for (auto& w : W_)
        for (char b : w) nw += b;
      std::fprintf(stderr,
                   "  as it %ld: |W| %ld status %d (stage %ld player %ld) pivot %.1e feas %d\n",
                   static_cast<long>(it), static_cast<long>(nw), static_cast<int>(st),
                   static_cast<long>(sol_.failed_stage), static_cast<long>(sol_.failed_player),
                   sol_.min_pivot_ratio, cur_feasible ? 1 : 0);
      if (st != LqStatus::Ok && std::getenv("MHGAME_TRACE_W")) trace_working_set(W_);
    }
#endif
    stats_.time_lq += now_seconds() - t0;
    ++stats_.lq_solves;
    stats_.regularised_stages += sol_.regularised_stages;
    stats_.max_regularisation = std::max(stats_.max_regularisation, sol_.max_regularisation);
    if (st != LqStatus::Ok) {
      if (added_.size() > 1 && have_prev &&
          (st == LqStatus::Infeasible ||
           (opt_.bisect_singular_batches && st == LqStatus::Singular))) {
        if (st == LqStatus::Singular) singular_bisect = true;
        // A batch of violated rows (phase 1, most violated first) made the linearised
        // constraints inconsistent (or, with bisect_singular_batches, the stage system
        // singular): retry with its more violated half; the rest may come back in a later
        // batch. A single row that fails, or a singular batch without the option, is excluded
        // below.
        const size_t keep = added_.size() / 2;
        phase1_halved = !cur_feasible;
        for (size_t j = keep; j < added_.size(); ++j)
          W_[static_cast<size_t>(added_[j].first)][static_cast<size_t>(added_[j].second)] = 0;
        added_.resize(keep);
        continue;
      }
      if (!added_.empty() && have_prev) {
        // The blocking constraint made the working set infeasible / singular: exclude it
        // for this outer iteration and continue from the previous LQ solution.
        for (const auto& a : added_) {
          W_[static_cast<size_t>(a.first)][static_cast<size_t>(a.second)] = 0;
          blocked_[static_cast<size_t>(a.first)][static_cast<size_t>(a.second)] = 1;
#ifdef MHGAME_SOLVER_TRACE
          std::fprintf(stderr, "    excluded c %ld t %ld (phase 1: %d) value %.3e\n",
                       static_cast<long>(a.first), static_cast<long>(a.second),
                       cur_feasible ? 0 : 1, lin_value(a.first, a.second, dx_, du_));
#endif
        }
        added_.clear();
        singular_bisect = false;
        sol_ = prev_sol_;  // back to the last good solution, which stays the one to restore
        build_rows(p);     // row maps of the restored working set
        if (!cur_feasible) {
          phase1_batch = 1;
          phase1_halved = false;
        }
        if (!cur_feasible && opt_.max_phase1_exclusions > 0 &&
            ++phase1_exclusions >= opt_.max_phase1_exclusions) {
          msg = "phase 1 excluded " + std::to_string(phase1_exclusions) +
                " violated rows the linearised constraints cannot take (max_phase1_exclusions)";
          return SolveStatus::Infeasible;
        }
      } else if (last_drop_c >= 0 && have_prev) {
        // Dropping that constraint made the working set singular / inconsistent: keep it
        // (it will not be dropped again in this outer iteration) and restore the solution.
        W_[static_cast<size_t>(last_drop_c)][static_cast<size_t>(last_drop_t)] = 2;
        last_drop_c = -1;
        sol_ = prev_sol_;
        build_rows(p);
      } else {
        bool any = false;
        for (auto& w : W_)
          for (char& b : w) {
            any = any || b;
            b = 0;
          }
        if (it == 0 && any) continue;  // a stale warm working set: start again from empty
        msg = st == LqStatus::Infeasible
                  ? "linearised constraints of the working set are inconsistent"
                  : "singular stage system";
        return st == LqStatus::Infeasible ? SolveStatus::Infeasible : SolveStatus::NumericalFailure;
      }
    } else {
      if (!cur_feasible && !added_.empty()) {
        const Index taken = static_cast<Index>(added_.size());
        if (phase1_halved)
          phase1_batch = 2 * taken;
        else if (phase1_batch != kAllRows)
          phase1_batch = std::min(2 * phase1_batch, kAllRows / 4);
        phase1_halved = false;
      }
      added_.clear();
      singular_bisect = false;
      prev_sol_ = sol_;
      have_prev = true;
    }
    if (cur_feasible) {
      // Ratio test from the current point toward the new solution.
      double alpha = 1.0;
      Index bc = -1, bt = -1;
      for_each_free_inequality(p, [&](Index c, Index t) {
        const double vn = lin_value(c, t, sol_.x, sol_.u);
        if (vn >= -tol_lin) return;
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
      if (bc >= 0) {
        // Re-blocked at once by the constraint just dropped: keep it in the working set.
        const bool keep = bc == last_drop_c && bt == last_drop_t && alpha <= 1e-12;
        W_[static_cast<size_t>(bc)][static_cast<size_t>(bt)] = keep ? 2 : 1;
        added_.push_back({bc, bt});
        last_drop_c = -1;
        continue;
      }
      last_drop_c = -1;
    } else {
      for (Index t = 0; t <= T_; ++t) {
        const auto ts = static_cast<size_t>(t);
        dx_[ts] = sol_.x[ts];
        if (t < T_) du_[ts] = sol_.u[ts];
      }
      // Phase 1: add every violated inequality at once (the worst knot per run instead: 159
      // failed solves against 132 on highway seeds 1-20's recorded scenes).
      for_each_violated_row(p, PrimalDualAdds::AllViolated, [&](Index c, Index t) {
        W_[static_cast<size_t>(c)][static_cast<size_t>(t)] = 1;
        added_.push_back({c, t});
      });
      if (!added_.empty()) {
        std::sort(added_.begin(), added_.end(), [&](const auto& a, const auto& b) {
          return lin_value(a.first, a.second, dx_, du_) < lin_value(b.first, b.second, dx_, du_);
        });
        if (static_cast<Index>(added_.size()) > phase1_batch) {
          for (size_t j = static_cast<size_t>(phase1_batch); j < added_.size(); ++j)
            W_[static_cast<size_t>(added_[j].first)][static_cast<size_t>(added_[j].second)] = 0;
          added_.resize(static_cast<size_t>(phase1_batch));
        }
        continue;
      }
      cur_feasible = true;
    }
    // Full step taken with no blocking constraint: check the multipliers.
    recover_working_owners(p);
    Index wc = -1, wt = -1;
    const double dv = dual_violation(p, sol_, &wc, &wt);
#ifdef MHGAME_SOLVER_TRACE
    std::fprintf(stderr, "    dual violation %.3e at c %ld t %ld\n", dv, static_cast<long>(wc),
                 static_cast<long>(wt));
#endif
    if (dv <= opt_.tol_dual) return SolveStatus::Converged;
    if (dv < best_dual) {
      best_dual = dv;
      best_sol_ = sol_;
      for (size_t c = 0; c < W_.size(); ++c) W_best_[c] = W_[c];
    }
    const std::uint64_t h = working_set_hash();
    const bool seen = std::find(hashes_.begin(), hashes_.end(), h) != hashes_.end();
    if (seen && batch) {
      batch = false;  // batch drops cycled: continue with single drops
      hashes_.clear();
    }
    if ((seen && !batch && !hashes_.empty()) || wc < 0) {
      std::swap(sol_, best_sol_);
      for (size_t c = 0; c < W_.size(); ++c) W_[c] = W_best_[c];
      build_rows(p);
      stats_.dual_violation = best_dual;
      msg = "active set cycles: no working set with non-negative multipliers";
      return SolveStatus::DualInfeasible;
    }
    if (hashes_.size() < hashes_.capacity()) hashes_.push_back(h);
    if (batch) {
      // Drop every (droppable) working-set inequality with a negative multiplier.
      for_each_working_inequality(p, sol_, [&](Index c, Index t, double mu) {
        char& w = W_[static_cast<size_t>(c)][static_cast<size_t>(t)];
        if (w == 1 && mu < -opt_.tol_dual) w = 0;
      });
    } else {
      W_[static_cast<size_t>(wc)][static_cast<size_t>(wt)] = 0;
    }
    last_drop_c = batch ? -1 : wc;
    last_drop_t = wt;
  }
  msg = "active-set iteration cap reached";
  return SolveStatus::MaxIterations;
}

void GameSolver::rollout(const GameProblem& p, double alpha) {
  xtrial_[0] = p.x0;
  for (Index t = 0; t < T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    utrial_[ts] = ubar_[ts] + alpha * sol_.u[ts];
    tmpx_ = xtrial_[ts] - xbar_[ts] - alpha * sol_.x[ts];
    utrial_[ts].noalias() += sol_.K[ts] * tmpx_;
    p.dynamics.step(xtrial_[ts], utrial_[ts], p.dt, xtrial_[ts + 1]);
  }
}

void GameSolver::take_multipliers(const GameProblem& p) {
  for (auto& v : mu_) v.setZero();
  for (Index i = 0; i < N_; ++i) {
    const auto is = static_cast<size_t>(i);
    for (Index t = 0; t <= T_; ++t) {
      const auto ts = static_cast<size_t>(t);
      for (Index r = 0; r < lq_.nrows[is][ts]; ++r)
        mu_[static_cast<size_t>(row_con_[is][ts][static_cast<size_t>(r)])](t) = sol_.mu[is](r, t);
    }
    for (Index t = 0; t < T_; ++t)
      lambda_[is][static_cast<size_t>(t)] = sol_.lambda[is][static_cast<size_t>(t)];
  }
  (void)p;
}

void GameSolver::measure(const GameProblem& p) {
  stats_.feasibility = violation(p, xbar_, ubar_, nullptr);
  double step = 0.0;
  for (Index t = 0; t <= T_; ++t) {
    step = std::max(step, sol_.x[static_cast<size_t>(t)].cwiseAbs().maxCoeff());
    if (t < T_) step = std::max(step, sol_.u[static_cast<size_t>(t)].cwiseAbs().maxCoeff());
  }
  stats_.stationarity = step;
  double compl_max = 0.0, dual = 0.0;
  Index active = 0;
  for (Index c = 0; c < C_; ++c) {
    const auto cs = static_cast<size_t>(c);
    const Constraint& con = p.constraints[cs];
    if (con.kind != ConstraintKind::Inequality) continue;
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const double m = mu_[cs](t);
      compl_max = std::max(compl_max, std::abs(m * gval_[cs](t)));
      dual = std::max(dual, -m);
      active += W_[cs][static_cast<size_t>(t)] ? 1 : 0;
    }
  }
  stats_.complementarity = compl_max;
  stats_.dual_violation = std::max(0.0, dual);
  stats_.active_constraints = active;
  stats_.lq_residual = sol_.stationarity_residual;
  // Under Nash the recovered multipliers solve the players' KKT conditions exactly, so their
  // residual is part of the KKT residual. Under ConstraintPreserving they are a least-squares fit
  // of the Nash conditions, which that concept does not satisfy: its stationarity is the step
  // norm, and the fit residual stays reported on its own (stats.lq_residual).
  stats_.kkt_residual = std::max(
      {stats_.stationarity, stats_.feasibility, stats_.complementarity, stats_.dual_violation,
       opt_.stage_equilibrium == StageEquilibrium::Nash ? stats_.lq_residual : 0.0});
}

SolveResult GameSolver::solve(const GameProblem& problem, const WarmStart& warm) {
  SolveResult r = make_result();
  solve(problem, r, warm);
  return r;
}

void GameSolver::solve(const GameProblem& p, SolveResult& r, const WarmStart& warm) {
  solve(p, r, warm, nullptr);
}

void GameSolver::solve(const GameProblem& p, SolveResult& r, const WarmStart& warm,
                       const SolveControl* control) {
  control_ = control;
  check_shape(p);
  // Result storage of another shape (e.g. default-constructed) is re-sized here, outside the
  // solve loop; pass a make_result() object for an allocation-free call.
  if (r.xs.size() != xbar_.size() || r.us.size() != ubar_.size() ||
      r.multipliers.size() != mu_.size() || r.costates.size() != lambda_.size() ||
      r.working_set.size() != W_.size() || r.K.size() != ubar_.size() ||
      (!r.xs.empty() && r.xs[0].size() != nx_))
    r = make_result();
  t_start_ = now_seconds();
  stats_ = SolveStats{};
  r.message.clear();
  initialise(p, warm);
#ifdef MHGAME_SOLVER_TRACE
  for (Index c = 0; c < C_; ++c) {
    const Constraint& con = p.constraints[static_cast<size_t>(c)];
    std::fprintf(stderr, "  con %ld: owner %ld %s %s knots %ld-%ld g0 %.4f\n", static_cast<long>(c),
                 static_cast<long>(con.owner), typeid(*con.function).name(),
                 con.kind == ConstraintKind::Equality ? "eq" : "ineq",
                 static_cast<long>(con.first_knot), static_cast<long>(con.last(T_)),
                 con.function->value(p.x0, Vector::Zero(nu_)) + con.offset(0));
  }
#endif
  SolveStatus status = SolveStatus::MaxIterations;
  std::string& msg = r.message;
  bool done = false;
  Index dual_infeasible_run = 0;
  double step_cap = opt_.max_step;  // this outer step's cap (SolverOptions::max_step_growth)
  // SolverOptions::max_stalled_iterations: the step length at the first feasible iterate of
  // the present run without progress (< 0: none), that iterate's number, and the length of
  // the steps taken since.
  double stall_step = -1.0, stall_travel = 0.0;
  Index stall_iter = 0;
  for (Index iter = 0; iter < opt_.max_outer_iterations && !done; ++iter) {
    stats_.outer_iterations = iter + 1;
    if (time_exceeded()) {
      status = SolveStatus::TimeBudgetExceeded;
      msg = "time budget exceeded";
      done = true;
      break;
    }
    const double td = now_seconds();
    evaluate_derivatives(p);
    stats_.time_data += now_seconds() - td;
    const SolveStatus as = active_set(p, msg);
    const bool dual_infeasible = as == SolveStatus::DualInfeasible;
    if (as != SolveStatus::Converged && !dual_infeasible) {
      status = as;
      measure(p);
      done = true;
      break;
    }
    const double dv = stats_.dual_violation;  // of the best working set, if cycling
    take_multipliers(p);
    measure(p);
#ifdef MHGAME_SOLVER_TRACE
    std::fprintf(stderr,
                 "outer %ld: as %s step %.3e feas %.3e compl %.3e dual %.3e (cyc %.3e) lq %ld "
                 "active %ld reg %.2e\n",
                 static_cast<long>(iter), to_string(as), stats_.stationarity, stats_.feasibility,
                 stats_.complementarity, stats_.dual_violation, dv,
                 static_cast<long>(stats_.lq_solves), static_cast<long>(stats_.active_constraints),
                 sol_.max_regularisation);
#endif
    if (dual_infeasible) {
      // No dual-feasible working set for this linearisation: continue from its best point;
      // if the step vanishes here, the point is stationary with negative multipliers.
      stats_.dual_violation = std::max(stats_.dual_violation, dv);
      stats_.kkt_residual = std::max(stats_.kkt_residual, dv);
      status = SolveStatus::DualInfeasible;
      ++dual_infeasible_run;
      if (stats_.stationarity <= opt_.tol_step ||
          dual_infeasible_run >= opt_.max_dual_infeasible_iterations) {
        msg = stats_.stationarity <= opt_.tol_step
                  ? "stationary point without a dual-feasible working set"
                  : "active set cycled in consecutive outer iterations (no dual-feasible working "
                    "set)";
        done = true;
        break;
      }
    } else {
      dual_infeasible_run = 0;
      status = SolveStatus::MaxIterations;
      msg.clear();
    }
    if (!dual_infeasible && stats_.stationarity <= opt_.tol_step &&
        stats_.feasibility > opt_.tol_feasibility) {
      // A zero step that leaves constraints violated: the working set that the active set could
      // form (some rows were excluded as inconsistent) cannot satisfy them.
      status = SolveStatus::Infeasible;
      msg = "stationary but infeasible: the linearised constraints cannot all hold";
      done = true;
      break;
    }
    if (!dual_infeasible && stats_.stationarity <= opt_.tol_step &&
        stats_.feasibility <= opt_.tol_feasibility &&
        stats_.complementarity <= opt_.tol_complementarity &&
        stats_.dual_violation <= opt_.tol_dual &&
        (opt_.stage_equilibrium != StageEquilibrium::Nash || stats_.lq_residual <= opt_.tol_step)) {
      status = SolveStatus::Converged;
      done = true;
      break;
    }
    if (opt_.max_stalled_iterations > 0) {
      if (stats_.feasibility > opt_.tol_feasibility) {
        stall_step = -1.0;
      } else if (stall_step < 0.0 ||
                 stats_.stationarity <=
                     std::max(0.5 * stall_step, stall_step - 0.5 * stall_travel)) {
        stall_step = stats_.stationarity;
        stall_travel = 0.0;
        stall_iter = iter;
      } else if (iter - stall_iter >= opt_.max_stalled_iterations) {
        if (!dual_infeasible) status = SolveStatus::NoProgress;
        msg = "no progress: " + std::to_string(iter - stall_iter) +
              " outer iterations from feasible iterates shortened the LQ step by neither half " +
              "its length nor half the length travelled (max_stalled_iterations)";
        if (dual_infeasible) msg += "; the last active set cycled (no dual-feasible working set)";
        done = true;
        break;
      }
    }
    // Backtracking line search on the l1 constraint violation.
    double phi0 = 0.0;
    violation(p, xbar_, ubar_, &phi0);
    // Without sufficient decrease for any trial step, take the trial with the least
    // violation (the largest such step on ties).
    double alpha = 1.0;
    const bool capped = step_cap > 0 && stats_.stationarity > step_cap;
    if (capped) alpha = step_cap / stats_.stationarity;  // optional step-length cap
    const double alpha_first = alpha;
    double best_alpha = alpha, best_phi = kInf;
    bool accepted = false;
    double phi_first = kInf;  // the violation after the first trial (the whole capped step)
    for (Index ls = 0; ls < opt_.max_line_search_steps; ++ls) {
      rollout(p, alpha);
      double phi = 0.0;
      const double vmax = violation(p, xtrial_, utrial_, &phi);
      if (ls == 0) phi_first = phi;
      if (phi <= (1.0 - 1e-4 * alpha) * phi0 || vmax <= opt_.tol_feasibility) {
        accepted = true;
        break;
      }
      if (phi < best_phi * (1.0 - 1e-12)) {
        best_phi = phi;
        best_alpha = alpha;
      }
      alpha *= 0.5;
    }
    if (!accepted) {
      alpha = best_alpha;
      rollout(p, alpha);
    }
    stats_.min_step_length = std::min(stats_.min_step_length, alpha);
    stall_travel += alpha * stats_.stationarity;
    // Trust-region update of the cap (SolverOptions::max_step_growth): it grows after a capped
    // step, taken whole from a dual-feasible working set, that removed at least 3/4 of the
    // violation the linearisation predicted it to (alpha phi0: the working set's rows are
    // linear in the step); otherwise it is max_step again. A feasible point (phi0 = 0) gives
    // no such evidence.
    const bool predicted = capped && !dual_infeasible && alpha == alpha_first &&
                           phi0 > opt_.tol_feasibility && phi0 - phi_first >= 0.75 * alpha * phi0;
    step_cap = predicted ? step_cap * opt_.max_step_growth : opt_.max_step;
#ifdef MHGAME_SOLVER_TRACE
    std::fprintf(stderr, "  line search: phi0 %.3e alpha %.3e accepted %d\n", phi0, alpha,
                 accepted ? 1 : 0);
#endif
    std::swap(xbar_, xtrial_);
    std::swap(ubar_, utrial_);
  }
  if (!done) {
    if (status != SolveStatus::DualInfeasible) {
      status = SolveStatus::MaxIterations;
      msg = "outer-iteration cap reached";
    } else {
      msg = "outer-iteration cap reached; last active set cycled (no dual-feasible working set)";
    }
    // Report the KKT measures of the final point with the last LQ step.
    stats_.feasibility = violation(p, xbar_, ubar_, nullptr);
  }
  stats_.time_total = now_seconds() - t_start_;
  r.status = status;
  write_result(p, r);
}

void GameSolver::write_result(const GameProblem& p, SolveResult& r) const {
  (void)p;
  for (Index t = 0; t <= T_; ++t) r.xs[static_cast<size_t>(t)] = xbar_[static_cast<size_t>(t)];
  for (Index t = 0; t < T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    r.us[ts] = ubar_[ts];
    r.K[ts] = sol_.K[ts];
    // u = ubar + K (x - xbar) + k_delta  =>  k = ubar + k_delta - K xbar.
    r.k[ts] = ubar_[ts] + sol_.k[ts];
    r.k[ts].noalias() -= sol_.K[ts] * xbar_[ts];
  }
  for (Index c = 0; c < C_; ++c) {
    r.multipliers[static_cast<size_t>(c)] = mu_[static_cast<size_t>(c)];
    r.working_set[static_cast<size_t>(c)] = W_[static_cast<size_t>(c)];
  }
  for (Index i = 0; i < N_; ++i)
    for (Index t = 0; t < T_; ++t)
      r.costates[static_cast<size_t>(i)][static_cast<size_t>(t)] =
          lambda_[static_cast<size_t>(i)][static_cast<size_t>(t)];
  r.stats = stats_;
}

}  // namespace mhgame::planner
