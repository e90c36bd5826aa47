// The paper's examples as games (see paper_examples.hpp).
#include "planner/paper_examples.hpp"

#include <memory>

namespace mhgame::planner {

namespace {
struct AgentInit {
  double lat, lon, vlat, vlon;
  double r_lat, r_long, v_weight, v_target;
};
}  // namespace

GameProblem paper_example_a(double p, Index horizon, double dt, Integrator integ) {
  GameProblem g;
  auto di = std::make_shared<DoubleIntegrator>(integ);
  g.dynamics = JointDynamics({di, di, di, di});
  g.horizon = horizon;
  g.dt = dt;
  const AgentInit a[4] = {{-2, -15, 0, 2.05, 100, 100, 1, 2.05},  // ego
                          {2, 0, 0, 1, 1, 10, 1, 1},              // red stays
                          {2, 0, 0, 1, 1, 10, 1, 1},              // red changes lane
                          {2, 13, 0, 1, 1, 1, 1, 1}};             // green ahead
  const char* names[4] = {"ego", "red_stay", "red_lane_change", "green"};
  g.x0 = Vector::Zero(16);
  std::vector<PlayerCost> own(4);
  for (Index i = 0; i < 4; ++i) {
    const auto s = static_cast<size_t>(i);
    g.x0.segment(4 * i, 4) << a[s].lat, a[s].lon, a[s].vlat, a[s].vlon;
    Matrix R = Matrix::Zero(2, 2);
    R(0, 0) = a[s].r_lat;
    R(1, 1) = a[s].r_long;
    own[s].add_running(1.0, make_control_cost(g.dynamics.control_offset(i), R));
    own[s].add_running(a[s].v_weight,
                       make_speed_tracking(g.dynamics.state_offset(i) + 3, a[s].v_target));
  }
  for (Index i = 0; i < 4; ++i) {
    Player pl;
    pl.name = names[i];
    pl.agent = i;
    pl.cost = own[static_cast<size_t>(i)];
    g.players.push_back(pl);
  }
  g.players[0].cost.add_scaled(own[2], p / (1 - p), false);
  g.players[0].cost.add_scaled(own[1], (1 - p) / p, false);
  const double d = 3.354102;  // 2 * sqrt(1.5^2 + 0.75^2): one circle per car
  auto coll = [&](Index owner, Index other) {
    Constraint c;
    c.function = std::make_shared<CollisionAvoidance>(
        g.dynamics.position_index(owner, 0), g.dynamics.position_index(owner, 1),
        g.dynamics.position_index(other, 0), g.dynamics.position_index(other, 1), d);
    c.owner = owner;
    c.kind = ConstraintKind::Inequality;
    g.constraints.push_back(c);
  };
  coll(1, 3);  // red stay avoids green
  coll(2, 0);  // red lane-change avoids ego
  coll(3, 0);  // green avoids ego
  {
    Constraint c;  // red lane-change: p_lat + 2.1 >= 0
    c.function = make_state_lower_bound(g.dynamics.state_offset(2), -2.1);
    c.owner = 2;
    g.constraints.push_back(c);
  }
  const double lanes[4] = {-2, 2, -2, 2};
  for (Index i = 0; i < 4; ++i) {
    Constraint c;
    c.function = make_state_equality(g.dynamics.state_offset(i), lanes[i]);
    c.owner = i;
    c.kind = ConstraintKind::Equality;
    c.first_knot = horizon;
    c.last_knot = horizon;
    g.constraints.push_back(c);
  }
  g.guess.kind = InitialGuess::Kind::RolloutState;
  g.guess.state = g.x0;
  g.guess.state(3) = 1.0;           // ego v_long 1
  g.guess.state(4 * 2 + 2) = -0.1;  // red lane-change v_lat -0.1
  g.guess.state(4 * 2 + 3) = 2.0;   // and v_long 2
  return g;
}

}  // namespace mhgame::planner
