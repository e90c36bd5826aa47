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

// Collision classes on constructed road-frame geometry: the ego on the lane centre d = 0, cars
// of 4.5 x 1.8 m. Each case gives both cars one 0.1 s step before the contact and at it, moved
// by hand as the case says (not by the code's rewind).
RoadBody body(double s, double d, double vs, double vd) {
  return {s, d, vs, vd, 4.5, 1.8};
}

TEST(CollisionClass, ACarClosingFromBehindInTheLaneRearEndsTheEgo) {
  // The ego at 25 m/s; the car behind at 28 m/s, 0.3 m to the side in the same lane, 0.1 m
  // behind the ego's rear bumper, then 0.2 m into it.
  const CollisionPair before{body(100, 0, 25, 0), body(100 - 4.5 - 0.1, 0.3, 28, 0)};
  const CollisionPair now{body(102.5, 0, 25, 0), body(102.5 - 4.5 + 0.2, 0.3, 28, 0)};
  EXPECT_EQ(classifyCollision(before, now), CollisionClass::RearEnded);
  // The same contact seen from the follower's side: it ran into the car ahead.
  EXPECT_EQ(classifyCollision({before.other, before.ego}, {now.other, now.ego}),
            CollisionClass::EgoAtFault);
}

TEST(CollisionClass, AnEgoHitFromBehindWhileBrakingHardIsStillRearEnded) {
  // The ego brakes at 6 m/s^2 (15.3 -> 14.7 m/s over the step), the car behind does not (25).
  const CollisionPair before{body(100, 0, 15.3, 0), body(100 - 4.5 - 0.5, -0.2, 25, 0)};
  const CollisionPair now{body(101.5, 0, 14.7, 0), body(102.0 - 4.5, -0.2, 25, 0)};
  EXPECT_EQ(classifyCollision(before, now), CollisionClass::RearEnded);
  // Stopped: still the car behind's doing.
  const CollisionPair stopped_before{body(100, 0, 0, 0), body(100 - 4.5 - 1.0, 0, 12, 0)};
  const CollisionPair stopped_now{body(100, 0, 0, 0), body(100 - 4.5 + 0.2, 0, 12, 0)};
  EXPECT_EQ(classifyCollision(stopped_before, stopped_now), CollisionClass::RearEnded);
}

TEST(CollisionClass, TheEgoChangingLaneIntoACarAlongsideIsAtFault) {
  // The ego moves left at 1 m/s into a car of the left lane 1 m behind it: the sides 0.1 m apart
  // before, 0.1 m into each other at the contact.
  const CollisionPair before{body(100, 1.6, 25, 1.0), body(99, 3.5, 25, 0)};
  const CollisionPair now{body(102.5, 1.7 + 0.1, 25, 1.0), body(101.5, 3.5, 25, 0)};
  EXPECT_EQ(classifyCollision(before, now), CollisionClass::EgoAtFault);
  // The same car 4.4 m behind: the ego's rear corner meets its front corner; still the lane
  // change.
  const CollisionPair corner_before{body(100, 1.6, 25, 1.0), body(95.6, 3.5, 26, 0)};
  const CollisionPair corner_now{body(102.5, 1.8, 25, 1.0), body(98.2, 3.5, 26, 0)};
  EXPECT_EQ(classifyCollision(corner_before, corner_now), CollisionClass::EgoAtFault);
}

TEST(CollisionClass, TheEgoRearEndingItsLeaderIsAtFault) {
  const CollisionPair before{body(100, 0, 25, 0), body(100 + 4.5 + 0.2, 0.1, 20, 0)};
  const CollisionPair now{body(102.5, 0, 25, 0), body(102.7 + 4.5 - 0.3, 0.1, 20, 0)};
  EXPECT_EQ(classifyCollision(before, now), CollisionClass::EgoAtFault);
}

TEST(CollisionClass, TheEgoCuttingInFrontOfACarIsAtFaultWhileItStillMovesSideways) {
  // The ego moves right at 0.8 m/s into the lane of a car 3 m/s faster behind it; their sides
  // overlap (by 0.52 m) already the step before the car's front reaches the ego's rear.
  const CollisionPair before{body(100, 0.08, 25, -0.8), body(95.4, -1.2, 28, 0)};
  const CollisionPair now{body(102.5, 0, 25, -0.8), body(98.2, -1.2, 28, 0)};
  EXPECT_EQ(classifyCollision(before, now), CollisionClass::EgoAtFault);
  // Moving sideways away from it, or no faster than the tolerance towards it, the ego is hit
  // from behind.
  auto with_vd = [](CollisionPair p, double vd) {
    p.ego.vd = vd;
    return p;
  };
  EXPECT_EQ(classifyCollision(with_vd(before, 0.8), with_vd(now, 0.8)), CollisionClass::RearEnded);
  EXPECT_EQ(classifyCollision(with_vd(before, -0.15), with_vd(now, -0.15)),
            CollisionClass::RearEnded);
  CollisionClassRule strict;
  strict.lateralSpeedTol = 0.1;
  EXPECT_EQ(classifyCollision(with_vd(before, -0.15), with_vd(now, -0.15), strict),
            CollisionClass::EgoAtFault);
}

TEST(CollisionClass, ACarChangingLaneIntoTheEgoInOneStepCutsIn) {
  // SUMO changes lanes in one step: the car was in the left lane, 4.3 m behind, and is now in the
  // ego's lane with its front 0.2 m in the ego's rear, moving straight along its lane. Not a
  // rear-end in the ego's lane (the bodies did not overlap sideways before): the car moved 3.4 m
  // sideways into the ego, which kept its lane.
  const CollisionPair before{body(100, 0, 25, 0), body(95.4, 3.5, 27, 0)};
  const CollisionPair now{body(102.5, 0, 25, 0), body(98.2, 0.1, 27, 0)};
  EXPECT_EQ(classifyCollision(before, now), CollisionClass::CutIn);
  // The same car, but the ego moved further towards it than it moved towards the ego (both
  // changing into the lane between them): the ego's part.
  const CollisionPair both_before{body(100, 0, 25, 0), body(95.4, 7.0, 27, 0)};
  const CollisionPair both_now{body(102.5, 3.2, 25, 0.1), body(98.2, 4.9, 27, 0)};
  EXPECT_EQ(classifyCollision(both_before, both_now), CollisionClass::EgoAtFault);
  // The ego moving sideways into it at the contact: at fault, whoever moved more.
  EXPECT_EQ(classifyCollision(before, {body(102.5, 0.1, 25, 0.5), body(98.2, 0.4, 27, 0)}),
            CollisionClass::EgoAtFault);
  // Seen only at the contact, rewound at its velocity, it looks like a rear-end: the step
  // before is what tells them apart.
  const CollisionPair rewound_before{rewound(now.ego, 0.1), rewound(now.other, 0.1)};
  EXPECT_NEAR(rewound_before.other.s, 98.2 - 2.7, 1e-12);
  EXPECT_NEAR(rewound_before.ego.s, 102.5 - 2.5, 1e-12);
  EXPECT_EQ(classifyCollision(rewound_before, now), CollisionClass::RearEnded);
}

TEST(CollisionClass, MirroredAndShiftedCasesKeepTheirClass) {
  // The classes do not depend on where along the road the contact is, nor on the side (d -> -d).
  const std::vector<std::pair<CollisionPair, CollisionPair>> cases{
      {{body(100, 0, 25, 0), body(95.4, 0.3, 28, 0)},  // rear-ended
       {body(102.5, 0, 25, 0), body(98.2, 0.3, 28, 0)}},
      {{body(100, 1.6, 25, 1.0), body(99, 3.5, 25, 0)},  // lane change into a car alongside
       {body(102.5, 1.8, 25, 1.0), body(101.5, 3.5, 25, 0)}},
      {{body(100, 0, 25, 0), body(104.7, 0.1, 20, 0)},  // into the leader
       {body(102.5, 0, 25, 0), body(106.9, 0.1, 20, 0)}},
      {{body(100, 0.08, 25, -0.8), body(95.4, -1.2, 28, 0)},  // cut-in while moving sideways
       {body(102.5, 0, 25, -0.8), body(98.2, -1.2, 28, 0)}}};
  auto mirror = [](CollisionPair p) {
    for (RoadBody* b : {&p.ego, &p.other}) {
      b->d = -b->d;
      b->vd = -b->vd;
    }
    return p;
  };
  auto shift = [](CollisionPair p) {
    for (RoadBody* b : {&p.ego, &p.other}) {
      b->s += 1234.5;
      b->d += 3.5;
    }
    return p;
  };
  const std::vector<CollisionClass> expected{CollisionClass::RearEnded, CollisionClass::EgoAtFault,
                                             CollisionClass::EgoAtFault,
                                             CollisionClass::EgoAtFault};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& [before, now] = cases[i];
    EXPECT_EQ(classifyCollision(before, now), expected[i]) << i;
    EXPECT_EQ(classifyCollision(mirror(before), mirror(now)), expected[i]) << i;
    EXPECT_EQ(classifyCollision(shift(before), shift(now)), expected[i]) << i;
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
  const VehicleInfo ego0 = car("ego", 98, 0, 20), ego = car("ego", 100, 0, 20);
  const VehicleInfo behind0 = car("behind", 93.35, 0.25, 24),
                    behind = car("behind", 95.75, 0.25, 24);
  const VehicleInfo ahead = car("ahead", 104.25, 0, 18);
  {
    EpisodeRecorder rec(tmp.path(), false);
    EXPECT_EQ(rec.collision(50.5, true, "behind", {&ego, &behind, &ego0, &behind0}),
              CollisionClass::RearEnded);
    // SUMO's record of the same car one step later, without its state: still the first class.
    EXPECT_EQ(rec.collision(50.6, false, "behind", {&ego, nullptr, &ego0, nullptr}),
              CollisionClass::RearEnded);
    // No state the step before: rewound by the step at its velocity (ahead of the ego).
    EXPECT_EQ(rec.collision(51.0, true, "ahead", {&ego, &ahead, &ego0, nullptr, 0.1}),
              CollisionClass::EgoAtFault);
    EXPECT_EQ(rec.collision(51.1, false, "gone", {&ego, nullptr, &ego0, nullptr}),
              CollisionClass::EgoAtFault);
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
  EXPECT_EQ(rows[0],
            "t,source,other,class,ds,dd,ds_before,dd_before,ego_v_s,ego_v_d,other_v_s,other_v_d");
  EXPECT_EQ(rows[1], "50.5,ours,behind,rear_ended,-4.25,0.25,-4.65,0.25,20,0,24,0");
  EXPECT_EQ(rows[2], "50.6,sumo,behind,rear_ended,,,,,20,0,,");
  // Rewound 0.1 s: the ego to 98, the car ahead to 102.45.
  EXPECT_EQ(rows[3], "51,ours,ahead,ego_at_fault,4.25,0,4.45,0,20,0,18,0");
  EXPECT_EQ(rows[4], "51.1,sumo,gone,ego_at_fault,,,,,20,0,,");
}

}  // namespace
}  // namespace mhgame::sim
