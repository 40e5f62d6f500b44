# libFuzzer targets (SAFETELEOP_FUZZ=ON, clang++ only; scripts/fuzz.sh configures a separate build):
#   fuzz_scenario_parser  io::parse_scenario on arbitrary text (+ write/parse round trip)
#   fuzz_assistant_step   assist::Assistant::step on decoded states, commands and obstacles
# Every library of the build is instrumented for coverage (-fsanitize=fuzzer-no-link) and built with
# AddressSanitizer + UndefinedBehaviorSanitizer; the targets link libFuzzer's main.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SAFETELEOP_FUZZ needs clang++ (configure with -DCMAKE_CXX_COMPILER=clang++); "
                      "got ${CMAKE_CXX_COMPILER_ID}")
endif()
target_compile_options(safeteleop_build_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                        -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_link_options(safeteleop_build_flags INTERFACE -fsanitize=address,undefined)
foreach(target scenario_parser assistant_step)
  add_executable(fuzz_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE safeteleop::io safeteleop_build_flags)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
