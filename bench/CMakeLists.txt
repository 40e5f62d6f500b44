find_package(benchmark REQUIRED)
# bench/<name>.cpp -> bench_<name>; shared helpers live in bench/support/.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_include_directories(bench_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(bench_${name} PRIVATE safeteleop::safeteleop benchmark::benchmark_main
                                              safeteleop_build_flags)
endforeach()
