#pragma once
// The paper's examples as games, built with the planner API alone, for tests and benchmarks
// (no YAML here). configs/paper/ holds the same scenes as `mhgame solve` configs; a test
// (tests/app/paper_examples_test.cpp) checks that the game built here is the one built from
// the config.
#include "planner/game.hpp"

namespace mhgame::planner {

/// Example A (passing slow-moving traffic, configs/paper/passing.yaml): 4 players, joint state
/// 16. Players ego, red_stay, red_lane_change, green; p = probability of red's lane change (the
/// ego's politeness weights p/(1-p) and (1-p)/p). Constraints in this order: collision (red_stay
/// vs green, red_lane_change vs ego, green vs ego; knots 0..T), red_lane_change's p_lat >= -2.1,
/// then each player's terminal lane (knot T).
GameProblem paper_example_a(double p, Index horizon = 50, double dt = 0.5,
                            Integrator integ = Integrator::ExplicitEuler);

}  // namespace mhgame::planner
