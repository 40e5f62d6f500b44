#pragma once
// Smoke runs of the benchmarks (ctest label `bench`, bench/CMakeLists.txt): with SAFETELEOP_BENCH_SMOKE set
// in the environment every registered benchmark and argument set still runs, on a smaller workload, so that
// the sanitizer build checks the harness in seconds instead of replaying 1000-cycle sequences dozens of
// times. Timings of a smoke run mean nothing; the figures in the docs come from full runs in the Release
// build.

#include <cstdlib>

namespace safeteleop::bench {

/// True when SAFETELEOP_BENCH_SMOKE is set (to anything but "0").
inline bool smoke_run() noexcept {
  static const bool on = [] {
    const char* v = std::getenv("SAFETELEOP_BENCH_SMOKE");
    return v != nullptr && v[0] != '\0' && !(v[0] == '0' && v[1] == '\0');
  }();
  return on;
}

/// `full` in a measuring run, `smoke` in a smoke run (a count of cycles, problems, runs).
inline int workload(int full, int smoke) noexcept { return smoke_run() ? smoke : full; }

}  // namespace safeteleop::bench
