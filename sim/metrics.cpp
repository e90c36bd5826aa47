// Episode metrics from the per-step record.
#include "sim/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace mhgame::sim {
namespace {

struct Stat {
  double sumSq = 0.0;
  double maxAbs = 0.0;
  int n = 0;
  void add(double v) {
    sumSq += v * v;
    maxAbs = std::max(maxAbs, std::abs(v));
    ++n;
  }
  double rms() const { return n > 0 ? std::sqrt(sumSq / n) : 0.0; }
};

nlohmann::json num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double timeToCollision(double gap, double closing) {
  if (gap <= 0.0) return 0.0;
  if (closing <= 0.0) return std::numeric_limits<double>::infinity();
  return gap / closing;
}

double drac(double gap, double closing) {
  if (gap <= 0.0 || closing <= 0.0 || !std::isfinite(gap)) return 0.0;
  return closing * closing / (2.0 * gap);
}

EpisodeMetrics computeMetrics(const std::vector<StepRecord>& rec, const MetricsConfig& cfg) {
  EpisodeMetrics m;
  m.steps = static_cast<int>(rec.size());
  if (rec.empty()) return m;
  m.duration = rec.back().t - rec.front().t;
  m.progress = rec.back().s - rec.front().s;
  m.timeLoss = 0.0;
  Stat aLong, aLat, jLong, jLat;
  double speedSum = 0.0;
  int lastLane = -1;
  double prevALong = 0.0, prevALat = 0.0;
  for (std::size_t k = 0; k < rec.size(); ++k) {
    const StepRecord& r = rec[k];
    speedSum += r.speed;
    m.minGap = std::min({m.minGap, r.gapAhead, r.gapBehind});
    if (std::isfinite(r.gapAhead)) {
      const double closing = r.speed - r.leaderSpeed;
      m.minTtc = std::min(m.minTtc, timeToCollision(r.gapAhead, closing));
      m.maxDrac = std::max(m.maxDrac, drac(r.gapAhead, closing));
    }
    if (std::isfinite(r.gapBehind)) {
      const double closing = r.followerSpeed - r.speed;
      m.minTtc = std::min(m.minTtc, timeToCollision(r.gapBehind, closing));
      m.maxDrac = std::max(m.maxDrac, drac(r.gapBehind, closing));
      m.followerDecelMax = std::max(m.followerDecelMax, -r.followerAccel);
    }
    if (k > 0) {
      const double dt = r.t - rec[k - 1].t;
      const StepRecord& q = rec[k - 1];
      if (std::isfinite(q.gapBehind) && -q.followerAccel > cfg.hardBrakeDecel)
        m.followerHardBrakeTime += dt;
      // The free-flow speed where the interval starts (the lane the ego is leaving counts).
      const double vFree =
          rec[k - 1].freeFlowSpeed > 0.0 ? rec[k - 1].freeFlowSpeed : cfg.freeFlowSpeed;
      m.timeLoss += vFree > 0.0 ? dt - (r.s - rec[k - 1].s) / vFree
                                : std::numeric_limits<double>::quiet_NaN();
      if (r.speed > 0.1 && r.gapAhead / r.speed < cfg.headwayThreshold) m.timeBelowHeadway += dt;
      if (dt > 0.0) {
        const double al = (r.vs - rec[k - 1].vs) / dt;
        const double at = (r.vd - rec[k - 1].vd) / dt;
        aLong.add(al);
        aLat.add(at);
        if (k > 1) {
          jLong.add((al - prevALong) / dt);
          jLat.add((at - prevALat) / dt);
        }
        prevALong = al;
        prevALat = at;
      }
    }
    if (r.laneIndex >= 0) {
      if (lastLane >= 0 && r.laneIndex != lastLane) ++m.laneChanges;
      lastLane = r.laneIndex;
    }
  }
  m.meanSpeed = speedSum / static_cast<double>(rec.size());
  m.accelLongRms = aLong.rms();
  m.accelLongMax = aLong.maxAbs;
  m.accelLatRms = aLat.rms();
  m.accelLatMax = aLat.maxAbs;
  m.jerkLongRms = jLong.rms();
  m.jerkLongMax = jLong.maxAbs;
  m.jerkLatRms = jLat.rms();
  m.jerkLatMax = jLat.maxAbs;
  return m;
}

nlohmann::json toJson(const EpisodeMetrics& m) {
  return {{"steps", m.steps},
          {"duration_s", num(m.duration)},
          {"min_gap_m", num(m.minGap)},
          {"min_ttc_s", num(m.minTtc)},
          {"time_headway_below_s", num(m.timeBelowHeadway)},
          {"max_drac", num(m.maxDrac)},
          {"follower_decel_max_mps2", num(m.followerDecelMax)},
          {"follower_hard_brake_s", num(m.followerHardBrakeTime)},
          {"accel_long_rms", num(m.accelLongRms)},
          {"accel_long_max", num(m.accelLongMax)},
          {"accel_lat_rms", num(m.accelLatRms)},
          {"accel_lat_max", num(m.accelLatMax)},
          {"jerk_long_rms", num(m.jerkLongRms)},
          {"jerk_long_max", num(m.jerkLongMax)},
          {"jerk_lat_rms", num(m.jerkLatRms)},
          {"jerk_lat_max", num(m.jerkLatMax)},
          {"mean_speed_mps", num(m.meanSpeed)},
          {"progress_m", num(m.progress)},
          {"time_loss_s", num(m.timeLoss)},
          {"lane_changes", m.laneChanges}};
}

}  // namespace mhgame::sim
