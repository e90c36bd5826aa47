// YAML binding and validation of multi-hypothesis scenes.
#include "app/scene_config.hpp"

#include <cmath>
#include <set>
#include <stdexcept>
#include <type_traits>

namespace mhgame::app {

using config::Above;
using config::Need;
using config::NoCheck;
using config::OneOf;
using config::Range;

namespace {

const OneOf<planner::Component>& componentNames() {
  static const OneOf<planner::Component> names = [] {
    OneOf<planner::Component> n;
    for (planner::Component c : planner::kAllComponents) n.names.push_back({to_string(c), c});
    return n;
  }();
  return names;
}

const Range<double> kFinite{-1e12, 1e12};
const Range<double> kWeight{0.0, 1e12};

}  // namespace

template <class V>
void describe(V& v, SpeedConfig& c) {
  v("target", c.target, kFinite);
  v("weight", c.weight, kWeight);
}
template <class V>
void describe(V& v, LaneConfig& c) {
  v("center", c.center, kFinite);
  v("weight", c.weight, kWeight);
  v("from_stage", c.from_stage, Range<int>{0, 100000});
}
template <class V>
void describe(V& v, BoundConfig& c) {
  v("component", c.component, componentNames(), Need::kRequired);
  v("min", c.min, kFinite);
  v("max", c.max, kFinite);
  if constexpr (std::is_same_v<V, config::Reader>) {
    if (!c.min && !c.max) v.failHere("min", "a bound needs min, max or both");
    if (c.min && c.max && *c.min > *c.max) v.failHere("min", "min must not exceed max");
  }
}

template <class V>
void describeAgentFields(V& v, AgentConfig& c) {
  v("state", c.state, 4);
  if constexpr (std::is_same_v<V, config::Writer>) {
    if (!c.guess_state.empty()) v("guess_state", c.guess_state, 4);
  } else {
    v("guess_state", c.guess_state, 4);
  }
  v("control_weights", c.control_weights, 2);
  v.section("speed", c.speed);
  v.section("lane", c.lane);
  v("terminal_lateral", c.terminal_lateral, kFinite);
  v.list("bounds", c.bounds);
  v("avoid", c.avoid);
  if constexpr (std::is_same_v<V, config::Reader>) {
    for (double w : c.control_weights)
      if (!(w > 0)) v.failHere("control_weights", "control weights must be > 0");
  }
}

template <class V>
void describe(V& v, AgentConfig& c) {
  describeAgentFields(v, c);
}

template <class V>
void describe(V& v, CarConfig& c) {
  v("name", c.name, NoCheck{}, Need::kRequired);
  v("politeness", c.politeness, kWeight);
  v("avoids_ego", c.avoids_ego);
  describeAgentFields(v, c.agent);
}

template <class V>
void describe(V& v, HypothesisConfig& c) {
  v("car", c.car, NoCheck{}, Need::kRequired);
  v("name", c.name, NoCheck{}, Need::kRequired);
  v("agent", c.agent);
  v("p", c.p, NoCheck{}, Need::kRequired);
  v("politeness", c.politeness, kWeight);
  v("avoids_ego", c.avoids_ego);
  describeAgentFields(v, c.model);
}

template <class V>
void describe(V& v, HorizonConfig& c) {
  v("knots", c.knots, Range<int>{1, 10000});
  v("dt", c.dt, Above<double>{0.0, 1e3});
}
template <class V>
void describe(V& v, LanesConfig& c) {
  v("centers", c.centers);
  v("width", c.width, Above<double>{0.0, 1e3});
}

namespace {

// A hypothesis' probability expression without its spaces and its "1-" prefix (NAME, or a
// number); `complement` says whether it had the prefix.
std::string probabilityTerm(const std::string& expr, bool& complement) {
  std::string e;
  for (char ch : expr)
    if (ch != ' ') e += ch;
  complement = e.rfind("1-", 0) == 0;
  return complement ? e.substr(2) : e;
}

}  // namespace

double resolveProbability(const std::string& expr, const std::map<std::string, double>& p) {
  bool complement = false;
  const std::string e = probabilityTerm(expr, complement);
  double value = 0;
  if (auto it = p.find(e); it != p.end()) {
    value = it->second;
  } else {
    size_t used = 0;
    try {
      value = std::stod(e, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != e.size()) {
      std::string names;
      for (const auto& kv : p) names += (names.empty() ? "" : ", ") + kv.first;
      throw std::invalid_argument("'" + expr + "' is neither a number nor a name in p: (names: " +
                                  (names.empty() ? "none" : names) + "), nor 1-NAME");
    }
  }
  return complement ? 1.0 - value : value;
}

namespace {

// Every name under p: is one a hypothesis uses (NAME or 1-NAME): a misspelt name in a --set
// (p.lane_chnge=0.99) would otherwise add an unused entry and change nothing.
template <class Scene>
void checkProbabilityNamesUsed(const config::Reader& r, const Scene& c) {
  std::set<std::string> used;
  for (const auto& h : c.hypotheses) {
    bool complement = false;
    const std::string e = probabilityTerm(h.p, complement);
    if (c.p.count(e)) used.insert(e);
  }
  std::string names;
  for (const auto& n : used) names += (names.empty() ? "" : ", ") + n;
  for (const auto& [name, value] : c.p) {
    if (!used.count(name))
      r.failAt("p." + name,
               "no hypothesis uses the probability '" + name +
                   "' (the names the hypotheses use: " + (names.empty() ? "none" : names) + ")");
  }
}

// Checks across fields, reported at the key they concern.
void validate(const config::Reader& r, const SolveScene& c) {
  for (const auto& [name, value] : c.p) {
    if (!(value > 0.0 && value < 1.0))
      r.failAt("p." + name, "a probability strictly inside (0, 1) is required, got " +
                                std::to_string(value) + " (use 0.01 or 0.99 for near-certainty)");
  }
  std::set<std::string> names{"ego"};
  std::map<std::string, double> sum_by_car;
  std::map<std::string, size_t> last_by_car;
  for (size_t i = 0; i < c.cars.size(); ++i) {
    if (!names.insert(c.cars[i].name).second)
      r.failAt("cars[" + std::to_string(i) + "].name",
               "duplicate agent name '" + c.cars[i].name + "'");
  }
  std::set<std::string> cars_with_hypotheses;
  for (size_t i = 0; i < c.hypotheses.size(); ++i) {
    const auto& h = c.hypotheses[i];
    const std::string at = "hypotheses[" + std::to_string(i) + "]";
    cars_with_hypotheses.insert(h.car);
    const std::string agent = h.agent.empty() ? h.car + "_" + h.name : h.agent;
    if (!names.insert(agent).second && agent != h.car)
      r.failAt(at + ".name", "duplicate agent name '" + agent + "'");
    double p = 0;
    try {
      p = resolveProbability(h.p, c.p);
    } catch (const std::invalid_argument& e) {
      r.failAt(at + ".p", e.what());
    }
    if (!(p > 0.0 && p < 1.0))
      r.failAt(at + ".p", "the probability must be strictly inside (0, 1), '" + h.p + "' gives " +
                              std::to_string(p));
    sum_by_car[h.car] += p;
    last_by_car[h.car] = i;
  }
  for (const auto& [car, sum] : sum_by_car) {
    if (sum > 1.0 + 1e-12)
      r.failAt(
          "hypotheses[" + std::to_string(last_by_car[car]) + "].p",
          "the probabilities of car '" + car + "' sum to " + std::to_string(sum) + ", more than 1");
  }
  // Agent names for avoid lists: replicas replace their car.
  std::set<std::string> agents{"ego"};
  for (const auto& car : c.cars)
    if (!cars_with_hypotheses.count(car.name)) agents.insert(car.name);
  for (const auto& h : c.hypotheses)
    agents.insert(h.agent.empty() ? h.car + "_" + h.name : h.agent);
  std::string all;
  for (const auto& a : agents) all += (all.empty() ? "" : ", ") + a;
  auto check_avoid = [&](const std::vector<std::string>& avoid, const std::string& at,
                         const std::string& self) {
    for (size_t k = 0; k < avoid.size(); ++k) {
      const std::string key = at + ".avoid[" + std::to_string(k) + "]";
      if (!agents.count(avoid[k]))
        r.failAt(key, "unknown agent '" + avoid[k] + "' (agents: " + all + ")");
      if (avoid[k] == self) r.failAt(key, "an agent cannot avoid itself");
    }
  };
  check_avoid(c.ego.avoid, "ego", "ego");
  for (size_t i = 0; i < c.cars.size(); ++i)
    check_avoid(c.cars[i].agent.avoid, "cars[" + std::to_string(i) + "]", c.cars[i].name);
  for (size_t i = 0; i < c.hypotheses.size(); ++i) {
    const auto& h = c.hypotheses[i];
    check_avoid(h.model.avoid, "hypotheses[" + std::to_string(i) + "]",
                h.agent.empty() ? h.car + "_" + h.name : h.agent);
  }
  auto check_stage = [&](const AgentConfig& a, const std::string& at) {
    if (a.lane.from_stage > c.horizon.knots)
      r.failAt(at + ".lane.from_stage",
               "must be at most horizon.knots (" + std::to_string(c.horizon.knots) + ")");
  };
  check_stage(c.ego, "ego");
  for (size_t i = 0; i < c.cars.size(); ++i)
    check_stage(c.cars[i].agent, "cars[" + std::to_string(i) + "]");
  for (size_t i = 0; i < c.hypotheses.size(); ++i)
    check_stage(c.hypotheses[i].model, "hypotheses[" + std::to_string(i) + "]");
  checkProbabilityNamesUsed(r, c);
}

// A named probability: strictly inside (0, 1) (a NaN or infinity is not one either).
struct Probability {
  std::optional<std::string> operator()(double v) const {
    if (v > 0.0 && v < 1.0) return std::nullopt;
    return describe();
  }
  std::string describe() const {
    return "a probability strictly inside (0, 1) (use 0.01 or 0.99 for near-certainty)";
  }
};

}  // namespace

template <class V>
void describe(V& v, SolveScene& c) {
  v("name", c.name);
  v("description", c.description);
  v("p", c.p, Probability{});
  v.section("horizon", c.horizon);
  v("integrator", c.integrator,
    OneOf<planner::Integrator>{{{"explicit_euler", planner::Integrator::ExplicitEuler},
                                {"zero_order_hold", planner::Integrator::ZeroOrderHold}}});
  v("collision_distance", c.collision_distance, Above<double>{0.0, 1e6});
  v.section("lanes", c.lanes);
  v.section("solver", c.solver);
  v.section("ego", c.ego, Need::kRequired);
  v.list("cars", c.cars);
  const std::vector<CarConfig>& cars = c.cars;
  v.listWith("hypotheses", c.hypotheses, [&cars](auto& sub, HypothesisConfig& h) {
    // A hypothesis starts as a copy of its car's model, then overrides what it lists.
    sub("car", h.car, NoCheck{}, Need::kRequired);
    for (const auto& car : cars) {
      if (car.name == h.car) {
        h.model = car.agent;
        return;
      }
    }
    std::string names;
    for (const auto& car : cars) names += (names.empty() ? "" : ", ") + car.name;
    sub.failHere("car", "unknown car '" + h.car + "' (cars: " + (names.empty() ? "none" : names) +
                            "); every hypothesis must name one of the scene's cars");
  });
  if constexpr (std::is_same_v<V, config::Reader>) validate(v, c);
}

SolveScene parseScene(const std::string& text, const std::string& origin,
                      const std::vector<std::string>& overrides) {
  config::Document doc = config::Document::fromString(text, origin);
  for (const auto& o : overrides) doc.applyOverride(o);
  SolveScene c;
  config::read(doc, c);
  return c;
}

SolveScene loadScene(const std::string& path, const std::vector<std::string>& overrides) {
  return config::load<SolveScene>(path, overrides);
}

std::string sceneToYaml(const SolveScene& c) {
  return config::toYaml(c);
}

namespace {

planner::AgentSpec toSpec(const AgentConfig& a) {
  planner::AgentSpec s;
  for (int i = 0; i < 4; ++i) s.state[i] = a.state[i];
  if (!a.guess_state.empty()) {
    std::array<double, 4> g{};
    for (int i = 0; i < 4; ++i) g[i] = a.guess_state[i];
    s.guess_state = g;
  }
  s.control_weights = {a.control_weights[0], a.control_weights[1]};
  s.speed_weight = a.speed.weight;
  s.speed_target = a.speed.target;
  s.lane_weight = a.lane.weight;
  s.lane_center = a.lane.center;
  s.lane_from_stage = a.lane.from_stage;
  s.terminal_lateral = a.terminal_lateral;
  for (const auto& b : a.bounds) {
    planner::ComponentBound cb;
    cb.component = b.component;
    if (b.min) cb.lo = *b.min;
    if (b.max) cb.hi = *b.max;
    s.bounds.push_back(cb);
  }
  s.avoid = a.avoid;
  return s;
}

}  // namespace

planner::MultiHypothesisScene toScene(const SolveScene& c) {
  planner::MultiHypothesisScene s;
  s.knots = c.horizon.knots;
  s.dt = c.horizon.dt;
  s.integrator = c.integrator;
  s.collision_distance = c.collision_distance;
  s.ego = toSpec(c.ego);
  // Agents in file order of the cars; a car with hypotheses is replaced by its replicas.
  for (const auto& car : c.cars) {
    bool has_hypotheses = false;
    for (const auto& h : c.hypotheses) {
      if (h.car != car.name) continue;
      has_hypotheses = true;
      planner::OtherAgentSpec o;
      o.agent = h.agent.empty() ? h.car + "_" + h.name : h.agent;
      o.car = h.car;
      o.p = resolveProbability(h.p, c.p);
      o.politeness = h.politeness;
      o.avoids_ego = h.avoids_ego;
      o.spec = toSpec(h.model);
      s.others.push_back(o);
    }
    if (has_hypotheses) continue;
    planner::OtherAgentSpec o;
    o.agent = car.name;
    o.car = car.name;
    o.politeness = car.politeness;
    o.avoids_ego = car.avoids_ego;
    o.spec = toSpec(car.agent);
    s.others.push_back(o);
  }
  return s;
}

std::vector<std::string> agentNames(const SolveScene& c) {
  const auto s = toScene(c);
  std::vector<std::string> names{"ego"};
  for (const auto& o : s.others) names.push_back(o.agent);
  return names;
}

}  // namespace mhgame::app
