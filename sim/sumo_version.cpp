#include "sim/sumo_version.hpp"

#include <libsumo/libsumo.h>

namespace mhgame::sim {

std::string sumoVersion() {
  return libsumo::Simulation::getVersion().second;
}

}  // namespace mhgame::sim
