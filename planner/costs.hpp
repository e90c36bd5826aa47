#pragma once
// Cost terms with analytic gradients and Hessians, and a player's cost as a weighted list of
// terms. Terms are functions of the JOINT state and JOINT control, so a player's cost can
// reference any agent's blocks (the game builder adds other agents' terms scaled by a
// politeness weight). Conventions: no factor 1/2 (u'Ru means exactly u'Ru).
#include <memory>
#include <vector>

#include "planner/types.hpp"

namespace mhgame::planner {

class CostTerm {
 public:
  virtual ~CostTerm() = default;
  virtual double value(const Eigen::Ref<const Vector>& x,
                       const Eigen::Ref<const Vector>& u) const = 0;
  // Adds weight * (gradient, Hessian) into gx (nx), gu (nu), Hxx (nx x nx), Hux (nu x nx), Huu.
  virtual void add_derivatives(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                               double weight, Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu,
                               Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                               Eigen::Ref<Matrix> Huu) const = 0;
  virtual bool uses_control() const = 0;
  // Throws InvalidProblem if the term does not fit joint dimensions (nx, nu).
  virtual void validate(Index nx, Index nu) const = 0;
};

// (u[offset : offset+k])' R (u[offset : offset+k]), R symmetric positive semidefinite (k x k).
class QuadraticControlCost final : public CostTerm {
 public:
  QuadraticControlCost(Index control_offset, Matrix R);
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void add_derivatives(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                       double weight, Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu,
                       Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                       Eigen::Ref<Matrix> Huu) const override;
  bool uses_control() const override { return true; }
  void validate(Index nx, Index nu) const override;

 private:
  Index offset_;
  Matrix R_;
};

// (x[index] - target)^2: speed tracking (index = v_long) or lane-centre tracking (p_lat).
class StateTrackingCost final : public CostTerm {
 public:
  StateTrackingCost(Index state_index, double target) : index_(state_index), target_(target) {}
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void add_derivatives(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                       double weight, Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu,
                       Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                       Eigen::Ref<Matrix> Huu) const override;
  bool uses_control() const override { return false; }
  void validate(Index nx, Index nu) const override;

 private:
  Index index_;
  double target_;
};

// 1/2 [x;u]' H [x;u] + h'[x;u] over the joint state (size nx) and control (H symmetric,
// size nx + nu, or nx for a state-only / terminal term).
class GeneralQuadraticCost final : public CostTerm {
 public:
  GeneralQuadraticCost(Index nx, Matrix H, Vector h);
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void add_derivatives(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                       double weight, Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu,
                       Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                       Eigen::Ref<Matrix> Huu) const override;
  bool uses_control() const override { return H_.rows() > nx_; }
  void validate(Index nx, Index nu) const override;

 private:
  Index nx_;
  Matrix H_;
  Vector h_;
};

// Convenience factories (joint indices).
std::shared_ptr<CostTerm> make_control_cost(Index control_offset, const Matrix& R);
std::shared_ptr<CostTerm> make_speed_tracking(Index v_long_index, double target_speed);
std::shared_ptr<CostTerm> make_lane_tracking(Index p_lat_index, double lane_centre);

// A player's cost: sum over running terms active on stages [first_stage, last_stage) of
// weight * term(x_t, u_t), plus sum over terminal terms of weight * term(x_T).
struct RunningCostTerm {
  double weight = 1.0;
  std::shared_ptr<const CostTerm> term;
  Index first_stage = 0;
  Index last_stage = -1;  // exclusive; -1 = until the end of the horizon
  bool active(Index t, Index horizon) const {
    return t >= first_stage && t < (last_stage < 0 ? horizon : last_stage);
  }
};
struct TerminalCostTerm {
  double weight = 1.0;
  std::shared_ptr<const CostTerm> term;
};

struct PlayerCost {
  std::vector<RunningCostTerm> running;
  std::vector<TerminalCostTerm> terminal;

  PlayerCost& add_running(double weight, std::shared_ptr<const CostTerm> term,
                          Index first_stage = 0, Index last_stage = -1);
  PlayerCost& add_terminal(double weight, std::shared_ptr<const CostTerm> term);
  // Appends every term of `other` scaled by `scale` (running terms only if terminal == false).
  PlayerCost& add_scaled(const PlayerCost& other, double scale, bool include_terminal);

  double stage_value(Index t, Index horizon, const Eigen::Ref<const Vector>& x,
                     const Eigen::Ref<const Vector>& u) const;
  double terminal_value(const Eigen::Ref<const Vector>& x,
                        const Eigen::Ref<const Vector>& u_zero) const;
};

}  // namespace mhgame::planner
