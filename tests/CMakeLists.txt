find_package(GTest REQUIRED)
include(GoogleTest)

# Test support: the allocation counter replaces the global operator new/delete, so it is an
# OBJECT library linked into every test executable.
add_library(safeteleop_test_support OBJECT support/alloc_counter.cpp)
target_include_directories(safeteleop_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(safeteleop_test_support PUBLIC safeteleop::core GTest::gtest
                                              PRIVATE safeteleop_build_flags)

add_subdirectory(bridge/dds_peer)  # Fast DDS peer of the DDS tests; before the loop, so tests/bridge can use it

# One test executable per module directory: tests/<module>/*.cpp -> safeteleop_<module>_tests.
file(GLOB test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${test_dirs})
  get_filename_component(module ${dir} NAME)
  if(NOT IS_DIRECTORY ${dir} OR module STREQUAL "support" OR module STREQUAL "e2e")
    continue()
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(NOT sources)
    continue()
  endif()
  set(exe safeteleop_${module}_tests)
  add_executable(${exe} ${sources})
  # A module's tests link that module (and what it depends on) only, so they build without the rest.
  if(TARGET safeteleop::${module})
    set(module_target safeteleop::${module})
  else()
    set(module_target safeteleop::safeteleop)
  endif()
  target_link_libraries(${exe} PRIVATE ${module_target} safeteleop_test_support GTest::gtest_main GTest::gmock
                                       safeteleop_build_flags)
  if(EXISTS ${dir}/CMakeLists.txt)
    include(${dir}/CMakeLists.txt)  # optional extra dependencies of a module's tests
  endif()
  target_compile_definitions(${exe} PRIVATE SAFETELEOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(SAFETELEOP_PCH)
    # parsed once per test executable instead of once per test file
    target_precompile_headers(${exe} PRIVATE <gtest/gtest.h> <gmock/gmock.h> <Eigen/Dense> <algorithm> <cmath>
                              <random> <string> <vector>)
  endif()
  gtest_discover_tests(${exe} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "unit;${module}" DISCOVERY_TIMEOUT 60)
endforeach()
