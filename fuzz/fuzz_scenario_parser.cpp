// libFuzzer target: the scenario parser (see fuzz_targets.hpp for the property checked).
#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string problem = safeteleop::fuzz::scenario_parser(data, size);
  if (!problem.empty()) {
    std::fprintf(stderr, "fuzz_scenario_parser: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
