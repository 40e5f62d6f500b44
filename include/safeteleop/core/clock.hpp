#pragma once
// Monotonic time for the timing reports of the real-time path (never used in results).

#include <chrono>
#include <cstdint>

namespace safeteleop {

/// Nanoseconds of a monotonic clock; noexcept, allocation-free.
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace safeteleop
