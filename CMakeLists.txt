cmake_minimum_required(VERSION 3.20)
project(mhgame VERSION 0.1.0 LANGUAGES CXX)

# Multi-hypothesis game-theoretic motion planning in closed loop with SUMO.
# Libraries: mhgame_common (configs, logging), mhgame_planner (the game solver, no SUMO),
# mhgame_sim (SUMO co-simulation, metrics), mhgame_experiments (sweeps, results database, report
# statistics; neither SUMO nor the planner), mhgame_replay (replay cases and golden records),
# mhgame_view (the episode's page from a run folder).
# Executable: mhgame.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MHGAME_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MHGAME_WERROR "Treat warnings in the project's own code as errors" ON)
option(MHGAME_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)

# Debian installs SUMO's CMake package under /usr/share/sumo/cmake.
list(APPEND CMAKE_PREFIX_PATH /usr/share/sumo)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(SUMO REQUIRED)
find_package(Threads REQUIRED)

# Warnings for the project's own targets only (third-party headers are SYSTEM includes).
add_library(mhgame_warnings INTERFACE)
target_compile_options(mhgame_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                 -Wnon-virtual-dtor -Wconversion-null)
if(MHGAME_WERROR)
  target_compile_options(mhgame_warnings INTERFACE -Werror)
endif()
if(MHGAME_SANITIZE)
  # GCC 12 reports false "may be used uninitialized" warnings inside libstdc++ (std::function in
  # <regex>) when ASan instrumentation is on; the Release build keeps the warning.
  target_compile_options(mhgame_warnings INTERFACE -Wno-maybe-uninitialized)
endif()

if(MHGAME_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(MHGAME_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(common)
add_subdirectory(planner)
add_subdirectory(sim)
add_subdirectory(experiments)
add_subdirectory(replay)
add_subdirectory(view)
add_subdirectory(app)

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MHGAME_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
