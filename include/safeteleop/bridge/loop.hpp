#pragma once
// A fixed-rate loop on the monotonic clock for the bridge and the simulated vehicle: cycle k starts at the
// absolute time t0 + k / rate (clock_nanosleep to that deadline, so there is no drift); a cycle that starts
// more than one period late is an overrun (counted; the loop does not try to catch up, it skips to the next
// deadline).

#include <atomic>
#include <cstdint>
#include <functional>

namespace safeteleop::bridge {

struct LoopStats {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;    ///< deadlines missed by more than one period (skipped)
  double max_lateness_us = 0.0;  ///< the latest start after its deadline [µs]
};

/// Calls step(now) with now = seconds since the loop started, at `rate` Hz, until step returns false or
/// `stop` becomes true. Throws InvalidArgument when rate is not in (0, 10 kHz].
LoopStats run_at_rate(double rate, const std::atomic<bool>& stop, const std::function<bool(double)>& step);

}  // namespace safeteleop::bridge
