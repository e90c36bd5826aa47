#pragma once
// Agent dynamics models with analytic first and second derivatives, and the joint (product)
// dynamics of all agents. Immutable models: evaluation writes into caller-owned storage.
//   DoubleIntegrator: state [p_lat, p_long, v_lat, v_long], control [a_lat, a_long],
//                     explicit Euler or exact zero-order hold.
//   Unicycle:         state [p_x, p_y, heading, speed], control [yaw_rate, accel], explicit Euler.
#include <memory>
#include <vector>

#include "planner/types.hpp"

namespace mhgame::planner {

enum class Integrator { ExplicitEuler, ZeroOrderHold };

class AgentDynamics {
 public:
  virtual ~AgentDynamics() = default;
  virtual Index state_dim() const = 0;
  virtual Index control_dim() const = 0;
  // Indices (within the agent's state) of the planar position used by collision constraints.
  virtual Index position_index(int axis) const = 0;
  virtual bool is_linear() const = 0;
  // x_next = f(x, u).
  virtual void step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
                    Eigen::Ref<Vector> x_next) const = 0;
  // Writes A = df/dx (nx x nx) and B = df/du (nx x nu).
  virtual void jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                         double dt, Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const = 0;
  // Adds sum_k w_k * d^2 f_k / d(x,u)^2 into Hxx (nx x nx), Hux (nu x nx), Huu (nu x nu).
  virtual void add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                    const Eigen::Ref<const Vector>& u, double dt,
                                    const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                                    Eigen::Ref<Matrix> Hux, Eigen::Ref<Matrix> Huu) const = 0;
};

class DoubleIntegrator final : public AgentDynamics {
 public:
  // State indices.
  static constexpr Index kLat = 0, kLong = 1, kVLat = 2, kVLong = 3;
  explicit DoubleIntegrator(Integrator integrator = Integrator::ExplicitEuler)
      : integrator_(integrator) {}
  Index state_dim() const override { return 4; }
  Index control_dim() const override { return 2; }
  Index position_index(int axis) const override { return axis == 0 ? kLat : kLong; }
  bool is_linear() const override { return true; }
  Integrator integrator() const { return integrator_; }
  void step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
            Eigen::Ref<Vector> x_next) const override;
  void jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
                 Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>&,
                            double, const Eigen::Ref<const Vector>&, Eigen::Ref<Matrix>,
                            Eigen::Ref<Matrix>, Eigen::Ref<Matrix>) const override {}

 private:
  Integrator integrator_;
};

class Unicycle final : public AgentDynamics {
 public:
  static constexpr Index kX = 0, kY = 1, kHeading = 2, kSpeed = 3;
  Index state_dim() const override { return 4; }
  Index control_dim() const override { return 2; }
  Index position_index(int axis) const override { return axis == 0 ? kX : kY; }
  bool is_linear() const override { return false; }
  void step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
            Eigen::Ref<Vector> x_next) const override;
  void jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
                 Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                            double dt, const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                            Eigen::Ref<Matrix> Hux, Eigen::Ref<Matrix> Huu) const override;
};

// Product of agent dynamics: x = (x^1, ..., x^M), u = (u^1, ..., u^M).
class JointDynamics {
 public:
  JointDynamics() = default;
  explicit JointDynamics(std::vector<std::shared_ptr<const AgentDynamics>> agents);
  Index num_agents() const { return static_cast<Index>(agents_.size()); }
  Index state_dim() const { return nx_; }
  Index control_dim() const { return nu_; }
  Index state_offset(Index agent) const { return x_off_.at(static_cast<size_t>(agent)); }
  Index control_offset(Index agent) const { return u_off_.at(static_cast<size_t>(agent)); }
  Index agent_state_dim(Index agent) const { return agent_ref(agent).state_dim(); }
  Index agent_control_dim(Index agent) const { return agent_ref(agent).control_dim(); }
  // Joint-state index of an agent's planar position component (axis 0 or 1).
  Index position_index(Index agent, int axis) const {
    return state_offset(agent) + agent_ref(agent).position_index(axis);
  }
  const AgentDynamics& agent_ref(Index agent) const {
    return *agents_.at(static_cast<size_t>(agent));
  }
  bool is_linear() const;

  void step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
            Eigen::Ref<Vector> x_next) const;
  // Writes the full (block-diagonal) A (nx x nx) and B (nx x nu).
  void jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
                 Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const;
  // Adds sum_k w_k d^2 f_k into the joint Hessian blocks Hxx (nx x nx), Hux (nu x nx), Huu.
  void add_weighted_hessian(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                            double dt, const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                            Eigen::Ref<Matrix> Hux, Eigen::Ref<Matrix> Huu) const;

 private:
  std::vector<std::shared_ptr<const AgentDynamics>> agents_;
  std::vector<Index> x_off_, u_off_;
  Index nx_ = 0, nu_ = 0;
};

}  // namespace mhgame::planner
