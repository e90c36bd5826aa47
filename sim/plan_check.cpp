// The replan's choice of plan and the check of a feasible plan (sim/plan_check.hpp).
#include "sim/plan_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "sim/collision.hpp"
#include "sim/fallback_policy.hpp"

namespace mhgame::sim {

namespace {

bool allFinite(const std::vector<planner::Vector>& vs) {
  return std::all_of(vs.begin(), vs.end(), [](const planner::Vector& v) { return v.allFinite(); });
}

template <size_t N>
bool allFinite(const std::vector<std::array<double, N>>& vs) {
  for (const auto& v : vs)
    for (double e : v)
      if (!std::isfinite(e)) return false;
  return true;
}

}  // namespace

EgoPlan egoPlanFromResult(const planner::SolveResult& res, double t0, double dt, double s_origin,
                          PlanSource source) {
  EgoPlan p;
  p.t0 = t0;
  p.dt = dt;
  p.source = source;
  for (const auto& x : res.xs) p.x.push_back({x(0), x(1) + s_origin, x(2), x(3)});
  for (const auto& u : res.us) p.u.push_back({u(0), u(1)});
  return p;
}

double committedWindow(const EgoPlan& plan, double period, double decel) {
  const double length = plan.endTime() - plan.t0;
  if (plan.empty() || !(decel > 0)) return length;
  const auto x0 = plan.at(plan.t0);
  const auto xp = plan.at(plan.t0 + period);
  const double v = std::max(0.0, xp[3]);
  const double distance = xp[1] - x0[1] + v * v / (2.0 * decel);
  // The first knot at or past the period by which the plan has covered that distance.
  for (size_t k = 0; k < plan.x.size(); ++k) {
    const double tau = plan.dt * static_cast<double>(k);
    if (tau + 1e-9 < period) continue;
    if (plan.x[k][1] - x0[1] >= distance) return std::min(tau, length);
  }
  return length;
}

std::vector<AgentBody> agentBodies(const std::vector<HypothesisInfo>& agents,
                                   const std::vector<VehicleInfo>& all) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<AgentBody> bodies;
  for (const auto& a : agents) {
    const auto it =
        std::find_if(all.begin(), all.end(), [&](const VehicleInfo& v) { return v.id == a.car; });
    bodies.push_back(it == all.end() ? AgentBody{kNaN, kNaN} : AgentBody{it->length, it->width});
  }
  return bodies;
}

namespace {
// clearOfReplicas, saying where it fails: "not finite" / "too short" conflicts have no car.
std::optional<PlanConflict> replicaConflict(const EgoPlan& plan, double window,
                                            const std::vector<planner::Vector>& xs, double s_origin,
                                            const std::vector<AgentBody>& bodies, double ego_length,
                                            double ego_width,
                                            const std::vector<HypothesisInfo>* agents) {
  if (plan.empty() || !std::isfinite(window) || !std::isfinite(s_origin) ||
      !std::isfinite(ego_length) || !std::isfinite(ego_width) || !allFinite(xs))
    return PlanConflict{"", 0.0, "a value of the plan or of the solve is not finite"};
  for (const auto& b : bodies)
    if (!std::isfinite(b.length) || !std::isfinite(b.width))
      return PlanConflict{"", 0.0, "an agent's car is not among the cars"};
  const auto last = static_cast<size_t>(std::ceil(std::max(0.0, window) / plan.dt - 1e-9));
  const auto state_size = static_cast<planner::Index>(4 * (bodies.size() + 1));
  if (last >= xs.size()) return PlanConflict{"", 0.0, "the solve is shorter than the window"};
  for (size_t k = 0; k <= last; ++k) {
    if (xs[k].size() < state_size)
      return PlanConflict{"", 0.0, "the solve has fewer agents than the scene"};
    const auto xe = plan.at(plan.t0 + plan.dt * static_cast<double>(k));
    const OrientedBox be{{xe[1], xe[0], 0.0}, ego_length, ego_width};
    for (size_t i = 0; i < bodies.size(); ++i) {
      const auto b = static_cast<planner::Index>(4 * (i + 1));
      const OrientedBox bi{
          {xs[k](b + 1) + s_origin, xs[k](b), 0.0}, bodies[i].length, bodies[i].width};
      if (overlaps(be, bi)) {
        const std::string car = agents && i < agents->size() ? (*agents)[i].car : "";
        char at[32];
        std::snprintf(at, sizeof at, " at +%.1f s", plan.dt * static_cast<double>(k));
        return PlanConflict{car, plan.dt * static_cast<double>(k),
                            "crosses the predicted path of " +
                                (car.empty() ? "agent " + std::to_string(i + 1) : "car " + car) +
                                at};
      }
    }
  }
  return std::nullopt;
}
}  // namespace

bool clearOfReplicas(const EgoPlan& plan, double window, const std::vector<planner::Vector>& xs,
                     double s_origin, const std::vector<AgentBody>& bodies, double ego_length,
                     double ego_width) {
  return !replicaConflict(plan, window, xs, s_origin, bodies, ego_length, ego_width, nullptr);
}

namespace {
// Over the committed window of `plan`: clear of every car within 300 m (planIsClear, 0.2 m
// margin) and, with `rear_gap`, not cutting in front of one (planCutsInFront).
std::optional<PlanConflict> committedCheck(const EgoPlan& plan, const VehicleInfo& ego,
                                           const std::vector<VehicleInfo>& all,
                                           const PlannerSection& pc, bool rear_gap) {
  if (plan.empty() || !allFinite(plan.x) || !allFinite(plan.u))
    return PlanConflict{"", 0.0, "the plan is empty or not finite"};
  const double window = committedWindow(plan, pc.replan_period_s, -pc.a_long_min);
  const std::vector<VehicleInfo> near = carsNear(ego, all);
  if (auto c = overlapConflict(plan, plan.t0, window, ego, near, 0.2)) return c;
  if (rear_gap) return cutInConflict(plan, plan.t0, window, ego, near, pc);
  return std::nullopt;
}
}  // namespace

bool committedPartIsClearOfCars(const EgoPlan& plan, const VehicleInfo& ego,
                                const std::vector<VehicleInfo>& all, const PlannerSection& pc) {
  return !committedCheck(plan, ego, all, pc, false);
}

bool committedPartIsClear(const EgoPlan& plan, const VehicleInfo& ego,
                          const std::vector<VehicleInfo>& all, const PlannerSection& pc) {
  return !committedCheck(plan, ego, all, pc, pc.kept_plan_rear_gap);
}

double committedSoftViolation(const planner::SolveResult& res, const EgoPlan& plan,
                              const PlannerSection& pc) {
  const auto& by_knot = res.verdict.soft_violation_knots;
  if (by_knot.size() != res.xs.size() || res.xs.empty() || plan.empty())
    return res.verdict.soft_violation;
  // The committed window of the plan (its speed profile), in knots, rounded up.
  const double window = committedWindow(plan, pc.replan_period_s, -pc.a_long_min);
  const auto last =
      std::min(by_knot.size() - 1, static_cast<size_t>(std::ceil(window / pc.knot_dt - 1e-9)));
  return *std::max_element(by_knot.begin(), by_knot.begin() + static_cast<long>(last) + 1);
}

namespace {
std::optional<PlanConflict> feasibleConflict(const EgoPlan& plan, const planner::SolveResult& res,
                                             const std::vector<HypothesisInfo>& agents,
                                             double s_origin, const VehicleInfo& ego,
                                             const std::vector<VehicleInfo>& all,
                                             const PlannerSection& pc) {
  if (plan.empty() || !allFinite(plan.x) || !allFinite(plan.u) || !allFinite(res.xs) ||
      !allFinite(res.us))
    return PlanConflict{"", 0.0, "the plan is empty or not finite"};
  const double window = committedWindow(plan, pc.replan_period_s, -pc.a_long_min);
  if (auto c = replicaConflict(plan, window, res.xs, s_origin, agentBodies(agents, all), ego.length,
                               ego.width, &agents))
    return c;
  return committedCheck(plan, ego, all, pc, pc.kept_plan_rear_gap);
}
}  // namespace

bool feasiblePlanIsClear(const EgoPlan& plan, const planner::SolveResult& res,
                         const std::vector<HypothesisInfo>& agents, double s_origin,
                         const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                         const PlannerSection& pc) {
  return !feasibleConflict(plan, res, agents, s_origin, ego, all, pc);
}

namespace {
// The one judgement behind solverPlan and responsePlan (see the header), with the reason of a
// rejection.
PlanJudgement judge(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                    double s_origin, double t, const VehicleInfo& ego,
                    const std::vector<VehicleInfo>& all, const PlannerSection& pc, bool response) {
  // An equilibrium of an elastic game that breaks a soft row is not one of the hard game: it
  // is a least-violation plan, taken only if the check accepts it (planner.elastic_weight).
  const bool soft_rows_hold = res.verdict.soft_violation <= kSoftRowTolerance;
  const bool converged = res.status == planner::SolveStatus::Converged;
  const bool equilibrium = !response && converged && soft_rows_hold;
  const bool feasible = response ? converged || res.verdict.primal_feasible
                                 : pc.take_feasible_plans && res.verdict.primal_feasible;
  if (!equilibrium && !feasible) return {};  // nothing to check
  if (res.xs.empty()) return {{}, "the solve returned no trajectory"};
  EgoPlan p = egoPlanFromResult(res, t, pc.knot_dt, s_origin,
                                equilibrium ? PlanSource::Equilibrium
                                : response  ? PlanSource::Response
                                            : PlanSource::Feasible);
  std::optional<PlanConflict> c;
  if (equilibrium) {  // checked against the real cars (planner.check_equilibria)
    if (pc.check_equilibria) c = committedCheck(p, ego, all, pc, false);
  } else {
    // Nor one that, over the part of it the ego is committed to, breaks them by more than its
    // start forces, plus a bound (planner.elastic_max_added_violation_m).
    const double added =
        soft_rows_hold ? 0.0
                       : committedSoftViolation(res, p, pc) - res.verdict.soft_violation_start;
    if (added > pc.elastic_max_added_violation_m) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "adds %.2f m to the violation its start forces", added);
      return {{}, buf};
    }
    c = feasibleConflict(p, res, agents, s_origin, ego, all, pc);
  }
  if (c) return {{}, c->text};
  return {std::move(p), ""};
}
}  // namespace

PlanJudgement judgeSolverPlan(const planner::SolveResult& res,
                              const std::vector<HypothesisInfo>& agents, double s_origin, double t,
                              const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                              const PlannerSection& pc) {
  return judge(res, agents, s_origin, t, ego, all, pc, false);
}

PlanJudgement judgeResponsePlan(const planner::SolveResult& res,
                                const std::vector<HypothesisInfo>& agents, double s_origin,
                                double t, const VehicleInfo& ego,
                                const std::vector<VehicleInfo>& all, const PlannerSection& pc) {
  return judge(res, agents, s_origin, t, ego, all, pc, true);
}

EgoPlan solverPlan(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                   double s_origin, double t, const VehicleInfo& ego,
                   const std::vector<VehicleInfo>& all, const PlannerSection& pc) {
  return judge(res, agents, s_origin, t, ego, all, pc, false).plan;
}

EgoPlan responsePlan(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                     double s_origin, double t, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& all, const PlannerSection& pc) {
  return judge(res, agents, s_origin, t, ego, all, pc, true).plan;
}

EgoPlan choosePlan(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                   double s_origin, EgoPlan previous, double t, const VehicleInfo& ego,
                   const std::vector<VehicleInfo>& all, const RoadFrame& frame,
                   const PlannerSection& pc) {
  EgoPlan p = solverPlan(res, agents, s_origin, t, ego, all, pc);
  return p.empty() ? fallbackPlan(std::move(previous), t, ego, all, frame, pc) : p;
}

}  // namespace mhgame::sim
