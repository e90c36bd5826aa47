// Online beliefs about the other cars' intentions (sim/beliefs.hpp).
#include "sim/beliefs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mhgame::sim {

namespace {

// The probabilities of the classes the car has, summing to 1 with none below `floor` (the
// others 0): scaled to sum 1, then every class that falls below the floor is pinned at it and
// the rest share what is left in proportion, until none falls below.
void normalise(CarBelief& b, const std::array<bool, 3>& has, double floor) {
  double sum = 0;
  for (std::size_t c = 0; c < 3; ++c) {
    b.p[c] = has[c] && b.p[c] > 0 ? b.p[c] : 0.0;
    sum += b.p[c];
  }
  if (!(sum > 0)) {  // keep-lane is always there
    b.p = {1.0, 0.0, 0.0};
    sum = 1.0;
  }
  for (double& p : b.p) p /= sum;
  std::array<bool, 3> pinned{false, false, false};
  for (int pass = 0; pass < 3; ++pass) {
    double free_sum = 0, budget = 1.0;
    for (std::size_t c = 0; c < 3; ++c) {
      if (!has[c]) continue;
      if (pinned[c])
        budget -= floor;
      else
        free_sum += b.p[c];
    }
    bool pinned_more = false;
    for (std::size_t c = 0; c < 3; ++c) {
      if (!has[c] || pinned[c]) continue;
      b.p[c] = free_sum > 0 ? b.p[c] * budget / free_sum : budget;
      if (b.p[c] < floor) {
        b.p[c] = floor;
        pinned[c] = pinned_more = true;
      }
    }
    if (!pinned_more) break;
  }
}

}  // namespace

void BeliefTracker::update(
    double t, const std::vector<VehicleInfo>& cars, double prior,
    const std::function<std::vector<BeliefClass>(const VehicleInfo&)>& classes) {
  std::map<std::string, CarBelief> next = beliefs_;  // the cars not in `cars` keep theirs
  const double k_real = dt_ > 0 ? (t - t0_) / dt_ : -1.0;
  const auto k = static_cast<long>(std::lround(k_real));
  for (const VehicleInfo& v : cars) {
    std::array<bool, 3> has{true, false, false};
    for (BeliefClass c : classes(v)) has[static_cast<std::size_t>(c)] = true;
    const int targets = (has[1] ? 1 : 0) + (has[2] ? 1 : 0);
    CarBelief b;
    const auto old = beliefs_.find(v.id);
    if (old == beliefs_.end()) {  // new: the prior
      b.p = {1.0 - (targets ? prior : 0.0), 0.0, 0.0};
      for (std::size_t c = 1; c < 3; ++c)
        if (has[c]) b.p[c] = prior / targets;
    } else {
      b = old->second;
      for (std::size_t c = 1; c < 3; ++c)
        if (has[c] && b.p[c] == 0.0) b.p[c] = floor_;  // a class that appeared
    }
    // The likelihood of where the car is now under each class's replicas, at the knot of t.
    const auto pred = predicted_.find(v.id);
    if (old != beliefs_.end() && pred != predicted_.end() && k >= 1 &&
        std::abs(k_real - static_cast<double>(k)) < 0.25) {
      // Per class the log of its replicas' mixture density (up to a common constant), in log
      // space: a car far from every prediction must not underflow every class to 0.
      constexpr double kNone = -std::numeric_limits<double>::infinity();
      std::array<std::vector<double>, 3> terms;
      std::array<double, 3> mass{0, 0, 0};
      for (const Predicted& r : pred->second) {
        if (static_cast<std::size_t>(k) > r.sdv.size() || !(r.p > 0)) continue;
        const auto& at = r.sdv[static_cast<std::size_t>(k) - 1];
        const double ds = (v.road.s - at[0]) / noise_, dd = (v.road.d - at[1]) / noise_;
        const double dv = (v.road.vd - at[2]) / noise_v_;
        const auto c = static_cast<std::size_t>(r.cls);
        terms[c].push_back(std::log(r.p) - 0.5 * (ds * ds + dd * dd + dv * dv));
        mass[c] += r.p;
      }
      std::array<double, 3> loglike{kNone, kNone, kNone};
      for (std::size_t c = 0; c < 3; ++c) {
        if (terms[c].empty()) continue;
        const double m = *std::max_element(terms[c].begin(), terms[c].end());
        double sum = 0;
        for (double x : terms[c]) sum += std::exp(x - m);
        loglike[c] = m + std::log(sum) - std::log(mass[c]);
      }
      const double top = *std::max_element(loglike.begin(), loglike.end());
      if (std::isfinite(top))
        for (std::size_t c = 0; c < 3; ++c)
          if (has[c] && std::isfinite(loglike[c])) b.p[c] *= std::exp(loglike[c] - top);
    }
    normalise(b, has, floor_);
    next[v.id] = b;
  }
  beliefs_ = std::move(next);
}

void BeliefTracker::predicted(double t0, double dt, double s_origin,
                              const std::vector<HypothesisInfo>& agents,
                              const std::vector<planner::Vector>& xs) {
  predicted_.clear();
  t0_ = t0;
  dt_ = dt;
  for (std::size_t i = 0; i < agents.size(); ++i) {
    const HypothesisInfo& h = agents[i];
    if (h.kind == HypothesisKind::Cv) continue;
    const auto b = static_cast<planner::Index>(4 * (i + 1));
    Predicted r{beliefClass(h.kind), h.p, {}};
    for (std::size_t k = 1; k < xs.size(); ++k) {
      if (xs[k].size() < b + 3) break;
      r.sdv.push_back({xs[k](b + 1) + s_origin, xs[k](b), xs[k](b + 2)});
    }
    predicted_[h.car].push_back(std::move(r));
  }
}

const CarBelief* BeliefTracker::belief(const std::string& car) const {
  const auto it = beliefs_.find(car);
  return it == beliefs_.end() ? nullptr : &it->second;
}

}  // namespace mhgame::sim
