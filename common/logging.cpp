#include "common/logging.hpp"

#include <algorithm>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace mhgame {

const std::vector<std::string>& logLevelNames() {
  static const std::vector<std::string> names{"trace", "debug", "info", "warn", "error", "off"};
  return names;
}

bool setLogLevel(const std::string& name) {
  const auto& names = logLevelNames();
  if (std::find(names.begin(), names.end(), name) == names.end()) return false;
  auto logger = spdlog::get("mhgame");
  if (!logger) {
    logger = spdlog::stderr_color_mt("mhgame");
    logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  }
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(name));
  return true;
}

}  // namespace mhgame
