# libFuzzer targets (SAFETELEOP_FUZZ=ON, clang++ only; see scripts/fuzz.sh):
#   fuzz_scenario_parser  io::parse_scenario on arbitrary text (+ write/parse round trip)
#   fuzz_assistant_step   assist::Assistant::step on decoded states, commands and obstacles
#   fuzz_mavlink_parser   bridge::mavlink::Parser on one datagram (+ decode/encode round trip)
# Every module library of the build is instrumented for coverage (-fsanitize=fuzzer-no-link, set in the
# top-level CMakeLists.txt) and everything is built with AddressSanitizer + UndefinedBehaviorSanitizer
# (SAFETELEOP_FUZZ implies SAFETELEOP_SANITIZE), so the tests, benchmarks and apps of the same build use
# the same library objects (scripts/test.sh: one build for both); the targets link libFuzzer's main.
foreach(target scenario_parser assistant_step)
  add_executable(fuzz_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE safeteleop::io safeteleop_build_flags)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(fuzz_mavlink_parser ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_mavlink_parser.cpp)
target_link_libraries(fuzz_mavlink_parser PRIVATE safeteleop::bridge safeteleop_build_flags)
target_compile_options(fuzz_mavlink_parser PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(fuzz_mavlink_parser PRIVATE -fsanitize=fuzzer)
