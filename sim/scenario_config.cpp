// YAML binding and validation of closed-loop scenarios.
#include "sim/scenario_config.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <type_traits>

#include "common/config.hpp"

namespace mhgame::sim {

using config::Above;
using config::Need;
using config::NoCheck;
using config::OneOf;
using config::Range;

namespace {
const Range<double> kPos{0.0, 1e7};
const Range<double> kWeight{0.0, 1e9};
}  // namespace

template <class V>
void describe(V& v, SumoSection& c) {
  v("network", c.network, NoCheck{}, Need::kRequired);
  v("routes", c.routes);
  v("step_length", c.step_length, Range<double>{0.001, 1.0});
  v("seed", c.seed, Range<int>{0, 2147483647});
  v("fcd_output", c.fcd_output);
  v("collision_output", c.collision_output);
  v("lateral_resolution", c.lateral_resolution, Range<double>{0.0, 5.0});
  v("traffic_mix", c.traffic_mix,
    OneOf<TrafficMix>{{{"standard", TrafficMix::kStandard},
                       {"cooperative", TrafficMix::kCooperative},
                       {"uncooperative", TrafficMix::kUncooperative},
                       {"varied", TrafficMix::kVaried}}});
  v("extra_args", c.extra_args);
  if constexpr (std::is_same_v<V, config::Reader>) {
    if (c.lateral_resolution > 0.0 && c.lateral_resolution < 0.1) {
      std::ostringstream m;
      m << "expected 0 (off: one car per lane, lane changes in one step) or a value in [0.1, 5] "
           "m, got "
        << c.lateral_resolution << " (each lane would have more than 30 sublanes)";
      v.failHere("lateral_resolution", m.str());
    }
    for (const std::string& a : c.extra_args)
      if (a == "--lateral-resolution")
        v.failHere("extra_args",
                   "sets --lateral-resolution, which sumo.lateral_resolution already passes: "
                   "set sumo.lateral_resolution instead (0 turns the sublane model off)");
  }
}

template <class V>
void describe(V& v, EgoSection& c) {
  v("route", c.route, Need::kRequired);
  v("depart_lane", c.depart_lane);
  v("depart_pos", c.depart_pos, kPos);
  v("depart_time", c.depart_time, kPos);
  v("depart_speed", c.depart_speed, Range<double>{0.0, 70.0});
  v("desired_speed", c.desired_speed, Above<double>{0.0, 70.0});
  v("length", c.length, Above<double>{0.0, 30.0});
  v("width", c.width, Above<double>{0.0, 5.0});
  v("target_lane", c.target_lane, Range<int>{0, 10});
  v("respect_speed_limit", c.respect_speed_limit);
  v("anticipate_speed_limits", c.anticipate_speed_limits);
  v("speed_limit_margin_s", c.speed_limit_margin_s, Range<double>{0.0, 10.0});
  if constexpr (std::is_same_v<V, config::Reader>) {
    if (c.route.empty()) v.failHere("route", "the ego's route needs at least one edge");
  }
}

template <class V>
void describe(V& v, ScriptedVehicle& c) {
  v("id", c.id, NoCheck{}, Need::kRequired);
  v("route", c.route, Need::kRequired);
  v("type", c.type);
  v("depart_lane", c.depart_lane);
  v("depart_pos", c.depart_pos, kPos);
  v("depart_time", c.depart_time, kPos);
  v("depart_speed", c.depart_speed, Range<double>{0.0, 70.0});
  v("max_speed", c.max_speed, Above<double>{0.0, 70.0});
}

template <class V>
void describe(V& v, ScriptedEvent& c) {
  v("time", c.time, kPos, Need::kRequired);
  v("vehicle", c.vehicle, NoCheck{}, Need::kRequired);
  v("action", c.action, NoCheck{});
  v("lane", c.lane, Range<int>{0, 10});
  v("duration", c.duration, Above<double>{0.0, 1e4});
  if constexpr (std::is_same_v<V, config::Reader>) {
    if (c.action != "change_lane" && c.action != "overlap_ego")
      v.failHere("action", "expected one of change_lane, overlap_ego, got '" + c.action + "'");
  }
}

template <class V>
void describe(V& v, EpisodeSection& c) {
  v("duration_s", c.duration_s, Above<double>{0.0, 1e6});
  v("stop_on_collision", c.stop_on_collision);
  v("insert_timeout_s", c.insert_timeout_s, Above<double>{0.0, 1e5});
  v("record_scenes", c.record_scenes);
  v("view", c.view);
  v.list("vehicles", c.vehicles);
  v.list("events", c.events);
}

template <class V>
void describe(V& v, PlannerSection& c) {
  v("variant", c.variant,
    OneOf<Variant>{{{"game", Variant::kGame},
                    {"ignore", Variant::kIgnore},
                    {"cautious", Variant::kCautious},
                    {"predict_then_plan", Variant::kPredictThenPlan},
                    {"sumo", Variant::kSumo}}});
  v("horizon_s", c.horizon_s, Above<double>{0.0, 60.0});
  v("knot_dt", c.knot_dt, Above<double>{0.0, 5.0});
  v("replan_period_s", c.replan_period_s, Above<double>{0.0, 60.0});
  describeSolverFields(v, c.solver);
  v("retry_stage_equilibrium", c.retry_stage_equilibrium,
    OneOf<RetryConcept>{{{"other", RetryConcept::kOther},
                         {"none", RetryConcept::kNone},
                         {"nash", RetryConcept::kNash},
                         {"constraint_preserving", RetryConcept::kConstraintPreserving}}});
  v("retry_max_lq_solves", c.retry_max_lq_solves, Range<int>{0, 10000000});
  v("retry_sticky", c.retry_sticky);
  v("retry_choice", c.retry_choice,
    OneOf<RetryChoice>{{{"on_failure", RetryChoice::kOnFailure},
                        {"fewest_lq_solves", RetryChoice::kFewestLqSolves}}});
  v("solver_threads", c.solver_threads, Range<int>{1, 2});
  v("accel_lat_weight", c.accel_lat_weight, Above<double>{0.0, 1e9});
  v("accel_long_weight", c.accel_long_weight, Above<double>{0.0, 1e9});
  v("speed_weight", c.speed_weight, kWeight);
  v("lane_weight", c.lane_weight, kWeight);
  v("v_min", c.v_min, Range<double>{0.0, 70.0});
  v("v_max", c.v_max, Above<double>{0.0, 70.0});
  v("a_long_min", c.a_long_min, Range<double>{-20.0, 0.0});
  v("a_long_max", c.a_long_max, Range<double>{0.0, 20.0});
  v("a_lat_max", c.a_lat_max, Above<double>{0.0, 20.0});
  v("follow_headway_s", c.follow_headway_s, Range<double>{0.0, 10.0});
  v("follow_min_gap_m", c.follow_min_gap_m, Range<double>{0.0, 100.0});
  v("follow_recovery_mps", c.follow_recovery_mps, Range<double>{0.0, 100.0});
  v("lane_change_rear_headway_s", c.lane_change_rear_headway_s, Range<double>{0.0, 10.0});
  v("lane_change_rear_decel_mps2", c.lane_change_rear_decel_mps2, Above<double>{0.0, 20.0});
  v("lane_change_rear_standstill_m", c.lane_change_rear_standstill_m, Range<double>{0.0, 100.0});
  v("lane_change_rear_gap_min_m", c.lane_change_rear_gap_min_m, Range<double>{0.0, 1000.0});
  v("rear_gap_in_game", c.rear_gap_in_game);
  v("kept_plan_rear_gap", c.kept_plan_rear_gap);
  v("fallback_min_decel", c.fallback_min_decel, Range<double>{0.0, 20.0});
  v("take_feasible_plans", c.take_feasible_plans);
  v("check_equilibria", c.check_equilibria);
  v("response_plans", c.response_plans);
  v("road_edge_margin", c.road_edge_margin, Range<double>{0.0, 5.0});
  v("lane_end_margin", c.lane_end_margin, Range<double>{0.0, 5.0});
  v("lane_end_funnel_s", c.lane_end_funnel_s, Above<double>{0.0, 100.0});
  v("safety_margin", c.safety_margin, Range<double>{0.0, 10.0});
  v("collision_recovery_s", c.collision_recovery_s, Range<double>{0.0, 100.0});
  v("elastic_weight", c.elastic_weight, Range<double>{0.0, 1e9});
  v("elastic_max_added_violation_m", c.elastic_max_added_violation_m, Range<double>{0.0, 1e6});
  v("follow_guess", c.follow_guess);
  v("lane_change_guess", c.lane_change_guess);
  v("collision_hull", c.collision_hull);
  v("circles_per_car", c.circles_per_car, Range<int>{1, 8});
  v("circle_slack", c.circle_slack, Above<double>{0.0, 10.0});
  v("keep_right", c.keep_right);
  v("responsibility", c.responsibility,
    OneOf<Responsibility>{{{"traffic_rules", Responsibility::kTrafficRules},
                           {"replicas", Responsibility::kReplicas}}});
  if constexpr (std::is_same_v<V, config::Reader>) {
    if (c.v_min >= c.v_max) v.failHere("v_min", "v_min must be below v_max");
    if (c.knot_dt > c.horizon_s) v.failHere("knot_dt", "knot_dt must not exceed horizon_s");
    if (c.retry_sticky && c.retry_choice == RetryChoice::kFewestLqSolves)
      v.failHere("retry_sticky",
                 "retry_sticky needs retry_choice on_failure (fewest_lq_solves solves both)");
  }
}

template <class V>
void describe(V& v, SceneSection& c) {
  v("range_ahead_m", c.range_ahead_m, Range<double>{0.0, 1e4});
  v("range_behind_m", c.range_behind_m, Range<double>{0.0, 1e4});
  v("max_cars", c.max_cars, Range<int>{0, 20});
  v("max_lane_offset", c.max_lane_offset, Range<int>{0, 5});
}

template <class V>
void describe(V& v, HypothesesSection& c) {
  v("lane_change_prior", c.lane_change_prior, Range<double>{0.001, 0.999});
  v("speed_hypotheses", c.speed_hypotheses);
  v("braking_lookahead_s", c.braking_lookahead_s, Range<double>{0.0, 30.0});
  v("speed_priors", c.speed_priors, 3);
  v("politeness", c.politeness, Range<double>{0.0, 1000.0});
  v("politeness_keep", c.politeness_keep, Range<double>{0.0, 1000.0});
  v("politeness_lane_change", c.politeness_lane_change, Range<double>{0.0, 1000.0});
  v("politeness_yield", c.politeness_yield, Range<double>{0.0, 1000.0});
  v("politeness_lane_choice", c.politeness_lane_choice);
  v("yield_hypotheses", c.yield_hypotheses);
  v("yield_prior", c.yield_prior, Range<double>{0.001, 0.999});
  v("belief", c.belief,
    OneOf<BeliefMode>{{{"fixed", BeliefMode::kFixed}, {"bayes", BeliefMode::kBayes}}});
  v("belief_noise_m", c.belief_noise_m, Above<double>{0.0, 100.0});
  v("belief_noise_mps", c.belief_noise_mps, Above<double>{0.0, 100.0});
  v("belief_floor", c.belief_floor, Range<double>{0.0001, 0.2});
  v("control_lat_weight", c.control_lat_weight, Above<double>{0.0, 1e9});
  v("control_long_weight", c.control_long_weight, Above<double>{0.0, 1e9});
  v("speed_weight", c.speed_weight, kWeight);
  v("lane_weight", c.lane_weight, kWeight);
  if constexpr (std::is_same_v<V, config::Reader>) {
    double sum = 0;
    for (double s : c.speed_priors) {
      if (!(s > 0)) v.failHere("speed_priors", "every share must be > 0");
      sum += s;
    }
    if (std::abs(sum - 1.0) > 1e-9) v.failHere("speed_priors", "the shares must sum to 1");
  }
}

template <class V>
void describe(V& v, MetricsSection& c) {
  v("headway_threshold_s", c.headway_threshold_s, Above<double>{0.0, 100.0});
  v("hard_brake_decel_mps2", c.hard_brake_decel_mps2, Above<double>{0.0, 100.0});
}

template <class V>
void describe(V& v, ScenarioConfig& c) {
  v("name", c.name);
  v("description", c.description);
  v.section("sumo", c.sumo, Need::kRequired);
  v.section("ego", c.ego, Need::kRequired);
  v.section("episode", c.episode);
  v.section("planner", c.planner);
  v.section("scene", c.scene);
  v.section("hypotheses", c.hypotheses);
  v.section("metrics", c.metrics);
  if constexpr (std::is_same_v<V, config::Reader>) {
    // Replans happen at SUMO steps: a period below one step, or between two multiples of it,
    // would silently become another period.
    const double steps = c.planner.replan_period_s / c.sumo.step_length;
    if (steps < 1.0 - 1e-9 || std::abs(steps - std::round(steps)) > 1e-6 * std::max(1.0, steps)) {
      std::ostringstream m;
      m << "must be a whole multiple of sumo.step_length (" << c.sumo.step_length
        << " s), at least one step; got " << c.planner.replan_period_s << " s";
      v.failAt("planner.replan_period_s", m.str());
    }
  }
}

std::string ScenarioConfig::resolve(const std::string& path) const {
  if (path.empty() || path[0] == '/' || base_dir.empty()) return path;
  return base_dir + "/" + path;
}

ScenarioConfig loadScenario(const std::string& path, const std::vector<std::string>& overrides) {
  ScenarioConfig c = config::load<ScenarioConfig>(path, overrides);
  const auto slash = path.find_last_of('/');
  c.base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
  return c;
}

std::string scenarioToYaml(const ScenarioConfig& c) {
  return config::toYaml(c);
}

const char* variantName(Variant v) {
  switch (v) {
    case Variant::kGame:
      return "game";
    case Variant::kIgnore:
      return "ignore";
    case Variant::kCautious:
      return "cautious";
    case Variant::kPredictThenPlan:
      return "predict_then_plan";
    case Variant::kSumo:
      return "sumo";
  }
  return "?";
}

}  // namespace mhgame::sim
