#pragma once
// A simulated depth sensor (camera or lidar; used by scenario files with a `sensor:` section, the tests and
// the benchmarks): width x height rays on a regular grid over a horizontal / vertical field of view, centred
// on the heading `yaw` (about z, from +x) and the horizon, cast from the sensor position against convex
// obstacle polytopes (each translated by its current offset: moving obstacles where they are now). A ray
// gives the first hit within max_range (Cyrus-Beck clipping against the H-form A x <= b + A offset; a ray
// from inside an obstacle hits at range 0), moved along the ray by Gaussian range noise of standard deviation
// range_noise; no hit within max_range gives no point. Per ray, in this order of random draws: with
// probability dropout it drops out (no point, or a NaN point when nan_dropouts, as many drivers do); else
// with probability outlier_rate it returns a stray point at a uniform range in [min(0.5, max_range / 2),
// max_range] instead of the hit. The random stream is a std::mt19937_64 seeded with `seed`.
// Real-time contract: the constructor validates (throws InvalidArgument naming "depth.<field>") and
// allocates the frame (width x height points) and the rays' directions; frame() and set_yaw() are noexcept,
// never allocate and costs O(width x height x sum of the obstacles' half-spaces).
// Units: SI (m, rad); frame: world W, z up.

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::sim {

struct DepthSensorOptions {
  int width = 400;              ///< rays per row, in [1, 4096]
  int height = 250;             ///< rows, in [1, 4096]; width x height <= 2^22 (the default: 10^5 rays)
  double fov_horizontal = 1.5;  ///< [rad], in [0, 2 pi]
  double fov_vertical = 1.0;    ///< [rad], in [0, pi]
  double yaw = 0.0;             ///< heading of the field of view's centre about z, from +x [rad], finite
  double max_range = 15.0;      ///< [m], > 0
  double range_noise = 0.01;    ///< standard deviation of the range [m], >= 0
  double dropout = 0.05;        ///< probability per ray, in [0, 1]
  double outlier_rate = 0.001;  ///< probability per ray of a stray point, in [0, 1]
  bool nan_dropouts = false;    ///< a dropout gives a NaN point instead of none
  std::uint64_t seed = 0;       ///< of the random stream
  /// Throws InvalidArgument naming "depth.<field>" and the value.
  void validate() const;
};

/// Distance along unit `d` from `p` to the convex polytope {x : A x <= b + A offset} (0 when p is inside),
/// or +inf when the ray misses. noexcept, allocation-free.
[[nodiscard]] double ray_polytope(const Vec3& p_W, const Vec3& d_W, const geometry::Polytope& obstacle,
                                  const Vec3& offset_W = Vec3::Zero()) noexcept;

class DepthSensor {
 public:
  /// Validates `options` and allocates the frame and the rays.
  explicit DepthSensor(const DepthSensorOptions& options);

  /// One frame from the sensor at p_W: the points (at most width x height), valid until the next frame().
  /// `offsets_W` is empty (every obstacle at offset 0) or one offset per obstacle (a shorter span: the
  /// missing ones are 0). noexcept, allocation-free.
  std::span<const Vec3> frame(const Vec3& p_W, std::span<const geometry::Polytope> obstacles,
                              std::span<const Vec3> offsets_W = {}) noexcept;
  /// The same with obstacles given by pointer (every pointer non-null).
  std::span<const Vec3> frame(const Vec3& p_W, std::span<const geometry::Polytope* const> obstacles,
                              std::span<const Vec3> offsets_W = {}) noexcept;

  /// Turns the field of view to heading `yaw` [rad] (a finite value; a non-finite one is ignored) for the
  /// next frames: the rays are recomputed in place. noexcept, allocation-free, O(width x height).
  void set_yaw(double yaw) noexcept;

  [[nodiscard]] const DepthSensorOptions& options() const noexcept { return options_; }
  /// Rays per frame (width x height).
  [[nodiscard]] int rays() const noexcept { return static_cast<int>(directions_.size()); }

 private:
  template <typename Get>
  std::span<const Vec3> cast(const Vec3& p_W, std::size_t count, Get get,
                             std::span<const Vec3> offsets_W) noexcept;

  DepthSensorOptions options_;
  std::vector<Vec3> directions_;  ///< unit, in W (the heading applied)
  std::vector<Vec3> points_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
};

}  // namespace safeteleop::sim
