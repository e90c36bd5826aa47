// Episode metrics against hand-computed cases (no SUMO).
#include "sim/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace mhgame::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Metrics, TtcAndDrac) {
  EXPECT_DOUBLE_EQ(timeToCollision(20.0, 5.0), 4.0);
  EXPECT_EQ(timeToCollision(20.0, 0.0), kInf);
  EXPECT_EQ(timeToCollision(20.0, -1.0), kInf);
  EXPECT_EQ(timeToCollision(0.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(drac(20.0, 10.0), 2.5);
  EXPECT_EQ(drac(20.0, -10.0), 0.0);
  EXPECT_EQ(drac(kInf, 10.0), 0.0);
}

TEST(Metrics, EmptyRecord) {
  const EpisodeMetrics m = computeMetrics({}, MetricsConfig{});
  EXPECT_EQ(m.steps, 0);
  EXPECT_EQ(m.minGap, kInf);
  EXPECT_TRUE(toJson(m)["min_gap_m"].is_null());
}

TEST(Metrics, HandComputedFourSteps) {
  // dt = 0.5 s. v_s: 20, 21, 21, 20 -> a: 2, 0, -2 -> jerk: -4, -4.
  // v_d: 0, 0.5, 0.5, 0 -> a_lat: 1, 0, -1 -> jerk_lat: -2, -2.
  std::vector<StepRecord> r(4);
  const double vs[4] = {20, 21, 21, 20};
  const double vd[4] = {0, 0.5, 0.5, 0};
  const int lane[4] = {1, 1, 2, 2};
  const double gapA[4] = {30, 25, 15, kInf};
  const double leadV[4] = {20, 16, 21, 0};
  const double gapB[4] = {kInf, 40, 12, 10};
  const double follV[4] = {0, 20, 25, 22};
  double s = 0.0;
  for (int k = 0; k < 4; ++k) {
    r[k].t = 10.0 + 0.5 * k;
    r[k].s = s;
    s += 10.0;
    r[k].vs = vs[k];
    r[k].vd = vd[k];
    r[k].speed = std::hypot(vs[k], vd[k]);
    r[k].laneIndex = lane[k];
    r[k].gapAhead = gapA[k];
    r[k].leaderSpeed = leadV[k];
    r[k].gapBehind = gapB[k];
    r[k].followerSpeed = follV[k];
  }
  MetricsConfig cfg;
  cfg.headwayThreshold = 1.0;
  cfg.freeFlowSpeed = 25.0;
  const EpisodeMetrics m = computeMetrics(r, cfg);
  EXPECT_EQ(m.steps, 4);
  EXPECT_DOUBLE_EQ(m.duration, 1.5);
  EXPECT_DOUBLE_EQ(m.progress, 30.0);
  EXPECT_NEAR(m.timeLoss, 1.5 - 30.0 / 25.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.minGap, 10.0);
  // TTC ahead: step 1: 25 / (21.006 - 16); step 2: 15 / (21.006 - 21) = huge. Behind: step 2:
  // 12 / (25 - 21.006) = 3.004..., step 3: 10 / (22 - 20) = 5.
  const double v1 = std::hypot(21.0, 0.5);
  EXPECT_NEAR(m.minTtc, std::min(25.0 / (v1 - 16.0), 12.0 / (25.0 - v1)), 1e-12);
  // DRAC: max of (v1-16)^2/50, (25-v1)^2/24, (22-20)^2/20, (v1-21)^2/30.
  EXPECT_NEAR(m.maxDrac,
              std::max((v1 - 16.0) * (v1 - 16.0) / 50.0, (25.0 - v1) * (25.0 - v1) / 24.0), 1e-12);
  // Headway below 1 s: only step 2 (15 / 21.006 = 0.71 s) counts, for dt = 0.5.
  EXPECT_DOUBLE_EQ(m.timeBelowHeadway, 0.5);
  EXPECT_DOUBLE_EQ(m.accelLongMax, 2.0);
  EXPECT_NEAR(m.accelLongRms, std::sqrt(8.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(m.jerkLongMax, 4.0);
  EXPECT_DOUBLE_EQ(m.jerkLongRms, 4.0);
  EXPECT_DOUBLE_EQ(m.accelLatMax, 1.0);
  EXPECT_NEAR(m.accelLatRms, std::sqrt(2.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(m.jerkLatRms, 2.0);
  EXPECT_NEAR(m.meanSpeed, (20.0 + 2 * v1 + 20.0) / 4.0, 1e-12);
  EXPECT_EQ(m.laneChanges, 1);
  const nlohmann::json j = toJson(m);
  EXPECT_DOUBLE_EQ(j["min_gap_m"].get<double>(), 10.0);
  EXPECT_EQ(j["lane_changes"].get<int>(), 1);
}

TEST(Metrics, TimeLossUsesEachRecordsFreeFlowSpeed) {
  // 20 m/s for 10 s where the ego may drive 20 m/s (a limit below its desired 25 m/s), then
  // 20 m/s for 10 s where it may drive 25: only the second half loses time, 10 - 200 / 25 = 2 s.
  // Against the configured 25 m/s throughout it would be 20 - 400 / 25 = 4 s.
  std::vector<StepRecord> r(21);
  for (int k = 0; k <= 20; ++k) {
    r[k].t = k;
    r[k].s = 20.0 * k;
    r[k].vs = r[k].speed = 20.0;
    r[k].freeFlowSpeed = k < 10 ? 20.0 : 25.0;
  }
  MetricsConfig cfg;
  cfg.freeFlowSpeed = 25.0;
  EXPECT_NEAR(computeMetrics(r, cfg).timeLoss, 2.0, 1e-12);
  // Records without their own free-flow speed take the configured one.
  for (auto& x : r) x.freeFlowSpeed = 0.0;
  EXPECT_NEAR(computeMetrics(r, cfg).timeLoss, 4.0, 1e-12);
  // Neither: no time loss can be computed.
  EXPECT_TRUE(std::isnan(computeMetrics(r, MetricsConfig{}).timeLoss));
}

TEST(Metrics, OverlapGivesZeroTtcAndNegativeGap) {
  std::vector<StepRecord> r(2);
  r[0].t = 0.0;
  r[1].t = 0.1;
  r[0].speed = r[1].speed = 10.0;
  r[0].gapAhead = 1.0;
  r[0].leaderSpeed = 5.0;
  r[1].gapAhead = -0.3;
  r[1].leaderSpeed = 5.0;
  r[0].laneIndex = 0;
  r[1].laneIndex = -1;  // unknown lane: skipped for lane changes
  const EpisodeMetrics m = computeMetrics(r, MetricsConfig{});
  EXPECT_DOUBLE_EQ(m.minGap, -0.3);
  EXPECT_EQ(m.minTtc, 0.0);
  EXPECT_DOUBLE_EQ(m.maxDrac, 25.0 / 2.0);
  EXPECT_EQ(m.laneChanges, 0);
  EXPECT_TRUE(std::isnan(m.timeLoss));
}

// The follower's braking: its largest deceleration over the records that have a follower, and
// the time it brakes harder than the threshold (intervals starting at such a record).
TEST(Metrics, FollowerBraking) {
  std::vector<StepRecord> r(6);
  const double acc[6] = {-1.0, -5.0, -6.5, -2.0, -9.0, -4.5};
  const double gap[6] = {8.0, 7.0, 6.0, 6.0, kInf, 9.0};  // no follower at record 4
  for (int k = 0; k < 6; ++k) {
    r[k].t = 0.1 * k;
    r[k].speed = 20.0;
    r[k].gapBehind = gap[k];
    r[k].followerSpeed = 20.0;
    r[k].followerAccel = acc[k];
  }
  MetricsConfig cfg;
  cfg.hardBrakeDecel = 4.0;
  EpisodeMetrics m = computeMetrics(r, cfg);
  // Record 4's -9 has no follower; the largest of the others is 6.5.
  EXPECT_DOUBLE_EQ(m.followerDecelMax, 6.5);
  // Intervals starting at records 1 and 2 (5 and 6.5 > 4); record 5 is the last (no interval).
  EXPECT_NEAR(m.followerHardBrakeTime, 0.2, 1e-12);
  cfg.hardBrakeDecel = 6.0;
  m = computeMetrics(r, cfg);
  EXPECT_NEAR(m.followerHardBrakeTime, 0.1, 1e-12);
  // Accelerating followers only: no braking.
  for (auto& x : r) x.followerAccel = 1.0;
  m = computeMetrics(r, cfg);
  EXPECT_EQ(m.followerDecelMax, 0.0);
  EXPECT_EQ(m.followerHardBrakeTime, 0.0);
  const nlohmann::json j = toJson(m);
  EXPECT_TRUE(j.contains("follower_decel_max_mps2"));
  EXPECT_TRUE(j.contains("follower_hard_brake_s"));
}

}  // namespace
}  // namespace mhgame::sim
