// view.jsonl, the episode page's record (sim/episode_view.hpp).
#include "sim/episode_view.hpp"

#include <cmath>
#include <optional>

#include "planner/multi_hypothesis.hpp"
#include "sim/episode_recorder.hpp"
#include "sim/sim_error.hpp"

namespace mhgame::sim {

namespace {

constexpr double kCarRadius = 250.0;  // m around the ego: the cars a step records

double cm(double v) {
  return std::isfinite(v) ? std::round(v * 100.0) / 100.0 : 0.0;
}
double mrad(double v) {
  return std::isfinite(v) ? std::round(v * 1000.0) / 1000.0 : 0.0;
}
// Speeds to 10 um/s: the page differentiates them twice (jerk).
double fine(double v) {
  return std::isfinite(v) ? std::round(v * 1e5) / 1e5 : 0.0;
}

void push(nlohmann::json& xy, Vec2 p) {
  xy.push_back(cm(p.x));
  xy.push_back(cm(p.y));
}

// Agent a's position (world) at knot k of a result's joint states (agent blocks of four:
// p_lat, p_long, v_lat, v_long).
std::optional<Vec2> agentAt(const planner::SolveResult& res, planner::Index a, std::size_t k,
                            double s_origin, const RoadFrame& frame) {
  const planner::Index b = 4 * a;
  if (k >= res.xs.size() || res.xs[k].size() < b + 2) return std::nullopt;
  return frame.reference().toWorld(res.xs[k](b + 1) + s_origin, res.xs[k](b));
}

nlohmann::json agentPath(const planner::SolveResult& res, planner::Index a, double s_origin,
                         const RoadFrame& frame) {
  nlohmann::json xy = nlohmann::json::array();
  for (std::size_t k = 0; k < res.xs.size(); ++k)
    if (auto p = agentAt(res, a, k, s_origin, frame)) push(xy, *p);
  return xy;
}

nlohmann::json pointOrNull(const std::optional<Vec2>& p) {
  if (!p) return nullptr;
  return nlohmann::json::array({cm(p->x), cm(p->y)});
}

}  // namespace

nlohmann::json replanView(double t, const RecedingHorizonSolver::Attempt& attempt,
                          const std::string& message, const EgoPlan& plan, const PlannerScene& ps,
                          const RoadFrame& frame, double elastic_weight, double latency_ms) {
  const planner::SolveResult& res = attempt.result;
  nlohmann::json r = {{"t", t},
                      {"status", planner::to_string(res.status)},
                      {"source", toString(plan.source)},
                      {"message", message},
                      {"latency_ms", std::round(latency_ms * 1000.0) / 1000.0},
                      {"players", ps.agents.size() + 1}};
  nlohmann::json xy = nlohmann::json::array();
  for (double tk = t; !plan.empty() && tk <= plan.endTime() + 1e-9; tk += plan.dt) {
    const auto x = plan.at(tk);  // [d, s, v_d, v_s]
    push(xy, frame.reference().toWorld(x[1], x[0]));
  }
  r["plan"] = std::move(xy);

  // The game of the result, for the owners and kinds of its constraints; a scene the builder
  // rejects (the solve threw) has neither.
  std::optional<planner::MultiHypothesisGame> game;
  if (!attempt.threw) {
    planner::MultiHypothesisScene scene = ps.scene;
    if (attempt.elastic) scene.elastic_weight = elastic_weight;
    try {
      game = planner::buildGame(scene);
    } catch (const std::exception&) {
      game.reset();
    }
  }
  auto name = [&](planner::Index a) -> nlohmann::json {
    if (a == 0) return "ego";
    if (a < 1 || static_cast<std::size_t>(a) > ps.agents.size()) return nullptr;
    const HypothesisInfo& h = ps.agents[static_cast<std::size_t>(a - 1)];
    return h.car + ":" + toString(h.kind);
  };

  nlohmann::json agents = nlohmann::json::array();
  for (std::size_t i = 0; i < ps.agents.size(); ++i) {
    const HypothesisInfo& h = ps.agents[i];
    const auto a = static_cast<planner::Index>(i + 1);
    std::string owner = "none";
    if (game)
      for (const auto& c : game->collisions) {
        if (c.owner == a && c.other == 0) owner = "replica";
        if (c.owner == 0 && c.other == a) owner = "ego";
      }
    agents.push_back({{"car", h.car},
                      {"kind", toString(h.kind)},
                      {"p", h.p},
                      {"weight", h.weight},
                      {"owner", owner},
                      {"xy", agentPath(res, a, ps.s_origin, frame)}});
  }
  r["agents"] = std::move(agents);

  nlohmann::json binding = nlohmann::json::array();
  if (game && res.working_set.size() == game->problem.constraints.size()) {
    std::vector<planner::Index> other(game->problem.constraints.size(), -1);
    for (const auto& c : game->collisions) other[static_cast<std::size_t>(c.constraint)] = c.other;
    for (std::size_t c = 0; c < res.working_set.size(); ++c) {
      const auto& ws = res.working_set[c];
      int first = -1, last = -1;
      for (std::size_t k = 0; k < ws.size(); ++k)
        if (ws[k]) {
          if (first < 0) first = static_cast<int>(k);
          last = static_cast<int>(k);
        }
      if (first < 0) continue;
      const planner::Index owner = game->problem.constraints[c].owner;
      const auto k = static_cast<std::size_t>(first);
      binding.push_back({{"what", game->constraint_kinds[c]},
                         {"owner", name(owner)},
                         {"other", other[c] < 0 ? nlohmann::json(nullptr) : name(other[c])},
                         {"first", first},
                         {"last", last},
                         {"xy", pointOrNull(agentAt(res, owner, k, ps.s_origin, frame))},
                         {"other_xy", other[c] < 0 ? nlohmann::json(nullptr)
                                                   : pointOrNull(agentAt(res, other[c], k,
                                                                         ps.s_origin, frame))}});
    }
  }
  r["binding"] = std::move(binding);
  return r;
}

ViewRecorder::ViewRecorder(const std::string& path, double step_length, double knot_dt,
                           double ego_length, double ego_width)
    : path_(path), f_(path) {
  if (!f_) throw SimError(SimError::Kind::kInput, "cannot write " + path);
  line("meta", {{"step_length", step_length}, {"knot_dt", knot_dt}});
  carIndex("ego", "ego", ego_length, ego_width);
}

void ViewRecorder::line(const char* key, nlohmann::json value) {
  nlohmann::json j;
  j[key] = std::move(value);
  f_ << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
}

int ViewRecorder::carIndex(const std::string& id, const std::string& type, double length,
                           double width) {
  const auto it = cars_.find(id);
  if (it != cars_.end()) return it->second;
  const int i = static_cast<int>(cars_.size());
  cars_.emplace(id, i);
  line("car", {{"i", i}, {"id", id}, {"type", type}, {"length", length}, {"width", width}});
  return i;
}

void ViewRecorder::road(const std::vector<LaneGeometry>& lanes) {
  nlohmann::json out = nlohmann::json::array();
  for (const LaneGeometry& l : lanes) {
    nlohmann::json shape = nlohmann::json::array();
    for (const Vec2& p : l.shape) push(shape, p);
    out.push_back({{"id", l.id}, {"width", l.width}, {"shape", std::move(shape)}});
  }
  line("road", std::move(out));
}

void ViewRecorder::step(const StepRow& ego, const std::vector<VehicleInfo>& all) {
  const StepRecord& r = ego.record;
  nlohmann::json cars = nlohmann::json::array();
  for (const VehicleInfo& v : all) {
    if (std::hypot(v.world.x - ego.world.x, v.world.y - ego.world.y) > kCarRadius) continue;
    cars.push_back(carIndex(v.id, v.typeId, v.length, v.width));
    cars.push_back(cm(v.world.x));
    cars.push_back(cm(v.world.y));
    cars.push_back(mrad(v.world.heading));
  }
  line("step", {{"t", r.t},
                {"ego",
                 {cm(ego.world.x), cm(ego.world.y), mrad(ego.world.heading), cm(r.s), cm(r.d),
                  fine(r.vs), fine(r.vd), fine(r.speed), r.laneIndex, toString(ego.plan)}},
                {"cars", std::move(cars)}});
}

void ViewRecorder::replan(const nlohmann::json& replan_view) {
  line("replan", replan_view);
}

void ViewRecorder::collision(double t, const std::string& other, CollisionClass c, bool ours) {
  line("collision",
       {{"t", t}, {"other", other}, {"class", toString(c)}, {"source", ours ? "ours" : "sumo"}});
}

std::string ViewRecorder::close() {
  f_.close();
  return f_ ? "" : "cannot write " + path_ + " (disk full?)";
}

}  // namespace mhgame::sim
