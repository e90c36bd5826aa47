# mhgame_sim: SUMO co-simulation (libsumo), scene extraction, metrics, batch experiments.
file(GLOB MHGAME_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mhgame_sim ${MHGAME_SIM_SOURCES})
target_include_directories(mhgame_sim PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_sim PUBLIC mhgame_planner mhgame_common SUMO::libsumocpp SQLite::SQLite3
                      Threads::Threads PRIVATE mhgame_warnings)
