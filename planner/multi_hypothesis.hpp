#pragma once
// The multi-hypothesis scene (paper section III): the ego, the other cars, and the discrete
// hypotheses the ego keeps about each car. A hypothesis becomes a replica agent of its own with
// its own objective and constraints; the ego's objective adds each replica's running cost
// weighted by the odds p/(1-p) (the "politeness" term, paper eq. 9), and collision avoidance
// between the ego and a replica belongs to the replica.
//
// This header is the plain description (no YAML, no SUMO). buildGame() turns it into a game.
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "planner/dynamics.hpp"
#include "planner/elastic.hpp"
#include "planner/game.hpp"

namespace mhgame::planner {

/// Components of an agent's state [p_lat, p_long, v_lat, v_long] and control [a_lat, a_long].
enum class Component { kPLat, kPLong, kVLat, kVLong, kALat, kALong };
inline constexpr std::array<Component, 6> kAllComponents{Component::kPLat, Component::kPLong,
                                                         Component::kVLat, Component::kVLong,
                                                         Component::kALat, Component::kALong};
/// The component's name in configs and scene files: p_lat, p_long, v_lat, v_long, a_lat, a_long.
const char* to_string(Component c);

/// A linear bound lo <= component <= hi on an agent's state or control, at every stage
/// (lo == hi makes it an equality, e.g. a zero control for a constant-velocity prediction).
struct ComponentBound {
  Component component = Component::kPLat;
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
};

/// What one agent (the ego, a certain car, or a replica) is: its initial state, its running
/// costs and its own constraints.
struct AgentSpec {
  std::array<double, 4> state{0, 0, 0, 0};           ///< [p_lat, p_long, v_lat, v_long]
  std::optional<std::array<double, 4>> guess_state;  ///< initial guess = rollout from here
  std::array<double, 2> control_weights{1, 1};       ///< u' diag(r_lat, r_long) u
  double speed_weight = 0;                           ///< w (v_long - v*)^2
  double speed_target = 0;
  /// Optional steps of the speed target along the horizon (a speed limit ahead): from stage
  /// `from_stage` on the target is `target`, until the next step. Stages strictly increasing,
  /// in 1 .. knots - 1; speed_target holds before the first.
  struct SpeedStep {
    int from_stage = 0;
    double target = 0;
  };
  std::vector<SpeedStep> speed_steps;
  double lane_weight = 0;  ///< w (p_lat - c)^2 from lane_from_stage on
  double lane_center = 0;
  int lane_from_stage = 0;
  std::optional<double> terminal_lateral;  ///< terminal equality p_lat(T) = value
  std::vector<ComponentBound> bounds;      ///< linear bounds, this agent's own constraints
  std::vector<std::string> avoid;          ///< agents this agent keeps clear of (it owns these)
  /// Collision geometry: circles centred on the agent's longitudinal axis at these offsets
  /// (along p_long) with this radius. Empty: the scene's single-circle collision_distance.
  std::vector<double> circle_offsets;
  double circle_radius = 0;
  /// Following constraints this agent owns: stay behind `leader` by gap + headway * v_long,
  /// p_long(leader) - p_long(self) - headway * v_long(self) >= gap, at knots 1..T.
  /// When the agent starts closer than that, `relaxed` (knots + 1 entries) relaxes it knot by
  /// knot: the required gap at knot t is min(gap, relaxed[t]), e.g. the present gap growing
  /// back at some rate, so that it must recover instead of staying relaxed. Empty: no
  /// relaxation.
  struct Follow {
    std::string leader;
    double gap = 0;
    double headway = 0;
    std::vector<double> relaxed;
  };
  std::vector<Follow> follow;
  /// Optional: the agent's lane ends at p_long = s_end; by then its centre must be past `line`
  /// on the side `side` (+1: p_lat >= line, -1: p_lat <= line). Before the end the bound is
  /// loosened by slope * (s_end - s_t), where s_t is where the agent's present speed takes it by
  /// knot t (a per-knot bound, knots 1..T: a lane change that must be done by the time the
  /// agent reaches the end at that speed; braking does not loosen it).
  struct LaneEnd {
    double s_end = 0;
    double line = 0;
    double side = 1;
    double slope = 0.1;
  };
  std::optional<LaneEnd> lane_end;
};

/// Another agent of the game: a replica (one hypothesis about a car, with probability p) or a
/// car the ego is certain about (no p).
struct OtherAgentSpec {
  std::string agent;                 ///< agent name, unique in the scene
  std::string car;                   ///< the car it stands for
  std::optional<double> p;           ///< hypothesis probability, strictly inside (0, 1)
  std::optional<double> politeness;  ///< explicit weight in the ego's cost
  bool avoids_ego = true;            ///< owns a collision constraint with the ego
  AgentSpec spec;

  /// The weight of this agent's running cost in the ego's: explicit, else p/(1-p), else 0.
  double politenessWeight() const {
    if (politeness) return *politeness;
    if (p) return *p / (1.0 - *p);
    return 0.0;
  }
};

/// The scene: everything the game builder needs.
struct MultiHypothesisScene {
  int knots = 50;  ///< T: stages 0..T-1 carry controls, the state has T+1 knots
  double dt = 0.5;
  Integrator integrator = Integrator::ExplicitEuler;
  double collision_distance = 3.354102;  ///< centre distance between two single-circle agents
  /// A collision constraint already violated at the start, or one the initial velocities carry
  /// into violation at knot 1, is relaxed by that violation at knot 1, and the relaxation
  /// shrinks linearly to zero over this many seconds. Otherwise such a start makes the game
  /// infeasible from x0 (under explicit Euler knot 1 follows from x0 alone; under zero-order
  /// hold the controls add dt^2/2 times the relative acceleration). What the velocities can
  /// carry: dt |v_rel| for circles; for the hull (convex) dt times the rate at which its
  /// distance falls along v_rel, nothing for a car passing alongside. 0: off (the paper's
  /// scenes).
  double collision_recovery_s = 0.0;
  /// With no guess_state anywhere, an agent with following constraints starts (cold) from a
  /// rollout that brakes as little as keeps them, the others coasting; false: every agent
  /// coasts (zero controls).
  bool follow_guess = true;
  /// With no guess_state anywhere, an agent with a terminal lateral equality (a lane change)
  /// starts (cold) from the least-energy lateral accelerations that meet it at zero lateral
  /// speed, so that the cold-start guess satisfies every equality; false (the default, and the
  /// paper's examples): its lateral acceleration is zero in the guess, which breaks the equality
  /// by the lane change's width.
  bool lane_change_guess = false;
  /// Two agents covered by circles avoid the hull of each other's circles (a capsule: the
  /// distance of the segments between their end circles' centres, CollisionAvoidance with
  /// hull) instead of their closest pair of circles. The hull is convex in the relative
  /// position, so a linearised row never over-states it; the closest pair is not (it switches
  /// pairs as the cars move past each other). It covers the circles and the gaps between
  /// them: about 0.1 m more clearance for cars side by side in adjacent lanes.
  bool collision_hull = false;
  /// Elastic constraints (planner/elastic.hpp): > 0 softens every row a start state can
  /// violate (collisions, following gaps, lane ends, state bounds such as the road edges) with
  /// a slack per row and knot, penalised by this weight times its square. Control bounds and
  /// equalities stay hard; a soft row does not constrain the terminal knot. 0: every
  /// constraint hard (the paper's scenes).
  double elastic_weight = 0.0;
  AgentSpec ego;                       ///< agent "ego", always agent 0
  std::vector<OtherAgentSpec> others;  ///< agents 1..N-1 in this order
};

/// A collision constraint of the built game, for reporting its multipliers.
struct CollisionConstraintInfo {
  Index constraint = -1;  ///< index into GameProblem::constraints
  Index owner = -1;       ///< agent (= player) that owns it
  Index other = -1;       ///< agent it keeps clear of
};

/// The game of a scene: agent i is player i (agent 0 is the ego), names in the same order.
struct MultiHypothesisGame {
  GameProblem problem;
  std::vector<std::string> agent_names;
  std::vector<double> politeness;  ///< [agent] weight of its running cost in the ego's (ego: 1)
  std::vector<CollisionConstraintInfo> collisions;
  /// [constraint] what it is, for reports: collision, following, lane_end, terminal_lateral or
  /// bound (an agent's state or control bound; softened rows keep their kind).
  std::vector<std::string> constraint_kinds;
  /// With elastic_weight > 0: the softened rows and their slacks (joint control indices, after
  /// each agent's own two controls), in constraint order.
  std::vector<SoftRow> soft_rows;
};

/// Builds the game of paper section III-B: one player per agent; the ego's running cost plus
/// politeness-weighted copies of every other agent's running cost; each agent's own
/// constraints (bounds, terminal lateral equality) on itself; collision constraints owned by
/// the avoiding agent at knots 1..T (one per pair of agents: their closest circles). Throws
/// InvalidProblem on a bad scene (a probability outside (0, 1), a car's probabilities summing above
/// 1, an unknown or duplicate agent name).
MultiHypothesisGame buildGame(const MultiHypothesisScene& scene);

/// Index of a state or control component within one agent's block (state: 0..3, control 0..1)
/// and whether it is a control component.
std::pair<Index, bool> componentIndex(Component c);

}  // namespace mhgame::planner
