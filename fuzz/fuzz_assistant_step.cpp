// libFuzzer target: Assistant::step inputs (see fuzz_targets.hpp for the decoding and the property).
#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string problem = safeteleop::fuzz::assistant_step(data, size);
  if (!problem.empty()) {
    std::fprintf(stderr, "fuzz_assistant_step: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
