// Elastic (soft) constraints (planner/elastic.hpp).
#include "planner/elastic.hpp"

#include <cmath>
#include <set>
#include <string>

#include "planner/solver.hpp"

namespace mhgame::planner {

SlackedAgent::SlackedAgent(std::shared_ptr<const AgentDynamics> inner, Index slacks)
    : inner_(std::move(inner)), slacks_(slacks) {
  if (!inner_) throw InvalidProblem("SlackedAgent: null dynamics");
  if (slacks_ < 0) throw InvalidProblem("SlackedAgent: negative slack count");
}

void SlackedAgent::step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                        double dt, Eigen::Ref<Vector> x_next) const {
  inner_->step(x, u.head(inner_->control_dim()), dt, x_next);
}

void SlackedAgent::jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                             double dt, Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const {
  const Index n = inner_->control_dim();
  inner_->jacobians(x, u.head(n), dt, A, B.leftCols(n));
  B.rightCols(slacks_).setZero();
}

void SlackedAgent::add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                        const Eigen::Ref<const Vector>& u, double dt,
                                        const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                                        Eigen::Ref<Matrix> Hux, Eigen::Ref<Matrix> Huu) const {
  const Index n = inner_->control_dim();
  inner_->add_weighted_hessian(x, u.head(n), dt, w, Hxx, Hux.topRows(n), Huu.topLeftCorner(n, n));
}

ElasticRowFunction::ElasticRowFunction(std::shared_ptr<const ConstraintFunction> inner, Index slack,
                                       double scale)
    : inner_(std::move(inner)), slack_(slack), scale_(scale) {
  if (!inner_) throw InvalidProblem("ElasticRowFunction: null function");
  if (!(scale_ > 0) || !std::isfinite(scale_))
    throw InvalidProblem("ElasticRowFunction: the slack's scale must be finite and > 0");
}

double ElasticRowFunction::value(const Eigen::Ref<const Vector>& x,
                                 const Eigen::Ref<const Vector>& u) const {
  return inner_->value(x, u) + scale_ * u[slack_];
}

void ElasticRowFunction::gradient(const Eigen::Ref<const Vector>& x,
                                  const Eigen::Ref<const Vector>& u, Eigen::Ref<Vector> gx,
                                  Eigen::Ref<Vector> gu) const {
  inner_->gradient(x, u, gx, gu);
  gu[slack_] += scale_;
}

void ElasticRowFunction::add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                              const Eigen::Ref<const Vector>& u, double w,
                                              Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                                              Eigen::Ref<Matrix> Huu) const {
  inner_->add_weighted_hessian(x, u, w, Hxx, Hux, Huu);  // the slack enters linearly
}

bool ElasticRowFunction::control_range(Index* first, Index* last) const {
  *first = *last = slack_;
  return true;
}

void ElasticRowFunction::validate(Index nx, Index nu) const {
  inner_->validate(nx, nu);
  Index a = 0, b = 0;
  if (inner_->control_range(&a, &b))
    throw InvalidProblem("ElasticRowFunction: only a state constraint can be softened");
  if (slack_ < 0 || slack_ >= nu)
    throw InvalidProblem("ElasticRowFunction: slack index " + std::to_string(slack_) +
                         " outside the " + std::to_string(nu) + " joint controls");
}

namespace {

// The row's owner owns the slack, which is one of its agent's extra controls.
void checkRow(const GameProblem& p, const SoftRow& row, std::set<Index>& used) {
  const std::string what = "soft row (constraint " + std::to_string(row.constraint) + ")";
  if (row.constraint < 0 || row.constraint >= static_cast<Index>(p.constraints.size()))
    throw InvalidProblem(what + ": no such constraint");
  const Constraint& c = p.constraints[static_cast<size_t>(row.constraint)];
  if (c.kind != ConstraintKind::Inequality || !c.function)
    throw InvalidProblem(what + ": only an inequality can be softened");
  Index a = 0, b = 0;
  if (c.function->control_range(&a, &b))
    throw InvalidProblem(what + ": depends on a control; control bounds stay hard");
  if (c.owner < 0 || c.owner >= p.num_players())
    throw InvalidProblem(what + ": not assigned to a player");
  const Index agent = p.players[static_cast<size_t>(c.owner)].agent;
  const auto* slacked = dynamic_cast<const SlackedAgent*>(&p.dynamics.agent_ref(agent));
  const Index off = p.dynamics.control_offset(agent);
  const Index own = slacked ? slacked->inner().control_dim() : p.dynamics.agent_control_dim(agent);
  if (!slacked || row.slack < off + own || row.slack >= off + p.dynamics.agent_control_dim(agent))
    throw InvalidProblem(what + ": slack " + std::to_string(row.slack) +
                         " is not an extra control of its owner's agent (SlackedAgent)");
  if (!used.insert(row.slack).second)
    throw InvalidProblem(what + ": slack " + std::to_string(row.slack) + " used twice");
}

// The initial guess as a trajectory (the problem's own, or the rollout of zero controls from its
// guess state or x0) whose slacks make every soft row hold: the active set then starts from a
// point that satisfies them and keeps them by its ratio test, instead of adding every violated
// soft row in phase 1.
void startWithFeasibleSlacks(GameProblem& p, const std::vector<SoftRow>& rows) {
  const Index T = p.horizon;
  const Index nu = p.dynamics.control_dim();
  InitialGuess& g = p.guess;
  if (g.kind != InitialGuess::Kind::Trajectory) {
    const Vector start = g.kind == InitialGuess::Kind::RolloutState ? g.state : p.x0;
    g.xs.assign(static_cast<size_t>(T + 1), start);
    g.us.assign(static_cast<size_t>(T), Vector::Zero(nu));
    for (Index t = 0; t < T; ++t) {
      const auto ts = static_cast<size_t>(t);
      p.dynamics.step(g.xs[ts], g.us[ts], p.dt, g.xs[ts + 1]);
    }
    g.kind = InitialGuess::Kind::Trajectory;
  }
  for (const SoftRow& row : rows) {
    const Constraint& c = p.constraints[static_cast<size_t>(row.constraint)];
    const auto* f = dynamic_cast<const ElasticRowFunction*>(c.function.get());
    if (!f) continue;
    for (Index t = c.first_knot; t <= c.last(T); ++t) {
      const auto ts = static_cast<size_t>(t);
      Vector& u = g.us[ts];
      u[row.slack] = 0.0;
      const double v = f->inner().value(g.xs[ts], u) + c.offset(t);
      u[row.slack] = std::isfinite(v) ? std::max(0.0, -v) / f->scale() : 0.0;
    }
  }
}

}  // namespace

bool startFrom(GameProblem& p, const std::vector<SoftRow>& rows, const std::vector<Vector>& xs,
               const std::vector<Vector>& us) {
  const Index T = p.horizon, nx = p.dynamics.state_dim();
  if (static_cast<Index>(xs.size()) != T + 1 || static_cast<Index>(us.size()) != T) return false;
  const Index agents = p.dynamics.num_agents();
  std::vector<Index> own(static_cast<size_t>(agents));  // each agent's controls before its slacks
  Index nu_hard = 0;
  for (Index a = 0; a < agents; ++a) {
    const auto* s = dynamic_cast<const SlackedAgent*>(&p.dynamics.agent_ref(a));
    own[static_cast<size_t>(a)] = s ? s->inner().control_dim() : p.dynamics.agent_control_dim(a);
    nu_hard += own[static_cast<size_t>(a)];
  }
  for (const auto& x : xs)
    if (x.size() != nx || !x.allFinite()) return false;
  for (const auto& u : us)
    if (u.size() != nu_hard || !u.allFinite()) return false;
  InitialGuess& g = p.guess;
  g.kind = InitialGuess::Kind::Trajectory;
  g.xs = xs;
  g.us.assign(static_cast<size_t>(T), Vector::Zero(p.dynamics.control_dim()));
  for (Index t = 0; t < T; ++t) {
    Index from = 0;
    for (Index a = 0; a < agents; ++a) {
      const Index n = own[static_cast<size_t>(a)];
      g.us[static_cast<size_t>(t)].segment(p.dynamics.control_offset(a), n) =
          us[static_cast<size_t>(t)].segment(from, n);
      from += n;
    }
  }
  startWithFeasibleSlacks(p, rows);
  return true;
}

void soften(GameProblem& p, const std::vector<SoftRow>& rows, const ElasticPenalty& penalty) {
  if (!(penalty.weight > 0) || !std::isfinite(penalty.weight))
    throw InvalidProblem("elastic penalty: the weight must be finite and > 0");
  std::set<Index> used;
  for (const SoftRow& row : rows) checkRow(p, row, used);
  const Index T = p.horizon;
  const double scale = 1.0 / std::sqrt(penalty.weight);
  for (const SoftRow& row : rows) {
    Constraint& c = p.constraints[static_cast<size_t>(row.constraint)];
    const Index owner = c.owner;
    if (c.first_knot < T) {  // a row at knot T only keeps its slack unused (zero)
      c.last_knot = std::min(c.last(T), T - 1);  // knot T has no control to carry a slack
      c.function = std::make_shared<ElasticRowFunction>(c.function, row.slack, scale);
    }
    // weight * (scale u)^2 = u^2
    p.players[static_cast<size_t>(owner)].cost.add_running(
        1.0, make_control_cost(row.slack, Matrix::Identity(1, 1)));
  }
  startWithFeasibleSlacks(p, rows);
}

SlackUse slackUse(const GameProblem& p, const std::vector<SoftRow>& rows, const SolveResult& r) {
  SlackUse use;
  const Index T = p.horizon;
  if (static_cast<Index>(r.us.size()) != T) return use;
  for (size_t i = 0; i < rows.size(); ++i) {
    const Constraint& c = p.constraints[static_cast<size_t>(rows[i].constraint)];
    const auto* f = dynamic_cast<const ElasticRowFunction*>(c.function.get());
    if (!f) continue;
    for (Index t = c.first_knot; t <= c.last(T); ++t) {  // soften ends it at T - 1
      const double s = std::max(0.0, f->scale() * r.us[static_cast<size_t>(t)][rows[i].slack]);
      use.sum += s;
      if (s > use.max) {
        use.max = s;
        use.row = static_cast<Index>(i);
        use.knot = t;
      }
    }
  }
  return use;
}

}  // namespace mhgame::planner
