#pragma once
// Logging setup for the command line: spdlog to stderr, level chosen by --log-level.
#include <string>
#include <vector>

namespace mhgame {

/// The accepted --log-level names, most verbose first.
const std::vector<std::string>& logLevelNames();

/// Sets the default logger's level; returns false for an unknown name.
bool setLogLevel(const std::string& name);

}  // namespace mhgame
