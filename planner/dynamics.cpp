// Agent and joint dynamics: discretised double integrator (Euler / ZOH), unicycle, product.
#include "planner/dynamics.hpp"

#include <cmath>

namespace mhgame::planner {

void DoubleIntegrator::step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                            double dt, Eigen::Ref<Vector> x_next) const {
  const double h = integrator_ == Integrator::ZeroOrderHold ? 0.5 * dt * dt : 0.0;
  for (int a = 0; a < 2; ++a) {
    x_next(a) = x(a) + dt * x(2 + a) + h * u(a);
    x_next(2 + a) = x(2 + a) + dt * u(a);
  }
}

void DoubleIntegrator::jacobians(const Eigen::Ref<const Vector>&, const Eigen::Ref<const Vector>&,
                                 double dt, Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const {
  const double h = integrator_ == Integrator::ZeroOrderHold ? 0.5 * dt * dt : 0.0;
  A.setIdentity();
  B.setZero();
  for (int a = 0; a < 2; ++a) {
    A(a, 2 + a) = dt;
    B(a, a) = h;
    B(2 + a, a) = dt;
  }
}

void Unicycle::step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
                    Eigen::Ref<Vector> x_next) const {
  const double th = x(kHeading), v = x(kSpeed);
  x_next(kX) = x(kX) + dt * v * std::cos(th);
  x_next(kY) = x(kY) + dt * v * std::sin(th);
  x_next(kHeading) = th + dt * u(0);
  x_next(kSpeed) = v + dt * u(1);
}

void Unicycle::jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>&,
                         double dt, Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const {
  const double th = x(kHeading), v = x(kSpeed);
  A.setIdentity();
  B.setZero();
  A(kX, kHeading) = -dt * v * std::sin(th);
  A(kX, kSpeed) = dt * std::cos(th);
  A(kY, kHeading) = dt * v * std::cos(th);
  A(kY, kSpeed) = dt * std::sin(th);
  B(kHeading, 0) = dt;
  B(kSpeed, 1) = dt;
}

void Unicycle::add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                    const Eigen::Ref<const Vector>&, double dt,
                                    const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                                    Eigen::Ref<Matrix>, Eigen::Ref<Matrix>) const {
  const double th = x(kHeading), v = x(kSpeed);
  const double c = std::cos(th), s = std::sin(th);
  // f_x = x + dt v cos(th); f_y = y + dt v sin(th).
  const double d_thth = dt * (-w(kX) * v * c - w(kY) * v * s);
  const double d_thv = dt * (-w(kX) * s + w(kY) * c);
  Hxx(kHeading, kHeading) += d_thth;
  Hxx(kHeading, kSpeed) += d_thv;
  Hxx(kSpeed, kHeading) += d_thv;
}

JointDynamics::JointDynamics(std::vector<std::shared_ptr<const AgentDynamics>> agents)
    : agents_(std::move(agents)) {
  for (const auto& a : agents_) {
    if (!a) throw InvalidProblem("JointDynamics: null agent dynamics");
    x_off_.push_back(nx_);
    u_off_.push_back(nu_);
    nx_ += a->state_dim();
    nu_ += a->control_dim();
  }
}

bool JointDynamics::is_linear() const {
  for (const auto& a : agents_)
    if (!a->is_linear()) return false;
  return true;
}

void JointDynamics::step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                         double dt, Eigen::Ref<Vector> x_next) const {
  for (size_t k = 0; k < agents_.size(); ++k) {
    const Index nx = agents_[k]->state_dim(), nu = agents_[k]->control_dim();
    agents_[k]->step(x.segment(x_off_[k], nx), u.segment(u_off_[k], nu), dt,
                     x_next.segment(x_off_[k], nx));
  }
}

void JointDynamics::jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                              double dt, Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const {
  A.setZero();
  B.setZero();
  for (size_t k = 0; k < agents_.size(); ++k) {
    const Index nx = agents_[k]->state_dim(), nu = agents_[k]->control_dim();
    agents_[k]->jacobians(x.segment(x_off_[k], nx), u.segment(u_off_[k], nu), dt,
                          A.block(x_off_[k], x_off_[k], nx, nx),
                          B.block(x_off_[k], u_off_[k], nx, nu));
  }
}

void JointDynamics::add_weighted_hessian(const Eigen::Ref<const Vector>& x,
                                         const Eigen::Ref<const Vector>& u, double dt,
                                         const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                                         Eigen::Ref<Matrix> Hux, Eigen::Ref<Matrix> Huu) const {
  for (size_t k = 0; k < agents_.size(); ++k) {
    if (agents_[k]->is_linear()) continue;
    const Index nx = agents_[k]->state_dim(), nu = agents_[k]->control_dim();
    agents_[k]->add_weighted_hessian(
        x.segment(x_off_[k], nx), u.segment(u_off_[k], nu), dt, w.segment(x_off_[k], nx),
        Hxx.block(x_off_[k], x_off_[k], nx, nx), Hux.block(u_off_[k], x_off_[k], nu, nx),
        Huu.block(u_off_[k], u_off_[k], nu, nu));
  }
}

}  // namespace mhgame::planner
