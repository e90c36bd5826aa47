// The episode's outputs and counters (sim/episode_recorder.hpp).
#include "sim/episode_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>

#include "common/config.hpp"
#include "common/version.hpp"
#include "sim/closed_loop.hpp"
#include "sim/scene_io.hpp"
#include "sim/sim_error.hpp"
#include "sim/sumo_version.hpp"

namespace mhgame::sim {

namespace {

nlohmann::json numberOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// steps.csv's optional numbers: std::to_string's six decimals, empty when not finite.
std::string optionalNumber(double v) {
  return std::isfinite(v) ? std::to_string(v) : std::string();
}

}  // namespace

EpisodeRecorder::EpisodeRecorder(const std::string& out_dir, bool record_scenes)
    : out_(out_dir),
      steps_file_(out_dir + "/steps.csv"),
      snaps_file_(out_dir + "/snapshots.csv"),
      replans_file_(out_dir + "/replans.csv"),
      collisions_file_(out_dir + "/collisions.csv"),
      predictions_file_(out_dir + "/predictions.csv"),
      steps_(steps_file_),
      snaps_(snaps_file_),
      replans_csv_(replans_file_),
      collisions_csv_(collisions_file_),
      predictions_csv_(predictions_file_) {
  if (record_scenes) {
    scenes_ = std::make_unique<std::ofstream>(out_ + "/scenes.jsonl");
    if (!*scenes_) throw SimError(SimError::Kind::kInput, "cannot write into " + out_);
  }
  if (!steps_file_ || !snaps_file_ || !replans_file_ || !collisions_file_ || !predictions_file_)
    throw SimError(SimError::Kind::kInput, "cannot write into " + out_);
  predictions_csv_.header({"t", "car", "hypotheses", "p_lane_change", "lane_changed",
                           "ade_most_probable_m", "fde_most_probable_m", "ade_best_m",
                           "fde_best_m"});
  replans_csv_.header({"t", "status", "plan", "players", "warm", "outer_iterations", "lq_solves",
                       "active_constraints", "kkt_residual", "latency_ms", "elastic",
                       "soft_violation", "message"});
  steps_.header({"t",
                 "s",
                 "d",
                 "v_s",
                 "v_d",
                 "x",
                 "y",
                 "heading_deg",
                 "speed",
                 "sumo_speed",
                 "lane",
                 "cmd_x",
                 "cmd_y",
                 "cmd_angle",
                 "cmd_a_s",
                 "cmd_a_d",
                 "gap_ahead",
                 "leader_speed",
                 "gap_behind",
                 "follower_speed",
                 "follower_accel",
                 "plan",
                 "solver_status",
                 "hypotheses"});
  snaps_.header({"t", "why", "id", "s", "d", "length", "width", "is_ego"});
  collisions_csv_.header({"t", "source", "other", "class", "ds", "dd", "ds_before", "dd_before",
                          "ego_v_s", "ego_v_d", "other_v_s", "other_v_d"});
}

void EpisodeRecorder::replan(double t, const RecedingHorizonSolver::Attempt& attempt,
                             const std::string& solve_message, PlanSource plan, size_t players,
                             double latency_ms) {
  const planner::SolveResult& res = attempt.result;
  const std::string status = planner::to_string(res.status);
  if (attempt.warm) ++warm_starts_;
  if (attempt.retried) ++retries_;
  if (attempt.retried && res.status == planner::SolveStatus::Converged) ++retries_converged_;
  if (attempt.elastic) ++elastic_plans_;
  lq_solves_not_taken_ += attempt.other_lq_solves;
  ++status_counts_[status];
  ++plan_counts_[plan];
  // A replan without a solver plan (the previous one kept, or braking) is a fallback; an
  // equilibrium, an accepted feasible plan or an accepted response plan is not.
  const bool no_plan = plan == PlanSource::Previous || plan == PlanSource::Brake;
  no_plan_streak_ = no_plan ? no_plan_streak_ + 1 : 0;
  no_plan_longest_streak_ = std::max(no_plan_longest_streak_, no_plan_streak_);
  if (res.stats.time_over_budget > 0) {
    ++over_budget_;
    over_budget_max_s_ = std::max(over_budget_max_s_, res.stats.time_over_budget);
  }
  latency_ms_.push_back(latency_ms);
  latency_by_players_[static_cast<int>(players)].push_back(latency_ms);
  // The message in one cell that needs no quoting, as replans.csv has always had it.
  std::string message = solve_message;
  for (char& ch : message)
    if (ch == ',' || ch == '\n' || ch == '"') ch = ';';
  replans_csv_.cell(t).cell(status).cell(toString(plan)).cell(players).cell(attempt.warm ? 1 : 0);
  replans_csv_.cell(res.stats.outer_iterations).cell(res.stats.lq_solves);
  replans_csv_.cell(res.stats.active_constraints).cell(res.stats.kkt_residual).cell(latency_ms);
  replans_csv_.cell(attempt.elastic ? 1 : 0).cell(res.verdict.soft_violation);
  replans_csv_.cell(message).endRow();
}

void EpisodeRecorder::scene(double t, const PlannerScene& ps) {
  if (!scenes_) return;
  nlohmann::json line{{"t", t}, {"key", ps.key}, {"scene", sceneToJson(ps.scene)}};
  *scenes_ << line.dump() << '\n';
}

void EpisodeRecorder::step(const StepRow& row) {
  const StepRecord& r = row.record;
  const LaneGaps& lt = row.gaps;
  records_.push_back(r);
  steps_.cell(r.t).cell(r.s).cell(r.d).cell(r.vs).cell(r.vd);
  steps_.cell(row.world.x).cell(row.world.y).cell(navigationDegFromHeading(row.world.heading));
  steps_.cell(row.world.speed).cell(row.sumo_speed).cell(r.laneIndex);
  steps_.cell(row.command.x).cell(row.command.y).cell(row.command.angleDeg);
  steps_.cell(row.accel[1]).cell(row.accel[0]);
  steps_.cell(optionalNumber(lt.gapAhead))
      .cell(lt.leaderId.empty() ? "" : optionalNumber(lt.leaderSpeed))
      .cell(optionalNumber(lt.gapBehind))
      .cell(lt.followerSpeed)
      .cell(lt.followerId.empty() ? "" : optionalNumber(lt.followerAccel));
  steps_.cell(toString(row.plan)).cell(row.solver_status).cell(row.hypotheses).endRow();
}

void EpisodeRecorder::prediction(const PredictionOutcome& o) {
  predictions_csv_.cell(o.t).cell(o.car).cell(o.hypotheses).cell(o.p_lane_change);
  predictions_csv_.cell(o.lane_changed ? 1 : 0).cell(o.ade_most_probable).cell(o.fde_most_probable);
  predictions_csv_.cell(o.ade_best).cell(o.fde_best).endRow();
  addOutcome(predictions_, o);
}

void EpisodeRecorder::snapshot(double t, const std::string& why, const VehicleInfo& ego,
                               const std::vector<VehicleInfo>& all) {
  auto row = [&](const VehicleInfo& v, int is_ego) {
    snaps_.cell(t).cell(why).cell(v.id).cell(v.road.s).cell(v.road.d).cell(v.length);
    snaps_.cell(v.width).cell(is_ego).endRow();
  };
  row(ego, 1);
  for (const auto& v : all)
    if (std::abs(v.road.s - ego.road.s) < 80 && std::abs(v.road.d - ego.road.d) < 12) row(v, 0);
}

CollisionClass EpisodeRecorder::collision(double t, bool ours, const std::string& other_id,
                                          const CollisionStates& at) {
  if (ours)
    ++collisions_ours_;
  else
    ++collisions_sumo_;
  auto body = [](const VehicleInfo& v) {
    return RoadBody{v.road.s, v.road.d, v.road.vs, v.road.vd, v.length, v.width};
  };
  const bool known = at.ego && at.other;
  CollisionPair now, before;
  if (known) {
    now = {body(*at.ego), body(*at.other)};
    before = {at.ego_before ? body(*at.ego_before) : rewound(now.ego, at.step),
              at.other_before ? body(*at.other_before) : rewound(now.other, at.step)};
  }
  const CollisionClass c = known ? classifyCollision(before, now) : CollisionClass::EgoAtFault;
  const auto [it, first] = collided_with_.emplace(other_id, c);
  if (first) ++collisions_;
  // Numbers the record does not have (no geometry) are empty cells.
  auto number = [&](bool have, double v) {
    if (have && std::isfinite(v))
      collisions_csv_.cell(v);
    else
      collisions_csv_.cell("");
  };
  number(true, t);
  collisions_csv_.cell(ours ? "ours" : "sumo").cell(other_id).cell(toString(it->second));
  number(known, now.other.s - now.ego.s);
  number(known, now.other.d - now.ego.d);
  number(known, before.other.s - before.ego.s);
  number(known, before.other.d - before.ego.d);
  number(at.ego, at.ego ? at.ego->road.vs : 0.0);
  number(at.ego, at.ego ? at.ego->road.vd : 0.0);
  number(known, now.other.vs);
  number(known, now.other.vd);
  collisions_csv_.endRow();
  return it->second;
}

void EpisodeRecorder::collision(bool ours, const std::string& other) {
  collision(std::nan(""), ours, other, CollisionStates{});
}

std::string EpisodeRecorder::close() {
  std::string failed;
  const auto closeOne = [&](std::ofstream& f, const char* name) {
    if (!f.is_open()) return;
    f.flush();
    const bool written = static_cast<bool>(f);
    f.close();
    if ((!written || !f) && failed.empty())
      failed = "cannot write " + out_ + "/" + name + " (is the disk full?)";
  };
  closeOne(steps_file_, "steps.csv");
  closeOne(snaps_file_, "snapshots.csv");
  closeOne(replans_file_, "replans.csv");
  closeOne(collisions_file_, "collisions.csv");
  closeOne(predictions_file_, "predictions.csv");
  if (scenes_) closeOne(*scenes_, "scenes.jsonl");
  return failed;
}

nlohmann::json EpisodeRecorder::metricsJson(const ScenarioConfig& cfg) const {
  MetricsConfig mc;
  mc.headwayThreshold = cfg.metrics.headway_threshold_s;
  mc.hardBrakeDecel = cfg.metrics.hard_brake_decel_mps2;
  mc.freeFlowSpeed = cfg.ego.desired_speed;  // each record has its own (StepRow)
  nlohmann::json metrics = toJson(computeMetrics(records_, mc));
  metrics["collisions"] = collisions_;
  metrics["collisions_ours"] = collisions_ours_;
  metrics["collisions_sumo"] = collisions_sumo_;
  // The cars collided with by the class of the contact (sim/collision.hpp classifyCollision).
  int rear_ended = 0, cut_in = 0;
  for (const auto& [id, c] : collided_with_) {
    rear_ended += c == CollisionClass::RearEnded ? 1 : 0;
    cut_in += c == CollisionClass::CutIn ? 1 : 0;
  }
  metrics["collisions_rear_ended"] = rear_ended;
  metrics["collisions_cut_in"] = cut_in;
  metrics["collisions_ego_at_fault"] = collisions_ - rear_ended - cut_in;
  metrics["replans"] = replans_;
  // How the hypotheses predicted the cars (predictions.csv): means over its rows, null without
  // any, and the counts of the lane-change probability's reliability diagram per tenth of P.
  const PredictionSummary ps = finalized(predictions_);
  const bool any = ps.outcomes > 0;
  const double nan = std::nan("");
  metrics["hyp_outcomes"] = ps.outcomes;
  metrics["hyp_lane_changes"] = ps.lane_changes;
  metrics["hyp_ade_most_probable_m"] = numberOrNull(any ? ps.ade_most_probable : nan);
  metrics["hyp_fde_most_probable_m"] = numberOrNull(any ? ps.fde_most_probable : nan);
  metrics["hyp_ade_best_m"] = numberOrNull(any ? ps.ade_best : nan);
  metrics["hyp_fde_best_m"] = numberOrNull(any ? ps.fde_best : nan);
  metrics["hyp_brier"] = numberOrNull(any ? ps.brier : nan);
  metrics["hyp_log_likelihood"] = numberOrNull(any ? ps.log_likelihood : nan);
  for (int b = 0; b < PredictionSummary::kBins; ++b) {
    const auto i = static_cast<std::size_t>(b);
    metrics["hyp_rel_n_" + std::to_string(b)] = ps.bin_count[i];
    metrics["hyp_rel_changed_" + std::to_string(b)] = ps.bin_changed[i];
    metrics["hyp_rel_psum_" + std::to_string(b)] = ps.bin_p_sum[i];
  }
  // What the ego's lane changes made the cars behind it brake (sim/imposed_braking.hpp).
  const ImposedSummary& im = imposed_;
  metrics["imposed_events"] = im.events;
  metrics["imposed_decel_new_max_mps2"] = numberOrNull(im.new_events ? im.decel_new_max : nan);
  metrics["imposed_decel_led_new_max_mps2"] =
      numberOrNull(im.new_events ? im.decel_led_new_max : nan);
  metrics["imposed_decel_old_max_mps2"] = numberOrNull(im.old_events ? im.decel_old_max : nan);
  metrics["imposed_decel_mean_mps2"] = numberOrNull(im.events ? im.decel_mean : nan);
  metrics["imposed_hard_brake_share"] = numberOrNull(im.events ? im.hard_share : nan);
  metrics["imposed_time_loss_s"] = im.time_loss;
  // Where each replan's plan came from (sim/plan_check.hpp); they add up to the replans.
  auto plans = [&](PlanSource p) {
    const auto it = plan_counts_.find(p);
    return it == plan_counts_.end() ? 0 : it->second;
  };
  metrics["plans_equilibrium"] = plans(PlanSource::Equilibrium);
  metrics["plans_feasible"] = plans(PlanSource::Feasible);
  metrics["plans_response"] = plans(PlanSource::Response);
  metrics["plans_previous"] = plans(PlanSource::Previous);
  metrics["plans_brake"] = plans(PlanSource::Brake);
  // Replans without a solver plan (the fallbacks): their share, and the most in a row.
  const int fallbacks = plans(PlanSource::Previous) + plans(PlanSource::Brake);
  metrics["no_plan_share"] =
      numberOrNull(replans_ > 0 ? static_cast<double>(fallbacks) / replans_ : std::nan(""));
  metrics["no_plan_longest_streak"] = no_plan_longest_streak_;
  // With a wall-clock budget (off by default): the replans that overran it, and by how much.
  if (cfg.planner.solver.time_budget_seconds > 0) {
    metrics["replans_over_budget"] = over_budget_;
    metrics["replan_over_budget_max_ms"] = over_budget_max_s_ * 1e3;
  }
  // fallbacks = plans_previous + plans_brake (kept under their earlier names).
  metrics["fallbacks"] = fallbacks;
  metrics["fallbacks_kept_previous"] = plans(PlanSource::Previous);
  metrics["retries"] = retries_;
  metrics["retries_converged"] = retries_converged_;
  metrics["elastic_retries_taken"] = elastic_plans_;
  // With planner.solver_threads 2 this count depends on when each solve stopped the other.
  metrics["lq_solves_not_taken"] = lq_solves_not_taken_;
  metrics["fallbacks_braking"] = plans(PlanSource::Brake);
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
  return metrics;
}

void EpisodeRecorder::writeSummary(EpisodeResult& r, const ScenarioConfig& cfg, int seed,
                                   double t_ego_start) {
  r.latency_ms_by_players = latency_by_players_;
  nlohmann::json statuses = nlohmann::json::object();
  for (const auto& [k, v] : status_counts_) statuses[k] = v;
  nlohmann::json s;
  s["end_reason"] = r.end_reason;
  if (!r.message.empty()) s["message"] = r.message;
  s["seed"] = seed;
  s["variant"] = variantName(cfg.planner.variant);
  s["scenario"] = cfg.name;
  s["metrics"] = metricsJson(cfg);
  s["solver_status_counts"] = statuses;
  s["ego_start_time_s"] = t_ego_start;
  s["versions"] = {{"mhgame", version()}, {"sumo", sumoVersion()}};
  s["config"] = nlohmann::json::parse(config::yamlToJsonText(scenarioToYaml(cfg)));
  r.summary = s;
  const std::string path = out_ + "/summary.json", tmp = path + ".tmp";
  std::ofstream f(tmp);
  f << std::setw(2) << s << '\n';
  f.close();
  std::error_code ec;
  if (f) std::filesystem::rename(tmp, path, ec);
  if (!f || ec) {
    std::filesystem::remove(tmp, ec);
    throw SimError(
        SimError::Kind::kRuntime,
        "cannot write " + path + " (is the disk full?); the episode ended: " + r.end_reason);
  }
}

}  // namespace mhgame::sim
