#pragma once
// Per-episode safety and comfort metrics computed from a per-step record of the ego. No SUMO
// dependency. Definitions (dt = time between consecutive records, assumed constant but taken from
// the records):
// - gaps: bumper-to-bumper distances along the road to the leader (ahead) and the follower
//   (behind) in the ego's lane; +inf when there is none. A gap <= 0 is an overlap.
// - TTC (time to collision): gap / closing speed when closing (> 0), else +inf; 0 at gap <= 0.
//   Closing speed ahead = v_ego - v_leader, behind = v_follower - v_ego.
// - time headway (ahead only): gap / v_ego for v_ego > 0.1 m/s.
// - DRAC (deceleration rate to avoid a crash): closing^2 / (2 gap) when closing and gap > 0.
// - follower braking: the deceleration (-acceleration, m/s^2) of the car behind the ego in its
//   lane, the car the ego's manoeuvres make brake (a cut-in close in front of it, a hard brake):
//   its maximum over the records with a follower, and the time during which it exceeds
//   MetricsConfig::hardBrakeDecel (summed over the intervals that start at such a record).
// - accelerations: backward differences of v_s (longitudinal) and v_d (lateral); jerks: backward
//   differences of those. RMS and max |.| over the samples that exist (n-1 and n-2).
// - mean speed: mean of the ego speed over the records; progress: s_last - s_first; time loss
//   (as SUMO's tripinfo timeLoss, the time lost against driving at the free-flow speed): the
//   sum over consecutive records of dt - ds / v_free, v_free the record's freeFlowSpeed (the
//   speed the ego may drive there, e.g. its desired speed capped at the lane's limit) or, where
//   that is not set, MetricsConfig::freeFlowSpeed; with one constant v_free this is
//   duration - progress / v_free. Lane changes: changes of the lane index between
//   consecutive records (records with lane index < 0 are skipped). Fill laneIndex with the
//   road-frame lane number (sim/scene.hpp roadLaneNumber), not SUMO's lane index, which changes at
//   edge boundaries on the on-ramp and the lane drop without a lane change.
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>

namespace mhgame::sim {

struct StepRecord {
  double t = 0.0;
  double s = 0.0;
  double d = 0.0;
  double vs = 0.0;
  double vd = 0.0;
  double speed = 0.0;
  int laneIndex = -1;
  double gapAhead = std::numeric_limits<double>::infinity();
  double leaderSpeed = 0.0;
  double gapBehind = std::numeric_limits<double>::infinity();
  double followerSpeed = 0.0;
  double followerAccel = 0.0;  // m/s^2; the follower's, when there is one (gapBehind finite)
  double freeFlowSpeed = 0.0;  // m/s at this record; <= 0: MetricsConfig::freeFlowSpeed
};

struct MetricsConfig {
  double headwayThreshold = 1.0;  // s
  double hardBrakeDecel = 4.0;    // m/s^2: a follower braking harder than this brakes hard
  // m/s, for records without their own; <= 0 with a record that has none: time loss is NaN.
  double freeFlowSpeed = 0.0;
};

struct EpisodeMetrics {
  int steps = 0;
  double duration = 0.0;  // t_last - t_first
  double minGap = std::numeric_limits<double>::infinity();
  double minTtc = std::numeric_limits<double>::infinity();
  double timeBelowHeadway = 0.0;  // s
  double maxDrac = 0.0;
  double followerDecelMax = 0.0;       // m/s^2, >= 0
  double followerHardBrakeTime = 0.0;  // s
  double accelLongRms = 0.0, accelLongMax = 0.0;
  double accelLatRms = 0.0, accelLatMax = 0.0;
  double jerkLongRms = 0.0, jerkLongMax = 0.0;
  double jerkLatRms = 0.0, jerkLatMax = 0.0;
  double meanSpeed = 0.0;
  double progress = 0.0;
  double timeLoss = std::numeric_limits<double>::quiet_NaN();
  int laneChanges = 0;
};

/// Linearly interpolated q-quantile (0..1) of v; NaN when empty.
double percentile(std::vector<double> v, double q);
double timeToCollision(double gap, double closingSpeed);
double drac(double gap, double closingSpeed);

/// Computes the metrics; an empty record gives the defaults with steps = 0.
EpisodeMetrics computeMetrics(const std::vector<StepRecord>& rec, const MetricsConfig& cfg);

/// JSON object with the fields above, named with their units (min_gap_m, min_ttc_s,
/// time_headway_below_s, mean_speed_mps, progress_m, time_loss_s, duration_s, ...); infinite or
/// NaN values as null.
nlohmann::json toJson(const EpisodeMetrics& m);

}  // namespace mhgame::sim
