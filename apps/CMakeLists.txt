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

if(SAFETELEOP_BUILD_TESTS)
  # End-to-end checks of `safeteleop qp mpc` + `safeteleop qp solve` and of the exit code 2 path;
  # the checker is a CMake script (string(JSON)), no Python.
  set(cli_check ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_qp_cli.cmake)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/cli_tests)
  foreach(case easy hard)
    add_test(NAME cli.qp_mpc_solve_${case}
             COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DCASE=${case} -DWORK=${work}/${case}
                     -P ${cli_check})
    set_tests_properties(cli.qp_mpc_solve_${case} PROPERTIES LABELS "unit;cli")
  endforeach()
  add_test(NAME cli.qp_bad_input
           COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DCASE=bad -DWORK=${work}/bad -P ${cli_check})
  set_tests_properties(cli.qp_bad_input PROPERTIES LABELS "unit;cli")
  # `safeteleop run` / `safeteleop compare`: exit codes, files, determinism, compare table rows.
  foreach(case run determinism bad compare)
    add_test(NAME cli.run_${case}
             COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:safeteleop_cli> -DSRC=${PROJECT_SOURCE_DIR} -DCASE=${case}
                     -DWORK=${work}/run_${case} -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_run_cli.cmake)
    set_tests_properties(cli.run_${case} PROPERTIES LABELS "unit;cli")
  endforeach()
endif()
