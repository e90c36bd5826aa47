#pragma once
// view.jsonl: what the episode's page (episode.html, view/episode_page.hpp) shows, recorded as
// the episode runs (episode.view). One JSON object per line, in time order, each with one key:
// - {"meta": {"step_length", "knot_dt"}} first;
// - {"road": [{"id", "width", "shape": [x0, y0, x1, y1, ...]}]}: every lane of the network
//   (junction-internal lanes included), world metres;
// - {"car": {"i", "id", "type", "length", "width"}}: a car the first time it is recorded (the
//   ego is car 0);
// - {"step": {"t", "ego": [x, y, heading, s, d, v_s, v_d, speed, lane, plan], "cars": [i, x, y,
//   heading, ...]}}: after every SUMO step, the ego (centre, heading in rad CCW from +x, road
//   frame, speed, road-frame lane number, the plan source it follows) and the cars within 250 m;
// - {"replan": {...}}: every replan (replanView below);
// - {"collision": {"t", "other", "class", "source"}}: a new collision record of the ego.
// Positions are rounded to 1 cm and headings to 1 mrad (the page draws them; the CSVs keep
// the full numbers); speeds to 10 um/s, which the page differentiates twice.
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/collision.hpp"
#include "sim/ego_plan.hpp"
#include "sim/hypotheses.hpp"
#include "sim/receding_solver.hpp"
#include "sim/road_frame.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

struct StepRow;

/// A replan as the page shows it: t, status, source (the plan source), message, latency_ms,
/// players; `plan`: the plan the ego follows from t, at the planner's knots up to its end (world
/// centre, [x0, y0, x1, y1, ...]); `agents`: per replica its car, kind, p, weight (politeness
/// weight in the ego's cost), owner of the ego-replica collision constraint (replica, ego or none)
/// and `xy`, its trajectory in the solve's result (empty without one); `binding`: the
/// inequalities in the result's working set: what (planner::MultiHypothesisGame's
/// constraint_kinds), owner and other agent (null when none), first and last knot in the set,
/// and the owner's and other's positions at the first. The game is rebuilt from `ps` (elastic
/// when the attempt's result is the elastic retry's) for the owners and the constraints' kinds.
nlohmann::json replanView(double t, const RecedingHorizonSolver::Attempt& attempt,
                          const std::string& message, const EgoPlan& plan, const PlannerScene& ps,
                          const RoadFrame& frame, double elastic_weight, double latency_ms);

class ViewRecorder {
 public:
  /// Opens `path` (view.jsonl) and writes the meta line and the ego's car line. Throws
  /// SimError(kInput) when it cannot.
  ViewRecorder(const std::string& path, double step_length, double knot_dt, double ego_length,
               double ego_width);

  void road(const std::vector<LaneGeometry>& lanes);
  /// The ego after a step (as steps.csv has it) and the cars within 250 m of it.
  void step(const StepRow& ego, const std::vector<VehicleInfo>& all);
  void replan(const nlohmann::json& replan_view);
  void collision(double t, const std::string& other, CollisionClass c, bool ours);
  /// Flushes and closes; "" or a message naming the file when a write failed.
  std::string close();

 private:
  int carIndex(const std::string& id, const std::string& type, double length, double width);
  void line(const char* key, nlohmann::json value);

  std::string path_;
  std::ofstream f_;
  std::map<std::string, int> cars_;
};

}  // namespace mhgame::sim
