// The ego's plan (sim/ego_plan.hpp).
#include "sim/ego_plan.hpp"

#include <algorithm>
#include <cmath>

namespace mhgame::sim {

const char* toString(PlanSource source) {
  switch (source) {
    case PlanSource::None:
      return "";
    case PlanSource::Equilibrium:
      return "equilibrium";
    case PlanSource::Feasible:
      return "feasible";
    case PlanSource::Response:
      return "response";
    case PlanSource::Previous:
      return "previous";
    case PlanSource::Brake:
      return "brake";
  }
  return "?";
}

std::array<double, 4> EgoPlan::at(double t) const {
  if (x.empty()) return {0, 0, 0, 0};
  const double tau_all = std::max(0.0, t - t0);
  const size_t k = static_cast<size_t>(std::floor(tau_all / dt + 1e-9));
  if (k >= u.size()) {
    const auto& xl = x.back();
    const double tau = tau_all - static_cast<double>(u.size()) * dt;
    return {xl[0] + xl[2] * tau, xl[1] + xl[3] * tau, xl[2], xl[3]};
  }
  const double tau = tau_all - static_cast<double>(k) * dt;
  const auto& xk = x[k];
  const auto& uk = u[k];
  return {xk[0] + xk[2] * tau + 0.5 * uk[0] * tau * tau,
          xk[1] + xk[3] * tau + 0.5 * uk[1] * tau * tau, xk[2] + uk[0] * tau, xk[3] + uk[1] * tau};
}

std::array<double, 2> EgoPlan::controlAt(double t) const {
  if (u.empty()) return {0, 0};
  const double tau_all = std::max(0.0, t - t0);
  const size_t k = static_cast<size_t>(std::floor(tau_all / dt + 1e-9));
  return k < u.size() ? u[k] : std::array<double, 2>{0, 0};
}

}  // namespace mhgame::sim
