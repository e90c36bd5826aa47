#include "sim/scene_io.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace mhgame::sim {

namespace {

using nlohmann::json;
using planner::AgentSpec;
using planner::Component;
using planner::ComponentBound;
using planner::Integrator;
using planner::MultiHypothesisScene;
using planner::OtherAgentSpec;

constexpr double kInf = std::numeric_limits<double>::infinity();

json bound(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

// Reads j[key] as T, naming the path on failure.
template <class T>
T get(const json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key))
    throw std::runtime_error("scene JSON: missing field " + path + "." + key);
  try {
    return j.at(key).get<T>();
  } catch (const json::exception& e) {
    throw std::runtime_error("scene JSON: field " + path + "." + key + ": " + e.what());
  }
}

json agentToJson(const AgentSpec& a) {
  json j;
  j["state"] = a.state;
  if (a.guess_state) j["guess_state"] = *a.guess_state;
  j["control_weights"] = a.control_weights;
  j["speed_weight"] = a.speed_weight;
  j["speed_target"] = a.speed_target;
  if (!a.speed_steps.empty()) {
    j["speed_steps"] = json::array();
    for (const auto& st : a.speed_steps)
      j["speed_steps"].push_back({{"from_stage", st.from_stage}, {"target", st.target}});
  }
  j["lane_weight"] = a.lane_weight;
  j["lane_center"] = a.lane_center;
  j["lane_from_stage"] = a.lane_from_stage;
  if (a.terminal_lateral) j["terminal_lateral"] = *a.terminal_lateral;
  j["bounds"] = json::array();
  for (const auto& b : a.bounds)
    j["bounds"].push_back(
        {{"component", planner::to_string(b.component)}, {"lo", bound(b.lo)}, {"hi", bound(b.hi)}});
  j["avoid"] = a.avoid;
  j["circle_offsets"] = a.circle_offsets;
  j["circle_radius"] = a.circle_radius;
  j["follow"] = json::array();
  for (const auto& f : a.follow)
    j["follow"].push_back(
        {{"leader", f.leader}, {"gap", f.gap}, {"headway", f.headway}, {"relaxed", f.relaxed}});
  if (a.lane_end)
    j["lane_end"] = {{"s_end", a.lane_end->s_end},
                     {"line", a.lane_end->line},
                     {"side", a.lane_end->side},
                     {"slope", a.lane_end->slope}};
  return j;
}

AgentSpec agentFromJson(const json& j, const std::string& path) {
  AgentSpec a;
  a.state = get<std::array<double, 4>>(j, "state", path);
  if (j.contains("guess_state")) a.guess_state = get<std::array<double, 4>>(j, "guess_state", path);
  a.control_weights = get<std::array<double, 2>>(j, "control_weights", path);
  a.speed_weight = get<double>(j, "speed_weight", path);
  a.speed_target = get<double>(j, "speed_target", path);
  if (j.contains("speed_steps")) {  // optional: scenes recorded before it have none
    const json& steps = j.at("speed_steps");
    for (size_t k = 0; k < steps.size(); ++k) {
      const std::string sp = path + ".speed_steps[" + std::to_string(k) + "]";
      a.speed_steps.push_back(
          {get<int>(steps[k], "from_stage", sp), get<double>(steps[k], "target", sp)});
    }
  }
  a.lane_weight = get<double>(j, "lane_weight", path);
  a.lane_center = get<double>(j, "lane_center", path);
  a.lane_from_stage = get<int>(j, "lane_from_stage", path);
  if (j.contains("terminal_lateral")) a.terminal_lateral = get<double>(j, "terminal_lateral", path);
  const json& bounds = j.at("bounds");
  for (size_t k = 0; k < bounds.size(); ++k) {
    const std::string bp = path + ".bounds[" + std::to_string(k) + "]";
    const json& b = bounds[k];
    ComponentBound cb;
    const auto name = get<std::string>(b, "component", bp);
    bool found = false;
    for (Component c : planner::kAllComponents)
      if (name == planner::to_string(c)) {
        cb.component = c;
        found = true;
      }
    if (!found)
      throw std::runtime_error("scene JSON: " + bp + ".component: unknown '" + name + "'");
    cb.lo = b.at("lo").is_null() ? -kInf : get<double>(b, "lo", bp);
    cb.hi = b.at("hi").is_null() ? kInf : get<double>(b, "hi", bp);
    a.bounds.push_back(cb);
  }
  a.avoid = get<std::vector<std::string>>(j, "avoid", path);
  a.circle_offsets = get<std::vector<double>>(j, "circle_offsets", path);
  a.circle_radius = get<double>(j, "circle_radius", path);
  const json& follow = j.at("follow");
  for (size_t k = 0; k < follow.size(); ++k) {
    const std::string fp = path + ".follow[" + std::to_string(k) + "]";
    AgentSpec::Follow f;
    f.leader = get<std::string>(follow[k], "leader", fp);
    f.gap = get<double>(follow[k], "gap", fp);
    f.headway = get<double>(follow[k], "headway", fp);
    f.relaxed = get<std::vector<double>>(follow[k], "relaxed", fp);
    a.follow.push_back(f);
  }
  if (j.contains("lane_end")) {
    const std::string lp = path + ".lane_end";
    AgentSpec::LaneEnd e;
    e.s_end = get<double>(j.at("lane_end"), "s_end", lp);
    e.line = get<double>(j.at("lane_end"), "line", lp);
    e.side = get<double>(j.at("lane_end"), "side", lp);
    e.slope = get<double>(j.at("lane_end"), "slope", lp);
    a.lane_end = e;
  }
  return a;
}

}  // namespace

json sceneToJson(const MultiHypothesisScene& s) {
  json j;
  j["knots"] = s.knots;
  j["dt"] = s.dt;
  j["integrator"] = s.integrator == Integrator::ExplicitEuler ? "explicit_euler" : "zoh";
  j["collision_distance"] = s.collision_distance;
  j["collision_recovery_s"] = s.collision_recovery_s;
  j["follow_guess"] = s.follow_guess;
  j["lane_change_guess"] = s.lane_change_guess;
  j["collision_hull"] = s.collision_hull;
  if (s.elastic_weight > 0) {  // absent: hard rows (and scenes recorded before it existed)
    j["elastic_weight"] = s.elastic_weight;
  }
  j["ego"] = agentToJson(s.ego);
  j["others"] = json::array();
  for (const auto& o : s.others) {
    json oj;
    oj["agent"] = o.agent;
    oj["car"] = o.car;
    if (o.p) oj["p"] = *o.p;
    if (o.politeness) oj["politeness"] = *o.politeness;
    oj["avoids_ego"] = o.avoids_ego;
    oj["spec"] = agentToJson(o.spec);
    j["others"].push_back(oj);
  }
  return j;
}

MultiHypothesisScene sceneFromJson(const json& j) {
  MultiHypothesisScene s;
  s.knots = get<int>(j, "knots", "scene");
  if (s.knots < 1 || s.knots > 100000)
    throw std::runtime_error("scene JSON: scene.knots: expected an integer in [1, 100000], got " +
                             std::to_string(s.knots));
  s.dt = get<double>(j, "dt", "scene");
  if (!(s.dt > 0.0 && std::isfinite(s.dt)))
    throw std::runtime_error("scene JSON: scene.dt: expected a finite time step > 0, got " +
                             std::to_string(s.dt));
  const auto integ = get<std::string>(j, "integrator", "scene");
  if (integ == "explicit_euler")
    s.integrator = Integrator::ExplicitEuler;
  else if (integ == "zoh")
    s.integrator = Integrator::ZeroOrderHold;
  else
    throw std::runtime_error("scene JSON: scene.integrator: expected explicit_euler or zoh, got '" +
                             integ + "'");
  s.collision_distance = get<double>(j, "collision_distance", "scene");
  s.collision_recovery_s = get<double>(j, "collision_recovery_s", "scene");
  if (j.contains("follow_guess"))  // scenes recorded before it existed: the default
    s.follow_guess = get<bool>(j, "follow_guess", "scene");
  if (j.contains("lane_change_guess"))  // likewise
    s.lane_change_guess = get<bool>(j, "lane_change_guess", "scene");
  if (j.contains("collision_hull"))  // likewise
    s.collision_hull = get<bool>(j, "collision_hull", "scene");
  if (j.contains("elastic_weight")) {
    s.elastic_weight = get<double>(j, "elastic_weight", "scene");
    if (!(s.elastic_weight >= 0.0 && std::isfinite(s.elastic_weight)))
      throw std::runtime_error(
          "scene JSON: scene.elastic_weight: expected a finite weight >= 0 (0: hard rows), got " +
          std::to_string(s.elastic_weight));
  }
  s.ego = agentFromJson(j.at("ego"), "scene.ego");
  const json& others = j.at("others");
  for (size_t k = 0; k < others.size(); ++k) {
    const std::string op = "scene.others[" + std::to_string(k) + "]";
    OtherAgentSpec o;
    o.agent = get<std::string>(others[k], "agent", op);
    o.car = get<std::string>(others[k], "car", op);
    if (others[k].contains("p")) {
      const double p = get<double>(others[k], "p", op);
      o.p = p;
      if (!(p > 0.0 && p < 1.0))
        throw std::runtime_error("scene JSON: " + op + ".p: expected a probability strictly " +
                                 "inside (0, 1), got " + std::to_string(p));
    }
    if (others[k].contains("politeness")) o.politeness = get<double>(others[k], "politeness", op);
    o.avoids_ego = get<bool>(others[k], "avoids_ego", op);
    o.spec = agentFromJson(others[k].at("spec"), op + ".spec");
    s.others.push_back(o);
  }
  return s;
}

}  // namespace mhgame::sim
