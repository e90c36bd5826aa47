// Constraint functions: centre-distance collision avoidance and single-component affine rows.
#include "planner/constraints.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace mhgame::planner {

namespace {
// Below this centre distance the collision gradient is undefined; use a fixed direction.
constexpr double kMinDistance = 1e-9;
}  // namespace

CollisionAvoidance::CollisionAvoidance(Index a0, Index a1, Index b0, Index b1, double min_distance,
                                       double offset0, double offset1)
    : CollisionAvoidance(a0, a1, b0, b1, min_distance, std::vector<Offset>{{offset0, offset1}}) {}

CollisionAvoidance::CollisionAvoidance(Index a0, Index a1, Index b0, Index b1, double min_distance,
                                       std::vector<Offset> offsets, bool hull)
    : idx_{a0, a1, b0, b1}, d_(min_distance), off_(std::move(offsets)), hull_(hull) {
  if (!std::isfinite(min_distance) || min_distance < 0)
    throw InvalidProblem("CollisionAvoidance: distance must be finite and non-negative");
  if (off_.empty()) throw InvalidProblem("CollisionAvoidance: needs at least one circle offset");
  for (const Offset& o : off_)
    if (!std::isfinite(o[0]) || !std::isfinite(o[1]))
      throw InvalidProblem("CollisionAvoidance: circle offsets must be finite");
  if (hull_) {
    lo_ = hi_ = off_[0][1];
    for (const Offset& o : off_) {
      if (o[0] != off_[0][0])
        throw InvalidProblem(
            "CollisionAvoidance: a hull needs offsets on one line (the same first coordinate)");
      lo_ = std::min(lo_, o[1]);
      hi_ = std::max(hi_, o[1]);
    }
  }
}

void CollisionAvoidance::closest(const Eigen::Ref<const Vector>& x, double* dx, double* dy,
                                 double* r) const {
  const double bx = x(idx_[0]) - x(idx_[2]), by = x(idx_[1]) - x(idx_[3]);
  if (hull_) {
    // The closest point of the offsets' segment: by + o nearest to zero, o in [lo, hi].
    *dx = bx + off_[0][0];
    *dy = by + std::clamp(-by, lo_, hi_);
    *r = std::sqrt(*dx * *dx + *dy * *dy);
    return;
  }
  double best = std::numeric_limits<double>::infinity();
  for (const Offset& o : off_) {
    const double ex = bx + o[0], ey = by + o[1];
    const double r2 = ex * ex + ey * ey;
    if (r2 < best) {  // strict: the first closest offset wins a tie
      best = r2;
      *dx = ex;
      *dy = ey;
    }
  }
  *r = std::sqrt(best);
}

double CollisionAvoidance::value(const Eigen::Ref<const Vector>& x,
                                 const Eigen::Ref<const Vector>&) const {
  double dx = 0, dy = 0, r = 0;
  closest(x, &dx, &dy, &r);
  return r - d_;
}

void CollisionAvoidance::gradient(const Eigen::Ref<const Vector>& x,
                                  const Eigen::Ref<const Vector>&, Eigen::Ref<Vector> gx,
                                  Eigen::Ref<Vector> gu) const {
  gx.setZero();
  gu.setZero();
  double dx = 0, dy = 0, r = 0;
  closest(x, &dx, &dy, &r);
  double ex = 1.0, ey = 0.0;
  if (r > kMinDistance) {
    ex = dx / r;
    ey = dy / r;
  }
  gx(idx_[0]) += ex;
  gx(idx_[1]) += ey;
  gx(idx_[2]) -= ex;
  gx(idx_[3]) -= ey;
}

void CollisionAvoidance::add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                              const Eigen::Ref<const Vector>&, double w,
                                              Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix>,
                                              Eigen::Ref<Matrix>) const {
  double dx = 0, dy = 0, r = 0;
  closest(x, &dx, &dy, &r);
  if (r <= kMinDistance) return;
  if (hull_) {
    // Beside the segment the distance is |dx|: no curvature.
    const double by = x(idx_[1]) - x(idx_[3]);
    if (-by > lo_ && -by < hi_) return;
  }
  const double ex = dx / r, ey = dy / r;
  // d^2 r / dd^2 = (I - e e') / r for d = p_a - p_b.
  const double h[2][2] = {{(1 - ex * ex) / r, -ex * ey / r}, {-ex * ey / r, (1 - ey * ey) / r}};
  const double s[4] = {1, 1, -1, -1};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) Hxx(idx_[i], idx_[j]) += w * s[i] * s[j] * h[i % 2][j % 2];
}

void CollisionAvoidance::validate(Index nx, Index) const {
  for (Index i : idx_)
    if (i < 0 || i >= nx)
      throw InvalidProblem("CollisionAvoidance: position index " + std::to_string(i) +
                           " outside joint state of size " + std::to_string(nx));
  if (idx_[0] == idx_[2] || idx_[1] == idx_[3] || idx_[0] == idx_[1] || idx_[2] == idx_[3])
    throw InvalidProblem("CollisionAvoidance: position indices must be distinct");
}

LinearComponent::LinearComponent(Variable var, Index index, double sign, double bound)
    : var_(var), index_(index), sign_(sign), bound_(bound) {
  if (!std::isfinite(sign) || sign == 0.0 || !std::isfinite(bound))
    throw InvalidProblem("LinearComponent: sign must be non-zero and bound finite");
}

double LinearComponent::value(const Eigen::Ref<const Vector>& x,
                              const Eigen::Ref<const Vector>& u) const {
  const double z = var_ == Variable::State ? x(index_) : u(index_);
  return sign_ * (z - bound_);
}

void LinearComponent::gradient(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>&,
                               Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu) const {
  gx.setZero();
  gu.setZero();
  if (var_ == Variable::State)
    gx(index_) = sign_;
  else
    gu(index_) = sign_;
}

bool LinearComponent::control_range(Index* first, Index* last) const {
  if (var_ != Variable::Control) return false;
  *first = *last = index_;
  return true;
}

void LinearComponent::validate(Index nx, Index nu) const {
  const Index n = var_ == Variable::State ? nx : nu;
  if (index_ < 0 || index_ >= n)
    throw InvalidProblem("LinearComponent: index " + std::to_string(index_) + " outside " +
                         (var_ == Variable::State ? "state" : "control") + " of size " +
                         std::to_string(n));
}

LinearStateCombination::LinearStateCombination(std::vector<std::pair<Index, double>> terms,
                                               double offset)
    : terms_(std::move(terms)), offset_(offset) {
  if (terms_.empty()) throw InvalidProblem("LinearStateCombination: no terms");
  for (const auto& t : terms_)
    if (!std::isfinite(t.second))
      throw InvalidProblem("LinearStateCombination: non-finite coefficient");
  if (!std::isfinite(offset)) throw InvalidProblem("LinearStateCombination: non-finite offset");
}

double LinearStateCombination::value(const Eigen::Ref<const Vector>& x,
                                     const Eigen::Ref<const Vector>&) const {
  double v = offset_;
  for (const auto& [i, a] : terms_) v += a * x(i);
  return v;
}

void LinearStateCombination::gradient(const Eigen::Ref<const Vector>&,
                                      const Eigen::Ref<const Vector>&, Eigen::Ref<Vector> gx,
                                      Eigen::Ref<Vector> gu) const {
  gx.setZero();
  gu.setZero();
  for (const auto& [i, a] : terms_) gx(i) += a;
}

void LinearStateCombination::validate(Index nx, Index) const {
  for (const auto& t : terms_)
    if (t.first < 0 || t.first >= nx)
      throw InvalidProblem("LinearStateCombination: state index " + std::to_string(t.first) +
                           " outside joint state of size " + std::to_string(nx));
}

std::shared_ptr<ConstraintFunction> make_state_lower_bound(Index index, double bound) {
  return std::make_shared<LinearComponent>(LinearComponent::Variable::State, index, 1.0, bound);
}
std::shared_ptr<ConstraintFunction> make_state_upper_bound(Index index, double bound) {
  return std::make_shared<LinearComponent>(LinearComponent::Variable::State, index, -1.0, bound);
}
std::shared_ptr<ConstraintFunction> make_control_lower_bound(Index index, double bound) {
  return std::make_shared<LinearComponent>(LinearComponent::Variable::Control, index, 1.0, bound);
}
std::shared_ptr<ConstraintFunction> make_control_upper_bound(Index index, double bound) {
  return std::make_shared<LinearComponent>(LinearComponent::Variable::Control, index, -1.0, bound);
}
std::shared_ptr<ConstraintFunction> make_state_equality(Index index, double value) {
  return std::make_shared<LinearComponent>(LinearComponent::Variable::State, index, 1.0, value);
}

}  // namespace mhgame::planner
