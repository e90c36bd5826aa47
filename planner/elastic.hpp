#pragma once
// Elastic (soft) constraints in the game's own terms. A soft inequality c(x) >= 0 of player i
// becomes, at every knot 0 < t < T where it is defined,
//     c(x_t) + s_t >= 0,   player i's stage cost += weight * s_t^2,
// where the slack s is one more control of player i (an input of its agent that moves no
// state: SlackedAgent). The solver is unchanged. A slack row depends on its owner's control at
// the same stage, so any start state leaves the linearised rows consistent: phase 1 never has
// to exclude a row, and a game that its hard rows make infeasible from x0 gives the plan of
// least weighted squared violation instead of Infeasible.
//
// Why a quadratic penalty and not the exact L1 one (weight * s with s >= 0): the active set
// would hold every slack's bound s >= 0 as a working-set row of its own, at every knot of every
// soft row (about 900 rows in an 8-player scene), added one LQ solve at a time by the primal
// method, and a primal-dual update that adds a row and its bound at a violated knot makes the
// working set inconsistent. Measured on the closed loop (docs/closed-loop.md): every replan hit
// its LQ-solve cap. With the free slack the working set has the hard game's rows. The price:
// the penalty is not exact. Where the hard game has a solution with multiplier mu on a row, the
// soft one breaks that row by about mu / (2 weight), so the weight is large (1e5 per m^2: a
// multiplier of 10 costs 0.05 mm).
//
// Knot T carries no control: a soft row does not constrain it (the closed loop checks the
// committed part of every plan independently). Only state inequalities can be softened: control
// bounds stay hard.
#include <memory>
#include <vector>

#include "planner/constraints.hpp"
#include "planner/costs.hpp"
#include "planner/dynamics.hpp"
#include "planner/game.hpp"

namespace mhgame::planner {

struct SolveResult;  // solver.hpp

/// An agent's dynamics with `slacks` more controls after its own, which move nothing.
class SlackedAgent final : public AgentDynamics {
 public:
  SlackedAgent(std::shared_ptr<const AgentDynamics> inner, Index slacks);
  Index state_dim() const override { return inner_->state_dim(); }
  Index control_dim() const override { return inner_->control_dim() + slacks_; }
  Index position_index(int axis) const override { return inner_->position_index(axis); }
  bool is_linear() const override { return inner_->is_linear(); }
  void step(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
            Eigen::Ref<Vector> x_next) const override;
  void jacobians(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u, double dt,
                 Eigen::Ref<Matrix> A, Eigen::Ref<Matrix> B) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                            double dt, const Eigen::Ref<const Vector>& w, Eigen::Ref<Matrix> Hxx,
                            Eigen::Ref<Matrix> Hux, Eigen::Ref<Matrix> Huu) const override;
  const AgentDynamics& inner() const { return *inner_; }
  Index slacks() const { return slacks_; }

 private:
  std::shared_ptr<const AgentDynamics> inner_;
  Index slacks_;
};

/// inner(x) + scale * u[slack]: a state constraint with its slack, the joint control `slack` in
/// units of `scale` (soften scales it by 1 / sqrt(weight), so that the slack control's Hessian
/// is that of the other controls and the stage systems stay well conditioned).
class ElasticRowFunction final : public ConstraintFunction {
 public:
  ElasticRowFunction(std::shared_ptr<const ConstraintFunction> inner, Index slack,
                     double scale = 1.0);
  double value(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u) const override;
  void gradient(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                Eigen::Ref<Vector> gx, Eigen::Ref<Vector> gu) const override;
  void add_weighted_hessian(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                            double w, Eigen::Ref<Matrix> Hxx, Eigen::Ref<Matrix> Hux,
                            Eigen::Ref<Matrix> Huu) const override;
  bool control_range(Index* first, Index* last) const override;
  bool is_linear() const override { return inner_->is_linear(); }
  void validate(Index nx, Index nu) const override;
  const ConstraintFunction& inner() const { return *inner_; }
  Index slack() const { return slack_; }
  double scale() const { return scale_; }

 private:
  std::shared_ptr<const ConstraintFunction> inner_;
  Index slack_;
  double scale_;
};

/// The penalty of soft rows: `weight` times the squared slack per knot (problem units: per m^2
/// for positions).
struct ElasticPenalty {
  double weight = 1e5;
};

/// A soft row: constraint `constraint` of the problem, its slack the joint control `slack`
/// (a control of the constraint's owner that moves no state).
struct SoftRow {
  Index constraint = -1;
  Index slack = -1;
};

/// Softens the rows in place: each inequality's function gets its slack, its knots end at T - 1,
/// and its owner's running cost gets weight * slack^2; the initial guess becomes a trajectory
/// whose slacks make every soft row hold (the problem's own guess, or the rollout of zero
/// controls from its guess state or x0). The problem's dynamics must already carry the slack
/// controls (SlackedAgent). Throws InvalidProblem on a row that is not a state-only inequality,
/// a slack outside its owner's extra controls or used twice, or a weight not finite and > 0.
void soften(GameProblem& problem, const std::vector<SoftRow>& rows, const ElasticPenalty& penalty);

/// Starts the softened problem from a trajectory of the game before softening (its states and
/// its controls, every agent's own controls in the same order): the slack controls are inserted
/// after each agent's own and set so that every soft row holds, as soften does for its guess.
/// False (the guess unchanged) when the sizes do not fit or a value is not finite.
bool startFrom(GameProblem& soft, const std::vector<SoftRow>& rows, const std::vector<Vector>& xs,
               const std::vector<Vector>& us);

/// The slacks a result uses over the soft rows' knots (a negative slack is an idle one and counts
/// as 0): the largest and where (the SoftRow's index and the knot; -1, -1: none positive).
struct SlackUse {
  double max = 0.0;
  double sum = 0.0;  ///< over rows and knots: the L1 violation the plan accepts
  Index row = -1, knot = -1;
};
SlackUse slackUse(const GameProblem& problem, const std::vector<SoftRow>& rows,
                  const SolveResult& result);

}  // namespace mhgame::planner
