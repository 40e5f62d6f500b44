#pragma once
// Per-iteration latency percentiles for Google Benchmark loops (header-only bench helper).
//
//   IterationPercentiles timer;
//   for (auto _ : state) timer.time([&] { benchmark::DoNotOptimize(f()); });
//   timer.report(state);  // counters p50_ns, p99_ns, max_ns
//
// Each call is timed with std::chrono::steady_clock around the callable only (the clock read itself,
// ~20-40 ns, is included in every sample, so short calls are overstated by that much). Samples are
// stored in a buffer reserved up front (the first `capacity` iterations are kept), so the loop body
// does not allocate.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace safeteleop::bench {

class IterationPercentiles {
 public:
  explicit IterationPercentiles(std::size_t capacity = std::size_t{1} << 20) { samples_.reserve(capacity); }

  template <typename F>
  void time(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    if (samples_.size() < samples_.capacity()) {
      samples_.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
  }

  /// Writes p50_ns, p99_ns and max_ns (over the kept samples) as benchmark counters.
  void report(benchmark::State& state) {
    if (samples_.empty()) return;
    std::sort(samples_.begin(), samples_.end());
    auto at = [&](double q) {
      const auto i = static_cast<std::size_t>(q * static_cast<double>(samples_.size() - 1));
      return samples_[i];
    };
    state.counters["p50_ns"] = at(0.50);
    state.counters["p99_ns"] = at(0.99);
    state.counters["max_ns"] = samples_.back();
  }

 private:
  std::vector<double> samples_;
};

}  // namespace safeteleop::bench
