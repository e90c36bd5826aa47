// `mhgame solve`: placeholder registration until the multi-hypothesis builder lands.
#include "app/command.hpp"

namespace mhgame::app {

void addSolveCommand(CLI::App&, CommonOptions&, Action&) {}

}  // namespace mhgame::app
