# mhgame_common: typed YAML configs with validation and overrides, logging, version.
file(GLOB MHGAME_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mhgame_common ${MHGAME_COMMON_SOURCES})
target_include_directories(mhgame_common PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_common PUBLIC yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json Eigen3::Eigen
                      PRIVATE mhgame_warnings)
target_compile_definitions(mhgame_common PUBLIC MHGAME_VERSION="${PROJECT_VERSION}")
# The source path only where it is read (sourceDir()): the other objects do not depend on where
# the checkout is, so a compiler cache can share them between checkouts.
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS
                            MHGAME_SOURCE_DIR="${MHGAME_SOURCE_DIR}")
