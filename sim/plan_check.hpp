#pragma once
// Which plan the ego follows after a replan, and the independent check a solver plan that is
// not an equilibrium must pass first. In order of preference:
// 1. equilibrium: the solve converged and breaks no soft row (PlanSource::Equilibrium);
// 2. feasible: the solve did not converge, or converged to a plan that breaks soft rows (an
//    elastic game's least-violation plan, verdict.soft_violation), but the iterate it returned
//    (its best, least violation then least KKT residual) satisfies every constraint as posed
//    (verdict.primal_feasible) and feasiblePlanIsClear accepts it (PlanSource::Feasible);
// 3. response (planner.response_plans, the closed loop's, sim/closed_loop.cpp): the ego's best
//    response to the cars' constant-velocity predictions, solved as the predict-then-plan scene
//    (the ego owns every collision row; no replica can yield), checked as a feasible plan
//    (responsePlan; PlanSource::Response);
// 4. previous / brake: the fallback policy (sim/fallback_policy.hpp, fallbackPlan).
// Pure functions of the solve result, the scene's agents, the cars and the road: no SUMO.
#include <string>
#include <vector>

#include "planner/solver.hpp"
#include "sim/ego_plan.hpp"
#include "sim/hypotheses.hpp"
#include "sim/road_frame.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

/// A soft row broken by less than this (m, or m/s for a speed bound) counts as holding: the
/// quadratic penalty breaks a binding row by its multiplier over twice the weight.
inline constexpr double kSoftRowTolerance = 0.01;

/// The ego's plan in a solve result: agent 0's block of xs and us (the game's p_long is
/// measured from `s_origin`), knots every `dt` from `t0`.
EgoPlan egoPlanFromResult(const planner::SolveResult& res, double t0, double dt, double s_origin,
                          PlanSource source);

/// The part of `plan` (from its first knot) the ego is committed to: it follows the plan for
/// `period` seconds (until the next replan) and then, at the worst, brakes at `decel` from the
/// speed the plan has then. The time the plan takes to cover that distance, s(period) - s(0) +
/// v(period)^2 / (2 decel), at least `period` and at most the plan's length.
double committedWindow(const EgoPlan& plan, double period, double decel);

/// The largest soft-row violation of a solve's result (verdict.soft_violation_knots) over the
/// committed window of its ego plan `plan` (committedWindow with planner.replan_period_s and
/// a_long_min); the result's soft violation when it has no per-knot figures. Beyond that window
/// the plan is solved again before the ego gets there.
double committedSoftViolation(const planner::SolveResult& res, const EgoPlan& plan,
                              const PlannerSection& pc);

/// Length and width of the body of each agent of the game after the ego: `agents[i]` (agent i+1)
/// has its car's size from `all`, found by id. An agent whose car is not in `all` gets a
/// non-finite size (which the check rejects).
struct AgentBody {
  double length = 0;
  double width = 0;
};
std::vector<AgentBody> agentBodies(const std::vector<HypothesisInfo>& agents,
                                   const std::vector<VehicleInfo>& all);

/// Does the ego's `plan` keep clear of the predicted trajectory of every other agent of the game
/// in `xs` (agent i's state [p_lat, p_long, v_lat, v_long] is block 4 i of every knot, p_long
/// measured from `s_origin`, knot k at plan.t0 + k plan.dt) over `window` seconds from the
/// plan's start? Road-aligned boxes of the real sizes (the ego's `ego_length` x `ego_width`,
/// the agents' `bodies`) must not overlap at any knot within the window (the first knot at or
/// past its end included). False on a non-finite value anywhere in xs or the sizes, or when xs
/// has fewer knots or a shorter state than the window and the bodies need.
bool clearOfReplicas(const EgoPlan& plan, double window, const std::vector<planner::Vector>& xs,
                     double s_origin, const std::vector<AgentBody>& bodies, double ego_length,
                     double ego_width);

/// committedPartIsClear without the rear-gap rule: the committed window clear of every real car
/// within 300 m (planIsClear's prediction, 0.2 m margin). The check of an equilibrium
/// (planner.check_equilibria): a lane change in front of a car is the game's to judge.
bool committedPartIsClearOfCars(const EgoPlan& plan, const VehicleInfo& ego,
                                const std::vector<VehicleInfo>& all, const PlannerSection& pc);

/// The check against the real traffic of a plan `plan` that starts now (plan.t0), shared by a
/// feasible plan and the braking fallback: over its committed window (committedWindow with
/// planner.replan_period_s and the fallback's hardest deceleration, -planner.a_long_min) it is
/// clear of every real car of `all` within 300 m along the road under constant velocity
/// (planIsClear, 0.2 m margin) and, with planner.kept_plan_rear_gap, does not cut in front of one
/// (planCutsInFront). False on an empty plan or a non-finite value in it.
bool committedPartIsClear(const EgoPlan& plan, const VehicleInfo& ego,
                          const std::vector<VehicleInfo>& all, const PlannerSection& pc);

/// The independent check of a feasible, non-equilibrium plan `plan` (from `res`, starting now)
/// over its committed window (committedWindow with planner.replan_period_s and the fallback's
/// hardest deceleration, -planner.a_long_min): clear of every replica's predicted trajectory in
/// `res` (clearOfReplicas, `agents` naming their cars) and of the real cars (committedPartIsClear).
/// False on a non-finite value in the plan or in res.xs / res.us.
bool feasiblePlanIsClear(const EgoPlan& plan, const planner::SolveResult& res,
                         const std::vector<HypothesisInfo>& agents, double s_origin,
                         const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                         const PlannerSection& pc);

/// The plan the ego follows after the replan at time `t` whose solve gave `res` (the file
/// comment's order): the equilibrium, else the accepted feasible plan, else
/// fallbackPlan(previous, ...). `agents` and `s_origin` are the planner scene's.
/// Steps 1 and 2 of the order above: the solve's plan the ego may take, or an empty plan.
EgoPlan solverPlan(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                   double s_origin, double t, const VehicleInfo& ego,
                   const std::vector<VehicleInfo>& all, const PlannerSection& pc);

/// The plan of the ego's best response to the cars' constant-velocity predictions (`res`, a
/// solve of the predict-then-plan scene whose agents are `agents`), or an empty plan: taken, as
/// PlanSource::Response, when that solve converged or returned a feasible iterate, its soft rows
/// break no more than a feasible elastic plan may (solverPlan's bound), and feasiblePlanIsClear
/// accepts it (the predictions, the real cars, the rear-gap rule).
EgoPlan responsePlan(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                     double s_origin, double t, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& all, const PlannerSection& pc);

/// A judged solve: the plan the ego may take (solverPlan's or responsePlan's), or an empty plan
/// and why the check rejected it: its first conflict ("within 0.2 m of car a at +1.2 s",
/// "crosses the predicted path of car b at +0.8 s", "cuts in front of car c ...", "adds 0.30 m
/// to the violation its start forces"), for replans.csv's message. Empty plan and empty reason:
/// nothing to check (neither an equilibrium nor a feasible iterate the rules would take).
struct PlanJudgement {
  EgoPlan plan;
  std::string rejection;
};
PlanJudgement judgeSolverPlan(const planner::SolveResult& res,
                              const std::vector<HypothesisInfo>& agents, double s_origin, double t,
                              const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                              const PlannerSection& pc);
PlanJudgement judgeResponsePlan(const planner::SolveResult& res,
                                const std::vector<HypothesisInfo>& agents, double s_origin,
                                double t, const VehicleInfo& ego,
                                const std::vector<VehicleInfo>& all, const PlannerSection& pc);

/// The order above: solverPlan, else fallbackPlan.
EgoPlan choosePlan(const planner::SolveResult& res, const std::vector<HypothesisInfo>& agents,
                   double s_origin, EgoPlan previous, double t, const VehicleInfo& ego,
                   const std::vector<VehicleInfo>& all, const RoadFrame& frame,
                   const PlannerSection& pc);

}  // namespace mhgame::sim
