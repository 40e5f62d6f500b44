// libFuzzer target: the MAVLink v2 parser on one datagram (see fuzz_mavlink.hpp for the property checked).
#include <cstdio>
#include <cstdlib>

#include "fuzz_mavlink.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string problem = safeteleop::fuzz::mavlink_parser(data, size);
  if (!problem.empty()) {
    std::fprintf(stderr, "fuzz_mavlink_parser: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
