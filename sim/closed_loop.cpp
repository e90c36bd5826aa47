// The closed-loop episode runner: SUMO <-> scene -> hypotheses -> game -> ego command.
#include "sim/closed_loop.hpp"

#include <libsumo/libsumo.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "common/config.hpp"
#include "common/version.hpp"
#include "planner/solver.hpp"
#include "sim/collision.hpp"
#include "sim/hypotheses.hpp"
#include "sim/receding_solver.hpp"
#include "sim/road_frame_sumo.hpp"
#include "sim/scene.hpp"
#include "sim/scene_io.hpp"
#include "sim/sim_error.hpp"
#include "sim/sumo_session.hpp"
#include "sim/sumo_version.hpp"

namespace mhgame::sim {

namespace fs = std::filesystem;
using planner::Index;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
const char* kEgoId = "ego";
}  // namespace

std::array<double, 4> EgoPlan::at(double t) const {
  if (x.empty()) return {0, 0, 0, 0};
  const double tau_all = std::max(0.0, t - t0);
  const size_t k = static_cast<size_t>(std::floor(tau_all / dt + 1e-9));
  if (k >= u.size()) {
    const auto& xl = x.back();
    const double tau = tau_all - static_cast<double>(u.size()) * dt;
    return {xl[0] + xl[2] * tau, xl[1] + xl[3] * tau, xl[2], xl[3]};
  }
  const double tau = tau_all - static_cast<double>(k) * dt;
  const auto& xk = x[k];
  const auto& uk = u[k];
  return {xk[0] + xk[2] * tau + 0.5 * uk[0] * tau * tau,
          xk[1] + xk[3] * tau + 0.5 * uk[1] * tau * tau, xk[2] + uk[0] * tau, xk[3] + uk[1] * tau};
}

std::array<double, 2> EgoPlan::controlAt(double t) const {
  if (u.empty()) return {0, 0};
  const double tau_all = std::max(0.0, t - t0);
  const size_t k = static_cast<size_t>(std::floor(tau_all / dt + 1e-9));
  return k < u.size() ? u[k] : std::array<double, 2>{0, 0};
}

EgoPlan brakingPlan(double t0, const std::array<double, 4>& x0, double lane_d, double dt, int knots,
                    double decel) {
  EgoPlan p;
  p.t0 = t0;
  p.dt = dt;
  p.source = "brake";
  std::array<double, 4> x = x0;
  p.x.push_back(x);
  for (int k = 0; k < knots; ++k) {
    // Lateral: critically damped PD toward the lane centre; longitudinal: brake to a stop. A car
    // does not slide sideways: the lateral speed stays within 0.3 times the longitudinal one,
    // so the lateral motion ends when the car stops.
    double a_s = -decel;
    if (x[3] + a_s * dt < 0) a_s = -x[3] / dt;
    const double vd_max = 0.3 * (x[3] + a_s * dt);
    const double a_d = std::clamp(std::clamp(-1.0 * (x[0] - lane_d) - 2.0 * x[2], -2.0, 2.0),
                                  (-vd_max - x[2]) / dt, (vd_max - x[2]) / dt);
    x = {x[0] + x[2] * dt + 0.5 * a_d * dt * dt, x[1] + x[3] * dt + 0.5 * a_s * dt * dt,
         x[2] + a_d * dt, x[3] + a_s * dt};
    p.u.push_back({a_d, a_s});
    p.x.push_back(x);
  }
  return p;
}

double fallbackDeceleration(double v_ego, double gap, double v_leader, double min_gap, double least,
                            double max_decel) {
  const double hi = std::max(least, max_decel);
  if (!std::isfinite(gap)) return least;
  const double v_l = std::max(0.0, v_leader);
  const double room = gap - min_gap + v_l * v_l / (2.0 * hi);
  if (gap <= min_gap || room <= 0.0) return hi;
  const double v = std::max(0.0, v_ego);
  return std::clamp(v * v / (2.0 * room), least, hi);
}

BrakingFallback brakingFallback(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                const RoadFrame& frame, const PlannerSection& pc, double window) {
  const RoadSection& sec = frame.sectionAt(ego.road.s);
  const RoadLane* lane = &sec.nearestLane(ego.road.d);
  LaneGaps gaps = corridorGaps(ego, all, lane->dCenter, lane->width, window);
  auto rear_room = [&](const LaneGaps& g) {
    return g.gapBehind - (g.followerSpeed - ego.road.vs) * window;  // +inf without a follower
  };
  if (rear_room(gaps) < pc.follow_min_gap_m) {  // not clear behind: the other lanes it overlaps
    for (const RoadLane& l : sec.lanes) {
      if (&l == lane || ego.road.d + 0.5 * ego.width <= l.dRight() ||
          ego.road.d - 0.5 * ego.width >= l.dLeft())
        continue;
      const LaneGaps g = corridorGaps(ego, all, l.dCenter, l.width, window);
      if (rear_room(g) > rear_room(gaps)) {
        lane = &l;
        gaps = g;
      }
    }
  }
  // A fixed 3 m/s^2 ran into a leader braking for a lane drop (lanedrop seed 4); braking at
  // least 3 m/s^2 with nothing ahead slowed the ego for no reason after failed cold starts.
  const double a_max = -pc.a_long_min;
  BrakingFallback out;
  out.lane_d = lane->dCenter;
  out.decel = fallbackDeceleration(ego.road.vs, gaps.gapAhead, gaps.leaderSpeed,
                                   pc.follow_min_gap_m, pc.fallback_min_decel, a_max);
  // Lane ends are looked for as far as braking at the least deceleration reaches (and 50 m).
  const double v = std::max(0.0, ego.road.vs);
  const double reach = v * v / (2.0 * std::max(pc.fallback_min_decel, 0.5)) + 50.0;
  if (const auto end = laneEndAhead(frame, ego.road.s, lane->dCenter, reach))
    out.decel = std::max(
        out.decel, fallbackDeceleration(ego.road.vs, end->s_end - ego.road.s - 0.5 * ego.length,
                                        0.0, pc.follow_min_gap_m, pc.fallback_min_decel, a_max));
  return out;
}

bool planCutsInFront(const EgoPlan& plan, double t_now, double window, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& cars, const PlannerSection& pc) {
  auto side_by_side = [&](const VehicleInfo& c, double d_ego) {
    return std::abs(c.road.d - d_ego) < 0.5 * (c.width + ego.width);
  };
  // Already behind the ego in its path: a follower it did not cut in front of.
  auto follows_now = [&](const VehicleInfo& c) {
    return c.id == ego.id || (side_by_side(c, ego.road.d) && c.road.s < ego.road.s);
  };
  for (double tau = 0; tau <= window + 1e-9; tau += plan.dt) {
    const auto xe = plan.at(t_now + tau);  // once per knot, as in planIsClear
    for (const auto& c : cars) {
      const double s_c = c.road.s + c.road.vs * tau;
      if (s_c >= xe[1] || !side_by_side(c, xe[0]) || follows_now(c)) continue;
      const double gap = xe[1] - s_c - 0.5 * (ego.length + c.length);
      if (gap < laneChangeRearGap(c.road.vs, xe[3], pc)) return true;
    }
  }
  return false;
}

namespace {

// True if the ego's plan keeps clear of every car's constant-velocity prediction over `horizon`
// seconds (road-aligned boxes, a small margin).
bool planIsClear(const EgoPlan& plan, double t_now, double horizon, const VehicleInfo& ego,
                 const std::vector<VehicleInfo>& cars, double margin) {
  for (double tau = 0; tau <= horizon + 1e-9; tau += plan.dt) {
    const auto xe = plan.at(t_now + tau);
    OrientedBox be{{xe[1], xe[0], 0.0}, ego.length + 2 * margin, ego.width + 2 * margin};
    for (const auto& c : cars) {
      OrientedBox bc{
          {c.road.s + c.road.vs * tau, c.road.d + c.road.vd * tau, 0.0}, c.length, c.width};
      if (overlaps(be, bc)) return false;
    }
  }
  return true;
}

nlohmann::json numberOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

class Episode {
 public:
  Episode(const ScenarioConfig& cfg, int seed, std::string out, const std::atomic<bool>* stop)
      : cfg_(cfg), seed_(seed), out_(std::move(out)), stop_(stop) {}

  EpisodeResult run();

 private:
  void start();
  void insertEgo();
  void stepOnce();
  void replan(const std::vector<VehicleInfo>& all);
  void command();
  /// Reads the ego from SUMO: pose as SUMO has it, velocity as commanded (once commanded).
  void readEgo();
  void applyEvents();
  std::vector<VehicleInfo> readAll();
  void detectCollisions(const std::vector<VehicleInfo>& all);
  void record(const std::vector<VehicleInfo>& all);
  void snapshot(const std::vector<VehicleInfo>& all, const std::string& why);
  void finish(EpisodeResult& r);

  const ScenarioConfig& cfg_;
  int seed_;
  std::string out_;
  const std::atomic<bool>* stop_;
  std::unique_ptr<SumoSession> session_;
  std::optional<RoadFrame> frame_;
  std::ofstream steps_, snaps_, replans_csv_;
  double t_ego_start_ = 0, next_replan_ = 0, next_snapshot_ = 0, s_origin_ = 0;
  double target_d_ = std::numeric_limits<double>::quiet_NaN();
  VehicleInfo ego_;
  bool ego_in_ = false;
  EgoPlan plan_;
  std::optional<RecedingHorizonSolver> rhs_;
  std::unique_ptr<std::ofstream> scenes_;  ///< scenes.jsonl with episode.record_scenes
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
  // Counters.
  int replans_ = 0, fallbacks_ = 0, kept_previous_ = 0, braking_ = 0, warm_starts_ = 0;
  int retries_ = 0, retries_converged_ = 0;  // replans solved again under the retry concept
  long lq_solves_not_taken_ = 0;  // of solves whose result was not taken (timing-dependent)
  std::map<std::string, int> status_counts_;
  std::vector<double> latency_ms_;
  std::map<int, std::vector<double>> latency_by_players_;  // players (ego + replicas) -> ms
  std::vector<StepRecord> records_;
  std::set<std::pair<std::string, std::string>> ours_active_;
  int collisions_ours_ = 0, collisions_sumo_ = 0, collisions_ = 0;
  std::set<std::string> collided_with_;
  CollisionDeduplicator sumo_dedup_;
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
  o.extraArgs = cfg_.sumo.extra_args;
  session_ = std::make_unique<SumoSession>(o);
  // The ego's route must be on the network: fail early with the edge named.
  for (const auto& e : cfg_.ego.route) {
    const auto edges = sumoCall("edge list", [] { return libsumo::Edge::getIDList(); });
    if (std::find(edges.begin(), edges.end(), e) == edges.end())
      throw SimError(SimError::Kind::kInput,
                     "ego.route: edge '" + e + "' is not on the network " + o.netFile);
  }
  session_->addRoute("mhgame_ego_route", cfg_.ego.route);
  frame_ = roadFrameFromSumo(cfg_.ego.route);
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

  steps_.open(out_ + "/steps.csv");
  snaps_.open(out_ + "/snapshots.csv");
  replans_csv_.open(out_ + "/replans.csv");
  if (cfg_.episode.record_scenes) {
    scenes_ = std::make_unique<std::ofstream>(out_ + "/scenes.jsonl");
    if (!*scenes_) throw SimError(SimError::Kind::kInput, "cannot write into " + out_);
  }
  if (!steps_ || !snaps_ || !replans_csv_)
    throw SimError(SimError::Kind::kInput, "cannot write into " + out_);
  replans_csv_ << std::setprecision(9);
  replans_csv_ << "t,status,plan,players,warm,outer_iterations,lq_solves,active_constraints,"
                  "kkt_residual,latency_ms,message\n";
  steps_ << std::setprecision(9);
  snaps_ << std::setprecision(9);
  steps_ << "t,s,d,v_s,v_d,x,y,heading_deg,speed,sumo_speed,lane,"
            "cmd_x,cmd_y,cmd_angle,cmd_a_s,cmd_a_d,"
            "gap_ahead,leader_speed,gap_behind,follower_speed,follower_accel,plan,solver_status,"
            "hypotheses\n";
  snaps_ << "t,why,id,s,d,length,width,is_ego\n";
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
        libsumo::Vehicle::changeLane(e.vehicle, e.lane, e.duration);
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

void Episode::insertEgo() {
  session_->stepUntil(cfg_.ego.depart_time);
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
  ++replans_;
  SceneSelection sc;
  sc.rangeAhead = cfg_.scene.range_ahead_m;
  sc.rangeBehind = cfg_.scene.range_behind_m;
  sc.maxCars = cfg_.scene.max_cars;
  sc.maxLaneOffset = cfg_.scene.max_lane_offset;
  const RoadLane& lane = frame_->sectionAt(ego_.road.s).nearestLane(ego_.road.d);
  auto cars = selectCars(ego_, all, lane.dCenter, lane.width, sc);
  for (auto& c : cars) readLeader(c.info, sc.leaderLookAhead);
  target_d_ = chooseEgoLane(ego_, all, *frame_, cfg_, target_d_);
  PlannerScene ps = buildPlannerScene(ego_, cars, *frame_, cfg_, s_origin_, target_d_);
  std::ostringstream hyp;
  for (const auto& h : ps.agents) hyp << h.car << ':' << h.kind << ':' << h.p << ' ';
  hyp_text_ = hyp.str();

  if (!rhs_) rhs_.emplace(replanProtocol(cfg_.planner));
  // A problem the builder or solver rejects is a failed solve: the fallback keeps the ego
  // safe, and the message is logged.
  RecedingHorizonSolver::Attempt attempt = rhs_->solve(ps.scene, ps.key);
  if (attempt.warm) ++warm_starts_;
  if (attempt.retried) ++retries_;
  if (attempt.retried && attempt.result.status == planner::SolveStatus::Converged)
    ++retries_converged_;
  lq_solves_not_taken_ += attempt.other_lq_solves;
  if (attempt.threw) spdlog::warn("t={:.1f} s: replan failed: {}", t, attempt.result.message);
  const planner::SolveResult& res = attempt.result;
  last_status_ = planner::to_string(res.status);
  if (res.status != planner::SolveStatus::Converged)
    spdlog::debug("t={:.1f} s: {} ({}): outer {} lq {} kkt {:.2e} feas {:.2e} dual {:.2e} warm {}",
                  t, last_status_, res.message, res.stats.outer_iterations, res.stats.lq_solves,
                  res.stats.kkt_residual, res.stats.feasibility, res.stats.dual_violation,
                  attempt.warm);
  ++status_counts_[last_status_];
  // (A problem the builder or solver rejected comes back as NumericalFailure.)
  if (res.status == planner::SolveStatus::Converged) {
    EgoPlan p;
    p.t0 = t;
    p.dt = cfg_.planner.knot_dt;
    p.source = "solve";
    for (const auto& x : res.xs) p.x.push_back({x(0), x(1) + s_origin_, x(2), x(3)});
    for (const auto& u : res.us) p.u.push_back({u(0), u(1)});
    plan_ = std::move(p);
  } else {
    ++fallbacks_;
    // Checked against every car within 300 m, not only the scene's K: a car closing in from
    // behind the scene's range once met a kept plan's lane change (lanedrop seed 4).
    std::vector<VehicleInfo> near;
    for (const auto& c : all)
      if (c.id != ego_.id && std::abs(c.road.s - ego_.road.s) < 300.0) near.push_back(c);
    // The previous plan is kept only while it still covers the checked window (half the
    // horizon) and is clear over it: an old plan is not followed past its end.
    const double window = cfg_.planner.horizon_s * 0.5;
    const bool covers = plan_.covers(t, window);
    // Nor is it kept if it cuts in front of a car closer than that car needs not to brake.
    if (covers && plan_.source != "brake" && planIsClear(plan_, t, window, ego_, near, 0.2) &&
        !(cfg_.planner.kept_plan_rear_gap &&
          planCutsInFront(plan_, t, window, ego_, near, cfg_.planner))) {
      ++kept_previous_;
      plan_.source = "previous";
    } else {
      ++braking_;
      const BrakingFallback fb = brakingFallback(ego_, all, *frame_, cfg_.planner, window);
      plan_ = brakingPlan(
          t, {ego_.road.d, ego_.road.s, ego_.road.vd, ego_.road.vs}, fb.lane_d,
          cfg_.planner.knot_dt,
          static_cast<int>(std::lround(cfg_.planner.horizon_s / cfg_.planner.knot_dt)), fb.decel);
    }
  }
  latency_ms_.push_back(
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count());
  latency_by_players_[static_cast<int>(ps.agents.size()) + 1].push_back(latency_ms_.back());
  // One row per replan: what the solver did and what the ego follows. The scene is recorded
  // after the latency is taken: writing it is not part of the replan.
  std::string message = res.message;
  for (char& ch : message)
    if (ch == ',' || ch == '\n' || ch == '"') ch = ';';
  replans_csv_ << t << ',' << last_status_ << ',' << plan_.source << ',' << ps.agents.size() + 1
               << ',' << (attempt.warm ? 1 : 0) << ',' << res.stats.outer_iterations << ','
               << res.stats.lq_solves << ',' << res.stats.active_constraints << ','
               << res.stats.kkt_residual << ',' << latency_ms_.back() << ',' << message << '\n';
  if (scenes_) {
    nlohmann::json line{{"t", t}, {"key", ps.key}, {"scene", sceneToJson(ps.scene)}};
    *scenes_ << line.dump() << '\n';
  }
  next_replan_ += cfg_.planner.replan_period_s;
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
  const double moved = std::hypot(w.x - ego_.world.x, w.y - ego_.world.y);
  w.heading = turnToward(ego_.world.heading, w.heading, moved / kMinTurnRadius);
  last_cmd_ = toSumoPose({w.x, w.y, w.heading}, cfg_.ego.length);
  session_->moveTo(kEgoId, {w.x, w.y, w.heading}, cfg_.ego.length);
  commanded_ = Commanded{rs.vs, rs.vd, w.speed};
}

void Episode::readEgo() {
  ego_ = readVehicle(kEgoId, *frame_);
  sumo_speed_ = ego_.world.speed;
  if (!commanded_) return;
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
  for (const auto& pr : now) {
    if (!ours_active_.count(pr)) {
      ++collisions_ours_;
      if (collided_with_.insert(pr.second).second) ++collisions_;
      spdlog::warn("t={:.1f} s: collision (own check) between ego and {}", session_->time(),
                   pr.second);
    }
  }
  ours_active_ = now;
  // SUMO's list, de-duplicated; only those involving the ego count for the ego's metrics.
  for (const auto& c : sumo_dedup_.update(session_->collisionsLastStep())) {
    if (c.collider != kEgoId && c.victim != kEgoId) continue;
    ++collisions_sumo_;
    const std::string other = c.collider == kEgoId ? c.victim : c.collider;
    if (collided_with_.insert(other).second) ++collisions_;
  }
}

void Episode::record(const std::vector<VehicleInfo>& all) {
  const RoadLane& lane = frame_->sectionAt(ego_.road.s).nearestLane(ego_.road.d);
  const LaneGaps lt = laneGaps(ego_, all, lane.dCenter, lane.width);
  StepRecord r;
  r.t = session_->time();
  r.s = ego_.road.s;
  r.d = ego_.road.d;
  r.vs = ego_.road.vs;
  r.vd = ego_.road.vd;
  r.speed = ego_.world.speed;
  r.laneIndex = roadLaneNumber(lane.dCenter, lane.width);  // SUMO's index jumps at edge ends
  r.gapAhead = lt.gapAhead;
  r.leaderSpeed = lt.leaderSpeed;
  r.gapBehind = lt.gapBehind;
  r.followerSpeed = lt.followerSpeed;
  r.followerAccel = lt.followerAccel;
  r.freeFlowSpeed = egoSpeedTarget(cfg_, lane);
  records_.push_back(r);
  auto num = [](double v) { return std::isfinite(v) ? std::to_string(v) : std::string(); };
  steps_ << r.t << ',' << r.s << ',' << r.d << ',' << r.vs << ',' << r.vd << ',' << ego_.world.x
         << ',' << ego_.world.y << ',' << navigationDegFromHeading(ego_.world.heading) << ','
         << ego_.world.speed << ',' << sumo_speed_ << ',' << r.laneIndex << ',' << last_cmd_.x
         << ',' << last_cmd_.y << ',' << last_cmd_.angleDeg << ',' << last_accel_[1] << ','
         << last_accel_[0] << ',' << num(lt.gapAhead) << ','
         << (lt.leaderId.empty() ? "" : num(lt.leaderSpeed)) << ',' << num(lt.gapBehind) << ','
         << lt.followerSpeed << ',' << (lt.followerId.empty() ? "" : num(lt.followerAccel)) << ','
         << plan_.source << ',' << last_status_ << ',' << hyp_text_ << '\n';
}

void Episode::snapshot(const std::vector<VehicleInfo>& all, const std::string& why) {
  const double t = session_->time();
  snaps_ << t << ',' << why << ',' << kEgoId << ',' << ego_.road.s << ',' << ego_.road.d << ','
         << ego_.length << ',' << ego_.width << ",1\n";
  for (const auto& v : all)
    if (std::abs(v.road.s - ego_.road.s) < 80 && std::abs(v.road.d - ego_.road.d) < 12)
      snaps_ << t << ',' << why << ',' << v.id << ',' << v.road.s << ',' << v.road.d << ','
             << v.length << ',' << v.width << ",0\n";
}

EpisodeResult Episode::run() {
  EpisodeResult r;
  start();
  try {
    insertEgo();
    double min_gap_seen = kInf;
    const double t_end = t_ego_start_ + cfg_.episode.duration_s;
    const double route_len = frame_->reference().length();
    r.end_reason = "completed";
    while (true) {
      if (stop_ && stop_->load()) {
        r.end_reason = "interrupted";
        break;
      }
      const double t = session_->time();
      if (t >= t_end - 1e-9) break;
      auto all = readAll();
      if (cfg_.planner.variant != Variant::kSumo) {
        if (t >= next_replan_ - 1e-9) replan(all);
        command();
      }
      applyEvents();
      session_->step();
      if (session_->vehicleStatus(kEgoId) != VehicleStatus::kRunning) {
        r.end_reason = "ego_left";
        r.message = "the ego left the simulation at t = " + std::to_string(session_->time()) + " s";
        break;
      }
      readEgo();
      all = readAll();
      detectCollisions(all);
      record(all);
      const double gap = records_.back().gapAhead;
      if (session_->time() >= next_snapshot_ - 1e-9) {
        snapshot(all, "periodic");
        next_snapshot_ += 5.0;
      } else if (gap < min_gap_seen && gap < 10) {
        snapshot(all, "min_gap");
      }
      min_gap_seen = std::min(min_gap_seen, gap);
      if (collisions_ > 0 && cfg_.episode.stop_on_collision) {
        snapshot(all, "collision");
        r.end_reason = "collision";
        break;
      }
      if (ego_.road.s > route_len - 30.0) {
        r.end_reason = "route_end";
        break;
      }
    }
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

void Episode::finish(EpisodeResult& r) {
  steps_.flush();
  snaps_.flush();
  replans_csv_.flush();
  if (scenes_) scenes_->flush();
  if (session_) session_->close();
  MetricsConfig mc;
  mc.headwayThreshold = cfg_.metrics.headway_threshold_s;
  mc.hardBrakeDecel = cfg_.metrics.hard_brake_decel_mps2;
  mc.freeFlowSpeed = cfg_.ego.desired_speed;  // each record has its own (record())
  const EpisodeMetrics m = computeMetrics(records_, mc);
  nlohmann::json metrics = toJson(m);
  metrics["collisions"] = collisions_;
  metrics["collisions_ours"] = collisions_ours_;
  metrics["collisions_sumo"] = collisions_sumo_;
  metrics["replans"] = replans_;
  metrics["fallbacks"] = fallbacks_;
  metrics["fallbacks_kept_previous"] = kept_previous_;
  metrics["retries"] = retries_;
  metrics["retries_converged"] = retries_converged_;
  // With planner.solver_threads 2 this count depends on when each solve stopped the other.
  metrics["lq_solves_not_taken"] = lq_solves_not_taken_;
  metrics["fallbacks_braking"] = braking_;
  metrics["warm_starts"] = warm_starts_;
  metrics["replan_latency_p50_ms"] = numberOrNull(percentile(latency_ms_, 0.5));
  metrics["replan_latency_p95_ms"] = numberOrNull(percentile(latency_ms_, 0.95));
  metrics["replan_latency_max_ms"] =
      numberOrNull(latency_ms_.empty() ? std::nan("")
                                       : *std::max_element(latency_ms_.begin(), latency_ms_.end()));
  // The latency grows with the game's size: the same percentiles per number of players.
  nlohmann::json by_players = nlohmann::json::object();
  for (const auto& [n, v] : latency_by_players_)
    by_players[std::to_string(n)] = {
        {"replans", v.size()},
        {"p50_ms", numberOrNull(percentile(v, 0.5))},
        {"p95_ms", numberOrNull(percentile(v, 0.95))},
        {"max_ms", numberOrNull(*std::max_element(v.begin(), v.end()))}};
  metrics["replan_latency_by_players"] = by_players;
  r.latency_ms_by_players = latency_by_players_;
  nlohmann::json statuses = nlohmann::json::object();
  for (const auto& [k, v] : status_counts_) statuses[k] = v;
  nlohmann::json s;
  s["end_reason"] = r.end_reason;
  if (!r.message.empty()) s["message"] = r.message;
  s["seed"] = seed_;
  s["variant"] = variantName(cfg_.planner.variant);
  s["scenario"] = cfg_.name;
  s["metrics"] = metrics;
  s["solver_status_counts"] = statuses;
  s["ego_start_time_s"] = t_ego_start_;
  s["versions"] = {{"mhgame", version()}, {"sumo", sumoVersion()}};
  s["config"] = nlohmann::json::parse(config::yamlToJsonText(scenarioToYaml(cfg_)));
  std::ofstream f(out_ + "/summary.json");
  f << std::setw(2) << s << '\n';
  r.summary = s;
}

}  // namespace

EpisodeResult runEpisode(const ScenarioConfig& cfg, int seed, const std::string& out_dir,
                         const std::atomic<bool>* interrupted) {
  Episode e(cfg, seed, out_dir, interrupted);
  return e.run();
}

}  // namespace mhgame::sim
