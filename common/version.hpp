#pragma once
#include <string>

namespace mhgame {

/// The project's version (from CMake's project() call).
std::string version();

/// The source tree this binary was built from (its configs/, scripts/ and networks/).
std::string sourceDir();

/// One line naming mhgame's version and the libraries it was built with.
std::string versionLine();

}  // namespace mhgame
