# Google Benchmark targets: every *_bench.cpp joins mhgame_bench.
file(GLOB MHGAME_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(MHGAME_BENCH_SOURCES)
  add_executable(mhgame_bench ${MHGAME_BENCH_SOURCES})
  target_link_libraries(mhgame_bench PRIVATE mhgame_experiments mhgame_sim mhgame_planner
                        benchmark::benchmark benchmark::benchmark_main mhgame_warnings)
endif()
