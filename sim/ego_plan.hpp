#pragma once
// The plan the ego follows between replans, and where it came from.
#include <array>
#include <string>
#include <vector>

namespace mhgame::sim {

/// Where the ego's plan comes from, in the closed loop's order of preference
/// (sim/plan_check.hpp): the replan's equilibrium (a converged solve), the best feasible plan of
/// a solve that did not converge (accepted by the independent check, sim/plan_check.hpp), the
/// ego's best response to the cars' constant-velocity predictions (planner.response_plans, also
/// checked), the previous plan kept, or the braking fallback (sim/fallback_policy.hpp). None: no
/// plan yet (the `sumo` variant, whose ego SUMO drives, never has one).
enum class PlanSource { None, Equilibrium, Feasible, Response, Previous, Brake };

/// The text of steps.csv's and replans.csv's `plan` columns: equilibrium, feasible, response,
/// previous, brake; empty for None.
const char* toString(PlanSource source);

/// The ego's plan in road coordinates: knots every dt from t0, ZOH double integrator per axis.
struct EgoPlan {
  double t0 = 0;
  double dt = 0.2;
  std::vector<std::array<double, 4>> x;  ///< [d, s, v_d, v_s] at each knot (s absolute)
  std::vector<std::array<double, 2>> u;  ///< [a_d, a_s] per stage
  PlanSource source = PlanSource::None;
  /// How a braking fallback was chosen (sim/fallback_policy.hpp checkedBrakingPlan), for
  /// replans.csv's message; empty for the other sources.
  std::string note;

  bool empty() const { return x.empty(); }
  /// Time of the last knot (t0 if empty).
  double endTime() const { return x.empty() ? t0 : t0 + dt * static_cast<double>(x.size() - 1); }
  /// Does the plan still reach `window` seconds past t (a fallback may keep it only then)?
  bool covers(double t, double window) const { return !x.empty() && endTime() >= t + window; }
  /// State at time t (constant acceleration within a stage; constant velocity past the end).
  std::array<double, 4> at(double t) const;
  /// Control applied at time t (zero past the end).
  std::array<double, 2> controlAt(double t) const;
};

}  // namespace mhgame::sim
