// Oriented-rectangle overlap, rectangle distance and circle covers, without SUMO.
#include "sim/collision.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace mhgame::sim {
namespace {

OrientedBox box(double x, double y, double h, double l, double w) {
  return {{x, y, h}, l, w};
}

TEST(OrientedBox, AxisAlignedCases) {
  const OrientedBox a = box(0, 0, 0, 4.5, 1.8);
  EXPECT_TRUE(overlaps(a, a));
  EXPECT_TRUE(overlaps(a, box(4.0, 0, 0, 4.5, 1.8)));         // 0.5 m longitudinal overlap
  EXPECT_FALSE(overlaps(a, box(5.0, 0, 0, 4.5, 1.8)));        // 0.5 m apart
  EXPECT_TRUE(overlaps(a, box(0.0, 1.7, 0, 4.5, 1.8)));       // side by side, 0.1 m overlap
  EXPECT_FALSE(overlaps(a, box(0.0, 1.9, 0, 4.5, 1.8)));      // 0.1 m apart
  EXPECT_FALSE(overlaps(a, box(4.5, 0, 0, 4.5, 1.8)));        // touching: not an overlap
  EXPECT_TRUE(overlaps(a, box(4.5, 0, 0, 4.5, 1.8), -0.01));  // conservative tolerance
  EXPECT_NEAR(distance(a, box(5.0, 0, 0, 4.5, 1.8)), 0.5, 1e-12);
  EXPECT_NEAR(distance(a, box(0, -2.8, 0, 4.5, 1.8)), 1.0, 1e-12);
  EXPECT_NEAR(distance(a, box(6.5, 3.8, 0, 4.5, 1.8)), std::hypot(2.0, 2.0), 1e-12);
  EXPECT_EQ(distance(a, box(1, 0.5, 0, 4.5, 1.8)), 0.0);
}

TEST(OrientedBox, RotatedCaseWhereBoundingBoxesOverlapButBoxesDoNot) {
  const OrientedBox a = box(0, 0, 0, 4.0, 2.0);  // corner at (2, 1)
  // A 2 x 2 square rotated 45 degrees; its lower-left edge is the line x + y = 3.186.
  const OrientedBox b = box(2.8, 1.8, kPi / 4, 2.0, 2.0);
  EXPECT_FALSE(overlaps(a, b));
  EXPECT_FALSE(overlaps(b, a));
  EXPECT_NEAR(distance(a, b), (2.8 + 1.8 - std::sqrt(2.0) - 3.0) / std::sqrt(2.0), 1e-9);
  const OrientedBox c = box(2.6, 1.6, kPi / 4, 2.0, 2.0);  // edge x + y = 2.786 cuts the corner
  EXPECT_TRUE(overlaps(a, c));
  EXPECT_TRUE(overlaps(c, a));
}

TEST(OrientedBox, CutInAtAnAngle) {
  // A car cutting in from the left at 10 degrees with its front-right corner 0.2 m into the ego
  // car.
  const OrientedBox ego = box(0, 0, 0, 4.5, 1.8);
  const double h = -10.0 * kPi / 180.0;  // heading right, into the ego lane from the left
  // Place the cutting car so that its front-right corner sits at (1.0, 0.9 - 0.2) (inside ego).
  const Vec2 f = unitFromHeading(h), l = leftNormal(f);
  const Vec2 frontRight{1.0, 0.7};
  const Vec2 centre = frontRight - 2.25 * f + 0.9 * l;
  EXPECT_TRUE(overlaps(ego, box(centre.x, centre.y, h, 4.5, 1.8)));
  const Vec2 centreOut = centre + Vec2{0.0, 0.25};  // corner now 0.05 m outside
  EXPECT_FALSE(overlaps(ego, box(centreOut.x, centreOut.y, h, 4.5, 1.8)));
}

TEST(CircleCover, RadiusAndOffsets) {
  const CircleCover c = coverRectangle(4.5, 1.8, 3);
  ASSERT_EQ(c.offsets.size(), 3u);
  EXPECT_NEAR(c.offsets[0], -1.5, 1e-12);
  EXPECT_NEAR(c.offsets[1], 0.0, 1e-12);
  EXPECT_NEAR(c.offsets[2], 1.5, 1e-12);
  EXPECT_NEAR(c.radius, std::hypot(0.75, 0.9), 1e-12);
  EXPECT_THROW(coverRectangle(4.5, 1.8, 0), std::invalid_argument);
  EXPECT_THROW(coverRectangle(0.0, 1.8, 2), std::invalid_argument);
}

TEST(CircleCover, SlackGivesTheSmallestSufficientCount) {
  for (double slack : {0.05, 0.1, 0.25, 0.5, 1.0}) {
    for (double len : {4.5, 12.0}) {
      const int n = circlesForSlack(len, 1.8, slack);
      EXPECT_LE(coverRectangle(len, 1.8, n).radius, (1.0 + slack) * 0.9 + 1e-12);
      if (n > 1) {
        EXPECT_GT(coverRectangle(len, 1.8, n - 1).radius, (1.0 + slack) * 0.9);
      }
    }
  }
}

TEST(CircleCover, EveryPointOfTheRectangleIsCovered) {
  std::mt19937 rng(11);
  for (int n : {1, 2, 3, 5}) {
    for (auto [len, wid] : {std::pair{4.5, 1.8}, std::pair{12.0, 2.5}, std::pair{1.0, 3.0}}) {
      const Pose pose{3.0, -1.0, 0.7};
      const std::vector<Circle> cs = placeCover(coverRectangle(len, wid, n), pose);
      const Vec2 f = unitFromHeading(pose.heading), l = leftNormal(f);
      std::uniform_real_distribution<double> ul(-0.5 * len, 0.5 * len), uw(-0.5 * wid, 0.5 * wid);
      auto covered = [&](Vec2 p) {
        for (const Circle& c : cs) {
          if (norm(p - c.centre) <= c.radius + 1e-12) return true;
        }
        return false;
      };
      for (int k = 0; k < 20000; ++k) {
        const Vec2 p = Vec2{pose.x, pose.y} + ul(rng) * f + uw(rng) * l;
        ASSERT_TRUE(covered(p)) << "n " << n << " len " << len;
      }
      for (const Vec2& corner : OrientedBox{pose, len, wid}.corners()) EXPECT_TRUE(covered(corner));
      // And the cover is tight: a point just beyond a slice's corner along the diagonal is out.
      const Vec2 beyond = Vec2{pose.x, pose.y} + (0.5 * len + 1e-3) * f + (0.5 * wid + 1e-3) * l;
      EXPECT_FALSE(covered(beyond));
    }
  }
}

TEST(CircleCover, DisjointCoversImplyDisjointBoxes) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(-8, 8), uh(-kPi, kPi);
  const CircleCover cov = coverRectangle(4.5, 1.8, 3);
  int disjointCovers = 0;
  for (int k = 0; k < 20000; ++k) {
    const OrientedBox a = box(0, 0, uh(rng), 4.5, 1.8);
    const OrientedBox b = box(ux(rng), ux(rng), uh(rng), 4.5, 1.8);
    bool apart = true;
    for (const Circle& ca : placeCover(cov, a.pose)) {
      for (const Circle& cb : placeCover(cov, b.pose)) {
        if (norm(ca.centre - cb.centre) < ca.radius + cb.radius) apart = false;
      }
    }
    if (apart) {
      ++disjointCovers;
      ASSERT_FALSE(overlaps(a, b));
    }
  }
  EXPECT_GT(disjointCovers, 1000);  // the check above was exercised
}

}  // namespace
}  // namespace mhgame::sim
