// Finite-difference checks of every dynamics, cost and constraint derivative (gradients,
// Jacobians and Hessians, including the dynamics' weighted second derivatives).
#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "planner/constraints.hpp"
#include "planner/costs.hpp"
#include "planner/dynamics.hpp"

namespace mhgame::planner {
namespace {

constexpr double kH = 1e-6;

Vector random_vec(std::mt19937& rng, Index n, double s = 1.0) {
  std::normal_distribution<double> nd(0.0, s);
  Vector v(n);
  for (Index i = 0; i < n; ++i) v(i) = nd(rng);
  return v;
}

// Central differences of a scalar function of z = [x; u].
Vector fd_gradient(const std::function<double(const Vector&)>& f, const Vector& z) {
  Vector g(z.size());
  for (Index i = 0; i < z.size(); ++i) {
    Vector a = z, b = z;
    a(i) += kH;
    b(i) -= kH;
    g(i) = (f(a) - f(b)) / (2 * kH);
  }
  return g;
}

Matrix fd_hessian(const std::function<Vector(const Vector&)>& grad, const Vector& z) {
  Matrix H(z.size(), z.size());
  for (Index i = 0; i < z.size(); ++i) {
    Vector a = z, b = z;
    a(i) += kH;
    b(i) -= kH;
    H.col(i) = (grad(a) - grad(b)) / (2 * kH);
  }
  return H;
}

void check_dynamics(const AgentDynamics& dyn, std::mt19937& rng) {
  const Index nx = dyn.state_dim(), nu = dyn.control_dim();
  const double dt = 0.3;
  for (int trial = 0; trial < 5; ++trial) {
    const Vector x = random_vec(rng, nx), u = random_vec(rng, nu), w = random_vec(rng, nx);
    Matrix A(nx, nx), B(nx, nu);
    dyn.jacobians(x, u, dt, A, B);
    Matrix J(nx, nx + nu);
    for (Index i = 0; i < nx + nu; ++i) {
      Vector xa = x, xb = x, ua = u, ub = u;
      if (i < nx) {
        xa(i) += kH;
        xb(i) -= kH;
      } else {
        ua(i - nx) += kH;
        ub(i - nx) -= kH;
      }
      Vector fa(nx), fb(nx);
      dyn.step(xa, ua, dt, fa);
      dyn.step(xb, ub, dt, fb);
      J.col(i) = (fa - fb) / (2 * kH);
    }
    EXPECT_LT((J.leftCols(nx) - A).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((J.rightCols(nu) - B).cwiseAbs().maxCoeff(), 1e-7);
    // Hessian of w' f(x, u).
    Matrix Hxx = Matrix::Zero(nx, nx), Hux = Matrix::Zero(nu, nx), Huu = Matrix::Zero(nu, nu);
    dyn.add_weighted_hessian(x, u, dt, w, Hxx, Hux, Huu);
    auto grad = [&](const Vector& z) {
      Matrix Az(nx, nx), Bz(nx, nu);
      dyn.jacobians(z.head(nx), z.tail(nu), dt, Az, Bz);
      Vector g(nx + nu);
      g.head(nx) = Az.transpose() * w;
      g.tail(nu) = Bz.transpose() * w;
      return g;
    };
    Vector z(nx + nu);
    z << x, u;
    const Matrix Hfd = fd_hessian(grad, z);
    EXPECT_LT((Hfd.topLeftCorner(nx, nx) - Hxx).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((Hfd.bottomLeftCorner(nu, nx) - Hux).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((Hfd.bottomRightCorner(nu, nu) - Huu).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(Models, DoubleIntegratorEulerAndZohDerivatives) {
  std::mt19937 rng(1);
  check_dynamics(DoubleIntegrator(Integrator::ExplicitEuler), rng);
  check_dynamics(DoubleIntegrator(Integrator::ZeroOrderHold), rng);
}

TEST(Models, DoubleIntegratorZohIsExactForConstantAcceleration) {
  DoubleIntegrator zoh(Integrator::ZeroOrderHold), euler(Integrator::ExplicitEuler);
  Vector x(4), u(2), xn(4);
  x << 1, 2, 3, 4;
  u << 0.5, -1;
  const double dt = 0.4;
  zoh.step(x, u, dt, xn);
  EXPECT_NEAR(xn(0), 1 + 3 * dt + 0.5 * 0.5 * dt * dt, 1e-14);
  EXPECT_NEAR(xn(1), 2 + 4 * dt - 0.5 * dt * dt, 1e-14);
  EXPECT_NEAR(xn(3), 4 - dt, 1e-14);
  euler.step(x, u, dt, xn);
  EXPECT_NEAR(xn(0), 1 + 3 * dt, 1e-14);  // explicit Euler: u only moves v
}

TEST(Models, UnicycleDerivatives) {
  std::mt19937 rng(2);
  check_dynamics(Unicycle(), rng);
}

TEST(Models, JointDynamicsDerivativesAndOffsets) {
  auto di = std::make_shared<DoubleIntegrator>(Integrator::ZeroOrderHold);
  auto uni = std::make_shared<Unicycle>();
  JointDynamics jd({di, uni, di});
  EXPECT_EQ(jd.state_dim(), 12);
  EXPECT_EQ(jd.control_dim(), 6);
  EXPECT_EQ(jd.state_offset(2), 8);
  EXPECT_EQ(jd.control_offset(1), 2);
  EXPECT_EQ(jd.position_index(1, 1), 5);
  EXPECT_FALSE(jd.is_linear());
  std::mt19937 rng(3);
  const Index nx = 12, nu = 6;
  const double dt = 0.25;
  const Vector x = random_vec(rng, nx), u = random_vec(rng, nu), w = random_vec(rng, nx);
  Matrix A(nx, nx), B(nx, nu);
  jd.jacobians(x, u, dt, A, B);
  Vector z(nx + nu);
  z << x, u;
  auto f = [&](const Vector& zz, Index k) {
    Vector out(nx);
    jd.step(zz.head(nx), zz.tail(nu), dt, out);
    return out(k);
  };
  for (Index k = 0; k < nx; ++k) {
    const Vector g = fd_gradient([&](const Vector& zz) { return f(zz, k); }, z);
    EXPECT_LT((g.head(nx) - A.row(k).transpose()).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((g.tail(nu) - B.row(k).transpose()).cwiseAbs().maxCoeff(), 1e-7);
  }
  Matrix Hxx = Matrix::Zero(nx, nx), Hux = Matrix::Zero(nu, nx), Huu = Matrix::Zero(nu, nu);
  jd.add_weighted_hessian(x, u, dt, w, Hxx, Hux, Huu);
  auto wf = [&](const Vector& zz) {
    Vector out(nx);
    jd.step(zz.head(nx), zz.tail(nu), dt, out);
    return w.dot(out);
  };
  auto grad = [&](const Vector& zz) { return fd_gradient(wf, zz); };
  const Matrix Hfd = fd_hessian(grad, z);
  EXPECT_LT((Hfd.topLeftCorner(nx, nx) - Hxx).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((Hfd.bottomLeftCorner(nu, nx) - Hux).cwiseAbs().maxCoeff(), 1e-3);
}

void check_cost(const CostTerm& term, Index nx, Index nu, std::mt19937& rng) {
  term.validate(nx, nu);
  for (int trial = 0; trial < 3; ++trial) {
    Vector z = random_vec(rng, nx + nu);
    const double w = 1.7;
    Vector gx = Vector::Zero(nx), gu = Vector::Zero(nu);
    Matrix Hxx = Matrix::Zero(nx, nx), Hux = Matrix::Zero(nu, nx), Huu = Matrix::Zero(nu, nu);
    term.add_derivatives(z.head(nx), z.tail(nu), w, gx, gu, Hxx, Hux, Huu);
    auto f = [&](const Vector& zz) { return w * term.value(zz.head(nx), zz.tail(nu)); };
    const Vector g = fd_gradient(f, z);
    EXPECT_LT((g.head(nx) - gx).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((g.tail(nu) - gu).cwiseAbs().maxCoeff(), 1e-6);
    auto grad = [&](const Vector& zz) {
      Vector a = Vector::Zero(nx), b = Vector::Zero(nu);
      Matrix h1 = Matrix::Zero(nx, nx), h2 = Matrix::Zero(nu, nx), h3 = Matrix::Zero(nu, nu);
      term.add_derivatives(zz.head(nx), zz.tail(nu), w, a, b, h1, h2, h3);
      Vector out(nx + nu);
      out << a, b;
      return out;
    };
    const Matrix H = fd_hessian(grad, z);
    EXPECT_LT((H.topLeftCorner(nx, nx) - Hxx).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((H.bottomLeftCorner(nu, nx) - Hux).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((H.bottomRightCorner(nu, nu) - Huu).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST(Models, CostDerivatives) {
  std::mt19937 rng(4);
  const Index nx = 8, nu = 4;
  Matrix R(2, 2);
  R << 2.0, 0.3, 0.3, 5.0;
  check_cost(QuadraticControlCost(2, R), nx, nu, rng);
  check_cost(StateTrackingCost(3, 1.5), nx, nu, rng);
  Matrix H = Matrix::Random(nx + nu, nx + nu);
  H = (H + H.transpose()).eval();
  check_cost(GeneralQuadraticCost(nx, H, Vector::Random(nx + nu)), nx, nu, rng);
  // Values with the documented conventions (no factor 1/2 in u'Ru).
  Vector x = Vector::Zero(nx), u = Vector::Zero(nu);
  u(2) = 1.0;
  u(3) = 2.0;
  EXPECT_NEAR(QuadraticControlCost(2, R).value(x, u), 2 + 2 * 0.3 * 2 + 5 * 4, 1e-14);
  x(3) = 4.0;
  EXPECT_NEAR(StateTrackingCost(3, 1.5).value(x, u), 2.5 * 2.5, 1e-14);
}

// A circle set's value is the least of its circle pairs' values, and its gradient is the
// closest pair's: the oracle is one single-offset function per pair.
TEST(Models, CircleSetCollisionIsItsClosestPair) {
  std::mt19937 rng(11);
  const Index nx = 8, nu = 4;
  const std::vector<CollisionAvoidance::Offset> offs{{0.0, -3.0}, {0.0, 0.0}, {0.0, 3.0}};
  const CollisionAvoidance set(0, 1, 4, 5, 2.0, offs);
  for (int trial = 0; trial < 20; ++trial) {
    const Vector x = random_vec(rng, nx, 4.0), u = random_vec(rng, nu, 1.0);
    double best = 1e300;
    size_t arg = 0;
    for (size_t k = 0; k < offs.size(); ++k) {
      const double v = CollisionAvoidance(0, 1, 4, 5, 2.0, offs[k][0], offs[k][1]).value(x, u);
      if (v < best) {
        best = v;
        arg = k;
      }
    }
    EXPECT_NEAR(set.value(x, u), best, 1e-14);
    Vector g1(nx), g2(nx), gu(nu);
    set.gradient(x, u, g1, gu);
    CollisionAvoidance(0, 1, 4, 5, 2.0, offs[arg][0], offs[arg][1]).gradient(x, u, g2, gu);
    EXPECT_LT((g1 - g2).cwiseAbs().maxCoeff(), 1e-14);
  }
}

// A hull of circles along one line (a capsule): the distance to the closest point of the segment
// between the extreme offsets. Oracles: the least over 20001 circles spread along that segment
// (at most half their spacing, 1.25e-4, more, and never less);
// never more than the circles' own distance (a cover of them); convex in the relative position,
// so its linearisation never over-states it (the property the solver's linearised rows rely on).
TEST(Models, CircleHullCollisionIsTheDistanceToTheSegmentAndConvex) {
  std::mt19937 rng(13);
  const Index nx = 8, nu = 4;
  const std::vector<CollisionAvoidance::Offset> offs{{0.0, -3.0}, {0.0, 0.5}, {0.0, 2.0}};
  const CollisionAvoidance hull(0, 1, 4, 5, 2.0, offs, true), set(0, 1, 4, 5, 2.0, offs);
  std::vector<CollisionAvoidance::Offset> dense;
  for (int k = 0; k <= 20000; ++k) dense.push_back({0.0, -3.0 + 5.0 * k / 20000.0});
  const CollisionAvoidance fine(0, 1, 4, 5, 2.0, dense);
  for (int trial = 0; trial < 200; ++trial) {
    const Vector x = random_vec(rng, nx, 4.0), y = random_vec(rng, nx, 4.0);
    const Vector u = Vector::Zero(nu);
    EXPECT_LE(hull.value(x, u), fine.value(x, u) + 1e-14);
    EXPECT_GE(hull.value(x, u), fine.value(x, u) - 1.3e-4);
    EXPECT_LE(hull.value(x, u), set.value(x, u) + 1e-14);
    const Vector mid = 0.5 * (x + y);
    EXPECT_LE(hull.value(mid, u), 0.5 * (hull.value(x, u) + hull.value(y, u)) + 1e-12);
    Vector gx(nx), gu(nu);
    hull.gradient(x, u, gx, gu);
    EXPECT_GE(hull.value(y, u), hull.value(x, u) + gx.dot(y - x) - 1e-12);
  }
  EXPECT_THROW(CollisionAvoidance(0, 1, 4, 5, 1.0, {{0.0, -1.0}, {0.5, 1.0}}, true),
               InvalidProblem);
}

TEST(Models, PlayerCostStageRanges) {
  PlayerCost pc;
  pc.add_running(2.0, make_lane_tracking(0, 1.0), 3);
  pc.add_running(1.0, make_speed_tracking(1, 0.0), 0, 2);
  pc.add_terminal(5.0, make_lane_tracking(0, 0.0));
  Vector x(2), u(0);
  x << 2.0, 3.0;
  EXPECT_NEAR(pc.stage_value(0, 10, x, u), 9.0, 1e-14);
  EXPECT_NEAR(pc.stage_value(2, 10, x, u), 0.0, 1e-14);
  EXPECT_NEAR(pc.stage_value(5, 10, x, u), 2.0, 1e-14);
  EXPECT_NEAR(pc.terminal_value(x, u), 20.0, 1e-14);
  PlayerCost ego;
  ego.add_scaled(pc, 0.5, false);
  EXPECT_NEAR(ego.stage_value(5, 10, x, u), 1.0, 1e-14);
  EXPECT_TRUE(ego.terminal.empty());
}

void check_constraint(const ConstraintFunction& fn, Index nx, Index nu, std::mt19937& rng) {
  fn.validate(nx, nu);
  for (int trial = 0; trial < 4; ++trial) {
    Vector z = random_vec(rng, nx + nu, 3.0);
    Vector gx(nx), gu(nu);
    fn.gradient(z.head(nx), z.tail(nu), gx, gu);
    auto f = [&](const Vector& zz) { return fn.value(zz.head(nx), zz.tail(nu)); };
    const Vector g = fd_gradient(f, z);
    EXPECT_LT((g.head(nx) - gx).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((g.tail(nu) - gu).cwiseAbs().maxCoeff(), 1e-6);
    const double w = -0.8;
    Matrix Hxx = Matrix::Zero(nx, nx), Hux = Matrix::Zero(nu, nx), Huu = Matrix::Zero(nu, nu);
    fn.add_weighted_hessian(z.head(nx), z.tail(nu), w, Hxx, Hux, Huu);
    auto grad = [&](const Vector& zz) {
      Vector a(nx), b(nu);
      fn.gradient(zz.head(nx), zz.tail(nu), a, b);
      Vector out(nx + nu);
      out << w * a, w * b;
      return out;
    };
    const Matrix H = fd_hessian(grad, z);
    EXPECT_LT((H.topLeftCorner(nx, nx) - Hxx).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((H.bottomLeftCorner(nu, nx) - Hux).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((H.bottomRightCorner(nu, nu) - Huu).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST(Models, ConstraintDerivatives) {
  std::mt19937 rng(5);
  const Index nx = 8, nu = 4;
  check_constraint(CollisionAvoidance(0, 1, 4, 5, 3.354102), nx, nu, rng);
  check_constraint(CollisionAvoidance(0, 1, 4, 5, 1.5, 0.7, -0.3), nx, nu, rng);  // offsets
  // Several offsets (two cars covered by circles): the closest pair's derivatives. Random
  // points are away from ties between pairs, where the function is not differentiable.
  check_constraint(CollisionAvoidance(0, 1, 4, 5, 1.5, {{0.0, -2.0}, {0.0, 0.0}, {0.3, 2.5}}), nx,
                   nu, rng);
  // A hull (capsule): beside the segment and beyond its ends.
  for (int k = 0; k < 4; ++k)
    check_constraint(
        CollisionAvoidance(0, 1, 4, 5, 1.5, {{0.0, -2.0}, {0.0, 0.0}, {0.0, 2.5}}, true), nx, nu,
        rng);
  check_constraint(*make_state_lower_bound(2, -2.1), nx, nu, rng);
  check_constraint(*make_state_upper_bound(6, 1.0), nx, nu, rng);
  check_constraint(*make_control_lower_bound(1, -3.0), nx, nu, rng);
  check_constraint(*make_control_upper_bound(3, 3.0), nx, nu, rng);
  check_constraint(*make_state_equality(4, 2.0), nx, nu, rng);
  Vector x = Vector::Zero(nx), u = Vector::Zero(nu);
  x(0) = 3.0;
  x(1) = 4.0;
  EXPECT_NEAR(CollisionAvoidance(0, 1, 4, 5, 3.354102).value(x, u), 5.0 - 3.354102, 1e-14);
  EXPECT_NEAR(make_state_upper_bound(0, 1.0)->value(x, u), -2.0, 1e-14);
  EXPECT_THROW(CollisionAvoidance(0, 1, 4, 5, 1.0, std::vector<CollisionAvoidance::Offset>{}),
               InvalidProblem);
  EXPECT_NEAR(make_state_equality(1, 2.0)->value(x, u), 2.0, 1e-14);
}

}  // namespace
}  // namespace mhgame::planner
