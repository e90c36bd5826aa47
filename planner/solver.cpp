// SQP outer loop of the constrained feedback Nash game solver (solver.hpp): construction,
// initial guess, linearisation and quadraticisation, measures, stopping tests and the line
// search. The active-set method for one linearisation is in active_set.cpp.
#include "planner/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "planner/elastic.hpp"
#include "planner/solver_trace.hpp"

namespace mhgame::planner {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

double GameSolver::now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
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
  best_.xs = xbar_;
  best_.us = ubar_;
  best_.k = ubar_;
  best_.K.assign(T, Matrix::Zero(nu_, nx_));
  best_.mu = mu_;
  best_.lambda = lambda_;
  best_.W = W_;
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
  r.verdict.soft_violation_knots.assign(T + 1, 0.0);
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
    start_from_x0_ = true;
    return;
  }
  start_from_x0_ = p.guess.kind == InitialGuess::Kind::None ||
                   (p.guess.kind == InitialGuess::Kind::RolloutState && p.guess.state == p.x0);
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
  best_.have = false;
  at_best_ = false;
  from_best_ = false;
  r.message.clear();
  initialise(p, warm);
  if (trace_) trace_constraints(p);
  r.status = outer_loop(p, r.message);
  stats_.time_total = now_seconds() - t_start_;
  stats_.time_over_budget = opt_.time_budget_seconds > 0
                                ? std::max(0.0, stats_.time_total - opt_.time_budget_seconds)
                                : 0.0;
  write_result(p, r);
  write_verdict(p, r);
}

void GameSolver::trace_constraints(const GameProblem& p) const {
  for (Index c = 0; c < C_; ++c) {
    const Constraint& con = p.constraints[static_cast<size_t>(c)];
    trace_->on_constraint(
        {c, con, con.last(T_), con.function->value(p.x0, Vector::Zero(nu_)) + con.offset(0)});
  }
}

// One outer iteration: linearise the dynamics and constraints at the iterate and quadraticise
// the players' Lagrangians (evaluate_derivatives), solve the LQ subproblem with the active set,
// take its multipliers and measure the KKT conditions, test for a stop, then a line search
// along the LQ step's feedback rollout.
SolveStatus GameSolver::outer_loop(const GameProblem& p, std::string& msg) {
  SolveStatus status = SolveStatus::MaxIterations;
  outer_ = OuterLoop{};
  outer_.step_cap = opt_.max_step;
  outer_.from_x0 = start_from_x0_;
  for (Index iter = 0; iter < opt_.max_outer_iterations; ++iter) {
    outer_.iteration = iter;
    stats_.outer_iterations = iter + 1;
    if (time_exceeded()) {
      msg = "time budget exceeded";
      restore_best(p, kInf, msg);
      return SolveStatus::TimeBudgetExceeded;
    }
    const double td = now_seconds();
    evaluate_derivatives(p);
    stats_.time_data += now_seconds() - td;
    const SolveStatus as = active_set(p, msg);
    const bool dual_infeasible = as == SolveStatus::DualInfeasible;
    if (as != SolveStatus::Converged && !dual_infeasible) {
      measure(p);
      restore_best(p, kInf, msg);  // this point's active set did not finish: no KKT measures
      return as;
    }
    const double dv = stats_.dual_violation;  // of the best working set, if cycling
    take_multipliers(p);
    measure(p);
    if (trace_) trace_->on_outer_iteration({iter, as, stats_, dv, sol_.max_regularisation});
    const bool stop = stop_after_iterate(dual_infeasible, dv, status, msg);
    keep_if_best();
    if (stop) {
      if (status != SolveStatus::Converged) restore_best(p, stats_.kkt_residual, msg);
      return status;
    }
    line_search(p, dual_infeasible);
    std::swap(xbar_, xtrial_);
    std::swap(ubar_, utrial_);
    at_best_ = false;
    outer_.from_x0 = true;
  }
  if (status != SolveStatus::DualInfeasible) {
    status = SolveStatus::MaxIterations;
    msg = "outer-iteration cap reached";
  } else {
    msg = "outer-iteration cap reached; last active set cycled (no dual-feasible working set)";
  }
  // Report the KKT measures of the final point with the last LQ step.
  stats_.feasibility = violation(p, xbar_, ubar_, nullptr);
  restore_best(p, kInf, msg);  // the final point was not linearised: no KKT measures
  return status;
}

// The stopping tests of an iterate whose active set ended Converged or DualInfeasible.
bool GameSolver::stop_after_iterate(bool dual_infeasible, double cycling_dual, SolveStatus& status,
                                    std::string& msg) {
  if (dual_infeasible) {
    // No dual-feasible working set for this linearisation: continue from its best point;
    // if the step vanishes here, the point is stationary with negative multipliers.
    stats_.dual_violation = std::max(stats_.dual_violation, cycling_dual);
    stats_.kkt_residual = std::max(stats_.kkt_residual, cycling_dual);
    status = SolveStatus::DualInfeasible;
    ++outer_.dual_infeasible_run;
    if (stats_.stationarity <= opt_.tol_step ||
        outer_.dual_infeasible_run >= opt_.max_dual_infeasible_iterations) {
      msg = stats_.stationarity <= opt_.tol_step
                ? "stationary point without a dual-feasible working set"
                : "active set cycled in consecutive outer iterations (no dual-feasible working "
                  "set)";
      return true;
    }
  } else {
    outer_.dual_infeasible_run = 0;
    status = SolveStatus::MaxIterations;
    msg.clear();
    if (stats_.stationarity <= opt_.tol_step && stats_.feasibility > opt_.tol_feasibility) {
      // A zero step that leaves constraints violated: the working set that the active set
      // could form (some rows were excluded as inconsistent) cannot satisfy them.
      status = SolveStatus::Infeasible;
      msg = "stationary but infeasible: the linearised constraints cannot all hold";
      return true;
    }
    if (kkt_converged()) {
      status = SolveStatus::Converged;
      return true;
    }
  }
  return stalled(dual_infeasible, status, msg);
}

// Every convergence condition of solver.hpp at the iterate (the active set was dual feasible).
bool GameSolver::kkt_converged() const {
  return stats_.stationarity <= opt_.tol_step && stats_.feasibility <= opt_.tol_feasibility &&
         stats_.complementarity <= opt_.tol_complementarity &&
         stats_.dual_violation <= opt_.tol_dual &&
         (opt_.stage_equilibrium != StageEquilibrium::Nash || stats_.lq_residual <= opt_.tol_step);
}

// SolverOptions::max_stalled_iterations: true (status and msg set) after that many outer
// iterations from feasible iterates without progress.
bool GameSolver::stalled(bool dual_infeasible, SolveStatus& status, std::string& msg) {
  if (opt_.max_stalled_iterations <= 0) return false;
  OuterLoop& o = outer_;
  const Index iter = o.iteration;
  if (stats_.feasibility > opt_.tol_feasibility) {
    o.stall_step = -1.0;
  } else if (o.stall_step < 0.0 ||
             stats_.stationarity <=
                 std::max(0.5 * o.stall_step, o.stall_step - 0.5 * o.stall_travel)) {
    o.stall_step = stats_.stationarity;
    o.stall_travel = 0.0;
    o.stall_iter = iter;
  } else if (iter - o.stall_iter >= opt_.max_stalled_iterations) {
    if (!dual_infeasible) status = SolveStatus::NoProgress;
    msg = "no progress: " + std::to_string(iter - o.stall_iter) +
          " outer iterations from feasible iterates shortened the LQ step by neither half " +
          "its length nor half the length travelled (max_stalled_iterations)";
    if (dual_infeasible) msg += "; the last active set cycled (no dual-feasible working set)";
    return true;
  }
  return false;
}

void GameSolver::line_search(const GameProblem& p, bool dual_infeasible) {
  double phi0 = 0.0;
  violation(p, xbar_, ubar_, &phi0);
  // Without sufficient decrease for any trial step, take the trial with the least
  // violation (the largest such step on ties).
  double alpha = 1.0;
  const bool capped = outer_.step_cap > 0 && stats_.stationarity > outer_.step_cap;
  if (capped) alpha = outer_.step_cap / stats_.stationarity;  // optional step-length cap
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
  outer_.stall_travel += alpha * stats_.stationarity;
  // Trust-region update of the cap (SolverOptions::max_step_growth): it grows after a capped
  // step, taken whole from a dual-feasible working set, that removed at least 3/4 of the
  // violation the linearisation predicted it to (alpha phi0: the working set's rows are
  // linear in the step); otherwise it is max_step again. A feasible point (phi0 = 0) gives
  // no such evidence.
  const bool predicted = capped && !dual_infeasible && alpha == alpha_first &&
                         phi0 > opt_.tol_feasibility && phi0 - phi_first >= 0.75 * alpha * phi0;
  outer_.step_cap = predicted ? outer_.step_cap * opt_.max_step_growth : opt_.max_step;
  if (trace_) trace_->on_line_search({outer_.iteration, phi0, alpha, accepted});
}

namespace {
bool all_finite(const std::vector<Vector>& vs) {
  for (const auto& v : vs)
    if (!v.allFinite()) return false;
  return true;
}
// The violation the best-iterate order compares: all within the tolerance count as none.
double order_violation(double v, double tol) {
  return v <= tol ? 0.0 : v;
}
}  // namespace

bool GameSolver::better_than_best(double violation, double kkt) const {
  if (!best_.have) return true;
  const double a = order_violation(violation, opt_.tol_feasibility);
  const double b = order_violation(best_.violation, opt_.tol_feasibility);
  return a < b || (a == b && kkt < best_.kkt_residual);
}

void GameSolver::keep_if_best() {
  at_best_ = false;
  if (!outer_.from_x0) return;
  if (!all_finite(xbar_) || !all_finite(ubar_) || !std::isfinite(stats_.kkt_residual)) return;
  if (!better_than_best(stats_.feasibility, stats_.kkt_residual)) return;
  BestIterate& b = best_;
  b.have = true;
  b.iteration = outer_.iteration;
  b.violation = stats_.feasibility;
  b.kkt_residual = stats_.kkt_residual;
  for (Index t = 0; t <= T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    b.xs[ts] = xbar_[ts];
    if (t == T_) break;
    b.us[ts] = ubar_[ts];
    b.K[ts] = sol_.K[ts];
    b.k[ts] = sol_.k[ts];
  }
  for (Index c = 0; c < C_; ++c) {
    b.mu[static_cast<size_t>(c)] = mu_[static_cast<size_t>(c)];
    b.W[static_cast<size_t>(c)] = W_[static_cast<size_t>(c)];
  }
  for (Index i = 0; i < N_; ++i)
    for (Index t = 0; t < T_; ++t)
      b.lambda[static_cast<size_t>(i)][static_cast<size_t>(t)] =
          lambda_[static_cast<size_t>(i)][static_cast<size_t>(t)];
  b.stats = stats_;
  at_best_ = true;
}

void GameSolver::restore_best(const GameProblem& p, double kkt, std::string& msg) {
  if (!best_.have || at_best_) return;
  const bool finite = all_finite(xbar_) && all_finite(ubar_);
  const double v = finite ? violation(p, xbar_, ubar_, nullptr) : kInf;
  // The stopping point stays unless the kept one is strictly better (a tie keeps the last).
  if (finite && !std::isnan(kkt)) {
    const double a = order_violation(best_.violation, opt_.tol_feasibility);
    const double b = order_violation(v, opt_.tol_feasibility);
    if (!(a < b || (a == b && best_.kkt_residual < kkt))) return;
  }
  const BestIterate& b = best_;
  for (Index t = 0; t <= T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    xbar_[ts] = b.xs[ts];
    if (t < T_) ubar_[ts] = b.us[ts];
  }
  for (Index c = 0; c < C_; ++c) {
    mu_[static_cast<size_t>(c)] = b.mu[static_cast<size_t>(c)];
    W_[static_cast<size_t>(c)] = b.W[static_cast<size_t>(c)];
  }
  for (Index i = 0; i < N_; ++i)
    for (Index t = 0; t < T_; ++t)
      lambda_[static_cast<size_t>(i)][static_cast<size_t>(t)] =
          b.lambda[static_cast<size_t>(i)][static_cast<size_t>(t)];
  // The measures are the kept iterate's; the counts and times stay the whole solve's.
  stats_.active_constraints = b.stats.active_constraints;
  stats_.kkt_residual = b.stats.kkt_residual;
  stats_.stationarity = b.stats.stationarity;
  stats_.feasibility = b.stats.feasibility;
  stats_.complementarity = b.stats.complementarity;
  stats_.dual_violation = b.stats.dual_violation;
  stats_.lq_residual = b.stats.lq_residual;
  from_best_ = true;
  at_best_ = true;
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "returned the best iterate, outer iteration %ld (violation %.3g, KKT residual "
                "%.3g), not the last (violation %.3g)",
                static_cast<long>(b.iteration), b.violation, b.kkt_residual, v);
  msg += msg.empty() ? "" : "; ";
  msg += buf;
}

void GameSolver::write_result(const GameProblem& p, SolveResult& r) const {
  (void)p;
  // The policy of the returned point: the LQ solution there (the kept one if restored).
  const std::vector<Matrix>& K = from_best_ ? best_.K : sol_.K;
  const std::vector<Vector>& kd = from_best_ ? best_.k : sol_.k;
  for (Index t = 0; t <= T_; ++t) r.xs[static_cast<size_t>(t)] = xbar_[static_cast<size_t>(t)];
  for (Index t = 0; t < T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    r.us[ts] = ubar_[ts];
    r.K[ts] = K[ts];
    // u = ubar + K (x - xbar) + k_delta  =>  k = ubar + k_delta - K xbar.
    r.k[ts] = ubar_[ts] + kd[ts];
    r.k[ts].noalias() -= K[ts] * xbar_[ts];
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

void GameSolver::write_verdict(const GameProblem& p, SolveResult& r) {
  PlanVerdict& v = r.verdict;
  std::vector<double> by_knot = std::move(v.soft_violation_knots);  // its storage is reused
  v = PlanVerdict{};
  by_knot.assign(static_cast<size_t>(T_ + 1), 0.0);
  double dyn = (r.xs[0] - p.x0).cwiseAbs().maxCoeff();
  for (Index t = 0; t < T_; ++t) {
    const auto ts = static_cast<size_t>(t);
    p.dynamics.step(r.xs[ts], r.us[ts], p.dt, tmpx_);
    tmpx_ -= r.xs[ts + 1];
    dyn = std::max(dyn, tmpx_.cwiseAbs().maxCoeff());
  }
  if (!all_finite(r.xs) || !all_finite(r.us) || !std::isfinite(dyn)) dyn = kInf;
  v.dynamics_violation = dyn;
  // A slack moves no state: any trajectory keeps a soft row once its slack covers the row's
  // violation there. The iterate of an unfinished solve (its last LQ step held the soft rows to
  // first order only; a warm start's shifted tail not at all) gets those slacks; its trajectory
  // and soft_violation are unchanged.
  const bool cover = r.status != SolveStatus::Converged;
  for (Index c = 0; c < C_; ++c) {
    const Constraint& con = p.constraints[static_cast<size_t>(c)];
    const auto* soft = dynamic_cast<const ElasticRowFunction*>(con.function.get());
    for (Index t = con.first_knot; t <= con.last(T_); ++t) {
      const auto ts = static_cast<size_t>(t);
      Vector& u = t < T_ ? r.us[ts] : uzero_;
      if (soft) {
        const double g = soft->inner().value(r.xs[ts], u) + con.offset(t);
        double& s = u[soft->slack()];
        if (cover && t < T_ && std::isfinite(g) && g + soft->scale() * s < 0.0)
          s = -g / soft->scale();
        const double sv = std::isfinite(g) ? std::max(0.0, -g) : kInf;
        v.soft_violation = std::max(v.soft_violation, sv);
        if (t == con.first_knot) v.soft_violation_start = std::max(v.soft_violation_start, sv);
        by_knot[ts] = std::max(by_knot[ts], sv);
      }
      const double e = con.violation(t, r.xs[ts], u);
      if (e > v.max_violation) {
        v.max_violation = e;
        v.worst_constraint = c;
        v.worst_knot = t;
      }
    }
  }
  v.soft_violation_knots = std::move(by_knot);
  v.primal_feasible =
      v.max_violation <= opt_.tol_feasibility && v.dynamics_violation <= opt_.tol_feasibility;
  v.equilibrium = r.status == SolveStatus::Converged;
}

}  // namespace mhgame::planner
