// The game builder of paper section III-B: replica costs, politeness weights, ownership.
#include "planner/multi_hypothesis.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "planner/solver.hpp"

namespace mhgame::planner {
namespace {

MultiHypothesisScene twoHypotheses(double p) {
  MultiHypothesisScene s;
  s.knots = 10;
  s.dt = 0.5;
  s.ego.state = {-2, -15, 0, 2};
  s.ego.control_weights = {100, 100};
  s.ego.speed_weight = 1;
  s.ego.speed_target = 2;
  s.ego.terminal_lateral = -2;
  OtherAgentSpec stay, change;
  stay.agent = "red_stay";
  stay.car = "red";
  stay.p = 1 - p;
  stay.avoids_ego = false;
  stay.spec.state = {2, 0, 0, 1};
  stay.spec.control_weights = {1, 10};
  stay.spec.speed_weight = 1;
  stay.spec.speed_target = 1;
  change = stay;
  change.agent = "red_lane_change";
  change.p = p;
  change.avoids_ego = true;
  change.spec.lane_weight = 3;
  change.spec.lane_center = -2;
  change.spec.lane_from_stage = 4;
  change.spec.bounds.push_back({Component::kPLat, -2.1, std::numeric_limits<double>::infinity()});
  s.others = {stay, change};
  return s;
}

// The hand-written running cost of an agent (the oracle): u'Ru + ws (v - v*)^2 + wl (y - c)^2.
double handCost(const AgentSpec& a, const Vector& xa, const Vector& ua, Index t) {
  double c = a.control_weights[0] * ua(0) * ua(0) + a.control_weights[1] * ua(1) * ua(1);
  c += a.speed_weight * std::pow(xa(3) - a.speed_target, 2);
  if (t >= a.lane_from_stage) c += a.lane_weight * std::pow(xa(0) - a.lane_center, 2);
  return c;
}

TEST(MultiHypothesisGame, EgoCostAddsOddsWeightedReplicaCosts) {
  const double p = 0.8;
  const auto scene = twoHypotheses(p);
  const auto g = buildGame(scene);
  ASSERT_EQ(g.agent_names, (std::vector<std::string>{"ego", "red_stay", "red_lane_change"}));
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  const Index nx = g.problem.dynamics.state_dim(), nu = g.problem.dynamics.control_dim();
  for (Index t : {0, 3, 4, 9}) {
    Vector x(nx), u(nu);
    for (Index i = 0; i < nx; ++i) x(i) = n01(rng);
    for (Index i = 0; i < nu; ++i) u(i) = n01(rng);
    const double own = handCost(scene.ego, x.segment(0, 4), u.segment(0, 2), t);
    const double stay = handCost(scene.others[0].spec, x.segment(4, 4), u.segment(2, 2), t);
    const double change = handCost(scene.others[1].spec, x.segment(8, 4), u.segment(4, 2), t);
    const double expected = own + (1 - p) / p * stay + p / (1 - p) * change;
    EXPECT_NEAR(g.problem.players[0].cost.stage_value(t, 10, x, u), expected, 1e-9 * expected);
    EXPECT_NEAR(g.problem.players[2].cost.stage_value(t, 10, x, u), change, 1e-9 * change);
  }
}

// Speed steps (a limit ahead): the target is speed_target before the first step and each
// step's from its stage on; the hand-written cost with that piecewise target is the oracle.
TEST(MultiHypothesisGame, SpeedStepsSetTheSpeedTargetFromTheirStage) {
  auto scene = twoHypotheses(0.5);
  scene.others.clear();
  scene.ego.speed_steps = {{4, 3.5}, {7, 1.0}};
  const auto g = buildGame(scene);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  for (Index t = 0; t < 10; ++t) {
    Vector x(4), u(2);
    for (Index i = 0; i < 4; ++i) x(i) = n01(rng);
    for (Index i = 0; i < 2; ++i) u(i) = n01(rng);
    AgentSpec a = scene.ego;
    a.speed_target = t < 4 ? 2.0 : t < 7 ? 3.5 : 1.0;
    const double expected = handCost(a, x, u, t);
    EXPECT_NEAR(g.problem.players[0].cost.stage_value(t, 10, x, u), expected, 1e-12 * expected)
        << "stage " << t;
  }
}

TEST(MultiHypothesisGame, CollisionWithTheEgoBelongsToTheReplica) {
  const auto g = buildGame(twoHypotheses(0.3));
  ASSERT_EQ(g.collisions.size(), 1u);
  EXPECT_EQ(g.collisions[0].owner, 2);
  EXPECT_EQ(g.collisions[0].other, 0);
  for (const auto& c : g.problem.constraints) {
    if (c.owner == 0) {  // the ego's only constraint: its terminal lateral equality
      EXPECT_EQ(c.kind, ConstraintKind::Equality);
      EXPECT_EQ(c.first_knot, 10);
    }
  }
  // The replica's lateral bound and collision constraints exist on it and only it.
  int replica_constraints = 0;
  for (const auto& c : g.problem.constraints) replica_constraints += c.owner == 2;
  EXPECT_EQ(replica_constraints, 2);
}

// Cars covered by circles: one collision constraint per pair of agents (not per pair of
// circles), whose value is the gap of the closest circles.
TEST(MultiHypothesisGame, CircleCoveredCarsGetOneCollisionConstraintPerPair) {
  auto scene = twoHypotheses(0.3);
  scene.ego.circle_offsets = {-1.5, 0.0, 1.5};
  scene.ego.circle_radius = 1.2;
  for (auto& o : scene.others) {
    o.spec.circle_offsets = {-1.5, 0.0, 1.5};
    o.spec.circle_radius = 1.2;
  }
  const auto g = buildGame(scene);
  ASSERT_EQ(g.collisions.size(), 1u);
  const Constraint& c = g.problem.constraints[static_cast<size_t>(g.collisions[0].constraint)];
  const auto* f = dynamic_cast<const CollisionAvoidance*>(c.function.get());
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->offsets().size(), 5u);  // differences -3, -1.5, 0, 1.5, 3 (duplicates merged)
  // Replica 2 m to the side, 5 m ahead of the ego: its rear circle and the ego's front circle
  // are 2 m longitudinally apart: hypot(2, 2) - 2.4.
  const Index nx = g.problem.dynamics.state_dim(), nu = g.problem.dynamics.control_dim();
  Vector x = Vector::Zero(nx), u = Vector::Zero(nu);
  x(8 + DoubleIntegrator::kLat) = 2.0;
  x(8 + DoubleIntegrator::kLong) = 5.0;
  EXPECT_NEAR(c.function->value(x, u), std::hypot(2.0, 2.0) - 2.4, 1e-12);
  // With collision_hull, the segments between the end circles' centres (ego -1.5..1.5, replica
  // 3.5..6.5) have the same closest points: hypot(2, 2) - 2.4. Beside each other (the replica
  // 0.75 m ahead, half-way between two circle pairs) the hull's gap is the lateral one, 2 - 2.4,
  // and the circles' is larger.
  scene.collision_hull = true;
  const auto gh = buildGame(scene);
  const Constraint& ch = gh.problem.constraints[static_cast<size_t>(gh.collisions[0].constraint)];
  EXPECT_NEAR(ch.function->value(x, u), std::hypot(2.0, 2.0) - 2.4, 1e-12);
  x(8 + DoubleIntegrator::kLong) = 0.75;
  EXPECT_NEAR(ch.function->value(x, u), 2.0 - 2.4, 1e-12);
  EXPECT_NEAR(c.function->value(x, u), std::hypot(2.0, 0.75) - 2.4, 1e-12);
}

// An agent's bounds become its own rows, in the order given: lo < hi an inequality per finite
// side, lo == hi an equality; control rows at stages 0..T-1, state rows at knots 1..T. Oracle:
// the bound's slack (component - lo, hi - component) at a random point, its own block only.
TEST(MultiHypothesisGame, BoundsAreTheAgentsOwnRowsOnTheirKnots) {
  const double inf = std::numeric_limits<double>::infinity();
  MultiHypothesisScene s = twoHypotheses(0.5);
  s.others[0].spec.bounds = {{Component::kALong, -6.0, 3.0},
                             {Component::kVLong, 0.0, inf},
                             {Component::kALat, 0.0, 0.0},
                             {Component::kPLat, 1.5, 1.5}};
  const auto g = buildGame(s);
  std::vector<const Constraint*> own;
  for (const auto& c : g.problem.constraints)
    if (c.owner == 1) own.push_back(&c);
  ASSERT_EQ(own.size(), 5u);  // red_stay avoids no one: its bounds only
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Vector x(12), u(6);
  for (Index i = 0; i < 12; ++i) x(i) = n01(rng);
  for (Index i = 0; i < 6; ++i) u(i) = n01(rng);
  // red_stay is agent 1: state 4..7 [p_lat, p_long, v_lat, v_long], control 2..3 [a_lat, a_long].
  struct Row {
    ConstraintKind kind;
    bool control;
    double slack;
  };
  const std::vector<Row> expected{{ConstraintKind::Inequality, true, u(3) + 6.0},
                                  {ConstraintKind::Inequality, true, 3.0 - u(3)},
                                  {ConstraintKind::Inequality, false, x(7) - 0.0},
                                  {ConstraintKind::Equality, true, u(2) - 0.0},
                                  {ConstraintKind::Equality, false, x(4) - 1.5}};
  for (size_t j = 0; j < own.size(); ++j) {
    const Constraint& c = *own[j];
    EXPECT_EQ(c.kind, expected[j].kind) << "row " << j;
    EXPECT_EQ(c.first_knot, expected[j].control ? 0 : 1) << "row " << j;
    EXPECT_EQ(c.last(s.knots), expected[j].control ? s.knots - 1 : s.knots) << "row " << j;
    const double v = c.function->value(x, u);
    if (c.kind == ConstraintKind::Inequality)
      EXPECT_NEAR(v, expected[j].slack, 1e-12) << "row " << j;
    else
      EXPECT_NEAR(std::abs(v), std::abs(expected[j].slack), 1e-12) << "row " << j;
  }
}

// A guess_state on one agent: the solver's initial guess is the rollout from the guess states,
// every other agent's initial state elsewhere; without any, no guess (no following rows).
TEST(MultiHypothesisGame, AGuessStateMakesARolloutGuessFromIt) {
  MultiHypothesisScene s = twoHypotheses(0.5);
  EXPECT_EQ(buildGame(s).problem.guess.kind, InitialGuess::Kind::None);
  s.others[1].spec.guess_state = std::array<double, 4>{-1.0, 2.0, 0.5, 1.5};
  const auto g = buildGame(s);
  ASSERT_EQ(g.problem.guess.kind, InitialGuess::Kind::RolloutState);
  const Vector& x = g.problem.guess.state;
  ASSERT_EQ(x.size(), 12);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(x(k), s.ego.state[static_cast<size_t>(k)]);
    EXPECT_EQ(x(4 + k), s.others[0].spec.state[static_cast<size_t>(k)]);
    EXPECT_EQ(x(8 + k), (*s.others[1].spec.guess_state)[static_cast<size_t>(k)]);
    EXPECT_EQ(g.problem.x0(8 + k), s.others[1].spec.state[static_cast<size_t>(k)]);
  }
}

TEST(MultiHypothesisGame, ExplicitPolitenessReplacesTheOdds) {
  auto scene = twoHypotheses(0.5);
  scene.others[1].politeness = 7.0;
  const auto g = buildGame(scene);
  EXPECT_DOUBLE_EQ(g.politeness[2], 7.0);
  EXPECT_DOUBLE_EQ(g.politeness[1], 1.0);
}

TEST(MultiHypothesisGame, BadScenesAreRejected) {
  auto s = twoHypotheses(0.5);
  s.others[1].p = 1.0;
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s = twoHypotheses(0.5);
  s.others[0].p = 0.7;  // 0.7 + 0.5 > 1
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s = twoHypotheses(0.5);
  s.others[0].spec.avoid = {"blue"};
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s = twoHypotheses(0.5);
  s.others[1].agent = "red_stay";
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s = twoHypotheses(0.5);
  s.ego.state[1] = std::nan("");
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s = twoHypotheses(0.5);
  s.collision_recovery_s = -1.0;
  EXPECT_THROW(buildGame(s), InvalidProblem);
  // Speed steps: stages strictly increasing within 1 .. knots - 1, finite targets.
  for (const std::vector<AgentSpec::SpeedStep>& steps :
       {std::vector<AgentSpec::SpeedStep>{{0, 1.0}},
        {{10, 1.0}},
        {{5, 1.0}, {5, 2.0}},
        {{6, 1.0}, {3, 2.0}},
        {{3, std::nan("")}}}) {
    s = twoHypotheses(0.5);
    s.ego.speed_steps = steps;
    EXPECT_THROW(buildGame(s), InvalidProblem);
  }
  s = twoHypotheses(0.5);
  s.ego.speed_steps = {{1, 1.0}, {9, 2.0}};
  EXPECT_NO_THROW(buildGame(s));
}

// A 6 s scene at 0.2 s knots with the ego at p = (0, 0) driving 20 m/s, which it would keep.
MultiHypothesisScene egoAt20() {
  MultiHypothesisScene s;
  s.knots = 30;
  s.dt = 0.2;
  s.ego.state = {0, 0, 0, 20};
  s.ego.control_weights = {1, 1};
  s.ego.speed_weight = 1;
  s.ego.speed_target = 20;
  return s;
}

// Another car at 20 m/s that keeps its speed, at road-frame state {d, s, 0, 20}.
OtherAgentSpec carAt20(const std::string& name, double d, double s) {
  OtherAgentSpec car;
  car.agent = name;
  car.car = name;
  car.avoids_ego = false;
  car.spec.state = {d, s, 0, 20};
  car.spec.control_weights = {1, 1};
  car.spec.speed_weight = 1;
  car.spec.speed_target = 20;
  return car;
}

SolveResult solveScene(const MultiHypothesisScene& s) {
  const auto g = buildGame(s);
  GameSolver solver(g.problem);
  return solver.solve(g.problem);
}

// The ego starts alongside a car whose circles overlap its own (centres 2.5 m apart
// sideways, radii 1.5 + 1.5): the ego's collision constraint is violated at knot 0 and, with
// equal velocities under explicit Euler, at knot 1 whatever the controls. Without a recovery
// time the game cannot be solved; with one the violation may persist at knot 1 and must
// shrink linearly to zero over collision_recovery_s. Oracle: the closest-circle distance by
// hand on the solved trajectory, against that schedule.
TEST(MultiHypothesisGame, InitialOverlapRecoversOverTheRecoveryTime) {
  MultiHypothesisScene s = egoAt20();
  s.ego.circle_offsets = {-1.5, 0.0, 1.5};
  s.ego.circle_radius = 1.5;
  s.ego.avoid = {"car"};
  OtherAgentSpec car = carAt20("car", 2.5, 0.0);
  car.spec.circle_offsets = s.ego.circle_offsets;
  car.spec.circle_radius = 1.5;
  s.others = {car};
  const double e1 = 3.0 - 2.5;  // the overlap at knots 0 and 1

  EXPECT_NE(solveScene(s).status, SolveStatus::Converged);

  s.collision_recovery_s = 1.0;
  const SolveResult r = solveScene(s);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  auto gap = [&](Index t) {
    const Vector& x = r.xs[static_cast<size_t>(t)];
    double best = std::numeric_limits<double>::infinity();
    for (double oa : s.ego.circle_offsets)
      for (double ob : car.spec.circle_offsets)
        best = std::min(best, std::hypot(x(4) - x(0), (x(5) + ob) - (x(1) + oa)));
    return best - 3.0;
  };
  EXPECT_NEAR(gap(1), -e1, 1e-9);
  for (Index t = 1; t <= s.knots; ++t) {
    const double allowed = e1 * std::max(0.0, 1.0 - static_cast<double>(t - 1) * s.dt / 1.0);
    EXPECT_GE(gap(t), -allowed - 1e-6) << "knot " << t;
  }
  EXPECT_GE(gap(s.knots), -1e-6);  // recovered in full by the end
}

// The knot-1 slack of a collision constraint is what zero accelerations cannot avoid. Ego and
// car side by side, 3.2 m apart sideways (hull radii 1.5 + 1.5: 0.2 m of clearance), the car
// 3 m/s faster. Oracles by hand: with the hull (the distance to a segment, convex) the passing
// car moves along the segment, the distance's rate is 0 and there is no slack; closing in
// sideways at 2 m/s instead, knot 1 cannot be better than 0.2 - 0.2 * 2 = -0.2. Without the hull
// (a minimum over circle pairs, not convex) the Lipschitz bound stays: dt |v_rel| - 0.2.
TEST(MultiHypothesisGame, KnotOneSlackIsWhatZeroAccelerationsCannotAvoid) {
  auto slack = [](bool hull, double v_lat_car) {
    MultiHypothesisScene s = egoAt20();
    s.collision_recovery_s = 2.0;
    s.collision_hull = hull;
    s.ego.circle_offsets = {-1.5, 0.0, 1.5};
    s.ego.circle_radius = 1.5;
    s.ego.avoid = {"car"};
    OtherAgentSpec car = carAt20("car", 3.2, 0.0);
    car.spec.circle_offsets = s.ego.circle_offsets;
    car.spec.circle_radius = 1.5;
    car.spec.state[2] = v_lat_car;
    car.spec.state[3] = 23.0;
    s.others = {car};
    const auto g = buildGame(s);
    const auto& c = g.problem.constraints.at(static_cast<size_t>(g.collisions.at(0).constraint));
    return c.knot_offset.empty() ? 0.0 : c.knot_offset.at(1);
  };
  EXPECT_EQ(slack(true, 0.0), 0.0);
  EXPECT_NEAR(slack(true, -2.0), 0.2, 1e-12);
  EXPECT_NEAR(slack(false, 0.0), 0.2 * 3.0 - 0.2, 1e-12);
  EXPECT_NEAR(slack(false, -2.0), 0.2 * std::hypot(2.0, 3.0) - 0.2, 1e-12);
}

// The ego starts 15 m behind a leader at the same speed, with a 1 s headway and a 7 m gap
// required (27 m in all): the following gap is relaxed to the present one and must recover at
// 2 m/s. Oracle: the schedule min(gap, relaxed[t]), evaluated on the solved trajectory.
TEST(MultiHypothesisGame, RelaxedFollowingGapRecoversAtItsRate) {
  MultiHypothesisScene s = egoAt20();
  s.others = {carAt20("leader", 0.0, 15.0)};
  const double gap = 7.0, headway = 1.0;
  const double start = 15.0 - headway * 20.0 - 0.5;  // what holds now, less 0.5 m
  auto ramp = [&](double rate) {                     // start, growing by rate m/s
    std::vector<double> r(static_cast<size_t>(s.knots + 1));
    for (Index t = 0; t <= s.knots; ++t)
      r[static_cast<size_t>(t)] = start + rate * static_cast<double>(t) * s.dt;
    return r;
  };
  auto holds = [&](const SolveResult& res, double* last_slack) {
    const auto& need = s.ego.follow[0].relaxed;
    for (Index t = 1; t <= s.knots; ++t) {
      const Vector& x = res.xs[static_cast<size_t>(t)];
      const double value = x(4 + 1) - x(1) - headway * x(3);  // p_long(L) - p_long(E) - h v(E)
      const double n = std::min(gap, need[static_cast<size_t>(t)]);
      EXPECT_GE(value, n - 1e-6) << "knot " << t;
      if (last_slack) *last_slack = value - n;
    }
  };
  s.ego.follow.push_back({"leader", gap, headway, ramp(2.0)});
  const SolveResult r = solveScene(s);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  double last_slack = 1e9;
  holds(r, &last_slack);
  // The ego would rather keep its speed: the recovering bound is active at the end.
  EXPECT_NEAR(last_slack, 0.0, 1e-6);
  // A constant relaxation (rate 0, the old behaviour): the ego keeps its speed and the gap
  // never grows.
  s.ego.follow[0].relaxed = ramp(0.0);
  const SolveResult r0 = solveScene(s);
  ASSERT_EQ(r0.status, SolveStatus::Converged) << r0.message;
  const Vector& xT = r0.xs.back();
  EXPECT_NEAR(xT(5) - xT(1), 15.0, 1e-6);
  // Any schedule: here the gap may shrink by 1 m a knot for 5 knots (a nominal brake after a
  // cut-in), then it must be back at 7 m by the end.
  for (Index t = 0; t <= s.knots; ++t)
    s.ego.follow[0].relaxed[static_cast<size_t>(t)] =
        t <= 5 ? start - static_cast<double>(t) : start - 5.0 + 2.0 * static_cast<double>(t - 5);
  const SolveResult r2 = solveScene(s);
  ASSERT_EQ(r2.status, SolveStatus::Converged) << r2.message;
  holds(r2, nullptr);
  EXPECT_GE(r2.xs.back()(5) - r2.xs.back()(1) - headway * r2.xs.back()(3), gap - 1e-6);
  // Bad schedules are rejected: one entry short, a non-finite entry.
  s.ego.follow[0].relaxed.pop_back();
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s.ego.follow[0].relaxed = ramp(1.0);
  s.ego.follow[0].relaxed[3] = std::nan("");
  EXPECT_THROW(buildGame(s), InvalidProblem);
}

// The cold-start guess of an ego closing at 10 m/s on a leader 40 m ahead (1 s headway, 7 m
// gap: 20 m of the row's 27 m now, 7 m needed): the ego must brake before the gap is gone, as a
// coasting guess does not. Oracles, on the guess itself: the following row p_long(L) - p_long(E)
// - h v(E) >= 7 at every knot, the dynamics of the problem (each knot the step of the last), the
// leader coasting, the ego braking only longitudinally and within its a_long bound.
TEST(MultiHypothesisGame, ColdGuessBrakesToKeepTheFollowingGap) {
  MultiHypothesisScene s = egoAt20();
  OtherAgentSpec leader = carAt20("leader", 0.0, 40.0);
  leader.spec.state[3] = 10.0;
  leader.spec.speed_target = 10.0;
  s.others = {leader};
  const double gap = 7.0, headway = 1.0;
  s.ego.follow.push_back({"leader", gap, headway, {}});
  s.ego.bounds = {{Component::kVLong, 0.0, 40.0}, {Component::kALong, -6.0, 3.0}};
  const auto g = buildGame(s);
  const InitialGuess& guess = g.problem.guess;
  ASSERT_EQ(guess.kind, InitialGuess::Kind::Trajectory);
  ASSERT_EQ(guess.xs.size(), static_cast<size_t>(s.knots + 1));
  ASSERT_EQ(guess.us.size(), static_cast<size_t>(s.knots));
  EXPECT_TRUE(guess.xs[0].isApprox(g.problem.x0));
  Vector next(8);
  double hardest = 0.0;
  for (Index t = 0; t < s.knots; ++t) {
    const auto ts = static_cast<size_t>(t);
    g.problem.dynamics.step(guess.xs[ts], guess.us[ts], s.dt, next);
    EXPECT_LE((next - guess.xs[ts + 1]).cwiseAbs().maxCoeff(), 1e-12) << "knot " << t + 1;
    const Vector& u = guess.us[ts];
    EXPECT_EQ(u(0), 0.0);              // ego: no lateral control
    EXPECT_EQ(u.tail(2).norm(), 0.0);  // the leader coasts
    EXPECT_LE(u(1), 0.0);              // never faster than coasting
    EXPECT_GE(u(1), -6.0);             // within the a_long bound
    hardest = std::min(hardest, u(1));
    const Vector& x = guess.xs[ts + 1];
    EXPECT_GE(x(5) - x(1) - headway * x(3), gap - 1e-9) << "knot " << t + 1;
  }
  EXPECT_LT(hardest, -1.0);  // it did brake
  // The solve from it keeps the rows too.
  GameSolver solver(g.problem);
  const SolveResult r = solver.solve(g.problem);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  for (Index t = 1; t <= s.knots; ++t) {
    const Vector& x = r.xs[static_cast<size_t>(t)];
    EXPECT_GE(x(5) - x(1) - headway * x(3), gap - 1e-6) << "knot " << t;
  }
  // Switched off, or with no following constraint, the solver's own cold start (coasting).
  s.follow_guess = false;
  EXPECT_EQ(buildGame(s).problem.guess.kind, InitialGuess::Kind::None);
  s.follow_guess = true;
  s.ego.follow.clear();
  EXPECT_EQ(buildGame(s).problem.guess.kind, InitialGuess::Kind::None);
}

// Closer than its brake allows (the row at 8 m of 7 m needed, closing at 10 m/s): the guess
// brakes at the a_long bound, the hardest it may, and the v_long bound keeps it from reversing.
TEST(MultiHypothesisGame, ColdGuessBrakesNoHarderThanItsBounds) {
  MultiHypothesisScene s = egoAt20();
  OtherAgentSpec leader = carAt20("leader", 0.0, 28.0);
  leader.spec.state[3] = 0.0;  // stopped
  leader.spec.speed_target = 0.0;
  s.others = {leader};
  s.ego.follow.push_back({"leader", 7.0, 1.0, {}});
  s.ego.bounds = {{Component::kVLong, 0.0, 40.0}, {Component::kALong, -6.0, 3.0}};
  const InitialGuess guess = buildGame(s).problem.guess;
  ASSERT_EQ(guess.kind, InitialGuess::Kind::Trajectory);
  EXPECT_NEAR(guess.us[0](1), -6.0, 1e-9);
  for (const Vector& x : guess.xs) EXPECT_GE(x(3), -1e-12);
  EXPECT_NEAR(guess.xs.back()(3), 0.0, 1e-12);  // stopped, not reversing
}

// The cold-start guess of a lane-change replica (a car at d = 0 moving right at 0.4 m/s, its
// terminal lateral equality at d = 3.5) behind a keep-lane ego. Oracles, on the guess itself:
// the problem's dynamics (each knot the step of the last); the replica at d = 3.5 and lateral
// speed 0 at knot T; its lateral accelerations the least-energy ones, which under zero-order
// hold are affine in the stage (the response of p_lat(T) and v_lat(T) to the acceleration at
// stage t is dt^2 (T - t - 1/2) and dt: a least-norm solution lies in the span of those rows);
// the ego and the longitudinal controls as without it (coasting).
TEST(MultiHypothesisGame, ColdGuessMeetsALaneChangeReplicasTerminalLateralPosition) {
  MultiHypothesisScene s = egoAt20();
  s.integrator = Integrator::ZeroOrderHold;
  s.lane_change_guess = true;
  OtherAgentSpec car = carAt20("car:left", 0.0, 30.0);
  car.spec.state[2] = -0.4;
  car.spec.terminal_lateral = 3.5;
  s.others = {car};
  const auto g = buildGame(s);
  const InitialGuess& guess = g.problem.guess;
  ASSERT_EQ(guess.kind, InitialGuess::Kind::Trajectory);
  const Index T = s.knots;
  EXPECT_TRUE(guess.xs[0].isApprox(g.problem.x0));
  Vector next(8);
  for (Index t = 0; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    g.problem.dynamics.step(guess.xs[ts], guess.us[ts], s.dt, next);
    EXPECT_LE((next - guess.xs[ts + 1]).cwiseAbs().maxCoeff(), 1e-12) << "knot " << t + 1;
    EXPECT_EQ(guess.us[ts].head(2).norm(), 0.0);  // the ego coasts
    EXPECT_EQ(guess.us[ts](3), 0.0);              // no longitudinal control
  }
  EXPECT_NEAR(guess.xs.back()(4), 3.5, 1e-9);
  EXPECT_NEAR(guess.xs.back()(6), 0.0, 1e-9);
  for (Index t = 1; t + 1 < T; ++t) {  // second differences of an affine sequence vanish
    const double a0 = guess.us[static_cast<size_t>(t - 1)](2),
                 a1 = guess.us[static_cast<size_t>(t)](2),
                 a2 = guess.us[static_cast<size_t>(t + 1)](2);
    EXPECT_NEAR(a2 - 2.0 * a1 + a0, 0.0, 1e-9) << "stage " << t;
  }
  // The equality holds at the start, so a solve capped at one LQ solve returns a plan that
  // satisfies every constraint; from the coasting start (off, the default) its plan breaks the
  // equality.
  SolverOptions capped;
  capped.max_lq_solves = 1;
  GameSolver solver(g.problem, capped);
  const SolveResult r = solver.solve(g.problem);
  EXPECT_NE(r.status, SolveStatus::Converged);
  EXPECT_TRUE(r.verdict.primal_feasible) << r.verdict.max_violation;
  s.lane_change_guess = false;
  const auto off = buildGame(s);
  EXPECT_EQ(off.problem.guess.kind, InitialGuess::Kind::None);
  GameSolver solver_off(off.problem, capped);
  const SolveResult r_off = solver_off.solve(off.problem);
  EXPECT_FALSE(r_off.verdict.primal_feasible);
  EXPECT_GT(r_off.verdict.max_violation, 0.1);
}

// An ending lane: the ego alone, in a lane at p_lat = 0 that ends at p_long = 100, with lane
// cost keeping it there. The bound p_lat >= 1.75 + 0.5 - slope * max(0, 100 - s_t), where s_t is
// the present speed's prediction, must hold at every knot (the oracle: the bound evaluated
// here), bind before the end, and leave the ego past the line from the end on.
TEST(MultiHypothesisGame, EndingLaneIsLeftByItsEnd) {
  MultiHypothesisScene s = egoAt20();
  s.ego.lane_weight = 1;
  s.ego.lane_center = 0;  // the cost alone would keep the ego in the ending lane
  s.ego.bounds.push_back({Component::kALat, -2, 2});
  const AgentSpec::LaneEnd le{100.0, 2.25, 1.0, 3.5 / (20.0 * 3.0)};
  s.ego.lane_end = le;
  const SolveResult r = solveScene(s);
  ASSERT_EQ(r.status, SolveStatus::Converged) << r.message;
  double min_slack = 1e9;
  for (Index t = 1; t <= s.knots; ++t) {
    const Vector& x = r.xs[static_cast<size_t>(t)];
    const double s_t = 20.0 * static_cast<double>(t) * s.dt;
    const double need = le.line - le.slope * std::max(0.0, le.s_end - s_t);
    EXPECT_GE(x(0), need - 1e-6) << "knot " << t;
    min_slack = std::min(min_slack, x(0) - need);
    if (s_t >= le.s_end) {
      EXPECT_GE(x(0), le.line - 1e-6) << "knot " << t;
    }
  }
  EXPECT_NEAR(min_slack, 0.0, 1e-6);  // the lane cost pulls back: the bound is active
  // Without the lane end the ego stays in its lane.
  s.ego.lane_end.reset();
  const SolveResult r0 = solveScene(s);
  ASSERT_EQ(r0.status, SolveStatus::Converged) << r0.message;
  EXPECT_NEAR(r0.xs.back()(0), 0.0, 1e-6);
  // A right-hand continuing lane (side -1) mirrors it; bad values are rejected.
  s.ego.lane_end = AgentSpec::LaneEnd{100.0, -2.25, -1.0, le.slope};
  const SolveResult rm = solveScene(s);
  ASSERT_EQ(rm.status, SolveStatus::Converged) << rm.message;
  for (Index t = 0; t <= s.knots; ++t)
    EXPECT_NEAR(rm.xs[static_cast<size_t>(t)](0), -r.xs[static_cast<size_t>(t)](0), 1e-6);
  s.ego.lane_end->side = 0.5;
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s.ego.lane_end->side = 1;
  s.ego.lane_end->slope = -1;
  EXPECT_THROW(buildGame(s), InvalidProblem);
  s.ego.lane_end->slope = 0.1;
  s.ego.lane_end->s_end = std::nan("");
  EXPECT_THROW(buildGame(s), InvalidProblem);
}

}  // namespace
}  // namespace mhgame::planner
