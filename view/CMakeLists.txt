# mhgame_view: the episode's page (episode.html) from a run folder; no SUMO, no planner.
# The page's template, episode_page.html, is compiled into the library (a raw string literal
# generated at configure time; editing the template re-runs the configure step).
set(MHGAME_PAGE_TEMPLATE ${CMAKE_CURRENT_SOURCE_DIR}/episode_page.html)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MHGAME_PAGE_TEMPLATE})
file(READ ${MHGAME_PAGE_TEMPLATE} MHGAME_PAGE_HTML)
if(MHGAME_PAGE_HTML MATCHES "\\)mhgame\"")
  message(FATAL_ERROR "${MHGAME_PAGE_TEMPLATE} holds the raw string's delimiter )mhgame\"")
endif()
configure_file(episode_page_template.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/episode_page_template.cpp
               @ONLY)
add_library(mhgame_view episode_page.cpp ${CMAKE_CURRENT_BINARY_DIR}/episode_page_template.cpp)
target_include_directories(mhgame_view PUBLIC ${MHGAME_SOURCE_DIR})
target_link_libraries(mhgame_view PUBLIC mhgame_common nlohmann_json::nlohmann_json
                      PRIVATE mhgame_warnings)
# A page is longer than the 64 KiB string literal that ISO C++ compilers must accept (GCC and
# Clang take it).
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/episode_page_template.cpp PROPERTIES
                            COMPILE_OPTIONS -Wno-overlength-strings)
