#pragma once
#include <string>

namespace mhgame::sim {

/// The version of the libsumo this binary links (as libsumo reports it).
std::string sumoVersion();

}  // namespace mhgame::sim
