#pragma once
// Scalar constraint functions c(x, u) with analytic derivatives, and the Constraint record that
// assigns one to exactly one player over a knot range. Inequalities mean c >= 0, equalities
// c = 0. A constraint may depend on the joint state but only on its owner's control.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "planner/types.hpp"

namespace mhgame::planner {

class ConstraintFunction {
 public:
  virtual ~ConstraintFunction() = default;
  virtual double value(const Eigen::Ref<const Vector>& x,
                       const Eigen::Ref<const Vector>& u) const = 0;
  // Overwrites gx (nx) and gu (nu) with the gradient.
  virtual void gradient(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                        Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu) const = 0;
  // Adds w * Hessian into Hxx, Hux, Huu.
  virtual void add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                    const Eigen::Ref<const Vector>& u, double w,
                                    Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                                    Eigen::Ref<Matrix> Huu) const = 0;
  // Range [first, last] of joint control indices the function depends on; false if it
  // depends on the state only.
  virtual bool control_range(Index* first, Index* last) const = 0;
  virtual bool is_linear() const = 0;
  // Throws InvalidProblem if it does not fit the joint dimensions.
  virtual void validate(Index nx, Index nu) const = 0;
};

// ||(x[a0], x[a1]) - (x[b0], x[b1]) + offset|| - min_distance >= 0: centre-distance collision
// avoidance; the constant offset (o0, o1) = (circle offset of a) - (circle offset of b) places
// the two circles away from the agents' centres (a car covered by several circles).
//
// With several offsets the value is the least over them: one constraint for two cars covered
// by circles, the distance of their closest pair of circles. (One constraint per pair of
// circles would put up to n_a * n_b nearly parallel rows at a knot, some exact duplicates when
// the cars have the same length: a degenerate working set whose multipliers are not unique.)
// The derivatives are those of the closest pair (the first on a tie): the function is smooth
// wherever that pair is unique. It is not convex: as the cars move past each other the closest
// pair switches, and a step that keeps one pair's linearised row can bring another pair closer.
//
// With `hull` (offsets on one line, the same first coordinate) the value is the least over the
// whole segment between the extreme offsets instead: the distance between the two cars' hulls
// of circles (capsules). It is convex in the relative position (the distance to a segment), so
// its linearisation never over-states it, and C1 (its curvature is zero beside the segment).
class CollisionAvoidance final : public ConstraintFunction {
 public:
  using Offset = std::array<double, 2>;
  CollisionAvoidance(Index a0, Index a1, Index b0, Index b1, double min_distance,
                     double offset0 = 0.0, double offset1 = 0.0);
  CollisionAvoidance(Index a0, Index a1, Index b0, Index b1, double min_distance,
                     std::vector<Offset> offsets, bool hull = false);
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void gradient(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                            double w, Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                            Eigen::Ref<Matrix> Huu) const override;
  bool control_range(Index*, Index*) const override { return false; }
  bool is_linear() const override { return false; }
  void validate(Index nx, Index nu) const override;
  const std::vector<Offset>& offsets() const { return off_; }

 private:
  // The closest offset's centre difference (dx, dy) and its length.
  void closest(const Eigen::Ref<const Vector>& x, double* dx, double* dy, double* r) const;
  Index idx_[4];
  double d_;
  std::vector<Offset> off_;
  bool hull_ = false;
  double lo_ = 0.0, hi_ = 0.0;  // hull: the offsets' range along the second coordinate
};

// Affine in one component: sign * (z[index] - bound) >= 0 (or = 0), z = state or control.
// sign = +1: lower bound z >= bound; sign = -1: upper bound z <= bound.
class LinearComponent final : public ConstraintFunction {
 public:
  enum class Variable { State, Control };
  LinearComponent(Variable var, Index index, double sign, double bound);
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void gradient(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>&,
                            double, Eigen::Ref<Matrix>, Eigen::Ref<Matrix>,
                            Eigen::Ref<Matrix>) const override {}
  bool control_range(Index* first, Index* last) const override;
  bool is_linear() const override { return true; }
  void validate(Index nx, Index nu) const override;

 private:
  Variable var_;
  Index index_;
  double sign_, bound_;
};

// Sparse affine in the state: sum_k a_k x[i_k] + b >= 0 (or = 0). For example a following
// (headway) constraint p_leader - p_ego - h v_ego - gap >= 0.
class LinearStateCombination final : public ConstraintFunction {
 public:
  LinearStateCombination(std::vector<std::pair<Index, double>> terms, double offset);
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void gradient(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>&,
                            double, Eigen::Ref<Matrix>, Eigen::Ref<Matrix>,
                            Eigen::Ref<Matrix>) const override {}
  bool control_range(Index*, Index*) const override { return false; }
  bool is_linear() const override { return true; }
  void validate(Index nx, Index nu) const override;

 private:
  std::vector<std::pair<Index, double>> terms_;
  double offset_;
};

std::shared_ptr<ConstraintFunction> make_state_lower_bound(Index index, double bound);
std::shared_ptr<ConstraintFunction> make_state_upper_bound(Index index, double bound);
std::shared_ptr<ConstraintFunction> make_control_lower_bound(Index index, double bound);
std::shared_ptr<ConstraintFunction> make_control_upper_bound(Index index, double bound);
// x[index] - value (use as an equality, e.g. terminal p_lat(T) = lane centre).
std::shared_ptr<ConstraintFunction> make_state_equality(Index index, double value);

enum class ConstraintKind { Equality, Inequality };

// One scalar constraint of one player at knots first_knot..last_knot (inclusive; knot T is the
// terminal state, where the control is not available). last_knot = -1 means T.
struct Constraint {
  std::shared_ptr<const ConstraintFunction> function;
  Index owner = -1;  // player index
  ConstraintKind kind = ConstraintKind::Inequality;
  Index first_knot = 0;
  Index last_knot = -1;
  // Optional per-knot shift added to the function's value (empty: none; else horizon + 1
  // entries): one constraint whose bound varies over the horizon, e.g. a following gap that is
  // relaxed now and recovers over the first seconds, with the problem's shape unchanged.
  std::vector<double> knot_offset;
  Index last(Index horizon) const { return last_knot < 0 ? horizon : last_knot; }
  double offset(Index t) const {
    return knot_offset.empty() ? 0.0 : knot_offset[static_cast<size_t>(t)];
  }
  bool active(Index t, Index horizon) const { return t >= first_knot && t <= last(horizon); }
  // How far the nonlinear constraint is from holding at knot t for (x, u) (u: zero at the
  // terminal knot): |c + offset| for an equality, max(0, -(c + offset)) for an inequality,
  // infinite where the value is not finite (a NaN state violates every constraint).
  double violation(Index t, const Eigen::Ref<const Vector>& x,
                   const Eigen::Ref<const Vector>& u) const {
    const double g = function->value(x, u) + offset(t);
    if (!std::isfinite(g)) return std::numeric_limits<double>::infinity();
    return kind == ConstraintKind::Equality ? std::abs(g) : std::max(0.0, -g);
  }
};

}  // namespace mhgame::planner
