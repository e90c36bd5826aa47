// Cost terms (quadratic control, state tracking, general quadratic) and the player cost list.
#include "planner/costs.hpp"

#include <cmath>
#include <string>

namespace mhgame::planner {

namespace {
void check_finite_matrix(const Matrix& M, const char* what) {
  if (!M.allFinite()) throw InvalidProblem(std::string(what) + ": non-finite entries");
}
}  // namespace

QuadraticControlCost::QuadraticControlCost(Index control_offset, Matrix R)
    : offset_(control_offset), R_(std::move(R)) {
  if (R_.rows() != R_.cols()) throw InvalidProblem("QuadraticControlCost: R must be square");
  check_finite_matrix(R_, "QuadraticControlCost R");
  if ((R_ - R_.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + R_.cwiseAbs().maxCoeff()))
    throw InvalidProblem("QuadraticControlCost: R must be symmetric");
}

double QuadraticControlCost::value(const Eigen::Ref<const Vector>&,
                                   const Eigen::Ref<const Vector>& u) const {
  const Index k = R_.rows();
  double v = 0.0;
  for (Index a = 0; a < k; ++a)
    for (Index b = 0; b < k; ++b) v += u(offset_ + a) * R_(a, b) * u(offset_ + b);
  return v;
}

void QuadraticControlCost::add_derivatives(const Eigen::Ref<const Vector>&,
                                           const Eigen::Ref<const Vector>& u, double weight,
                                           Eigen::Ref<Vector>, Eigen::Ref<Vector> gu,
                                           Eigen::Ref<Matrix>, Eigen::Ref<Matrix>,
                                           Eigen::Ref<Matrix> Huu) const {
  const Index k = R_.rows();
  for (Index a = 0; a < k; ++a) {
    double g = 0.0;
    for (Index b = 0; b < k; ++b) {
      g += R_(a, b) * u(offset_ + b);
      Huu(offset_ + a, offset_ + b) += 2.0 * weight * R_(a, b);
    }
    gu(offset_ + a) += 2.0 * weight * g;
  }
}

void QuadraticControlCost::validate(Index, Index nu) const {
  if (offset_ < 0 || offset_ + R_.rows() > nu)
    throw InvalidProblem("QuadraticControlCost: control block [" + std::to_string(offset_) + ", " +
                         std::to_string(offset_ + R_.rows()) + ") outside joint control of size " +
                         std::to_string(nu));
}

double StateTrackingCost::value(const Eigen::Ref<const Vector>& x,
                                const Eigen::Ref<const Vector>&) const {
  const double e = x(index_) - target_;
  return e * e;
}

void StateTrackingCost::add_derivatives(const Eigen::Ref<const Vector>& x,
                                        const Eigen::Ref<const Vector>&, double weight,
                                        Eigen::Ref<Vector> gx, Eigen::Ref<Vector>,
                                        Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix>,
                                        Eigen::Ref<Matrix>) const {
  gx(index_) += 2.0 * weight * (x(index_) - target_);
  Hxx(index_, index_) += 2.0 * weight;
}

void StateTrackingCost::validate(Index nx, Index) const {
  if (index_ < 0 || index_ >= nx)
    throw InvalidProblem("StateTrackingCost: state index " + std::to_string(index_) +
                         " outside joint state of size " + std::to_string(nx));
  if (!std::isfinite(target_)) throw InvalidProblem("StateTrackingCost: non-finite target");
}

GeneralQuadraticCost::GeneralQuadraticCost(Index nx, Matrix H, Vector h)
    : nx_(nx), H_(std::move(H)), h_(std::move(h)) {
  if (H_.rows() != H_.cols() || H_.rows() != h_.size())
    throw InvalidProblem("GeneralQuadraticCost: H must be square and match h");
  check_finite_matrix(H_, "GeneralQuadraticCost H");
  if (!h_.allFinite()) throw InvalidProblem("GeneralQuadraticCost h: non-finite entries");
  if (H_.size() > 0 &&
      (H_ - H_.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + H_.cwiseAbs().maxCoeff()))
    throw InvalidProblem("GeneralQuadraticCost: H must be symmetric");
}

double GeneralQuadraticCost::value(const Eigen::Ref<const Vector>& x,
                                   const Eigen::Ref<const Vector>& u) const {
  const Index n = H_.rows();
  double v = 0.0;
  auto z = [&](Index a) { return a < nx_ ? x(a) : u(a - nx_); };
  for (Index a = 0; a < n; ++a) {
    const double za = z(a);
    v += h_(a) * za;
    for (Index b = 0; b < n; ++b) v += 0.5 * za * H_(a, b) * z(b);
  }
  return v;
}

void GeneralQuadraticCost::add_derivatives(const Eigen::Ref<const Vector>& x,
                                           const Eigen::Ref<const Vector>& u, double weight,
                                           Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu,
                                           Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                                           Eigen::Ref<Matrix> Huu) const {
  const Index n = H_.rows();
  auto z = [&](Index a) { return a < nx_ ? x(a) : u(a - nx_); };
  for (Index a = 0; a < n; ++a) {
    double g = h_(a);
    for (Index b = 0; b < n; ++b) g += H_(a, b) * z(b);
    if (a < nx_)
      gx(a) += weight * g;
    else
      gu(a - nx_) += weight * g;
  }
  for (Index a = 0; a < n; ++a)
    for (Index b = 0; b < n; ++b) {
      const double w = weight * H_(a, b);
      if (a < nx_ && b < nx_)
        Hxx(a, b) += w;
      else if (a >= nx_ && b < nx_)
        Hux(a - nx_, b) += w;
      else if (a >= nx_ && b >= nx_)
        Huu(a - nx_, b - nx_) += w;
    }
}

void GeneralQuadraticCost::validate(Index nx, Index nu) const {
  if (nx != nx_ || (H_.rows() != nx + nu && H_.rows() != nx))
    throw InvalidProblem("GeneralQuadraticCost: size " + std::to_string(H_.rows()) +
                         " (built for nx = " + std::to_string(nx_) + ") does not fit nx = " +
                         std::to_string(nx) + ", nu = " + std::to_string(nu));
}

std::shared_ptr<CostTerm> make_control_cost(Index control_offset, const Matrix& R) {
  return std::make_shared<QuadraticControlCost>(control_offset, R);
}
std::shared_ptr<CostTerm> make_speed_tracking(Index v_long_index, double target_speed) {
  return std::make_shared<StateTrackingCost>(v_long_index, target_speed);
}
std::shared_ptr<CostTerm> make_lane_tracking(Index p_lat_index, double lane_centre) {
  return std::make_shared<StateTrackingCost>(p_lat_index, lane_centre);
}

PlayerCost& PlayerCost::add_running(double weight, std::shared_ptr<const CostTerm> term,
                                    Index first_stage, Index last_stage) {
  running.push_back({weight, std::move(term), first_stage, last_stage});
  return *this;
}

PlayerCost& PlayerCost::add_terminal(double weight, std::shared_ptr<const CostTerm> term) {
  terminal.push_back({weight, std::move(term)});
  return *this;
}

PlayerCost& PlayerCost::add_scaled(const PlayerCost& other, double scale, bool include_terminal) {
  for (const auto& r : other.running)
    running.push_back({scale * r.weight, r.term, r.first_stage, r.last_stage});
  if (include_terminal)
    for (const auto& r : other.terminal) terminal.push_back({scale * r.weight, r.term});
  return *this;
}

double PlayerCost::stage_value(Index t, Index horizon, const Eigen::Ref<const Vector>& x,
                               const Eigen::Ref<const Vector>& u) const {
  double v = 0.0;
  for (const auto& r : running)
    if (r.active(t, horizon)) v += r.weight * r.term->value(x, u);
  return v;
}

double PlayerCost::terminal_value(const Eigen::Ref<const Vector>& x,
                                  const Eigen::Ref<const Vector>& u_zero) const {
  double v = 0.0;
  for (const auto& r : terminal) v += r.weight * r.term->value(x, u_zero);
  return v;
}

}  // namespace mhgame::planner
