// Online beliefs (sim/beliefs.hpp) on made-up predictions: one Bayes update against the hand
// computation, the floor, no underflow far from every prediction, classes that come and go.
#include "sim/beliefs.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace mhgame::sim {
namespace {

using K = HypothesisKind;
using C = BeliefClass;

VehicleInfo carAt(double s, double d, double vd) {
  VehicleInfo v;
  v.id = "c";
  v.road = {s, d, 20.0, vd};
  return v;
}

// A two-knot joint trajectory (ego block, then one block per agent: d, s - s_origin, v_d, v_s):
// at knot 1 the keep replica is at d = 0 with v_d = 0, the left one at d = 0.1 with v_d = 0.5,
// both at s = 104.
std::vector<planner::Vector> predictions() {
  std::vector<planner::Vector> xs(2, planner::Vector::Zero(12));
  xs[1].segment(4, 4) << 0.0, 4.0, 0.0, 20.0;
  xs[1].segment(8, 4) << 0.1, 4.0, 0.5, 20.0;
  return xs;
}

const std::vector<HypothesisInfo> kAgents = {{"c", K::Keep, 0.9, 0, 0, 20},
                                             {"c", K::Left, 0.1, 0, 3.5, 20}};

auto keepAndLeft = [](const VehicleInfo&) { return std::vector<C>{C::Keep, C::Left}; };

TEST(Beliefs, ANewCarStartsFromThePriorThenOneUpdateIsBayes) {
  BeliefTracker tr(0.5, 0.3, 0.01);
  tr.update(10.0, {carAt(100, 0, 0)}, 0.1, keepAndLeft);
  ASSERT_NE(tr.belief("c"), nullptr);
  EXPECT_DOUBLE_EQ((*tr.belief("c"))[C::Keep], 0.9);
  EXPECT_DOUBLE_EQ((*tr.belief("c"))[C::Left], 0.1);
  EXPECT_DOUBLE_EQ((*tr.belief("c"))[C::Right], 0.0);
  tr.predicted(10.0, 0.2, 100.0, kAgents, predictions());
  // At knot 1 the car is where the left replica said: likelihood ratio left / keep =
  // exp(((0.1 / 0.5)^2 + (0.5 / 0.3)^2) / 2).
  tr.update(10.2, {carAt(104, 0.1, 0.5)}, 0.1, keepAndLeft);
  const double ratio = std::exp(0.5 * (0.04 + 0.25 / 0.09));
  const double left = 0.1 * ratio / (0.9 + 0.1 * ratio);
  EXPECT_NEAR((*tr.belief("c"))[C::Left], left, 1e-12);
  EXPECT_NEAR((*tr.belief("c"))[C::Keep], 1.0 - left, 1e-12);
}

TEST(Beliefs, NoClassFallsBelowTheFloorAndFarObservationsDoNotUnderflow) {
  BeliefTracker tr(0.5, 0.3, 0.05);
  tr.update(10.0, {carAt(100, 0, 0)}, 0.1, keepAndLeft);
  for (int i = 1; i <= 20; ++i) {  // keeps its lane exactly as predicted, again and again
    tr.predicted(10.0 + 0.2 * (i - 1), 0.2, 100.0 + 4.0 * (i - 1), kAgents, predictions());
    tr.update(10.0 + 0.2 * i, {carAt(104 + 4.0 * (i - 1), 0.0, 0.0)}, 0.1, keepAndLeft);
  }
  EXPECT_NEAR((*tr.belief("c"))[C::Left], 0.05, 1e-12);
  EXPECT_NEAR((*tr.belief("c"))[C::Keep], 0.95, 1e-12);
  // 40 m sideways of every prediction: both densities underflow in linear space.
  tr.predicted(20.0, 0.2, 100.0, kAgents, predictions());
  tr.update(20.2, {carAt(104, 40.0, 0.0)}, 0.1, keepAndLeft);
  const CarBelief& b = *tr.belief("c");
  EXPECT_TRUE(std::isfinite(b[C::Keep]) && std::isfinite(b[C::Left]));
  EXPECT_NEAR(b[C::Keep] + b[C::Left], 1.0, 1e-12);
  EXPECT_GE(b[C::Left], 0.05);
  EXPECT_GE(b[C::Keep], 0.05);
}

TEST(Beliefs, AClassThatAppearsStartsAtTheFloorAndOneThatGoesIsDropped) {
  BeliefTracker tr(0.5, 0.3, 0.02);
  tr.update(10.0, {carAt(100, 0, 0)}, 0.1, keepAndLeft);
  tr.update(10.2, {carAt(104, 0, 0)}, 0.1, [](const VehicleInfo&) {
    return std::vector<C>{C::Keep, C::Left, C::Right};
  });
  const CarBelief& b = *tr.belief("c");
  // At the floor; keep and left share the rest as they were (0.9 : 0.1).
  EXPECT_NEAR(b[C::Right], 0.02, 1e-12);
  EXPECT_NEAR(b[C::Keep], 0.9 * 0.98, 1e-12);
  EXPECT_NEAR(b[C::Keep] + b[C::Left] + b[C::Right], 1.0, 1e-12);
  tr.update(10.4, {carAt(108, 0, 0)}, 0.1,
            [](const VehicleInfo&) { return std::vector<C>{C::Keep}; });
  EXPECT_DOUBLE_EQ((*tr.belief("c"))[C::Keep], 1.0);
  EXPECT_DOUBLE_EQ((*tr.belief("c"))[C::Left], 0.0);
}

}  // namespace
}  // namespace mhgame::sim
