// Oriented-rectangle overlap, rectangle distance, circle covers and the class of a collision,
// without SUMO.
#include "sim/collision.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "sim/closed_loop.hpp"
#include "sim/episode_recorder.hpp"
#include "tests/app/run_binary.hpp"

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

// Collision classes on constructed road-frame geometry: the ego at s = 100 m on the lane centre
// d = 0, cars of 4.5 x 1.8 m. Each case is placed at the first step of contact, as the closed
// loop sees it after a 0.1 s step: the overlap is what the relative motion made in that step.
RoadBody body(double s, double d, double vs, double vd) {
  return {s, d, vs, vd, 4.5, 1.8};
}

TEST(CollisionClass, ACarClosingFromBehindInTheLaneRearEndsTheEgo) {
  const RoadBody ego = body(100, 0, 25, 0);
  // 3 m/s faster, 0.2 m into the ego's rear after the step, 0.3 m to the side in the same lane.
  const RoadBody follower = body(100 - 4.5 + 0.2, 0.3, 28, 0);
  EXPECT_EQ(classifyCollision(ego, follower), CollisionClass::RearEnded);
  // The same contact seen from the follower's side: it is the follower that ran into the ego.
  EXPECT_EQ(classifyCollision(follower, ego), CollisionClass::EgoAtFault);
}

TEST(CollisionClass, AnEgoHitFromBehindWhileBrakingHardIsStillRearEnded) {
  // The ego braked from 25 to 15 m/s; the car behind did not brake and closes at 10 m/s.
  const RoadBody ego = body(100, 0, 15, 0);
  const RoadBody follower = body(100 - 4.5 + 0.9, -0.2, 25, 0);
  EXPECT_EQ(classifyCollision(ego, follower), CollisionClass::RearEnded);
  // Braking to a standstill changes nothing.
  EXPECT_EQ(classifyCollision(body(100, 0, 0, 0), follower), CollisionClass::RearEnded);
}

TEST(CollisionClass, TheEgoChangingLaneIntoACarAlongsideIsAtFault) {
  // The ego moves left at 1 m/s; the car in the left lane is 1 m behind it, alongside, slightly
  // faster. Their sides overlap by 0.1 m after the step (centres 1.7 m apart).
  const RoadBody ego = body(100, 1.8, 25, 1.0);
  const RoadBody alongside = body(99, 3.5, 26, 0);
  EXPECT_EQ(classifyCollision(ego, alongside), CollisionClass::EgoAtFault);
  // The same car a metre further back, its front 0.1 m into the ego's rear corner as the ego
  // moves over: the sides met last, so it is the lane change, not a rear-end.
  EXPECT_EQ(classifyCollision(ego, body(100 - 4.4, 3.5, 26, 0)), CollisionClass::EgoAtFault);
}

TEST(CollisionClass, TheEgoRearEndingItsLeaderIsAtFault) {
  const RoadBody ego = body(100, 0, 25, 0);
  const RoadBody leader = body(100 + 4.5 - 0.3, 0.1, 20, 0);
  EXPECT_EQ(classifyCollision(ego, leader), CollisionClass::EgoAtFault);
}

TEST(CollisionClass, TheEgoCuttingInFrontOfACarIsAtFaultWhileItStillMovesSideways) {
  // The ego moves right at 0.8 m/s into the lane of a car 3 m/s faster behind it; their sides
  // already overlap by 0.6 m when the car's front reaches the ego's rear.
  const RoadBody follower = body(100 - 4.5 + 0.3, -1.2, 28, 0);
  EXPECT_EQ(classifyCollision(body(100, 0, 25, -0.8), follower), CollisionClass::EgoAtFault);
  // Moving sideways away from it, or no faster than the tolerance towards it, the ego is hit
  // from behind.
  EXPECT_EQ(classifyCollision(body(100, 0, 25, 0.8), follower), CollisionClass::RearEnded);
  EXPECT_EQ(classifyCollision(body(100, 0, 25, -0.15), follower), CollisionClass::RearEnded);
  CollisionClassRule strict;
  strict.lateralSpeedTol = 0.1;
  EXPECT_EQ(classifyCollision(body(100, 0, 25, -0.15), follower, strict),
            CollisionClass::EgoAtFault);
}

TEST(CollisionClass, ACarMovingSidewaysIntoTheEgoCountsAgainstTheEgo) {
  // A car from the left lane, half a length behind, cuts into the ego's side at 1.5 m/s: not a
  // rear-end in the ego's lane, so the conservative class.
  const RoadBody ego = body(100, 0, 25, 0);
  const RoadBody cutting = body(100 - 2.0, 1.7, 26, -1.5);
  EXPECT_EQ(classifyCollision(ego, cutting), CollisionClass::EgoAtFault);
}

TEST(CollisionClass, MirroredAndShiftedCasesKeepTheirClass) {
  // The classes do not depend on where along the road the contact is, nor on the side (d -> -d).
  const std::vector<std::pair<RoadBody, RoadBody>> cases{
      {body(100, 0, 25, 0), body(95.8, 0.3, 28, 0)},       // rear-ended
      {body(100, 1.8, 25, 1.0), body(99, 3.5, 26, 0)},     // lane change into a car alongside
      {body(100, 0, 25, 0), body(104.2, 0.1, 20, 0)},      // into the leader
      {body(100, 0, 25, -0.8), body(95.8, -1.2, 28, 0)}};  // cut-in while moving sideways
  for (const auto& [ego, other] : cases) {
    const CollisionClass c = classifyCollision(ego, other);
    auto mirror = [](RoadBody b) {
      b.d = -b.d;
      b.vd = -b.vd;
      return b;
    };
    auto shift = [](RoadBody b) {
      b.s += 1234.5;
      b.d += 3.5;
      return b;
    };
    EXPECT_EQ(classifyCollision(mirror(ego), mirror(other)), c);
    EXPECT_EQ(classifyCollision(shift(ego), shift(other)), c);
  }
  EXPECT_EQ(toString(CollisionClass::RearEnded), "rear_ended");
  EXPECT_EQ(toString(CollisionClass::EgoAtFault), "ego_at_fault");
}

// The recorder keeps each car's class from its first record, counts the classes in the summary
// and writes every record to collisions.csv.
TEST(CollisionClass, TheRecorderCountsTheCarsCollidedWithByClass) {
  mhgame::testing::ScopedTempDir tmp("recorder-collision-classes");
  auto car = [](const std::string& id, double s, double d, double vs) {
    VehicleInfo v;
    v.id = id;
    v.road = {s, d, vs, 0.0};
    return v;
  };
  const VehicleInfo ego = car("ego", 100, 0, 20);
  const VehicleInfo behind = car("behind", 95.75, 0.25, 24), ahead = car("ahead", 104.5, 0, 18);
  {
    EpisodeRecorder rec(tmp.path(), false);
    EXPECT_EQ(rec.collision(50.5, true, ego, "behind", &behind), CollisionClass::RearEnded);
    // SUMO's record of the same car one step later, without its state: still the first class.
    EXPECT_EQ(rec.collision(50.6, false, ego, "behind", nullptr), CollisionClass::RearEnded);
    EXPECT_EQ(rec.collision(51.0, true, ego, "ahead", &ahead), CollisionClass::EgoAtFault);
    EXPECT_EQ(rec.collision(51.1, false, ego, "gone", nullptr), CollisionClass::EgoAtFault);
    EXPECT_EQ(rec.collisions(), 3);
    EXPECT_EQ(rec.close(), "");
    EpisodeResult r;
    r.end_reason = "collision";
    rec.writeSummary(r, ScenarioConfig{}, 1, 40.0);
    const auto& m = r.summary["metrics"];
    EXPECT_EQ(m["collisions"], 3);
    EXPECT_EQ(m["collisions_rear_ended"], 1);
    EXPECT_EQ(m["collisions_ego_at_fault"], 2);
  }
  std::ifstream f(tmp.path() + "/collisions.csv");
  std::vector<std::string> rows;
  for (std::string l; std::getline(f, l);) rows.push_back(l);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0], "t,source,other,class,ds,dd,ego_v_s,ego_v_d,other_v_s,other_v_d");
  EXPECT_EQ(rows[1], "50.5,ours,behind,rear_ended,-4.25,0.25,20,0,24,0");
  EXPECT_EQ(rows[2], "50.6,sumo,behind,rear_ended,,,20,0,,");
  EXPECT_EQ(rows[3], "51,ours,ahead,ego_at_fault,4.5,0,20,0,18,0");
  EXPECT_EQ(rows[4], "51.1,sumo,gone,ego_at_fault,,,20,0,,");
}

}  // namespace
}  // namespace mhgame::sim
