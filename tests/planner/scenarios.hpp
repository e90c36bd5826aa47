#pragma once
// Test scenarios built directly with the planner API (no builder): paper-like highway games.
// Example B keeps its own construction here: its ego tracks the left lane from stage 21, where
// configs/paper/lane-change.yaml has from_stage 20.
#include <memory>

#include "planner/game.hpp"
#include "planner/paper_examples.hpp"

namespace mhgame::planner::testing {

// Paper Example A (passing slow-moving traffic), built once in planner/paper_examples.hpp.
inline GameProblem example_a(double p, Index horizon = 50, double dt = 0.5,
                             Integrator integ = Integrator::ExplicitEuler) {
  return paper_example_a(p, horizon, dt, integ);
}

// Paper Example B (lane change in front of a car of uncertain speed), explicit Euler.
// p = probability that red is the fast one.
inline GameProblem example_b(double p, Index horizon = 50, double dt = 0.5) {
  GameProblem g;
  auto di = std::make_shared<DoubleIntegrator>(Integrator::ExplicitEuler);
  g.dynamics = JointDynamics({di, di, di, di});
  g.horizon = horizon;
  g.dt = dt;
  const double init[4][4] = {{2, 0, 0, 1}, {-2, -10, 0, 2}, {-2, -10, 0, 3}, {2, -5, 0, 1}};
  const double vt[4] = {1, 2, 3, 1};
  g.x0 = Vector::Zero(16);
  std::vector<PlayerCost> own(4);
  for (Index i = 0; i < 4; ++i) {
    const auto s = static_cast<size_t>(i);
    g.x0.segment(4 * i, 4) << init[s][0], init[s][1], init[s][2], init[s][3];
    own[s].add_running(1.0, make_control_cost(2 * i, 0.1 * Matrix::Identity(2, 2)));
    own[s].add_running(100.0, make_speed_tracking(4 * i + 3, vt[s]));
    if (i == 1 || i == 2) own[s].add_running(100.0, make_lane_tracking(4 * i, -2.0));
  }
  own[0].add_running(100.0, make_lane_tracking(0, -2.0), 21);
  const char* names[4] = {"ego", "red_slow", "red_fast", "green"};
  for (Index i = 0; i < 4; ++i) g.players.push_back({names[i], i, own[static_cast<size_t>(i)]});
  g.players[0].cost.add_scaled(own[2], p / (1 - p), false);
  g.players[0].cost.add_scaled(own[1], (1 - p) / p, false);
  for (Index owner : {1, 2, 3}) {
    Constraint c;
    c.function = std::make_shared<CollisionAvoidance>(4 * owner, 4 * owner + 1, 0, 1, 3.354102);
    c.owner = owner;
    g.constraints.push_back(c);
  }
  const double lanes[4] = {-2, -2, -2, 2};
  for (Index i = 0; i < 4; ++i) {
    Constraint c;
    c.function = make_state_equality(4 * i, lanes[i]);
    c.owner = i;
    c.kind = ConstraintKind::Equality;
    c.first_knot = c.last_knot = horizon;
    g.constraints.push_back(c);
  }
  g.guess.kind = InitialGuess::Kind::RolloutState;
  g.guess.state = g.x0;
  g.guess.state(2) = -0.1;  // ego v_lat -0.1
  g.guess.state(7) = 0.0;   // red replicas start the guess at rest
  g.guess.state(11) = 0.0;
  return g;
}

// One double integrator from rest at the origin, no players yet.
inline GameProblem integrator_shape(Index horizon, double dt) {
  GameProblem g;
  g.dynamics = JointDynamics({std::make_shared<DoubleIntegrator>()});
  g.horizon = horizon;
  g.dt = dt;
  g.x0 = Vector::Zero(4);
  return g;
}

// One double integrator at rest, horizon knots of dt: cost |u|^2 + w (v_long - v*)^2, no
// constraints yet.
inline GameProblem one_integrator(Index horizon, double dt, double speed_target,
                                  double speed_weight) {
  GameProblem g = integrator_shape(horizon, dt);
  Player pl;
  pl.agent = 0;
  pl.cost.add_running(1.0, make_control_cost(0, Matrix::Identity(2, 2)));
  pl.cost.add_running(speed_weight, make_speed_tracking(3, speed_target));
  g.players.push_back(pl);
  return g;
}

// One double integrator that must reach v_long 12 from rest at knots 1..30 with a_long <= 1:
// out of reach before knot 24 (phase 1 excludes rows, the solve ends Infeasible).
inline GameProblem unreachable_speed() {
  GameProblem g = one_integrator(30, 0.5, 30.0, 10.0);  // the bound on a_long binds first
  Constraint v;
  v.function = make_state_lower_bound(3, 12.0);
  v.owner = 0;
  v.first_knot = 1;
  v.last_knot = 30;
  Constraint a;
  a.function = make_control_upper_bound(1, 1.0);
  a.owner = 0;
  a.first_knot = 0;
  a.last_knot = 29;
  g.constraints = {v, a};
  return g;
}

}  // namespace mhgame::planner::testing
