#pragma once
// What the ego follows when a replan's solve gives no plan it may take (neither an equilibrium
// nor an accepted feasible plan, sim/plan_check.hpp): the previous plan while it is
// collision-free against the cars around the ego (constant-velocity check, every car within
// 300 m) and does not cut in front of a car closer than that car's braking gap
// (planCutsInFront), else a braking plan that is checked like a feasible one: on along a started
// lane change or back, or in lane (checkedBrakingPlan). Pure functions of the plan, the ego, the
// cars and the road: no SUMO.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "sim/ego_plan.hpp"
#include "sim/road_frame.hpp"
#include "sim/scenario_config.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

/// A car does not slide sideways: the braking fallback keeps its lateral speed within this times
/// the longitudinal one.
inline constexpr double kLateralSpeedRatio = 0.3;

/// A braking plan from x0 = [d, s, v_d, v_s] at `t0`, `knots` stages of `dt`: it decelerates
/// at `decel` to a stop while a critically damped PD steers toward `lane_d`, with the lateral
/// acceleration within +-`a_lat_max` (planner.a_lat_max) from the present lateral velocity:
/// never a sideways jump. The car brakes along its heading: its lateral speed shrinks in
/// proportion to its longitudinal one (that share of the lateral acceleration is the braking's,
/// not the bound's), so a stopped car has no lateral speed. Nor does it slide sideways: the
/// lateral speed grows only up to 0.3 times the longitudinal one.
EgoPlan brakingPlan(double t0, const std::array<double, 4>& x0, double lane_d, double dt, int knots,
                    double decel, double a_lat_max = 2.0);

/// Deceleration of the braking fallback: `least` (planner.fallback_min_decel), or more if the ego
/// would not stop `min_gap` behind a leader `gap` ahead at `v_leader` that itself brakes at
/// `max_decel` from now on: v^2 / (2 (gap - min_gap + v_leader^2 / (2 max_decel))), at most
/// `max_decel` (also when the gap is already below min_gap). No leader: an infinite gap.
double fallbackDeceleration(double v_ego, double gap, double v_leader, double min_gap, double least,
                            double max_decel);

/// The braking fallback's deceleration in `lane` (of the ego's section): the most that stopping
/// behind that lane's leader (corridorGaps over `window` seconds: a car cutting in counts) or
/// before the end of an ending lane (a standing leader) requires, from fallbackDeceleration with
/// `pc.follow_min_gap_m` and the limit -`pc.a_long_min`; at least `pc.fallback_min_decel`.
double laneBrakingDeceleration(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                               const RoadFrame& frame, const PlannerSection& pc,
                               const RoadLane& lane, double window);

/// The braking fallback of the old rule: the lane it keeps (its centre's lateral offset) and its
/// deceleration. It is the checked fallback's last resort (checkedBrakingPlan), at the hardest
/// deceleration.
struct BrakingFallback {
  double lane_d = 0;
  double decel = 0;
};

/// Lane: the lane nearest the ego's centre, unless its follower (corridorGaps over `window`
/// seconds) would be closer than `pc.follow_min_gap_m` behind after `window` seconds at present
/// speeds; then, of the lanes the ego's body overlaps (two while it straddles a line), the one
/// where that follower is farthest behind. Steering into the nearest lane alone once finished a
/// lane change in front of a car closing at 8 m/s (lanedrop seed 4). Deceleration:
/// laneBrakingDeceleration in that lane.
BrakingFallback brakingFallback(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                const RoadFrame& frame, const PlannerSection& pc, double window);

/// A braking plan the checked fallback may take: toward which lane, how hard, and why.
struct BrakingCandidate {
  enum class Kind {
    FinishLaneChange,  ///< on to the lane the ego moves into (it straddles the line, moving)
    ReturnToLane,      ///< back to the lane a started lane change leaves
    InLane,            ///< no lane change under way: a lane the ego's body overlaps
  };
  Kind kind = Kind::InLane;
  double lane_d = 0;
  double decel = 0;
};

/// The lateral speed (m/s) above which a straddling ego is in a lane change.
inline constexpr double kLaneChangeSpeed = 0.1;

/// The checked fallback's candidates in the order it prefers them. A lane change under way (the
/// ego's body overlaps two lanes, its lateral speed above kLaneChangeSpeed toward the one whose
/// centre is ahead of its own): first the lane it moves into (FinishLaneChange), then the one
/// it leaves (ReturnToLane). Else the lanes its body overlaps, nearest centre first (InLane).
/// In each lane three decelerations: the lane's own (laneBrakingDeceleration, and at least what
/// stopping behind the car ahead in the corridor of the ego's body, as wide as it and where it
/// is now, requires), halfway to the hardest, and the hardest (-pc.a_long_min); duplicates
/// dropped.
std::vector<BrakingCandidate> brakingCandidates(const VehicleInfo& ego,
                                                const std::vector<VehicleInfo>& all,
                                                const RoadFrame& frame, const PlannerSection& pc,
                                                double window);

/// The braking fallback as a checked plan (source Brake) from the ego's present state at `t`
/// over the horizon at knot_dt, lateral motion within planner.a_lat_max (brakingPlan): the first
/// of brakingCandidates that the check of a feasible plan accepts (committedPartIsClear,
/// sim/plan_check.hpp: its committed part clear of every real car within 300 m, and not cutting
/// in front of one); when none passes, brakingFallback's lane at the hardest deceleration. The
/// plan's note says which (replans.csv's message).
EgoPlan checkedBrakingPlan(double t, const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                           const RoadFrame& frame, const PlannerSection& pc);

/// Does the plan, over `window` seconds from `t_now`, put the ego in front of a car it is not
/// in front of now, closer than that car needs not to brake (laneChangeRearGap, Krauss)? The
/// cars move at their present speed along their present lateral offset (their own lateral
/// motion is theirs to answer for); "in front of" means ahead with the bodies overlapping
/// sideways or less than 0.2 m apart. A car already behind the ego in that sense is a follower
/// the plan did not cut in front of; a plan that moves the ego further into
/// its path must still leave it the gap it stops in (rearStoppingGap, no reaction time, no floor;
/// its standstill gap only up to the bumper gap it has now).
/// A kept plan (a failed solve's fallback) that merges in front of a faster car made SUMO brake
/// that car at its emergency 9 m/s^2 (onramp seed 4).
bool planCutsInFront(const EgoPlan& plan, double t_now, double window, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& cars, const PlannerSection& pc);

/// The first thing a check found wrong with a plan: what (`text`, for replans.csv's message,
/// e.g. "within 0.2 m of car a at +1.2 s"), with which car, and when (s after the plan's start).
struct PlanConflict {
  std::string car;
  double tau = 0;
  std::string text;
};
/// planCutsInFront's first cut-in, if any.
std::optional<PlanConflict> cutInConflict(const EgoPlan& plan, double t_now, double window,
                                          const VehicleInfo& ego,
                                          const std::vector<VehicleInfo>& cars,
                                          const PlannerSection& pc);

/// The cars of `all` (not the ego, by id) within `range` metres of the ego along the road: those
/// a kept or feasible plan is checked against. Not only the scene's K: a car closing in from
/// behind the scene's range once met a kept plan's lane change (lanedrop seed 4).
std::vector<VehicleInfo> carsNear(const VehicleInfo& ego, const std::vector<VehicleInfo>& all,
                                  double range = 300.0);

/// Does the plan keep clear of every car's prediction over `horizon` seconds from `t_now`
/// (road-aligned boxes, the ego's grown by `margin` on every side)? Checked once per knot. A car
/// keeps its velocity, or, when it brakes (VehicleInfo::acceleration < 0), its deceleration
/// until it stops (carAlong): a leader braking for a lane drop, predicted at its speed, let an
/// equilibrium follow it 0.6 m behind into a collision (lanedrop seed 4 at prior 0.99).
bool planIsClear(const EgoPlan& plan, double t_now, double horizon, const VehicleInfo& ego,
                 const std::vector<VehicleInfo>& cars, double margin);
/// planIsClear's first overlap, if any.
std::optional<PlanConflict> overlapConflict(const EgoPlan& plan, double t_now, double horizon,
                                            const VehicleInfo& ego,
                                            const std::vector<VehicleInfo>& cars, double margin);

/// A car's distance along the road after `tau` seconds: at its speed, or braking at its present
/// deceleration until it stops (never backwards). Its lateral motion is kept as it is.
double carAlong(const VehicleInfo& c, double tau);

/// The plan after a solve at time `t` that gave none the ego may take (sim/plan_check.hpp):
/// `previous` kept (source Previous) while it covers the checked window (half of
/// planner.horizon_s), is not itself a braking plan, is clear (planIsClear, 0.2 m margin) of
/// every car within 300 m along the road and, with planner.kept_plan_rear_gap, does not cut in
/// front of one (planCutsInFront); else the checked braking plan (checkedBrakingPlan, source
/// Brake). `all` are every other vehicle's states.
EgoPlan fallbackPlan(EgoPlan previous, double t, const VehicleInfo& ego,
                     const std::vector<VehicleInfo>& all, const RoadFrame& frame,
                     const PlannerSection& pc);

}  // namespace mhgame::sim
