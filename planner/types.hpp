#pragma once
// Basic numeric types of the planner. Double precision throughout.
#include <Eigen/Core>

namespace mhgame::planner {

using Index = Eigen::Index;
using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;

}  // namespace mhgame::planner
