#pragma once
// Online beliefs about the other cars' intentions (hypotheses.belief: bayes). A car's belief is
// a probability per hypothesis class: keep its lane, change to the left, change to the right.
// At every replan it is updated from the car's motion since the last replan whose plan came
// from the solver: each class's likelihood is that of the car's observed road-frame position
// and lateral speed under its replicas' predicted ones at that time (independent Gaussians of
// standard deviations `noise_m` on s and d and `noise_mps` on v_d: a replica starting a lane
// change is told from one keeping its lane by its lateral speed long before by its offset; a
// class with several replicas, keep-lane at several speeds, the mixture by their
// probabilities), multiplied into the belief and renormalised, with every
// class kept at `floor` or above so that no hypothesis dies. A car seen for the first time
// starts from the prior (1 - prior, prior split evenly over its lane-change targets). The
// classes a car has change with the road (no lane to its left at the road's edge): a class
// that appears starts at the floor, one that goes away is dropped and the rest renormalised.
// Plain structs and no SUMO: unit-tested on made-up predictions.
#include <array>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "planner/types.hpp"
#include "sim/hypotheses.hpp"
#include "sim/scene.hpp"

namespace mhgame::sim {

class BeliefTracker {
 public:
  BeliefTracker(double noise_m, double noise_mps, double floor)
      : noise_(noise_m), noise_v_(noise_mps), floor_(floor) {}

  /// The beliefs to build the replan at time t with: every car in `cars` updated from where it is
  /// now against the predictions of the last solver plan (if it made one for that car), started
  /// from `prior` when it has none yet; the other cars keep theirs. `classes(car)` are the classes
  /// the car has now (keep always).
  void update(double t, const std::vector<VehicleInfo>& cars, double prior,
              const std::function<std::vector<BeliefClass>(const VehicleInfo&)>& classes);
  /// The replan at t0 whose plan the ego takes: its agents (game order, agent i+1) and joint
  /// trajectory (agent block: d, s - s_origin, v_d, v_s) at knots dt apart, for the next update.
  void predicted(double t0, double dt, double s_origin, const std::vector<HypothesisInfo>& agents,
                 const std::vector<planner::Vector>& xs);
  /// The belief about a car (null if it has none).
  const CarBelief* belief(const std::string& car) const;
  const std::map<std::string, CarBelief>& beliefs() const { return beliefs_; }

 private:
  struct Predicted {  // one replica's predicted (s, d, v_d) at knots 1, 2, ...
    BeliefClass cls;
    double p;
    std::vector<std::array<double, 3>> sdv;
  };
  double noise_, noise_v_, floor_;
  double t0_ = 0, dt_ = 0;
  std::map<std::string, std::vector<Predicted>> predicted_;  // by car, from the last solver plan
  std::map<std::string, CarBelief> beliefs_;
};

}  // namespace mhgame::sim
