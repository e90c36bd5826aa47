#include "common/version.hpp"

#include <spdlog/version.h>
#include <yaml-cpp/yaml.h>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace mhgame {

std::string version() {
  return MHGAME_VERSION;
}

std::string sourceDir() {
  return MHGAME_SOURCE_DIR;
}

std::string versionLine() {
  return "mhgame " + version() + " (Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
         std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION) +
         ", spdlog " + std::to_string(SPDLOG_VER_MAJOR) + "." + std::to_string(SPDLOG_VER_MINOR) +
         ", nlohmann-json " + std::to_string(NLOHMANN_JSON_VERSION_MAJOR) + "." +
         std::to_string(NLOHMANN_JSON_VERSION_MINOR) + ")";
}

}  // namespace mhgame
