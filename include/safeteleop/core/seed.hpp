#pragma once
// splitmix64 (Steele, Lea, Flood 2014): the one seed mixer and portable random stream of the project.
// The same numbers on every platform and standard library; pure integer arithmetic, noexcept, no state
// beyond the caller's 64-bit word.
//   splitmix64_next(state): state += 0x9E3779B97F4A7C15, then the finalizer of that state (one draw of
//                           the stream seeded with the initial state).
//   mix_seed(a, b):         the finalizer of a + 0x9E3779B97F4A7C15 (b + 1): a seed for source b of a
//                           run seeded with a (flight: disturbance, sensor, operator, obstacles; campaign:
//                           run i of campaign seed S).

#include <cstdint>

namespace safeteleop {

/// The splitmix64 output function (a bijection of the 64-bit words).
[[nodiscard]] constexpr std::uint64_t splitmix64_finalize(std::uint64_t z) noexcept {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Next number of the splitmix64 stream whose state is `state` (advanced by the golden-ratio increment).
[[nodiscard]] constexpr std::uint64_t splitmix64_next(std::uint64_t& state) noexcept {
  state += 0x9E3779B97F4A7C15ull;
  return splitmix64_finalize(state);
}

/// splitmix64 of (a, b): the seed of source `b` of a run seeded with `a`.
[[nodiscard]] constexpr std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) noexcept {
  return splitmix64_finalize(a + 0x9E3779B97F4A7C15ull * (b + 1));
}

}  // namespace safeteleop
