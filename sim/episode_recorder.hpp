#pragma once
// The outputs of one closed-loop episode (sim/closed_loop.hpp) in its run folder, and the
// counters behind its summary:
// - steps.csv: one row per SUMO step (the ego's road and world state, its command, the gaps
//   around it, the plan it follows, the last solver status and the hypotheses);
// - replans.csv: one row per replan (solver status, plan source (equilibrium, feasible, previous,
//   brake), players, warm start, iterations, active constraints, KKT residual, latency, whether
//   it is the elastic retry's and its soft rows' largest violation, the solver's message);
// - snapshots.csv: the cars around the ego at key moments, for the plot;
// - collisions.csv: one row per collision record of the ego (our check's and SUMO's), with the
//   class of the contact with that car (sim/collision.hpp classifyCollision: rear_ended or
//   ego_at_fault, fixed at the car's first record) and the road-frame geometry it came from;
// - predictions.csv: per car and replan whose plan came from the solver, how its hypotheses
//   predicted it over the next 3 s (sim/prediction_accuracy.hpp): errors of the most probable
//   and the best hypothesis, P(lane change) and whether it changed lanes;
// - scenes.jsonl (episode.record_scenes): every replan's planner scene and its shape key;
// - summary.json: metrics (sim/metrics.hpp) and the counters (plans_* by plan source,
//   no_plan_share and no_plan_longest_streak over the replans without a solver plan; fallbacks =
//   plans_previous + plans_brake; collisions_rear_ended and collisions_ego_at_fault, the cars
//   collided with by class; hyp_* the means of predictions.csv, hyp_rel_* the counts of its
//   reliability diagram; imposed_* what the ego's lane changes made their new and old
//   followers brake, sim/imposed_braking.hpp), end reason, seed, effective config, versions.
// Numbers in the CSVs have 9 significant digits; the optional gaps of steps.csv are written as
// std::to_string (6 decimals) and left empty when there is none.
#include <array>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/csv.hpp"
#include "sim/collision.hpp"
#include "sim/ego_plan.hpp"
#include "sim/geometry.hpp"
#include "sim/hypotheses.hpp"
#include "sim/imposed_braking.hpp"
#include "sim/metrics.hpp"
#include "sim/prediction_accuracy.hpp"
#include "sim/receding_solver.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

struct EpisodeResult;

/// The cars of a collision record: the ego and the other car at the record and at the step
/// before it (null where unknown: the other car gone, or not there the step before; a missing
/// state before is the present one rewound by `step` at its velocity).
struct CollisionStates {
  const VehicleInfo* ego = nullptr;
  const VehicleInfo* other = nullptr;
  const VehicleInfo* ego_before = nullptr;
  const VehicleInfo* other_before = nullptr;
  double step = 0.1;  ///< s from the step before to the record
};

/// One row of steps.csv: the ego after a SUMO step and what it was last told.
struct StepRow {
  StepRecord record;                  ///< for the metrics; its t, s, d, v_s, v_d, lane
  LaneGaps gaps;                      ///< the gaps in the ego's lane (the record's come from them)
  WorldState world;                   ///< the ego's centre, heading and speed as the loop uses them
  double sumo_speed = 0;              ///< SUMO's getSpeed of the ego
  SumoPose command;                   ///< the pose last commanded through moveToXY
  std::array<double, 2> accel{0, 0};  ///< [a_d, a_s] of the plan at the command
  PlanSource plan = PlanSource::None;
  std::string solver_status;  ///< the last replan's
  std::string hypotheses;     ///< the last replan's agents, "car:kind:p " each
};

class EpisodeRecorder {
 public:
  /// Opens steps.csv, snapshots.csv, replans.csv and, with `record_scenes`, scenes.jsonl in
  /// `out_dir` (an existing folder) and writes the CSV headers. Throws SimError(kInput) when one
  /// cannot be opened.
  EpisodeRecorder(const std::string& out_dir, bool record_scenes);
  // The CSV writers refer to the recorder's own streams: it stays where it was built.
  EpisodeRecorder(const EpisodeRecorder&) = delete;
  EpisodeRecorder& operator=(const EpisodeRecorder&) = delete;

  /// Counts a replan as it starts (a replan that throws still counts).
  void replanStarted() { ++replans_; }
  /// A replan's outcome: its solve, its message (the solve's, with the fallback's note), the
  /// plan the ego follows from it, the game's players (the ego and its replicas) and its
  /// latency. Counts and writes a row of replans.csv.
  void replan(double t, const RecedingHorizonSolver::Attempt& attempt, const std::string& message,
              PlanSource plan, size_t players, double latency_ms);
  /// A row of predictions.csv; counts towards the hyp_* metrics.
  void prediction(const PredictionOutcome& o);
  /// A line of scenes.jsonl (when recording scenes).
  void scene(double t, const PlannerScene& ps);
  /// A row of steps.csv; keeps the record for the metrics.
  void step(const StepRow& row);
  /// Rows of snapshots.csv: the ego, then every car within 80 m along and 12 m across.
  void snapshot(double t, const std::string& why, const VehicleInfo& ego,
                const std::vector<VehicleInfo>& all);
  /// A new collision of the ego with `other_id`, found by our own check or SUMO's list at time
  /// `t`; the car counts once towards collisions() however often it collides. The contact is
  /// classified (classifyCollision) from the cars' road-frame bodies in `at` at the car's first
  /// record, which fixes its class; without the other car's state (SUMO named a car that is
  /// gone) it is ego_at_fault. Writes a row of collisions.csv and returns the class.
  CollisionClass collision(double t, bool ours, const std::string& other_id,
                           const CollisionStates& at);
  /// The same without geometry or time (ego_at_fault at a first record).
  void collision(bool ours, const std::string& other);
  /// Cars the ego has collided with.
  int collisions() const { return collisions_; }
  /// The braking the ego's lane changes imposed on others (sim/imposed_braking.hpp), for the
  /// summary's imposed_* metrics.
  void imposedBraking(const ImposedSummary& s) { imposed_ = s; }

  /// Flushes and closes the CSV and JSONL files (before SUMO closes). Returns "" or, when a
  /// write or the close failed (a full disk), a message naming the file.
  std::string close();
  /// Computes the metrics and writes summary.json (through a temporary file renamed into place,
  /// so a reader never sees half of one); sets r.summary and r.latency_ms_by_players. Throws
  /// SimError(kRuntime) naming the file when it cannot be written.
  void writeSummary(EpisodeResult& r, const ScenarioConfig& cfg, int seed, double t_ego_start);

 private:
  nlohmann::json metricsJson(const ScenarioConfig& cfg) const;

  std::string out_;
  std::ofstream steps_file_, snaps_file_, replans_file_, collisions_file_, predictions_file_;
  std::unique_ptr<std::ofstream> scenes_;  ///< scenes.jsonl with episode.record_scenes
  csv::Writer steps_, snaps_, replans_csv_, collisions_csv_, predictions_csv_;
  PredictionSummary predictions_;  // sums (finalized in metricsJson)
  ImposedSummary imposed_;
  int replans_ = 0, warm_starts_ = 0;
  std::map<PlanSource, int> plan_counts_;                // replans by the source of the plan taken
  int no_plan_streak_ = 0, no_plan_longest_streak_ = 0;  // replans in a row without a solver plan
  int over_budget_ = 0;                      // replans whose solve ran past planner.time_budget_s
  double over_budget_max_s_ = 0.0;           // the most one of them ran past it
  int retries_ = 0, retries_converged_ = 0;  // replans solved again under the retry concept
  int elastic_plans_ = 0;                    // replans that took the elastic retry's result
  long lq_solves_not_taken_ = 0;  // of solves whose result was not taken (timing-dependent)
  std::map<std::string, int> status_counts_;
  std::vector<double> latency_ms_;
  std::map<int, std::vector<double>> latency_by_players_;  // players (ego + replicas) -> ms
  std::vector<StepRecord> records_;
  int collisions_ours_ = 0, collisions_sumo_ = 0, collisions_ = 0;
  std::map<std::string, CollisionClass> collided_with_;  // the cars collided with, by class
};

}  // namespace mhgame::sim
