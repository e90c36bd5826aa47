# mhgame_experiments: sweep files, the local and Slurm sweep runners, the results database and the
# report statistics (experiments/README.md). Neither SUMO nor the planner: the runs are worker
# processes (`mhgame run`), and the scenario check is passed in by the caller (RunConfigCheck).
file(GLOB MHGAME_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mhgame_experiments ${MHGAME_EXPERIMENTS_SOURCES})
target_include_directories(mhgame_experiments PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_experiments PUBLIC mhgame_common SQLite::SQLite3 Threads::Threads
                      PRIVATE mhgame_warnings)
