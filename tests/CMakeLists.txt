# One GoogleTest executable per folder; every *_test.cpp in a folder joins its executable.
include(GoogleTest)
function(mhgame_test_suite name dir)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main GTest::gmock
                        mhgame_warnings)
  target_compile_definitions(${name} PRIVATE MHGAME_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                             MHGAME_BINARY="$<TARGET_FILE:mhgame>")
  add_dependencies(${name} mhgame)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${dir}
                       ENVIRONMENT "SUMO_HOME=/usr/share/sumo")
endfunction()

mhgame_test_suite(common_tests common mhgame_common)
mhgame_test_suite(planner_tests planner mhgame_planner)
mhgame_test_suite(sim_tests sim mhgame_sim)
mhgame_test_suite(app_tests app mhgame_app)
