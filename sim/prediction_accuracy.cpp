// Hypothesis accuracy: replicas' predicted trajectories against what the cars then did.
#include "sim/prediction_accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace mhgame::sim {
namespace {

bool isLaneChange(HypothesisKind k) {
  return k == HypothesisKind::Left || k == HypothesisKind::Right;
}

}  // namespace

PredictionOutcome evaluatePrediction(const std::vector<ReplicaPrediction>& replicas,
                                     const std::vector<std::array<double, 2>>& observed,
                                     bool lane_changed) {
  PredictionOutcome o;
  o.hypotheses = static_cast<int>(replicas.size());
  o.lane_changed = lane_changed;
  if (replicas.empty() || observed.empty()) return o;
  std::size_t most_probable = 0, best = 0;
  std::vector<double> ade(replicas.size(), 0.0), fde(replicas.size(), 0.0);
  for (std::size_t r = 0; r < replicas.size(); ++r) {
    const ReplicaPrediction& rp = replicas[r];
    if (isLaneChange(rp.kind)) o.p_lane_change += rp.p;
    const std::size_t n = std::min(rp.sd.size(), observed.size());
    for (std::size_t k = 0; k < n; ++k) {
      fde[r] = std::hypot(rp.sd[k][0] - observed[k][0], rp.sd[k][1] - observed[k][1]);
      ade[r] += fde[r];
    }
    if (n > 0) ade[r] /= static_cast<double>(n);
    if (rp.p > replicas[most_probable].p) most_probable = r;  // the first on a tie
    if (ade[r] < ade[best]) best = r;
  }
  o.ade_most_probable = ade[most_probable];
  o.fde_most_probable = fde[most_probable];
  o.ade_best = ade[best];
  o.fde_best = fde[best];
  const double y = lane_changed ? 1.0 : 0.0;
  const double p = std::clamp(o.p_lane_change, 1e-6, 1.0 - 1e-6);
  o.brier = (o.p_lane_change - y) * (o.p_lane_change - y);
  o.log_likelihood = y * std::log(p) + (1.0 - y) * std::log(1.0 - p);
  return o;
}

PredictionTracker::PredictionTracker(LaneOf lane_of, double step)
    : lane_of_(std::move(lane_of)), step_(step) {}

void PredictionTracker::predict(double t0, double dt, double horizon_s, double s_origin,
                                const std::vector<HypothesisInfo>& agents,
                                const std::vector<planner::Vector>& xs,
                                const std::vector<VehicleInfo>& cars) {
  if (xs.size() < 2 || !(dt > 0.0)) return;
  const std::size_t knots =
      std::min(xs.size() - 1, static_cast<std::size_t>(std::floor(horizon_s / dt + 1e-9)));
  if (knots == 0) return;
  for (std::size_t i = 0; i < agents.size(); ++i) {
    const HypothesisInfo& h = agents[i];
    if (h.kind == HypothesisKind::Cv) continue;
    const auto b = static_cast<planner::Index>(4 * (i + 1));
    if (xs.front().size() < b + 2) return;
    const auto car =
        std::find_if(cars.begin(), cars.end(), [&](const VehicleInfo& v) { return v.id == h.car; });
    if (car == cars.end()) continue;
    const std::optional<int> lane0 = lane_of_(*car);
    if (!lane0) continue;  // off the route's lanes
    auto it = std::find_if(open_.begin(), open_.end(),
                           [&](const Open& o) { return o.car == h.car && o.t0 == t0; });
    if (it == open_.end()) {
      Open o;
      o.t0 = t0;
      o.dt = dt;
      o.car = h.car;
      o.lane0 = *lane0;
      open_.push_back(std::move(o));
      it = open_.end() - 1;
    }
    ReplicaPrediction rp;
    rp.kind = h.kind;
    rp.p = h.p;
    for (std::size_t k = 1; k <= knots; ++k) rp.sd.push_back({xs[k](b + 1) + s_origin, xs[k](b)});
    it->replicas.push_back(std::move(rp));
  }
}

std::vector<PredictionOutcome> PredictionTracker::observe(double t,
                                                          const std::vector<VehicleInfo>& all) {
  std::vector<PredictionOutcome> done;
  std::vector<Open> still;
  for (Open& o : open_) {
    const std::size_t knots = o.replicas.empty() ? 0 : o.replicas.front().sd.size();
    const auto car =
        std::find_if(all.begin(), all.end(), [&](const VehicleInfo& v) { return v.id == o.car; });
    if (car == all.end()) continue;  // gone: no outcome
    const double t_next = o.t0 + static_cast<double>(o.observed.size() + 1) * o.dt;
    if (std::abs(t - t_next) <= 0.5 * step_) o.observed.push_back({car->road.s, car->road.d});
    if (o.observed.size() >= knots) {
      const std::optional<int> lane = lane_of_(*car);
      if (!lane) continue;  // off the route's lanes at the end: no outcome
      PredictionOutcome out = evaluatePrediction(o.replicas, o.observed, *lane != o.lane0);
      out.t = o.t0;
      out.car = o.car;
      done.push_back(std::move(out));
    } else if (t < t_next + 0.5 * step_) {
      still.push_back(std::move(o));
    }  // else a knot was missed (a step longer than a knot): dropped
  }
  open_ = std::move(still);
  return done;
}

void addOutcome(PredictionSummary& s, const PredictionOutcome& o) {
  ++s.outcomes;
  s.lane_changes += o.lane_changed ? 1 : 0;
  s.ade_most_probable += o.ade_most_probable;
  s.fde_most_probable += o.fde_most_probable;
  s.ade_best += o.ade_best;
  s.fde_best += o.fde_best;
  s.brier += o.brier;
  s.log_likelihood += o.log_likelihood;
  const int b = std::clamp(static_cast<int>(std::floor(o.p_lane_change * PredictionSummary::kBins)),
                           0, PredictionSummary::kBins - 1);
  ++s.bin_count[static_cast<std::size_t>(b)];
  s.bin_changed[static_cast<std::size_t>(b)] += o.lane_changed ? 1 : 0;
  s.bin_p_sum[static_cast<std::size_t>(b)] += o.p_lane_change;
}

PredictionSummary finalized(PredictionSummary s) {
  if (s.outcomes == 0) return s;
  const double n = static_cast<double>(s.outcomes);
  s.ade_most_probable /= n;
  s.fde_most_probable /= n;
  s.ade_best /= n;
  s.fde_best /= n;
  s.brier /= n;
  s.log_likelihood /= n;
  return s;
}

}  // namespace mhgame::sim
