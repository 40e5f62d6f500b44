# Command-line applications. apps/cli/*.cpp -> the `safeteleop` executable; each subcommand group
# (qp, and later run, compare, campaign, serve) lives in its own cli/<name>_command.cpp and is
# registered in cli/main.cpp.
find_package(CLI11 CONFIG REQUIRED)

file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(safeteleop_cli ${cli_sources})
set_target_properties(safeteleop_cli PROPERTIES OUTPUT_NAME safeteleop)
target_include_directories(safeteleop_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(safeteleop_cli PRIVATE safeteleop::safeteleop CLI11::CLI11 safeteleop_build_flags)
install(TARGETS safeteleop_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
add_subdirectory(serve)  # `safeteleop serve` (server library, page, its tests)

if(SAFETELEOP_BUILD_TESTS)
  # End-to-end checks of `safeteleop qp mpc` + `safeteleop qp solve` and of the exit code 2 path;
  # the checker is a CMake script (string(JSON)), no Python.
  set(cli_check ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_qp_cli.cmake)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/cli_tests)
  # custom: the explicit-flag generator (--halfspaces 10 --terminal --falling-weights, no solver in its loop).
  foreach(case easy hard custom)
    add_test(NAME cli.qp_mpc_solve_${case}
             COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DCASE=${case} -DWORK=${work}/${case}
                     -P ${cli_check})
    set_tests_properties(cli.qp_mpc_solve_${case} PROPERTIES LABELS "unit;cli")
  endforeach()
  add_test(NAME cli.qp_bad_input
           COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DCASE=bad -DWORK=${work}/bad -P ${cli_check})
  set_tests_properties(cli.qp_bad_input PROPERTIES LABELS "unit;cli")
  # `safeteleop run` / `safeteleop compare`: exit codes, files, determinism, compare table rows.
  foreach(case run determinism bad compare edges)
    add_test(NAME cli.run_${case}
             COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DSRC=${PROJECT_SOURCE_DIR} -DCASE=${case}
                     -DWORK=${work}/run_${case} -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_run_cli.cmake)
    set_tests_properties(cli.run_${case} PROPERTIES LABELS "unit;cli")
  endforeach()
endif()

if(SAFETELEOP_BUILD_TESTS)
  # `safeteleop bridge` + `safeteleop sim-vehicle` + a node-mavlink ground station over loopback UDP
  # (tests/bridge/closed_loop.mjs): the chain stops before the wall as `run` does, every datagram decodes in
  # node-mavlink, a killed vehicle is detected within 3 cycles and the bridge resumes with a new one. Real time:
  # serial, so that the machine's load does not stretch its cycles.
  find_program(SAFETELEOP_NODE node)
  if(SAFETELEOP_NODE)
    add_test(NAME bridge.closed_loop
             COMMAND ${SAFETELEOP_NODE} ${PROJECT_SOURCE_DIR}/tests/bridge/closed_loop.mjs --deps ${SAFETELEOP_WEB_DEPS}
                     --cli $<TARGET_FILE:safeteleop_cli> --scenario ${PROJECT_SOURCE_DIR}/scenarios/bridge/wall.yaml
                     --out ${CMAKE_CURRENT_BINARY_DIR}/bridge_closed_loop)
    set_tests_properties(bridge.closed_loop PROPERTIES LABELS "cli;bridge" TIMEOUT 180 RUN_SERIAL TRUE COST 300)
    # The same over DDS (tests/bridge/dds_closed_loop.mjs): ROS 2 topics, PX4's offboard topics, and a simulated
    # depth sensor's point cloud instead of the map; the scripted pilot and the decoding of the bridge's status
    # and setpoints are the independent Fast DDS peer.
    add_test(NAME bridge.dds_closed_loop
             COMMAND ${SAFETELEOP_NODE} ${PROJECT_SOURCE_DIR}/tests/bridge/dds_closed_loop.mjs
                     --cli $<TARGET_FILE:safeteleop_cli> --peer $<TARGET_FILE:safeteleop_dds_peer>
                     --scenario ${PROJECT_SOURCE_DIR}/scenarios/bridge/wall.yaml
                     --out ${CMAKE_CURRENT_BINARY_DIR}/bridge_dds_closed_loop)
    set_tests_properties(bridge.dds_closed_loop PROPERTIES LABELS "cli;bridge" TIMEOUT 180 RUN_SERIAL TRUE COST 300)
    # `safeteleop run --mcap`: flight.mcap read by @mcap/core (streaming with CRCs, indexed) and its CDR channels
    # decoded by @foxglove/rosmsg2-serialization with the file's own schemas (tests/report/mcap_check.mjs).
    add_test(NAME report.mcap_reader
             COMMAND ${SAFETELEOP_NODE} ${PROJECT_SOURCE_DIR}/tests/report/mcap_check.mjs --deps ${SAFETELEOP_WEB_DEPS}
                     --cli $<TARGET_FILE:safeteleop_cli> --scenario ${PROJECT_SOURCE_DIR}/scenarios/default.yaml
                     --tube-scenario ${PROJECT_SOURCE_DIR}/scenarios/ch7-fig7.6-tube-two-pairs.yaml --compare
                     --out ${CMAKE_CURRENT_BINARY_DIR}/report_mcap)
    set_tests_properties(report.mcap_reader PROPERTIES LABELS "cli;report" TIMEOUT 120)
  endif()
endif()

if(SAFETELEOP_BUILD_TESTS)
  # `safeteleop campaign` (docs/safety.md): the CI-sized campaign (label campaign; fails on a collision of a
  # guaranteed method), exact replay of collision files, shard merge, soundness sampling. (The zero-allocation
  # check of the assistant over campaign scenes is a unit test: tests/campaign/test_alloc_probe.cpp.)
  set(campaign_check ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_campaign.cmake)
  foreach(case ci replay merge soundness)
    add_test(NAME cli.campaign_${case}
             COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DCASE=${case} -DWORK=${work}/campaign_${case}
                     -P ${campaign_check})
    set_tests_properties(cli.campaign_${case} PROPERTIES LABELS "cli;campaign" TIMEOUT 900)
  endforeach()
  set_tests_properties(cli.campaign_ci PROPERTIES RUN_SERIAL TRUE)
  # COST orders a fresh run (no CTestCostData yet): the long serial tests first, so that no core idles
  # behind them at the end of `ctest -j` (scripts/test.sh); later runs use the measured times.
  set_tests_properties(cli.campaign_ci PROPERTIES COST 1000)
  set_tests_properties(cli.campaign_soundness cli.campaign_replay cli.campaign_merge PROPERTIES COST 100)
endif()
