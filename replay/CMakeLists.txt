# mhgame_replay: replay cases, golden records and canonical trajectories (`mhgame replay`,
# replay/README.md). It links mhgame_sim for the scenario config (loadScenario, ScenarioConfig)
# that a case applies its overrides to; the episode itself is run by app/cmd_replay.cpp.
file(GLOB MHGAME_REPLAY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mhgame_replay ${MHGAME_REPLAY_SOURCES})
target_include_directories(mhgame_replay PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_replay PUBLIC mhgame_sim mhgame_common PRIVATE mhgame_warnings)
