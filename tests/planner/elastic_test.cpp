// Elastic constraints (planner/elastic.hpp): a game infeasible from x0 gives the plan of least
// weighted squared violation, checked against a dense QP of the same problem solved here by an
// independent method (ADMM on the stacked controls); a feasible game is changed by them only by
// the violation its multipliers predict.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "planner/elastic.hpp"
#include "planner/multi_hypothesis.hpp"
#include "planner/solver.hpp"
#include "scenarios.hpp"

namespace mhgame::planner {
namespace {

// min 1/2 z'Pz + q'z  s.t.  l <= Az <= u, by ADMM (the OSQP iteration, fixed rho), to a
// residual of 1e-9: slow but independent of the game solver.
Vector denseQp(const Matrix& P, const Vector& q, const Matrix& A, const Vector& l,
               const Vector& u) {
  const double rho = 1.0, sigma = 1e-8, alpha = 1.6;
  const Index n = P.rows(), m = A.rows();
  const Matrix K = P + sigma * Matrix::Identity(n, n) + rho * A.transpose() * A;
  const Eigen::LDLT<Matrix> ldlt(K);
  Vector x = Vector::Zero(n), z = Vector::Zero(m), y = Vector::Zero(m);
  for (int it = 0; it < 200000; ++it) {
    const Vector xt = ldlt.solve(sigma * x - q + A.transpose() * (rho * z - y));
    const Vector zt = A * xt;
    x = alpha * xt + (1 - alpha) * x;
    const Vector zr = alpha * zt + (1 - alpha) * z;
    const Vector zn = (zr + y / rho).cwiseMax(l).cwiseMin(u);
    y += rho * (zr - zn);
    const double dual = (rho * A.transpose() * (zn - z)).lpNorm<Eigen::Infinity>();
    z = zn;
    if ((A * x - z).lpNorm<Eigen::Infinity>() < 1e-10 && dual < 1e-10) break;
  }
  return x;
}

// testing::unreachable_speed with a speed target the cost trades against: v_long >= 12 at
// knots 1..30 from rest with a_long <= 1 (dt 0.5: out of reach before knot 24), cost
// |u|^2 + wv (v_long - target)^2.
GameProblem unreachableSpeed(double target, double wv) {
  GameProblem g = testing::unreachable_speed();
  g.players[0].cost = PlayerCost{};
  g.players[0].cost.add_running(1.0, make_control_cost(0, Matrix::Identity(2, 2)));
  g.players[0].cost.add_running(wv, make_speed_tracking(3, target));
  return g;
}

// The same game with the speed row soft: one slack control after the agent's two.
GameProblem softened(GameProblem g, const ElasticPenalty& pen) {
  g.dynamics =
      JointDynamics({std::make_shared<SlackedAgent>(std::make_shared<DoubleIntegrator>(), 1)});
  soften(g, {{0, 2}}, pen);
  return g;
}

// A 20-knot scene of 0.2 s steps under zero-order hold, its ego at its 20 m/s speed target.
MultiHypothesisScene egoAt20() {
  MultiHypothesisScene sc;
  sc.knots = 20;
  sc.dt = 0.2;
  sc.integrator = Integrator::ZeroOrderHold;
  sc.ego.state = {0, 0, 0, 20};
  sc.ego.speed_weight = 1;
  sc.ego.speed_target = 20;
  return sc;
}

TEST(Elastic, InfeasibleFromTheStartGivesTheLeastViolationPlanOfTheDenseQp) {
  const double target = 12.0, wv = 1.0;
  const ElasticPenalty pen{50.0};
  const GameProblem hard = unreachableSpeed(target, wv);
  {
    GameSolver s(hard);
    EXPECT_EQ(s.solve(hard).status, SolveStatus::Infeasible);  // what elastic rows replace
  }
  const GameProblem soft = softened(hard, pen);
  GameSolver solver(soft);
  const SolveResult r = solver.solve(soft);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  EXPECT_TRUE(r.verdict.primal_feasible);

  // The dense problem in a_0..a_{T-1} (the lateral axis is decoupled and stays at rest) and
  // the violations e_1..e_{T-1} of v_t >= 12 (knot T free): with v_t = dt sum_{k<t} a_k,
  // min sum_t a_t^2 + wv (v_t - target)^2 + weight e_t^2,  v_t + e_t >= 12 (t < T), e >= 0,
  // a <= 1.
  const Index T = hard.horizon;
  const double dt = hard.dt;
  const Index n = 2 * T - 1;          // a_0..a_{T-1}, e_1..e_{T-1}
  Matrix V = Matrix::Zero(T + 1, n);  // v_t as a row over z
  for (Index t = 1; t <= T; ++t)
    for (Index k = 0; k < t; ++k) V(t, k) = dt;
  Matrix P = Matrix::Zero(n, n);
  Vector q = Vector::Zero(n);
  for (Index t = 0; t < T; ++t) {
    P(t, t) += 2.0;
    P += 2.0 * wv * V.row(t).transpose() * V.row(t);
    q += -2.0 * wv * target * V.row(t).transpose();
  }
  for (Index t = 1; t < T; ++t) P(T + t - 1, T + t - 1) += 2.0 * pen.weight;
  const Index m = (T - 1) + (T - 1) + T;
  Matrix A = Matrix::Zero(m, n);
  Vector lo = Vector::Constant(m, -1e20), hi = Vector::Constant(m, 1e20);
  Index row = 0;
  for (Index t = 1; t < T; ++t, ++row) {
    A.row(row) = V.row(t);
    A(row, T + t - 1) = 1.0;
    lo(row) = 12.0;
  }
  for (Index t = 1; t < T; ++t, ++row) {
    A(row, T + t - 1) = 1.0;
    lo(row) = 0.0;
  }
  for (Index t = 0; t < T; ++t, ++row) {
    A(row, t) = 1.0;
    hi(row) = 1.0;
  }
  const Vector z = denseQp(P, q, A, lo, hi);

  for (Index t = 0; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    EXPECT_NEAR(r.us[ts](1), z(t), 1e-5) << "a_long at stage " << t;
    EXPECT_NEAR(r.us[ts](0), 0.0, 1e-9) << "a_lat at stage " << t;
  }
  double l1 = 0.0, l1_dense = 0.0;
  for (Index t = 1; t < T; ++t) {
    l1 += std::max(0.0, 12.0 - r.xs[static_cast<size_t>(t)](3));
    l1_dense += z(T + t - 1);
  }
  EXPECT_NEAR(l1, l1_dense, 1e-4);
  // The slacks are the violations, and the verdict's soft violation the largest of them.
  const SlackUse use = slackUse(soft, {{0, 2}}, r);
  EXPECT_NEAR(use.sum, l1, 1e-6);
  EXPECT_NEAR(r.verdict.soft_violation, 12.0 - 0.5, 1e-6);  // knot 1: v_1 <= dt * 1
  EXPECT_EQ(use.knot, 1);
}

// A feasible game: the soft plan breaks the row where the hard game's multipliers mu hold it, by
// mu / (2 weight) (the soft row's stationarity in its slack: 2 weight s = mu), and is the hard
// plan up to that.
TEST(Elastic, AFeasibleGameIsChangedOnlyByWhatItsMultipliersPredict) {
  GameProblem hard = unreachableSpeed(2.0, 1.0);
  hard.constraints[0].function = make_state_lower_bound(3, 4.0);  // v_long >= 4 ...
  hard.constraints[0].first_knot = 10;                            // ... from knot 10 on: 5 m/s
  GameSolver hs(hard);
  const SolveResult h = hs.solve(hard);
  ASSERT_EQ(h.status, SolveStatus::Converged) << h.message;
  const double mu_max = h.multipliers[0].maxCoeff();
  ASSERT_GT(mu_max, 0.1);  // the row binds
  const double weight = 1e4;
  const GameProblem soft = softened(hard, {weight});
  GameSolver ss(soft);
  const SolveResult s = ss.solve(soft);
  ASSERT_EQ(s.status, SolveStatus::Converged) << s.message;
  const double predicted = mu_max / (2.0 * weight);
  EXPECT_NEAR(s.verdict.soft_violation, predicted, 0.05 * predicted);
  for (Index t = 1; t < hard.horizon; ++t) {
    const auto ts = static_cast<size_t>(t);
    const double mu = h.multipliers[0](t);
    EXPECT_NEAR(std::max(0.0, s.us[ts](2) / std::sqrt(weight)), mu / (2.0 * weight),
                0.05 * predicted)
        << t;
    EXPECT_NEAR(s.us[ts](1), h.us[ts](1), 1e-2) << t;
  }
  // The part of it at the row's first knot (knot 10), from the plan's own speed there.
  EXPECT_NEAR(s.verdict.soft_violation_start, std::max(0.0, 4.0 - s.xs[10](3)), 1e-9);
  EXPECT_LE(s.verdict.soft_violation_start, s.verdict.soft_violation);
}

TEST(Elastic, SoftenRejectsRowsItCannotSoften) {
  GameProblem g = unreachableSpeed(12.0, 1.0);
  g.dynamics =
      JointDynamics({std::make_shared<SlackedAgent>(std::make_shared<DoubleIntegrator>(), 1)});
  EXPECT_THROW(soften(g, {{1, 2}}, {}), InvalidProblem);  // the a_long bound: a control row
  EXPECT_THROW(soften(g, {{0, 1}}, {}), InvalidProblem);  // a_long is not a slack
  EXPECT_THROW(soften(g, {{0, 3}}, {}), InvalidProblem);  // outside the controls
  EXPECT_THROW(soften(g, {{7, 2}}, {}), InvalidProblem);  // no such constraint
  EXPECT_THROW(soften(g, {{0, 2}}, {0.0}), InvalidProblem);
  EXPECT_THROW(soften(g, {{0, 2}}, {std::nan("")}), InvalidProblem);
  GameProblem plain = unreachableSpeed(12.0, 1.0);  // no slack controls at all
  EXPECT_THROW(soften(plain, {{0, 2}}, {}), InvalidProblem);
}

// The scene builder: a follower that starts inside its following gap, with no relaxation,
// makes the hard game infeasible at knot 1; with elastic_weight the game has a slack per soft
// row, and its solve gives a plan whose only broken rows are the following ones, by no more
// than the start's shortfall.
TEST(Elastic, SceneWithAnUnavoidableGapViolationGivesALeastViolationPlan) {
  MultiHypothesisScene sc = egoAt20();
  sc.ego.bounds = {
      {Component::kALong, -4, 2}, {Component::kALat, -1, 1}, {Component::kPLat, -2, 2}};
  sc.ego.follow = {{"lead", 10.0, 1.0, {}}};  // gap 10 + 1 s headway: 30 m at 20 m/s
  OtherAgentSpec lead;
  lead.agent = lead.car = "lead";
  lead.avoids_ego = false;
  lead.spec.state = {0, 15, 0, 20};  // 15 m ahead: 15 m short
  lead.spec.bounds = {{Component::kALong, 0, 0}, {Component::kALat, 0, 0}};
  sc.others = {lead};
  const MultiHypothesisGame hard = buildGame(sc);
  EXPECT_TRUE(hard.soft_rows.empty());
  {
    GameSolver s(hard.problem);
    const SolveResult r = s.solve(hard.problem);
    EXPECT_NE(r.status, SolveStatus::Converged);
    EXPECT_FALSE(r.verdict.primal_feasible);
  }
  sc.elastic_weight = 1e4;
  const MultiHypothesisGame soft = buildGame(sc);
  // The ego's soft rows: the following row and the two p_lat bounds; lead's equalities stay hard.
  ASSERT_EQ(soft.soft_rows.size(), 3u);
  EXPECT_EQ(soft.problem.dynamics.agent_control_dim(0), 2 + 3);
  EXPECT_EQ(soft.problem.dynamics.agent_control_dim(1), 2);
  GameSolver s(soft.problem);
  const SolveResult r = s.solve(soft.problem);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  EXPECT_TRUE(r.verdict.primal_feasible);
  EXPECT_GT(r.verdict.soft_violation, 1.0);
  // Knot 1 under ZOH: the ego at best brakes at 4 m/s^2 for 0.2 s: the shortfall falls by
  // dt^2/2 * 4 (distance) + headway * dt * 4 (speed) at most.
  const double start_short = 30.0 - 15.0;
  EXPECT_GE(r.verdict.soft_violation, start_short - 0.5 * 0.04 * 4 - 1.0 * 0.2 * 4 - 1e-6);
  EXPECT_LE(r.verdict.soft_violation, start_short + 1e-6);
  // The ego brakes: the gap grows back.
  const auto& xT = r.xs.back();
  EXPECT_GT(xT(4 + 1) - xT(1), 15.0);
}

// An agent with more soft rows than the game has states: the ego alone (4 states), its lateral
// position and longitudinal speed bounds soft (4 slacks: 6 controls). Found on the on-ramp
// (seed 40, 2026-12-24): the ego alone on the ramp, whose elastic retry wrote past a
// scratch vector of the multipliers' recovery sized by the states. It starts 0.5 m past the
// road edge p_lat <= 2 at a lateral acceleration of at most 1 m/s^2: under ZOH it can be
// 2.5 - 0.5 * 0.2^2 * 1 = 2.48 at knot 1 at best, so the least violation is 0.48 m there.
TEST(Elastic, AnAgentWithMoreSoftRowsThanTheGameHasStatesIsSolved) {
  MultiHypothesisScene sc = egoAt20();
  sc.ego.state = {2.5, 0, 0, 20};
  sc.ego.bounds = {{Component::kALong, -4, 2},
                   {Component::kALat, -1, 1},
                   {Component::kPLat, -2, 2},
                   {Component::kVLong, 0, 30}};
  sc.elastic_weight = 1e4;
  const MultiHypothesisGame soft = buildGame(sc);
  ASSERT_EQ(soft.soft_rows.size(), 4u);
  ASSERT_EQ(soft.problem.dynamics.agent_control_dim(0), 6);
  ASSERT_GT(soft.problem.dynamics.agent_control_dim(0), soft.problem.dynamics.state_dim());
  GameSolver s(soft.problem);
  const SolveResult r = s.solve(soft.problem);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  EXPECT_GE(r.verdict.soft_violation, 0.48 - 1e-6);
  EXPECT_LE(r.verdict.soft_violation, 0.5);
  EXPECT_LE(r.xs.back()(0), 2.0 + 1e-3);  // back inside the edge by the end
}

// A solve that stops before it converges returns its best iterate, which need not cover the
// soft rows' nonlinear violation with its slacks: a warm start's shifted tail, or an unfinished
// line search. A slack moves no state, so the returned plan's slacks are raised to cover them
// (its trajectory is the iterate's). A car 6 m ahead of the ego, 1.2 m to the side and 5 m/s
// slower (circles of radius 1.5): the collision row is the car's and soft. The solve starts
// from both coasting with every slack 0 (the rows broken from about knot 3 on) and stops at
// its first LQ solve, before a step: not an equilibrium, and every soft row holds at the
// returned plan, evaluated here with the rows' own functions; soft_violation is their
// violation without the slacks.
TEST(Elastic, AnUnfinishedSolveCoversItsSoftRowsWithItsSlacks) {
  MultiHypothesisScene sc = egoAt20();
  sc.ego.bounds = {{Component::kALong, -4, 2}, {Component::kALat, -1, 1}};
  sc.ego.circle_offsets = {0.0};
  sc.ego.circle_radius = 1.5;
  OtherAgentSpec car;
  car.agent = car.car = "car";
  car.p = 0.5;
  car.avoids_ego = true;
  car.spec.state = {1.2, 6, 0, 15};
  car.spec.speed_weight = 1;
  car.spec.speed_target = 15;
  car.spec.circle_offsets = {0.0};
  car.spec.circle_radius = 1.5;
  sc.others = {car};
  sc.collision_recovery_s = 1.0;
  sc.elastic_weight = 1e5;
  MultiHypothesisGame soft = buildGame(sc);
  ASSERT_FALSE(soft.soft_rows.empty());
  GameProblem& p = soft.problem;
  const Index T = p.horizon;
  InitialGuess& g = p.guess;  // both coasting from x0, every slack 0
  g.kind = InitialGuess::Kind::Trajectory;
  g.xs.assign(static_cast<size_t>(T + 1), p.x0);
  g.us.assign(static_cast<size_t>(T), Vector::Zero(p.dynamics.control_dim()));
  for (Index t = 0; t < T; ++t)
    p.dynamics.step(g.xs[static_cast<size_t>(t)], g.us[static_cast<size_t>(t)], p.dt,
                    g.xs[static_cast<size_t>(t + 1)]);
  const auto uncovered = [&](const std::vector<Vector>& xs, const std::vector<Vector>& us,
                             bool with_slack) {
    double worst = 0.0;
    for (const SoftRow& row : soft.soft_rows) {
      const Constraint& c = p.constraints[static_cast<size_t>(row.constraint)];
      const auto& f = dynamic_cast<const ElasticRowFunction&>(*c.function);
      for (Index t = c.first_knot; t <= std::min(c.last(T), T - 1); ++t) {
        const auto ts = static_cast<size_t>(t);
        const double v =
            with_slack ? c.function->value(xs[ts], us[ts]) : f.inner().value(xs[ts], us[ts]);
        worst = std::max(worst, -(v + c.offset(t)));
      }
    }
    return worst;
  };
  ASSERT_GT(uncovered(g.xs, g.us, true), 0.5) << "the start breaks a soft row";
  SolverOptions o;
  o.max_lq_solves = 1;
  GameSolver s(p, o);
  const SolveResult r = s.solve(p);
  ASSERT_NE(r.status, SolveStatus::Converged) << r.message;
  for (Index t = 0; t <= T; ++t)  // the start's trajectory
    EXPECT_LE((r.xs[static_cast<size_t>(t)] - g.xs[static_cast<size_t>(t)]).norm(), 1e-12);
  EXPECT_LE(uncovered(r.xs, r.us, true), 1e-12);
  EXPECT_NEAR(r.verdict.soft_violation, uncovered(g.xs, g.us, false), 1e-12);
  EXPECT_LE(r.verdict.dynamics_violation, 1e-9);
  EXPECT_TRUE(r.verdict.primal_feasible) << r.verdict.max_violation;
  EXPECT_FALSE(r.verdict.equilibrium);
}

}  // namespace
}  // namespace mhgame::planner
