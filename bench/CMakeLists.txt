find_package(benchmark REQUIRED)
# bench/<name>.cpp -> bench_<name>; shared helpers live in bench/support/.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_include_directories(bench_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(bench_${name} PRIVATE safeteleop::safeteleop benchmark::benchmark_main
                                              safeteleop_build_flags)
  # Smoke run under ctest (scripts/test.sh): the harness and every registered argument set work, on the
  # smaller workloads of SAFETELEOP_BENCH_SMOKE (support/smoke.hpp); timings of such a run mean nothing.
  if(SAFETELEOP_BUILD_TESTS)
    add_test(NAME bench.${name} COMMAND bench_${name} --benchmark_min_time=0.001 --benchmark_repetitions=1
                                        --benchmark_out_format=json --benchmark_out=${CMAKE_CURRENT_BINARY_DIR}/smoke_${name}.json)
    set_tests_properties(bench.${name} PROPERTIES LABELS "bench" TIMEOUT 600 ENVIRONMENT SAFETELEOP_BENCH_SMOKE=1)
  endif()
endforeach()
# The DDS benchmark uses the bridge's private typed readers and writers and the idlc-generated types.
target_include_directories(bench_bridge_dds PRIVATE ${PROJECT_SOURCE_DIR}/src/bridge ${SAFETELEOP_IDL_DIR})

# DenseSolver against DAQP on the same problems (bench/peers/qp_dense_daqp.cpp). Off by default; DAQP is
# not part of this project: build and install it elsewhere and point CMake at it (-Ddaqp_DIR=<prefix>/cmake).
option(SAFETELEOP_BENCH_DAQP "Build bench_qp_dense_daqp against an externally installed DAQP" OFF)
if(SAFETELEOP_BENCH_DAQP)
  find_package(daqp CONFIG REQUIRED)
  add_executable(bench_qp_dense_daqp ${CMAKE_CURRENT_SOURCE_DIR}/peers/qp_dense_daqp.cpp)
  target_include_directories(bench_qp_dense_daqp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(bench_qp_dense_daqp PRIVATE safeteleop::safeteleop daqpstat benchmark::benchmark_main
                                                    safeteleop_build_flags)
endif()
