#pragma once
// Basic numeric types of the planner, plus the small shared enums (solver status, stage
// equilibrium concept). Double precision throughout. Pure C++17 + Eigen.
#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace mhgame::planner {

using Index = Eigen::Index;
using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
using MatrixMap = Eigen::Map<Matrix>;
using VectorMap = Eigen::Map<Vector>;

// Thrown for malformed problems (mismatched dimensions, NaN inputs, bad indices, ...).
class InvalidProblem : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Outcome of a solve. Converged only if every convergence condition holds.
enum class SolveStatus {
  Converged,
  MaxIterations,       // outer-iteration or LQ-solve cap hit before convergence
  Infeasible,          // the (linearised) constraints of the working set have no solution
  DualInfeasible,      // active set cycles: no working set with non-negative multipliers
  NumericalFailure,    // singular / ill-conditioned stage system, NaN, ...
  TimeBudgetExceeded,  // optional wall-clock budget ran out
  NoProgress,          // feasible, but no step along the LQ direction shortens the next step
};

const char* to_string(SolveStatus status);

// How each player's stage stationarity treats the other players' stage controls.
enum class StageEquilibrium {
  Nash,                  // others' stage controls held fixed (paper eq. 7; default)
  ConstraintPreserving,  // the authors' formulation (docs/solver.md, "Stage concepts")
};

const char* to_string(StageEquilibrium concept_kind);

}  // namespace mhgame::planner
