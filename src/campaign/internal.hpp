#pragma once
// Internal helpers of the campaign (campaign_*.cpp): a portable RNG, the margins of a scenario used by
// the feasible-start rule and the reachability test, and an exact box-polytope distance.

#include <cstdint>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::campaign::detail {

/// splitmix64 stream (core/seed.hpp): the same numbers on every platform and standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) noexcept : state_(seed) {}
  std::uint64_t next() noexcept;
  double uniform() noexcept;  ///< [0, 1)
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  int integer(int lo, int hi) noexcept;  ///< [lo, hi]

 private:
  std::uint64_t state_;
};

struct Margins {
  double Ts = 0.0, T = 0.0;
  int N = 0;
  Vec3 w = Vec3::Zero();        ///< simulated disturbance bound per axis [m/s²]
  Vec3 noise_p = Vec3::Zero();  ///< sensor position noise bound per axis [m]
  Vec3 noise_v = Vec3::Zero();  ///< sensor velocity noise bound per axis [m/s]
  Vec3 tube_v = Vec3::Zero();   ///< tube velocity margin [m/s]
  Vec3 tube_u = Vec3::Zero();   ///< tube input margin [m/s²]
  double tube_p = 0.0;          ///< tube position margin (largest per-axis extent) [m]
};
/// Margins of a scenario (the tube of assist.disturbance, as mpc::make_tube builds it).
[[nodiscard]] Margins margins_of(const io::Scenario& scenario);

/// Exact distance between the box [lo, hi] and P + offset (minimum-norm point of the Minkowski difference).
[[nodiscard]] double box_polytope_distance(const Vec3& lo, const Vec3& hi, const geometry::Polytope& P,
                                           const Vec3& offset);

}  // namespace safeteleop::campaign::detail
