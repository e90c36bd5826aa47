# The `mhgame` command line. Each subcommand lives in its own cmd_*.cpp file.
file(GLOB MHGAME_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM MHGAME_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(mhgame_app ${MHGAME_APP_SOURCES})
target_include_directories(mhgame_app PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_app PUBLIC mhgame_experiments mhgame_replay mhgame_view mhgame_sim mhgame_planner
                      mhgame_common CLI11::CLI11 PRIVATE mhgame_warnings)
add_executable(mhgame main.cpp)
target_link_libraries(mhgame PRIVATE mhgame_app mhgame_warnings)
set_target_properties(mhgame PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
