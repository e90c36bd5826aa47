// The paper examples built with the planner API (planner/paper_examples.hpp, used by the planner
// tests and benchmarks) are the games `mhgame solve` builds from configs/paper/: the config is
// the oracle. Costs and constraints are compared as functions, at random points.
#include "planner/paper_examples.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "app/scene_config.hpp"
#include "planner/multi_hypothesis.hpp"

namespace mhgame::app {
namespace {

using planner::Constraint;
using planner::GameProblem;
using planner::Index;
using planner::Vector;

std::string paper(const std::string& name) {
  return std::string(MHGAME_SOURCE_DIR) + "/configs/paper/" + name;
}

struct Point {
  Vector x, u;
};

std::vector<Point> randomPoints(Index nx, Index nu, int n) {
  std::mt19937 rng(20210601);
  std::uniform_real_distribution<double> d(-20.0, 20.0);
  std::vector<Point> pts;
  for (int k = 0; k < n; ++k) {
    Point p{Vector(nx), Vector(nu)};
    for (Index i = 0; i < nx; ++i) p.x(i) = d(rng);
    for (Index i = 0; i < nu; ++i) p.u(i) = d(rng);
    pts.push_back(p);
  }
  return pts;
}

bool close(double a, double b) {
  return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(a) + std::abs(b));
}

// Same owner, kind, knots 1..T (knot 0 is the given x0) and values at every point.
bool sameConstraint(const Constraint& a, const Constraint& b, Index T,
                    const std::vector<Point>& pts) {
  if (a.owner != b.owner || a.kind != b.kind) return false;
  for (Index t = 1; t <= T; ++t)
    if (a.active(t, T) != b.active(t, T) || (a.active(t, T) && !close(a.offset(t), b.offset(t))))
      return false;
  for (const auto& p : pts)
    if (!close(a.function->value(p.x, p.u), b.function->value(p.x, p.u))) return false;
  return true;
}

// The first difference between two games ("" if none).
std::string difference(const GameProblem& made, const GameProblem& configured) {
  const Index T = configured.horizon;
  if (made.horizon != T || made.dt != configured.dt) return "horizon or dt";
  if (made.dynamics.state_dim() != configured.dynamics.state_dim() ||
      made.dynamics.control_dim() != configured.dynamics.control_dim() ||
      made.dynamics.num_agents() != configured.dynamics.num_agents())
    return "dimensions";
  const Index nx = made.dynamics.state_dim(), nu = made.dynamics.control_dim();
  const auto pts = randomPoints(nx, nu, 12);
  // Dynamics: the same step from every point.
  Vector a(nx), b(nx);
  for (const auto& p : pts) {
    made.dynamics.step(p.x, p.u, made.dt, a);
    configured.dynamics.step(p.x, p.u, configured.dt, b);
    if ((a - b).cwiseAbs().maxCoeff() > 1e-12) return "dynamics";
  }
  if (made.x0 != configured.x0) return "x0";
  if (made.guess.kind != configured.guess.kind || made.guess.state != configured.guess.state)
    return "initial guess";
  // Players: names, agents, and the same running and terminal cost at every point.
  if (made.num_players() != configured.num_players()) return "number of players";
  const Vector u0 = Vector::Zero(nu);
  for (Index i = 0; i < made.num_players(); ++i) {
    const auto& pm = made.players[static_cast<size_t>(i)];
    const auto& pc = configured.players[static_cast<size_t>(i)];
    if (pm.name != pc.name || pm.agent != pc.agent) return "player " + std::to_string(i);
    for (Index t = 0; t < T; ++t)
      for (const auto& p : pts)
        if (!close(pm.cost.stage_value(t, T, p.x, p.u), pc.cost.stage_value(t, T, p.x, p.u)))
          return pm.name + "'s cost at stage " + std::to_string(t);
    for (const auto& p : pts)
      if (!close(pm.cost.terminal_value(p.x, u0), pc.cost.terminal_value(p.x, u0)))
        return pm.name + "'s terminal cost";
  }
  // Constraints: one to one, in any order.
  if (made.constraints.size() != configured.constraints.size()) return "number of constraints";
  std::vector<char> used(configured.constraints.size(), 0);
  for (size_t c = 0; c < made.constraints.size(); ++c) {
    const Constraint& m = made.constraints[c];
    bool found = false;
    for (size_t k = 0; k < configured.constraints.size() && !found; ++k) {
      if (used[k] || !sameConstraint(m, configured.constraints[k], T, pts)) continue;
      used[k] = 1;
      found = true;
      // Knot 0 holds the given initial state: a row only one game has there must hold at x0.
      if (m.active(0, T) != configured.constraints[k].active(0, T)) {
        const Constraint& at0 = m.active(0, T) ? m : configured.constraints[k];
        if (!(at0.function->value(made.x0, u0) + at0.offset(0) > 0.0))
          return "constraint " + std::to_string(c) + " at knot 0";
      }
    }
    if (!found)
      return "constraint " + std::to_string(c) + " (owner " + std::to_string(m.owner) + ")";
  }
  return "";
}

TEST(PaperExamples, ExampleAIsTheGameOfPassingYaml) {
  for (double p : {0.01, 0.25, 0.5, 0.9}) {
    SCOPED_TRACE("p = " + std::to_string(p));
    const SolveScene scene =
        loadScene(paper("passing.yaml"), {"p.lane_change=" + std::to_string(p)});
    const planner::MultiHypothesisGame configured = planner::buildGame(toScene(scene));
    EXPECT_EQ(difference(planner::paper_example_a(p), configured.problem), "");
  }
}

TEST(PaperExamples, ComparingGamesSeesAChange) {
  // The comparison is not blind: a different politeness or bound is a different game.
  const SolveScene scene = loadScene(paper("passing.yaml"), {"p.lane_change=0.25"});
  const GameProblem configured = planner::buildGame(toScene(scene)).problem;
  EXPECT_EQ(difference(planner::paper_example_a(0.25), configured), "");
  EXPECT_EQ(difference(planner::paper_example_a(0.3), configured), "ego's cost at stage 0");
  GameProblem moved = planner::paper_example_a(0.25);
  moved.constraints[3].function = planner::make_state_lower_bound(8, -2.2);
  EXPECT_EQ(difference(moved, configured), "constraint 3 (owner 2)");
  GameProblem late = planner::paper_example_a(0.25);
  late.constraints[0].first_knot = 2;  // red_stay vs green from knot 2 only
  EXPECT_EQ(difference(late, configured), "constraint 0 (owner 1)");
}

}  // namespace
}  // namespace mhgame::app
