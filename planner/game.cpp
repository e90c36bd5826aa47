// Game problem validation: dimensions, finiteness, ownership, knot ranges.
#include "planner/game.hpp"

#include <cmath>
#include <string>

namespace mhgame::planner {

Index GameProblem::control_offset(Index player) const {
  return dynamics.control_offset(players.at(static_cast<size_t>(player)).agent);
}
Index GameProblem::control_dim(Index player) const {
  return dynamics.agent_control_dim(players.at(static_cast<size_t>(player)).agent);
}

namespace {
[[noreturn]] void fail(const std::string& msg) {
  throw InvalidProblem("GameProblem: " + msg);
}
}  // namespace

void GameProblem::validate() const {
  // Messages are only built on failure, so validating a correct problem does not allocate.
  const Index nx = dynamics.state_dim(), nu = dynamics.control_dim();
  if (dynamics.num_agents() == 0) fail("no agents in the dynamics");
  if (horizon < 1) fail("horizon must be at least 1 stage (got " + std::to_string(horizon) + ")");
  if (!std::isfinite(dt) || dt <= 0) fail("dt must be finite and positive");
  if (x0.size() != nx)
    fail("initial state has size " + std::to_string(x0.size()) + ", joint state has size " +
         std::to_string(nx));
  if (!x0.allFinite()) fail("initial state contains NaN or infinite entries");
  if (players.empty()) fail("no players");
  auto who = [&](size_t i) { return "player " + std::to_string(i) + " (" + players[i].name + ")"; };
  for (size_t i = 0; i < players.size(); ++i) {
    const Player& p = players[i];
    if (p.agent < 0 || p.agent >= dynamics.num_agents())
      fail(who(i) + ": agent index out of range");
    for (size_t j = 0; j < i; ++j)
      if (players[j].agent == p.agent)
        fail(who(i) + " controls the same agent as " + who(j) + " (must be exactly one)");
    for (const auto& r : p.cost.running) {
      if (!r.term) fail(who(i) + ": null running cost term");
      if (!std::isfinite(r.weight)) fail(who(i) + ": non-finite cost weight");
      if (r.first_stage < 0 || (r.last_stage >= 0 && r.last_stage < r.first_stage))
        fail(who(i) + ": invalid stage range of a running cost term");
      r.term->validate(nx, nu);
    }
    for (const auto& r : p.cost.terminal) {
      if (!r.term) fail(who(i) + ": null terminal cost term");
      if (!std::isfinite(r.weight)) fail(who(i) + ": non-finite terminal cost weight");
      if (r.term->uses_control()) fail(who(i) + ": terminal cost term depends on the control");
      r.term->validate(nx, nu);
    }
  }
  if (static_cast<Index>(players.size()) != dynamics.num_agents())
    fail("every agent must be controlled by exactly one player (" + std::to_string(players.size()) +
         " players, " + std::to_string(dynamics.num_agents()) + " agents)");
  for (size_t c = 0; c < constraints.size(); ++c) {
    const Constraint& con = constraints[c];
    auto what = [c]() { return "constraint " + std::to_string(c); };
    if (!con.function) fail(what() + ": null function");
    if (con.owner < 0 || con.owner >= num_players())
      fail(what() + ": not assigned to a player (owner " + std::to_string(con.owner) + ")");
    con.function->validate(nx, nu);
    const Index last = con.last(horizon);
    if (con.first_knot < 0 || last > horizon || last < con.first_knot)
      fail(what() + ": invalid knot range [" + std::to_string(con.first_knot) + ", " +
           std::to_string(last) + "] for horizon " + std::to_string(horizon));
    if (!con.knot_offset.empty()) {
      if (static_cast<Index>(con.knot_offset.size()) != horizon + 1)
        fail(what() + ": knot_offset has " + std::to_string(con.knot_offset.size()) +
             " entries, the horizon needs " + std::to_string(horizon + 1));
      for (double o : con.knot_offset)
        if (!std::isfinite(o)) fail(what() + ": knot_offset has a non-finite entry");
    }
    const Index off = control_offset(con.owner), dim = control_dim(con.owner);
    Index first = 0, lastc = 0;
    if (con.function->control_range(&first, &lastc)) {
      if (first < off || lastc >= off + dim)
        fail(what() + ": depends on a control not owned by its player");
      if (last == horizon)
        fail(what() + ": depends on the control but is active at the terminal knot");
    }
  }
  if (guess.kind == InitialGuess::Kind::RolloutState) {
    if (guess.state.size() != nx || !guess.state.allFinite())
      fail("initial-guess state has the wrong size or non-finite entries");
  } else if (guess.kind == InitialGuess::Kind::Trajectory) {
    if (static_cast<Index>(guess.xs.size()) != horizon + 1 ||
        static_cast<Index>(guess.us.size()) != horizon)
      fail("initial-guess trajectory must have T+1 states and T controls");
    for (const auto& v : guess.xs)
      if (v.size() != nx || !v.allFinite()) fail("initial-guess state of wrong size or non-finite");
    for (const auto& v : guess.us)
      if (v.size() != nu || !v.allFinite())
        fail("initial-guess control of wrong size or non-finite");
  }
}

}  // namespace mhgame::planner
