#pragma once
// The game problem (TrajectoryGamesBase style: game = dynamics + per-player costs +
// per-player constraints; the solver turns game + x0 into a strategy). Horizon T stages:
// controls u_0..u_{T-1}, states x_0..x_T ("knots" 0..T).
#include <string>
#include <vector>

#include "planner/constraints.hpp"
#include "planner/costs.hpp"
#include "planner/dynamics.hpp"

namespace mhgame::planner {

struct Player {
  std::string name;
  Index agent = -1;  // the player chooses this agent's control block
  PlayerCost cost;
};

struct InitialGuess {
  enum class Kind { None, RolloutState, Trajectory };
  Kind kind = Kind::None;
  Vector state;            // RolloutState: roll out zero controls from this state
  std::vector<Vector> xs;  // Trajectory: T+1 states
  std::vector<Vector> us;  // Trajectory: T controls
};

struct GameProblem {
  JointDynamics dynamics;
  std::vector<Player> players;
  std::vector<Constraint> constraints;
  Index horizon = 0;  // T: number of stages
  double dt = 0.1;
  Vector x0;
  InitialGuess guess;

  Index num_players() const { return static_cast<Index>(players.size()); }
  Index control_offset(Index player) const;
  Index control_dim(Index player) const;
  // Throws InvalidProblem with a clear message on any malformed input.
  void validate() const;
};

}  // namespace mhgame::planner
