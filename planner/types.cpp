// String conversions of the planner's shared enums.
#include "planner/types.hpp"

namespace mhgame::planner {

const char* to_string(SolveStatus status) {
  switch (status) {
    case SolveStatus::Converged:
      return "Converged";
    case SolveStatus::MaxIterations:
      return "MaxIterations";
    case SolveStatus::Infeasible:
      return "Infeasible";
    case SolveStatus::DualInfeasible:
      return "DualInfeasible";
    case SolveStatus::NumericalFailure:
      return "NumericalFailure";
    case SolveStatus::TimeBudgetExceeded:
      return "TimeBudgetExceeded";
    case SolveStatus::NoProgress:
      return "NoProgress";
  }
  return "Unknown";
}

const char* to_string(StageEquilibrium concept_kind) {
  switch (concept_kind) {
    case StageEquilibrium::Nash:
      return "nash";
    case StageEquilibrium::ConstraintPreserving:
      return "constraint-preserving";
  }
  return "unknown";
}

}  // namespace mhgame::planner
