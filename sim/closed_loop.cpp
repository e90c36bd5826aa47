// The closed-loop episode runner: SUMO <-> scene -> hypotheses -> game -> ego command; the
// choice of plan (sim/plan_check.hpp), the fallback policy (sim/fallback_policy.hpp) and the
// outputs (sim/episode_recorder.hpp) apart.
#include "sim/closed_loop.hpp"

#include <libsumo/libsumo.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "planner/solver.hpp"
#include "sim/beliefs.hpp"
#include "sim/collision.hpp"
#include "sim/episode_recorder.hpp"
#include "sim/episode_view.hpp"
#include "sim/fallback_policy.hpp"
#include "sim/hypotheses.hpp"
#include "sim/imposed_braking.hpp"
#include "sim/plan_check.hpp"
#include "sim/prediction_accuracy.hpp"
#include "sim/receding_solver.hpp"
#include "sim/road_frame_sumo.hpp"
#include "sim/scene.hpp"
#include "sim/sim_error.hpp"
#include "sim/sumo_session.hpp"
#include "sim/traffic_mix.hpp"

namespace mhgame::sim {

namespace fs = std::filesystem;
using planner::Index;

namespace {

/// The lateral distance (m, + left) from a vehicle's centre to the centre of lane `lane` of the
/// edge it is on (libsumo::Vehicle::changeSublane's argument for a lane change).
double lateralDistanceToLane(const std::string& id, int lane) {
  const std::string edge = libsumo::Vehicle::getRoadID(id);
  const int here = libsumo::Vehicle::getLaneIndex(id);
  auto width = [&](int k) { return libsumo::Lane::getWidth(edge + "_" + std::to_string(k)); };
  double dist = -libsumo::Vehicle::getLateralLanePosition(id);  // to the centre of its lane
  for (int k = here; k < lane; ++k) dist += 0.5 * (width(k) + width(k + 1));
  for (int k = here; k > lane; --k) dist -= 0.5 * (width(k) + width(k - 1));
  return dist;
}

constexpr double kInf = std::numeric_limits<double>::infinity();
// How far the hypotheses' predictions are checked against what the cars did (predictions.csv).
constexpr double kPredictionHorizon = 3.0;  // s
// How long the followers of the ego's lane changes are watched (imposed_* metrics).
constexpr double kImposedWindow = 5.0;  // s
const char* kEgoId = "ego";

// SUMO only warns about a departure position past the end of the first edge (and moves the
// vehicle): an input error here, naming the key.
void requireDepartOnEdge(const std::string& key, double pos,
                         const std::vector<std::string>& route) {
  if (route.empty()) return;
  const double length = sumoCall("length of edge " + route.front(),
                                 [&] { return libsumo::Lane::getLength(route.front() + "_0"); });
  if (pos > length)
    throw SimError(SimError::Kind::kInput,
                   key + ": " + std::to_string(pos) + " m is past the end of the first edge '" +
                       route.front() + "' (" + std::to_string(length) + " m long)");
}

class Episode {
 public:
  Episode(const ScenarioConfig& cfg, int seed, std::string out, const std::atomic<bool>* stop)
      : cfg_(cfg), seed_(seed), out_(std::move(out)), stop_(stop) {}

  EpisodeResult run();

 private:
  void start();
  void insertEgo();
  /// One SUMO step, then the traffic mix for the cars it inserted.
  void stepSumo();
  void replan(const std::vector<VehicleInfo>& all);
  void command();
  /// Reads the ego from SUMO: pose as SUMO has it, velocity as commanded (once commanded).
  void readEgo();
  void applyEvents();
  std::vector<VehicleInfo> readAll();
  void detectCollisions(const std::vector<VehicleInfo>& all);
  /// A row of steps.csv for the ego as it is now; returns the gap to its leader.
  double record(const std::vector<VehicleInfo>& all);
  /// The steps from the ego's insertion to the end: its duration, or an end condition that
  /// sets r.end_reason (interrupted, ego_left, collision with episode.stop_on_collision,
  /// route_end).
  void drive(EpisodeResult& r);
  /// snapshots.csv every 5 s, and when the gap ahead falls below 10 m and below all before.
  void snapshots(const std::vector<VehicleInfo>& all, double gap, double min_gap_seen);
  /// Flushes the outputs, closes SUMO and writes summary.json.
  void finish(EpisodeResult& r);

  const ScenarioConfig& cfg_;
  int seed_;
  std::string out_;
  const std::atomic<bool>* stop_;
  std::unique_ptr<SumoSession> session_;
  std::optional<RoadFrame> frame_;
  std::optional<EpisodeRecorder> recorder_;  ///< the outputs, once SUMO has started
  std::optional<ViewRecorder> view_;         ///< view.jsonl, with episode.view
  double t_ego_start_ = 0, next_replan_ = 0, next_snapshot_ = 0, s_origin_ = 0;
  double target_d_ = std::numeric_limits<double>::quiet_NaN();
  VehicleInfo ego_;
  bool ego_in_ = false;
  EgoPlan plan_;
  std::optional<RecedingHorizonSolver> rhs_;
  /// planner.response_plans: the solver of the ego's best response (its own warm starts).
  std::optional<RecedingHorizonSolver> response_rhs_;
  struct ResponseSolve {
    PlannerScene scene;
    planner::SolveResult result;
    PlanJudgement judged;  ///< its plan, empty unless the check accepted it, or why not
  };
  ResponseSolve solveResponse(const std::vector<SceneCar>& cars,
                              const std::vector<VehicleInfo>& all, double t);
  std::optional<PredictionTracker> predictions_;  ///< hypothesis accuracy (predictions.csv)
  std::optional<ImposedBrakingTracker> imposed_;  ///< what the ego's lane changes cost others
  std::optional<BeliefTracker> beliefs_;          ///< hypotheses.belief: bayes
  std::optional<TrafficMixer> mixer_;  ///< sumo.traffic_mix's drivers for the cars SUMO inserts
  std::string last_status_ = "none", hyp_text_;
  SumoPose last_cmd_{};
  /// The state the ego was last commanded to (moveToXY places it there at the next step): its
  /// road-frame velocity and its speed.
  struct Commanded {
    double vs = 0.0, vd = 0.0, speed = 0.0;
  };
  std::optional<Commanded> commanded_;
  double sumo_speed_ = 0.0;  ///< SUMO's getSpeed of the ego, for steps.csv
  std::array<double, 2> last_accel_{0, 0};
  // Collision detection: our pairs overlapping at the last step, SUMO's de-duplicated list.
  std::set<std::pair<std::string, std::string>> ours_active_;
  CollisionDeduplicator sumo_dedup_;
  VehicleInfo prev_ego_;               ///< the ego and the cars at the last step (for collision
  std::vector<VehicleInfo> prev_all_;  ///< classes); no id before the first
  size_t next_vehicle_ = 0, next_event_ = 0;
  std::vector<ScriptedVehicle> vehicles_;
  std::vector<ScriptedEvent> events_;
};

void Episode::start() {
  std::error_code ec;
  fs::create_directories(out_, ec);
  if (ec)
    throw SimError(SimError::Kind::kInput,
                   "cannot create output folder " + out_ + ": " + ec.message());
  SumoOptions o;
  o.netFile = cfg_.resolve(cfg_.sumo.network);
  for (const auto& r : cfg_.sumo.routes) o.routeFiles.push_back(cfg_.resolve(r));
  o.seed = seed_;
  o.stepLength = cfg_.sumo.step_length;
  if (cfg_.sumo.fcd_output) o.fcdOutput = out_ + "/fcd.xml";
  if (cfg_.sumo.collision_output) o.collisionOutput = out_ + "/collisions.xml";
  o.logFile = out_ + "/sumo.log";
  o.lateralResolution = cfg_.sumo.lateral_resolution;
  if (cfg_.sumo.traffic_mix == TrafficMix::kVaried) {
    const std::string types = out_ + "/mhgame-follower-types.add.xml";
    std::ofstream f(types);
    f << followerTypesXml();
    f.close();
    if (!f) throw SimError(SimError::Kind::kInput, "cannot write " + types);
    o.additionalFiles.push_back(types);
  }
  o.extraArgs = cfg_.sumo.extra_args;
  session_ = std::make_unique<SumoSession>(o);
  std::set<std::string> keep_drivers = {kEgoId};  // the ego and the scripted vehicles
  for (const auto& v : cfg_.episode.vehicles) keep_drivers.insert(v.id);
  mixer_.emplace(cfg_.sumo.traffic_mix, static_cast<std::uint64_t>(seed_),
                 cfg_.sumo.lateral_resolution > 0.0, std::move(keep_drivers));
  // The ego's route must be on the network: fail early with the edge named.
  for (const auto& e : cfg_.ego.route) {
    const auto edges = sumoCall("edge list", [] { return libsumo::Edge::getIDList(); });
    if (std::find(edges.begin(), edges.end(), e) == edges.end())
      throw SimError(SimError::Kind::kInput,
                     "ego.route: edge '" + e + "' is not on the network " + o.netFile);
  }
  requireDepartOnEdge("ego.depart_pos", cfg_.ego.depart_pos, cfg_.ego.route);
  for (std::size_t i = 0; i < cfg_.episode.vehicles.size(); ++i) {
    const auto& v = cfg_.episode.vehicles[i];
    requireDepartOnEdge("episode.vehicles[" + std::to_string(i) + "].depart_pos", v.depart_pos,
                        v.route);
  }
  session_->addRoute("mhgame_ego_route", cfg_.ego.route);
  frame_ = roadFrameFromSumo(cfg_.ego.route);
  auto lane_of = [frame = &*frame_](const VehicleInfo& v) -> std::optional<int> {
    if (!v.onRouteLane) return std::nullopt;
    const RoadLane& l = frame->sectionAt(v.road.s).nearestLane(v.road.d);
    return roadLaneNumber(l.dCenter, l.width);
  };
  predictions_.emplace(lane_of, session_->stepLength());
  imposed_.emplace(lane_of, kImposedWindow, cfg_.metrics.hard_brake_decel_mps2);
  const HypothesesSection& hc = cfg_.hypotheses;
  if (hc.belief == BeliefMode::kBayes)
    beliefs_.emplace(hc.belief_noise_m, hc.belief_noise_mps, hc.belief_floor);
  sumoCall("ego vehicle type", [&] {
    libsumo::VehicleType::copy("DEFAULT_VEHTYPE", "mhgame_ego");
    libsumo::VehicleType::setLength("mhgame_ego", cfg_.ego.length);
    libsumo::VehicleType::setWidth("mhgame_ego", cfg_.ego.width);
    libsumo::VehicleType::setMaxSpeed(
        "mhgame_ego", cfg_.planner.variant == Variant::kSumo ? cfg_.ego.desired_speed : 70.0);
    // The `sumo` variant drives at exactly the ego's desired speed when free.
    libsumo::VehicleType::setSpeedFactor("mhgame_ego", 1.0);
    libsumo::VehicleType::setSpeedDeviation("mhgame_ego", 0.0);
    libsumo::VehicleType::setAccel("mhgame_ego", 3.0);
    libsumo::VehicleType::setDecel("mhgame_ego", 6.0);
    libsumo::VehicleType::setColor("mhgame_ego", libsumo::TraCIColor(0, 90, 255, 255));
  });
  vehicles_ = cfg_.episode.vehicles;
  std::sort(vehicles_.begin(), vehicles_.end(),
            [](const auto& a, const auto& b) { return a.depart_time < b.depart_time; });
  events_ = cfg_.episode.events;
  std::sort(events_.begin(), events_.end(),
            [](const auto& a, const auto& b) { return a.time < b.time; });
  for (const auto& v : vehicles_) session_->addRoute("mhgame_route_" + v.id, v.route);

  recorder_.emplace(out_, cfg_.episode.record_scenes);
  if (cfg_.episode.view) {
    view_.emplace(out_ + "/view.jsonl", session_->stepLength(), cfg_.planner.knot_dt,
                  cfg_.ego.length, cfg_.ego.width);
    view_->road(networkLanes());
  }
}

void Episode::applyEvents() {
  const double t = session_->time();
  while (next_vehicle_ < vehicles_.size() && vehicles_[next_vehicle_].depart_time <= t + 1e-9) {
    const auto& v = vehicles_[next_vehicle_++];
    session_->addVehicle(v.id, "mhgame_route_" + v.id, v.type, v.depart_lane,
                         std::to_string(v.depart_pos), std::to_string(v.depart_speed));
    if (v.max_speed)
      sumoCall("max speed of " + v.id, [&] { libsumo::Vehicle::setMaxSpeed(v.id, *v.max_speed); });
  }
  while (next_event_ < events_.size() && events_[next_event_].time <= t + 1e-9) {
    const auto& e = events_[next_event_++];
    if (session_->vehicleStatus(e.vehicle) != VehicleStatus::kRunning) {
      spdlog::warn("event at {} s: vehicle '{}' is not running; event skipped", e.time, e.vehicle);
      continue;
    }
    if (e.action == "change_lane") {
      sumoCall("changeLane " + e.vehicle, [&] {
        libsumo::Vehicle::setLaneChangeMode(e.vehicle, 0);
        if (cfg_.sumo.lateral_resolution > 0.0) {
          // Under the sublane model changeLane stops once the car's centre is in the lane (here
          // 0.85 m short of its centre for good); a lateral move to the lane's centre, at the
          // type's maxSpeedLat, is the lane change. Lane-change mode 0 keeps it there.
          libsumo::Vehicle::changeSublane(e.vehicle, lateralDistanceToLane(e.vehicle, e.lane));
        } else {
          libsumo::Vehicle::changeLane(e.vehicle, e.lane, e.duration);
        }
      });
    } else if (e.action == "overlap_ego" && ego_in_) {
      // Put the car beside the ego, overlapping it sideways by 0.5 m.
      const double L = sumoCall("length", [&] { return libsumo::Vehicle::getLength(e.vehicle); });
      const double W = sumoCall("width", [&] { return libsumo::Vehicle::getWidth(e.vehicle); });
      const double d = ego_.road.d + 0.5 * (ego_.width + W) - 0.5;
      const WorldState w = frame_->toWorld({ego_.road.s, d, ego_.road.vs, 0.0});
      const SumoPose sp = toSumoPose({w.x, w.y, w.heading}, L);
      sumoCall("moveToXY " + e.vehicle,
               [&] { libsumo::Vehicle::moveToXY(e.vehicle, "", -1, sp.x, sp.y, sp.angleDeg, 2); });
    }
  }
}

void Episode::stepSumo() {
  session_->step();
  // The cars SUMO inserted get their drivers from sumo.traffic_mix (the ego and the scripted
  // vehicles keep theirs).
  if (mixer_->mix() != TrafficMix::kStandard) mixer_->apply(session_->vehicleIds());
}

void Episode::insertEgo() {
  while (session_->time() < cfg_.ego.depart_time - 0.5 * session_->stepLength()) stepSumo();
  applyEvents();
  session_->addVehicle(kEgoId, "mhgame_ego_route", "mhgame_ego", cfg_.ego.depart_lane,
                       std::to_string(cfg_.ego.depart_pos), std::to_string(cfg_.ego.depart_speed));
  session_->waitForInsertion(kEgoId, cfg_.episode.insert_timeout_s);
  if (cfg_.planner.variant != Variant::kSumo) {
    session_->takeControl(kEgoId);
  }
  ego_in_ = true;
  t_ego_start_ = session_->time();
  next_replan_ = t_ego_start_;
  next_snapshot_ = t_ego_start_;
  readEgo();
  s_origin_ = ego_.road.s;
}

std::vector<VehicleInfo> Episode::readAll() {
  std::vector<VehicleInfo> all;
  for (const auto& id : session_->vehicleIds())
    if (id != kEgoId) all.push_back(readVehicle(id, *frame_));
  return all;
}

void Episode::replan(const std::vector<VehicleInfo>& all) {
  const double t = session_->time();
  const auto wall0 = std::chrono::steady_clock::now();
  recorder_->replanStarted();
  SceneSelection sc;
  sc.rangeAhead = cfg_.scene.range_ahead_m;
  sc.rangeBehind = cfg_.scene.range_behind_m;
  sc.maxCars = cfg_.scene.max_cars;
  sc.maxLaneOffset = cfg_.scene.max_lane_offset;
  const RoadLane& lane = frame_->sectionAt(ego_.road.s).nearestLane(ego_.road.d);
  target_d_ = chooseEgoLane(ego_, all, *frame_, cfg_, target_d_);
  sc.targetLane = relativeLane(target_d_, lane.dCenter, lane.width);
  auto cars = selectCars(ego_, all, lane.dCenter, lane.width, sc);
  for (auto& c : cars) readLeader(c.info, sc.leaderLookAhead);
  if (beliefs_) {  // the beliefs about the scene's cars, from what they did since the last plan
    std::vector<VehicleInfo> infos;
    for (const auto& c : cars) infos.push_back(c.info);
    beliefs_->update(t, infos, cfg_.hypotheses.lane_change_prior, [&](const VehicleInfo& v) {
      return beliefClasses(*frame_, v, cfg_.planner.horizon_s);
    });
  }
  PlannerScene ps = buildPlannerScene(ego_, cars, *frame_, cfg_, s_origin_, target_d_,
                                      beliefs_ ? &beliefs_->beliefs() : nullptr);
  std::ostringstream hyp;
  for (const auto& h : ps.agents) hyp << h.car << ':' << toString(h.kind) << ':' << h.p << ' ';
  hyp_text_ = hyp.str();

  if (!rhs_) rhs_.emplace(replanProtocol(cfg_.planner));
  // A problem the builder or solver rejects is a failed solve: the fallback keeps the ego
  // safe, and the message is logged.
  RecedingHorizonSolver::Attempt attempt = rhs_->solve(ps.scene, ps.key);
  if (attempt.threw) spdlog::warn("t={:.1f} s: replan failed: {}", t, attempt.result.message);
  const planner::SolveResult& res = attempt.result;  // the elastic retry may replace it
  if (res.status != planner::SolveStatus::Converged)
    spdlog::debug("t={:.1f} s: {} ({}): outer {} lq {} kkt {:.2e} feas {:.2e} dual {:.2e} warm {}",
                  t, planner::to_string(res.status), res.message, res.stats.outer_iterations,
                  res.stats.lq_solves, res.stats.kkt_residual, res.stats.feasibility,
                  res.stats.dual_violation, attempt.warm);
  // The equilibrium, else the best feasible plan the independent check accepts, else the
  // previous plan or braking (sim/plan_check.hpp). A problem the builder or solver rejected
  // comes back as NumericalFailure, without a plan.
  // A plan of the warm-started elastic game that the check rejects gets the hard solves, and a
  // feasible plan the check rejects the elastic retry (sim/receding_solver.hpp).
  // (A plan the check rejects says why in the message: the last one judged.)
  std::string rejection;
  auto judged = [&](const planner::SolveResult& r) {
    PlanJudgement j = judgeSolverPlan(r, ps.agents, s_origin_, t, ego_, all, cfg_.planner);
    rejection = std::move(j.rejection);
    return std::move(j.plan);
  };
  EgoPlan chosen = judged(res);
  if (chosen.empty() && rhs_->retryHard(ps.scene, attempt)) chosen = judged(attempt.result);
  if (chosen.empty() && rhs_->retryElastic(ps.scene, attempt)) chosen = judged(attempt.result);
  auto add = [&](const std::string& m) {
    attempt.result.message += (attempt.result.message.empty() ? "" : "; ") + m;
  };
  if (chosen.empty() && !rejection.empty()) add("plan not taken: " + rejection);
  // Else the ego's best response to the cars' constant-velocity predictions
  // (planner.response_plans), checked as a feasible plan.
  std::optional<ResponseSolve> response;
  if (chosen.empty() && cfg_.planner.response_plans && cfg_.planner.variant != Variant::kSumo &&
      cfg_.planner.variant != Variant::kPredictThenPlan) {
    response = solveResponse(cars, all, t);
    chosen = std::move(response->judged.plan);
    const planner::SolveResult& rr = response->result;
    attempt.result.stats.outer_iterations += rr.stats.outer_iterations;
    attempt.result.stats.lq_solves += rr.stats.lq_solves;
    const std::string& why = response->judged.rejection;
    add(std::string("response to constant-velocity predictions") +
        (chosen.empty() ? " not taken: " : ": ") + planner::to_string(rr.status) +
        (rr.message.empty() ? "" : " (" + rr.message + ")") + (why.empty() ? "" : ", " + why));
  } else if (response_rhs_) {
    response_rhs_->forgetWarmStart();  // warm starts only a response at the next replan
  }
  // The replicas of the plan the ego takes (attempt.result's, the retry's when it ran; the
  // predictions of a response plan) predict the cars; a fallback keeps the last ones.
  if (!chosen.empty()) {
    const bool by_response = chosen.source == PlanSource::Response;
    const auto& agents = by_response ? response->scene.agents : ps.agents;
    const auto& xs = by_response ? response->result.xs : attempt.result.xs;
    predictions_->predict(t, cfg_.planner.knot_dt, kPredictionHorizon, s_origin_, agents, xs, all);
    if (beliefs_) beliefs_->predicted(t, cfg_.planner.knot_dt, s_origin_, agents, xs);
  }
  plan_ = chosen.empty() ? fallbackPlan(std::move(plan_), t, ego_, all, *frame_, cfg_.planner)
                         : std::move(chosen);
  last_status_ = planner::to_string(res.status);
  const double latency_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count();
  // One row per replan: what the solver did and what the ego follows. The scene is recorded
  // after the latency is taken: writing it is not part of the replan.
  // A braking fallback says in the message which plan it took (checkedBrakingPlan's note).
  std::string message = attempt.result.message;
  if (!plan_.note.empty()) message += (message.empty() ? "" : "; ") + ("fallback: " + plan_.note);
  recorder_->replan(t, attempt, message, plan_.source, ps.agents.size() + 1, latency_ms);
  recorder_->scene(t, ps);
  if (view_)
    view_->replan(replanView(t, attempt, message, plan_, ps, *frame_, cfg_.planner.elastic_weight,
                             latency_ms));
  next_replan_ += cfg_.planner.replan_period_s;
}

// The predict-then-plan scene of the same cars (each a constant-velocity agent the ego keeps
// clear of, or follows) solved by its own receding-horizon solver, warm from its last response,
// and judged (judgeResponsePlan).
Episode::ResponseSolve Episode::solveResponse(const std::vector<SceneCar>& cars,
                                              const std::vector<VehicleInfo>& all, double t) {
  ScenarioConfig c = cfg_;
  c.planner.variant = Variant::kPredictThenPlan;
  ResponseSolve r;
  r.scene = buildPlannerScene(ego_, cars, *frame_, c, s_origin_, target_d_, nullptr);
  if (!response_rhs_) response_rhs_.emplace(replanProtocol(cfg_.planner));
  RecedingHorizonSolver::Attempt a = response_rhs_->solve(r.scene.scene, r.scene.key);
  r.result = std::move(a.result);
  if (!a.threw)
    r.judged = judgeResponsePlan(r.result, r.scene.agents, s_origin_, t, ego_, all, cfg_.planner);
  return r;
}

void Episode::command() {
  const double t_next = session_->time() + session_->stepLength();
  const auto x = plan_.at(t_next);
  last_accel_ = plan_.controlAt(session_->time());
  const RoadState rs{x[1], x[0], x[3], x[2]};
  WorldState w = frame_->toWorld(rs);
  // A car turns only as it moves: the heading turns by at most the distance its centre moves
  // over kMinTurnRadius. Without this, a lateral command at a standstill (the planned
  // velocity's direction is then that of a few cm/s) turned the car by 13 degrees in one step,
  // and SUMO read the front bumper's sideways jump as 5 m/s.
  constexpr double kMinTurnRadius = 5.0;  // m, a passenger car's
  // And the body stays nearly aligned with the road: its front bumper at most half the
  // planner's safety margin (the part added to each circle's radius) beside its axis
  // (maxBodyAngle: 3.8 degrees for the default 4.5 m and 0.3 m). The plans are double integrators
  // in the road frame, and the planner's circles and SUMO's lane-aligned boxes are the body's
  // unturned: SUMO places a turned body at its front bumper's lateral offset, and its cars react to
  // that. Turned with its velocity, the body of a merge creeping sideways near a standstill reached
  // 50 degrees and its corner hit a passing car (on-ramp seed 19 at prior 0.99); at 16.7 degrees
  // SUMO still put it 0.72 m into the next lane, in front of a car at 24 m/s (on-ramp seed 9,
  // politeness 0.25, yield hypotheses), and its turned corner clipped a truck (seed 19 at 2).
  const double max_body_angle = maxBodyAngle(cfg_.ego.length, 0.5 * cfg_.planner.safety_margin);
  const double moved = std::hypot(w.x - ego_.world.x, w.y - ego_.world.y);
  const double road_heading = wrapAngle(w.heading - frame_->relativeHeading(w));
  w.heading = clampHeadingAround(turnToward(ego_.world.heading, w.heading, moved / kMinTurnRadius),
                                 road_heading, max_body_angle);
  last_cmd_ = toSumoPose({w.x, w.y, w.heading}, cfg_.ego.length);
  session_->moveTo(kEgoId, {w.x, w.y, w.heading}, cfg_.ego.length);
  commanded_ = Commanded{rs.vs, rs.vd, w.speed};
}

void Episode::readEgo() {
  ego_ = readVehicle(kEgoId, *frame_);
  sumo_speed_ = ego_.world.speed;
  if (!commanded_) {
    // SUMO drives the ego (variant sumo). Under the sublane model its lateral velocity is
    // SUMO's lateral speed (readVehicle); the one-lane model moves the car 3.5 m sideways in one
    // step with a lateral speed of 0, so there it is the step's sideways motion: the metrics'
    // lateral acceleration and jerk must see that step.
    if (cfg_.sumo.lateral_resolution == 0.0 && !prev_ego_.id.empty()) {
      ego_.road.vd = (ego_.road.d - prev_ego_.road.d) / session_->stepLength();
    }
    return;
  }
  // A car moved by moveToXY is where it was put, but SUMO's getSpeed is not its motion: it is
  // capped at the lane's speed limit (22.22 m/s on the on-ramp while the ego drove faster) and
  // at a junction it reads the displacement along the internal lane (20.5 m/s for a step of
  // 22.4 m/s). The ego moves as commanded, so its velocity is the commanded one; SUMO's
  // reading stays in steps.csv (sumo_speed).
  ego_.road.vs = commanded_->vs;
  ego_.road.vd = commanded_->vd;
  ego_.world.speed = commanded_->speed;
}

void Episode::detectCollisions(const std::vector<VehicleInfo>& all) {
  // Ours: oriented rectangles, every step, de-duplicated by pair while they overlap.
  std::set<std::pair<std::string, std::string>> now;
  for (const auto& id : overlappingVehicles(ego_, all)) now.insert({kEgoId, id});
  // The cars' states now and at the step before, for the collision's class.
  auto find = [](const std::vector<VehicleInfo>& in, const std::string& id) -> const VehicleInfo* {
    const auto it = std::find_if(in.begin(), in.end(), [&](const auto& v) { return v.id == id; });
    return it == in.end() ? nullptr : &*it;
  };
  auto states = [&](const std::string& id) {
    return CollisionStates{&ego_, find(all, id), prev_ego_.id.empty() ? nullptr : &prev_ego_,
                           find(prev_all_, id), session_->stepLength()};
  };
  const double t = session_->time();
  for (const auto& pr : now) {
    if (!ours_active_.count(pr)) {
      const CollisionClass c = recorder_->collision(t, true, pr.second, states(pr.second));
      if (view_) view_->collision(t, pr.second, c, true);
      spdlog::warn("t={:.1f} s: collision (own check) between ego and {} ({})", t, pr.second,
                   toString(c));
    }
  }
  ours_active_ = now;
  // SUMO's list, de-duplicated; only those involving the ego count for the ego's metrics.
  for (const auto& c : sumo_dedup_.update(session_->collisionsLastStep())) {
    if (c.collider != kEgoId && c.victim != kEgoId) continue;
    const std::string& other = c.collider == kEgoId ? c.victim : c.collider;
    const CollisionClass cls = recorder_->collision(t, false, other, states(other));
    if (view_) view_->collision(t, other, cls, false);
  }
  prev_ego_ = ego_;
  prev_all_ = all;
}

double Episode::record(const std::vector<VehicleInfo>& all) {
  const RoadLane& lane = frame_->sectionAt(ego_.road.s).nearestLane(ego_.road.d);
  StepRow row;
  row.gaps = laneGaps(ego_, all, lane.dCenter, lane.width);
  StepRecord& r = row.record;
  r.t = session_->time();
  r.s = ego_.road.s;
  r.d = ego_.road.d;
  r.vs = ego_.road.vs;
  r.vd = ego_.road.vd;
  r.speed = ego_.world.speed;
  r.laneIndex = roadLaneNumber(lane.dCenter, lane.width);  // SUMO's index jumps at edge ends
  r.gapAhead = row.gaps.gapAhead;
  r.leaderSpeed = row.gaps.leaderSpeed;
  r.gapBehind = row.gaps.gapBehind;
  r.followerSpeed = row.gaps.followerSpeed;
  r.followerAccel = row.gaps.followerAccel;
  r.freeFlowSpeed = egoSpeedTarget(cfg_, lane);
  row.world = ego_.world;
  row.sumo_speed = sumo_speed_;
  row.command = last_cmd_;
  row.accel = last_accel_;
  row.plan = plan_.source;
  row.solver_status = last_status_;
  row.hypotheses = hyp_text_;
  recorder_->step(row);
  if (view_) view_->step(row, all);
  return r.gapAhead;
}

EpisodeResult Episode::run() {
  EpisodeResult r;
  start();
  try {
    insertEgo();
    r.end_reason = "completed";
    drive(r);
  } catch (const SimError& e) {
    r.end_reason = e.kind() == SimError::Kind::kInput ? "input_error" : "sumo_error";
    r.message = e.what();
    r.exit_code = e.exitCode();
  } catch (const libsumo::TraCIException& e) {
    r.end_reason = "sumo_error";
    r.message = e.what();
    r.exit_code = 1;
  } catch (const std::exception& e) {
    r.end_reason = "error";
    r.message = e.what();
    r.exit_code = 1;
  }
  finish(r);
  return r;
}

void Episode::drive(EpisodeResult& r) {
  double min_gap_seen = kInf;
  const double t_end = t_ego_start_ + cfg_.episode.duration_s;
  const double route_len = frame_->reference().length();
  while (true) {
    if (stop_ && stop_->load()) {
      r.end_reason = "interrupted";
      return;
    }
    const double t = session_->time();
    if (t >= t_end - 1e-9) return;
    auto all = readAll();
    if (cfg_.planner.variant != Variant::kSumo) {
      if (t >= next_replan_ - 1e-9) replan(all);
      command();
    }
    applyEvents();
    stepSumo();
    if (session_->vehicleStatus(kEgoId) != VehicleStatus::kRunning) {
      r.end_reason = "ego_left";
      r.message = "the ego left the simulation at t = " + std::to_string(session_->time()) + " s";
      return;
    }
    readEgo();
    all = readAll();
    for (const PredictionOutcome& o : predictions_->observe(session_->time(), all))
      recorder_->prediction(o);
    detectCollisions(all);
    const RoadLane& lane = frame_->sectionAt(ego_.road.s).nearestLane(ego_.road.d);
    imposed_->observe(session_->time(), ego_, roadLaneNumber(lane.dCenter, lane.width), all);
    const double gap = record(all);
    snapshots(all, gap, min_gap_seen);
    min_gap_seen = std::min(min_gap_seen, gap);
    if (recorder_->collisions() > 0 && cfg_.episode.stop_on_collision) {
      recorder_->snapshot(session_->time(), "collision", ego_, all);
      r.end_reason = "collision";
      return;
    }
    if (ego_.road.s > route_len - 30.0) {
      r.end_reason = "route_end";
      return;
    }
  }
}

void Episode::snapshots(const std::vector<VehicleInfo>& all, double gap, double min_gap_seen) {
  if (session_->time() >= next_snapshot_ - 1e-9) {
    recorder_->snapshot(session_->time(), "periodic", ego_, all);
    next_snapshot_ += 5.0;
  } else if (gap < min_gap_seen && gap < 10) {
    recorder_->snapshot(session_->time(), "min_gap", ego_, all);
  }
}

void Episode::finish(EpisodeResult& r) {
  std::string failed = recorder_->close();
  if (view_) {
    const std::string view_failed = view_->close();
    if (failed.empty()) failed = view_failed;
  }
  if (!failed.empty() && r.exit_code == 0) {
    r.end_reason = "io_error";
    r.message = failed;
    r.exit_code = 1;
  }
  if (session_) session_->close();
  if (imposed_) recorder_->imposedBraking(imposed_->summary());
  recorder_->writeSummary(r, cfg_, seed_, t_ego_start_);
}

}  // namespace

EpisodeResult runEpisode(const ScenarioConfig& cfg, int seed, const std::string& out_dir,
                         const std::atomic<bool>* interrupted) {
  Episode e(cfg, seed, out_dir, interrupted);
  return e.run();
}

}  // namespace mhgame::sim
