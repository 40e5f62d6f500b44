#include "safeteleop/bridge/loop.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>

#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {
std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
void sleep_until_ns(std::int64_t deadline) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline / 1000000000LL);
  ts.tv_nsec = static_cast<long>(deadline % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}
}  // namespace

LoopStats run_at_rate(double rate, const std::atomic<bool>& stop, const std::function<bool(double)>& step) {
  require(std::isfinite(rate) && rate > 0.0 && rate <= 1e4, "rate", "must be in (0, 10000] Hz", rate);
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / rate));
  const std::int64_t t0 = now_ns();
  LoopStats stats;
  std::int64_t k = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    const std::int64_t deadline = t0 + k * period;
    sleep_until_ns(deadline);
    const std::int64_t started = now_ns();
    const std::int64_t late = started - deadline;
    stats.max_lateness_us = std::max(stats.max_lateness_us, 1e-3 * static_cast<double>(late));
    if (late > period) {
      ++stats.overruns;
      k += late / period;  // skip the missed deadlines
    }
    ++stats.cycles;
    if (!step(1e-9 * static_cast<double>(started - t0))) break;
    ++k;
  }
  return stats;
}

}  // namespace safeteleop::bridge
