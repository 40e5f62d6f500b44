# `safeteleop serve`: the live flight server (Boost.Beast, header-only) and its page (web/).
#   safeteleop_server   library: web root, protocol, live simulation, HTTP + WebSocket server
#   cmd_serve.cpp       the subcommand, compiled into safeteleop_cli
#   safeteleop_web      copies web/ and the vendored three.js (from npm, scripts/web-deps.sh) into
#                       ${CMAKE_BINARY_DIR}/web, the default web root
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)

add_library(safeteleop_server STATIC web_root.cpp protocol.cpp live_sim.cpp server.cpp)
target_include_directories(safeteleop_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(safeteleop_server PUBLIC safeteleop::safeteleop Boost::headers Threads::Threads
                                        PRIVATE safeteleop_build_flags)
target_compile_definitions(safeteleop_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW)

target_sources(safeteleop_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cmd_serve.cpp)
target_link_libraries(safeteleop_cli PRIVATE safeteleop_server)
target_compile_definitions(safeteleop_cli PRIVATE SAFETELEOP_WEB_ROOT="${CMAKE_BINARY_DIR}/web")

set(SAFETELEOP_WEB_DEPS ${CMAKE_BINARY_DIR}/web-deps/node_modules
    CACHE PATH "node_modules with three and playwright-core (scripts/web-deps.sh installs them)")
add_custom_target(safeteleop_web ALL
                  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/web -DDEPS=${SAFETELEOP_WEB_DEPS}
                          -DOUT=${CMAKE_BINARY_DIR}/web -P ${CMAKE_CURRENT_SOURCE_DIR}/copy_web.cmake
                  COMMENT "web root ${CMAKE_BINARY_DIR}/web" VERBATIM)
add_dependencies(safeteleop_cli safeteleop_web)

if(SAFETELEOP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(safeteleop_serve_tests tests/test_web_root.cpp tests/test_protocol.cpp tests/test_server.cpp)
  target_link_libraries(safeteleop_serve_tests PRIVATE safeteleop_server GTest::gtest_main safeteleop_build_flags)
  target_compile_definitions(safeteleop_serve_tests PRIVATE SAFETELEOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(safeteleop_serve_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "unit;serve"
                       DISCOVERY_TIMEOUT 60)

  add_test(NAME serve.bad_input
           COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DSRC=${PROJECT_SOURCE_DIR}
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/serve_bad_input -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_serve_cli.cmake)
  set_tests_properties(serve.bad_input PROPERTIES LABELS "unit;serve")

  # End-to-end: headless Debian chromium driven by playwright-core (node), against a real server.
  find_program(SAFETELEOP_NODE node)
  if(SAFETELEOP_NODE)
    add_test(NAME e2e.fly_in_browser
             COMMAND ${SAFETELEOP_NODE} ${PROJECT_SOURCE_DIR}/tests/e2e/fly.mjs --cli $<TARGET_FILE:safeteleop_cli>
                     --deps ${SAFETELEOP_WEB_DEPS} --scenario ${PROJECT_SOURCE_DIR}/scenarios/default.yaml
                     --out ${CMAKE_BINARY_DIR}/e2e)
    set_tests_properties(e2e.fly_in_browser PROPERTIES LABELS "e2e" TIMEOUT 240 RUN_SERIAL TRUE COST 900)
    # --foxglove: Foxglove's own client library (@foxglove/ws-protocol) as the viewer (tests/foxglove_view.mjs).
    add_test(NAME serve.foxglove_view
             COMMAND ${SAFETELEOP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/foxglove_view.mjs --deps ${SAFETELEOP_WEB_DEPS}
                     --cli $<TARGET_FILE:safeteleop_cli> --scenario ${PROJECT_SOURCE_DIR}/scenarios/default.yaml)
    set_tests_properties(serve.foxglove_view PROPERTIES LABELS "cli;serve" TIMEOUT 120)
  else()
    message(WARNING "node not found: the e2e test is not registered (scripts/web-deps.sh installs it)")
  endif()
endif()
