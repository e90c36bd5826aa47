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
                             MHGAME_SOURCE_DIR="${MHGAME_SOURCE_DIR}"
                             MHGAME_BINARY="$<TARGET_FILE:mhgame>")
  add_dependencies(${name} mhgame)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${dir}
                       ENVIRONMENT "SUMO_HOME=/usr/share/sumo")
endfunction()

mhgame_test_suite(common_tests common mhgame_common)
mhgame_test_suite(planner_tests planner mhgame_planner)
mhgame_test_suite(sim_tests sim mhgame_sim)
mhgame_test_suite(experiments_tests experiments mhgame_experiments)
mhgame_test_suite(app_tests app mhgame_app)
mhgame_test_suite(view_tests view mhgame_view)

# The replay suite (tests/replay/README.md): fixed traffic seeds against their golden records,
# exact (trajectory hash) in optimized builds, within the tolerances under the sanitizers.
set(MHGAME_REPLAY_MODE "")
if(MHGAME_SANITIZE)
  set(MHGAME_REPLAY_MODE --tolerance)
endif()
add_test(NAME replay COMMAND mhgame replay ${CMAKE_CURRENT_SOURCE_DIR}/replay
                             --out ${CMAKE_CURRENT_BINARY_DIR}/replay-out ${MHGAME_REPLAY_MODE})
set_tests_properties(replay PROPERTIES LABELS replay ENVIRONMENT SUMO_HOME=/usr/share/sumo
                                       TIMEOUT 900)

# scripts/paper-c-search on its smallest grid: it runs on a fresh machine (PyYAML installed by
# scripts/install-deps) and writes its table; the search itself is documented in the README.
add_test(NAME paper_c_search_quick
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/paper-c-search --quick
                 --bin $<TARGET_FILE:mhgame> --out ${CMAKE_CURRENT_BINARY_DIR}/paper-c-search-out)
set_tests_properties(paper_c_search_quick PROPERTIES LABELS scripts TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "4 settings x 3 cases")

# The redesign's size targets: no function over 120 lines, no source file over 800, in the
# solver and the co-simulation and their tooling (scripts/check-code-size).
add_test(NAME code_size COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check-code-size
                                planner sim experiments replay view)
set_tests_properties(code_size PROPERTIES LABELS scripts TIMEOUT 60)

# The episode page in a real headless browser (tests/browser/README.md): two runs (a curved-road
# episode, and the overlap scenario that ends in a collision), then each page checked against its
# steps.csv and collisions.csv. Needs Node.js, Chromium and playwright-core (scripts/install-deps
# with MHGAME_DEPS_EXTRA=browser); without them the page tests report "skipped" (77), except under
# scripts/test, which sets MHGAME_BROWSER_REQUIRED=1.
find_program(MHGAME_NODE node)
if(NOT MHGAME_NODE)
  set(MHGAME_NODE node)
endif()
set(MHGAME_BROWSER_RUNS ${CMAKE_CURRENT_BINARY_DIR}/browser-runs)
add_test(NAME browser_run_curved
         COMMAND mhgame run ${PROJECT_SOURCE_DIR}/configs/sumo/curved.yaml --seed 2 --no-plot
                 --set episode.duration_s=20 --out ${MHGAME_BROWSER_RUNS}/curved)
add_test(NAME browser_run_overlap
         COMMAND mhgame run ${CMAKE_CURRENT_SOURCE_DIR}/sim/scenarios/overlap.yaml --no-plot
                 --out ${MHGAME_BROWSER_RUNS}/overlap)
# The overlap run ends in a collision: exit code 0 all the same (a collision is an outcome).
set_tests_properties(browser_run_curved browser_run_overlap PROPERTIES
                     FIXTURES_SETUP browser_runs LABELS browser TIMEOUT 300
                     ENVIRONMENT SUMO_HOME=/usr/share/sumo)
add_test(NAME browser_episode_page
         COMMAND ${MHGAME_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/episode_page_test.mjs
                 ${MHGAME_BROWSER_RUNS}/curved)
add_test(NAME browser_collision_page
         COMMAND ${MHGAME_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/episode_page_test.mjs
                 ${MHGAME_BROWSER_RUNS}/overlap --expect-collision)
set_tests_properties(browser_episode_page browser_collision_page PROPERTIES
                     FIXTURES_REQUIRED browser_runs LABELS browser TIMEOUT 120
                     SKIP_RETURN_CODE 77)

# scripts/param-curves (metrics against a parameter with paired tests) on a made-up database.
add_test(NAME param_curves COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/param_curves_test.py)
set_tests_properties(param_curves PROPERTIES LABELS scripts TIMEOUT 60)
