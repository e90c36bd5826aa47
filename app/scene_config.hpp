#pragma once
// The YAML form of a multi-hypothesis scene (`mhgame solve CONFIG`), its validation and its
// conversion to planner::MultiHypothesisScene.
//
//   p: {lane_change: 0.5}              # probabilities, overridable with --set p.NAME=VALUE
//   horizon: {knots: 50, dt: 0.5}
//   integrator: explicit_euler         # or zero_order_hold
//   ego: {state: [...], control_weights: [...], speed: {target, weight}, lane: {...},
//         terminal_lateral: -2, bounds: [...], avoid: [...]}
//   cars:                              # every other car, with its nominal model
//     - {name: red, state: [...], ...}
//   hypotheses:                        # replicas; each inherits its car's fields, overrides some
//     - {car: red, name: lane_change, p: lane_change, terminal_lateral: -2}
//     - {car: red, name: stay, p: 1-lane_change, avoids_ego: false, avoid: [green]}
//
// A car without hypotheses is one agent the ego is certain about (politeness weight
// `politeness`, default 0). A hypothesis' `p` is a name from the `p:` map, `1-NAME`, or a number.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/config.hpp"
#include "planner/multi_hypothesis.hpp"
#include "sim/solver_section.hpp"

namespace mhgame::app {

struct SpeedConfig {
  double target = 0;
  double weight = 0;
};
struct LaneConfig {
  double center = 0;
  double weight = 0;
  int from_stage = 0;
};
struct BoundConfig {
  planner::Component component = planner::Component::kPLat;
  std::optional<double> min, max;
};

/// The fields every agent has (ego, car, hypothesis).
struct AgentConfig {
  std::vector<double> state{0, 0, 0, 0};
  std::vector<double> guess_state;  ///< empty: the rollout starts from `state`
  std::vector<double> control_weights{1, 1};
  SpeedConfig speed;
  LaneConfig lane;
  std::optional<double> terminal_lateral;
  std::vector<BoundConfig> bounds;
  std::vector<std::string> avoid;
};

struct CarConfig {
  std::string name;
  double politeness = 0;
  bool avoids_ego = true;
  AgentConfig agent;
};

struct HypothesisConfig {
  std::string car;
  std::string name;
  std::string agent;  ///< default car_name
  std::string p;      ///< NAME, 1-NAME, or a number
  std::optional<double> politeness;
  bool avoids_ego = true;
  AgentConfig model;
};

struct HorizonConfig {
  int knots = 50;
  double dt = 0.5;
};
struct LanesConfig {
  std::vector<double> centers{-2, 2};
  double width = 4;
};

struct SolveScene {
  std::string name = "scene";
  std::string description;
  std::map<std::string, double> p;
  HorizonConfig horizon;
  planner::Integrator integrator = planner::Integrator::ExplicitEuler;
  double collision_distance = 3.354102;
  LanesConfig lanes;
  planner::SolverOptions solver;  ///< the `solver:` section (sim/solver_section.hpp)
  AgentConfig ego;
  std::vector<CarConfig> cars;
  std::vector<HypothesisConfig> hypotheses;
};

/// Loads and validates a scene file with `--set` overrides. Throws config::ConfigError.
SolveScene loadScene(const std::string& path, const std::vector<std::string>& overrides);
/// The same from YAML text (`origin` names it in messages).
SolveScene parseScene(const std::string& text, const std::string& origin,
                      const std::vector<std::string>& overrides = {});
/// The effective config as YAML.
std::string sceneToYaml(const SolveScene& c);

/// The probability a hypothesis' `p` expression resolves to (throws std::invalid_argument).
double resolveProbability(const std::string& expr, const std::map<std::string, double>& p);

/// The planner's scene: "ego", then each car in file order (a car with hypotheses as its replicas).
planner::MultiHypothesisScene toScene(const SolveScene& c);
/// Every agent name of the scene, in the order toScene() lays them out (ego first).
std::vector<std::string> agentNames(const SolveScene& c);

}  // namespace mhgame::app
