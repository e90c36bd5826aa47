# mhgame_planner: the constrained feedback Nash game solver. No SUMO dependency, ever.
file(GLOB MHGAME_PLANNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mhgame_planner ${MHGAME_PLANNER_SOURCES})
target_include_directories(mhgame_planner PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_planner PUBLIC Eigen3::Eigen PRIVATE mhgame_warnings)
