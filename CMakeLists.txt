cmake_minimum_required(VERSION 3.25)
project(safeteleop VERSION 0.1.0 DESCRIPTION "Collision-avoidance assistance for UAV teleoperation"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SAFETELEOP_BUILD_TESTS "Build the unit tests" ON)
option(SAFETELEOP_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(SAFETELEOP_BUILD_EXAMPLES "Build the numbered examples" ON)
option(SAFETELEOP_BUILD_APPS "Build the command-line and server applications" ON)
option(SAFETELEOP_BUILD_PYTHON "Build the Python package (pybind11; docs/python.md)" ON)
option(SAFETELEOP_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SAFETELEOP_WERROR "Treat warnings as errors" OFF)
option(SAFETELEOP_PCH "Precompiled headers (gtest, gmock, Eigen, std) for the test executables: a faster fresh build (scripts/test.sh); ccache does not cache such objects" OFF)
option(SAFETELEOP_FUZZ "Build the libFuzzer targets in fuzz/ (clang++ only, implies SAFETELEOP_SANITIZE; see scripts/fuzz.sh)" OFF)
if(SAFETELEOP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SAFETELEOP_FUZZ needs clang++ (configure with -DCMAKE_CXX_COMPILER=clang++); "
                        "got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(SAFETELEOP_SANITIZE ON CACHE BOOL "Build with AddressSanitizer + UndefinedBehaviorSanitizer" FORCE)
endif()

find_program(SAFETELEOP_CCACHE ccache)
if(SAFETELEOP_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SAFETELEOP_CCACHE})
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(cmake/SafeteleopModule.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(Threads REQUIRED)  # campaign: the worker pool
find_package(zstd 1.4 REQUIRED CONFIG)  # io: MCAP chunk compression
find_package(ZLIB REQUIRED)  # io: MCAP's CRC-32
find_package(SDL2 2.24 REQUIRED CONFIG)  # bridge: game controllers (virtual ones for the tests need >= 2.24)

# Warnings and sanitizers apply to everything built here (not exported to consumers).
add_library(safeteleop_build_flags INTERFACE)
target_compile_options(safeteleop_build_flags INTERFACE -Wall -Wextra -Wpedantic
                                                        $<$<BOOL:${SAFETELEOP_WERROR}>:-Werror>)
if(SAFETELEOP_SANITIZE)
  target_compile_options(safeteleop_build_flags INTERFACE -fsanitize=address,undefined
                                                          -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(safeteleop_build_flags INTERFACE -fsanitize=address,undefined)
endif()

# ---- Modules (one library each; one-way dependencies, see docs/architecture.md) ----
# Real time:   core <- geometry <- reach <- region;  qp <- region;  {geometry, reach, qp} <- mpc;
#              {mpc, region} <- assist.   Simulation: core <- operator;  geometry <- sim.
# Above them:  {assist, sim} <- io (formats) <- flight (+ operator; the closed loop) <- {report, campaign}
#              <- bridge (links to real pilots and vehicles) <- apps. No module includes one to its right (checked by grep of the #include lines).
safeteleop_add_module(core DEPS Eigen3::Eigen)
safeteleop_add_module(geometry DEPS safeteleop::core)
safeteleop_add_module(reach DEPS safeteleop::geometry)
safeteleop_add_module(region DEPS safeteleop::geometry safeteleop::reach safeteleop::qp)
safeteleop_add_module(qp DEPS safeteleop::core)
safeteleop_add_module(mpc DEPS safeteleop::geometry safeteleop::qp safeteleop::reach)
safeteleop_add_module(assist DEPS safeteleop::mpc safeteleop::region)
safeteleop_add_module(sim DEPS safeteleop::geometry)
safeteleop_add_module(operator DEPS safeteleop::core)
safeteleop_add_module(io DEPS safeteleop::assist safeteleop::sim nlohmann_json::nlohmann_json yaml-cpp
                      zstd::libzstd_shared ZLIB::ZLIB)
safeteleop_add_module(flight DEPS safeteleop::io safeteleop::assist safeteleop::sim safeteleop::operator)
safeteleop_add_module(report DEPS safeteleop::flight)
safeteleop_add_module(campaign DEPS safeteleop::flight Threads::Threads)
# The links to real pilots and vehicles (MAVLink over UDP; docs/bridges.md): at the level of report and campaign.
safeteleop_add_module(bridge DEPS safeteleop::flight safeteleop::operator SDL2::SDL2)
if(SAFETELEOP_FUZZ)
  # Coverage instrumentation for libFuzzer, on the module libraries only (what the fuzz targets explore); the
  # tests and tools of the same build link these objects too (the sanitizer runtime provides the hooks).
  # The default is libFuzzer's full set; scripts/test.sh, whose tests run on these objects, passes edge
  # counters only: comparison tracing (trace-cmp) made the sanitized CI campaign 3.4x slower (docs/safety.md).
  set(SAFETELEOP_FUZZ_LIBRARY_FLAGS "-fsanitize=fuzzer-no-link" CACHE STRING
      "Coverage flags of the module libraries in a SAFETELEOP_FUZZ build")
  separate_arguments(fuzz_library_flags NATIVE_COMMAND "${SAFETELEOP_FUZZ_LIBRARY_FLAGS}")
  foreach(module ${SAFETELEOP_MODULES})
    get_target_property(type ${module} TYPE)
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      target_compile_options(${module} PRIVATE ${fuzz_library_flags})
    endif()
  endforeach()
endif()

# Umbrella target.
add_library(safeteleop_safeteleop INTERFACE)
set_target_properties(safeteleop_safeteleop PROPERTIES EXPORT_NAME safeteleop)
target_link_libraries(safeteleop_safeteleop INTERFACE ${SAFETELEOP_MODULES})
add_library(safeteleop::safeteleop ALIAS safeteleop_safeteleop)
install(TARGETS safeteleop_safeteleop EXPORT safeteleopTargets)

# ---- Install + exported package ----
install(DIRECTORY include/safeteleop DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT safeteleopTargets NAMESPACE safeteleop::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/safeteleop)
configure_package_config_file(cmake/safeteleopConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/safeteleopConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/safeteleop)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/safeteleopConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/safeteleopConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/safeteleopConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/safeteleop)

if(SAFETELEOP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SAFETELEOP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(SAFETELEOP_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(SAFETELEOP_BUILD_APPS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/apps/CMakeLists.txt)
  add_subdirectory(apps)
endif()
if(SAFETELEOP_BUILD_PYTHON AND SAFETELEOP_BUILD_APPS)
  add_subdirectory(python)
endif()
if(SAFETELEOP_FUZZ)
  add_subdirectory(fuzz)
endif()

target_compile_definitions(safeteleop_core PRIVATE SAFETELEOP_VERSION_STRING="${PROJECT_VERSION}")
