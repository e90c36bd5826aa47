# mhgame_sim: SUMO co-simulation (libsumo), scene extraction, hypotheses, the receding-horizon
# solver, the closed loop and its metrics (sim/README.md).
file(GLOB MHGAME_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mhgame_sim ${MHGAME_SIM_SOURCES})
target_include_directories(mhgame_sim PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_sim PUBLIC mhgame_planner mhgame_common SUMO::libsumocpp
                      Threads::Threads PRIVATE mhgame_warnings)
