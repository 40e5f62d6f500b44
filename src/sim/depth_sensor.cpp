// Simulated depth sensor: see include/safeteleop/sim/depth_sensor.hpp.
#include "safeteleop/sim/depth_sensor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "safeteleop/core/error.hpp"

namespace safeteleop::sim {

void DepthSensorOptions::validate() const {
  require(width >= 1 && width <= 4096, "depth.width", "must be in [1, 4096]", width);
  require(height >= 1 && height <= 4096, "depth.height", "must be in [1, 4096]", height);
  require(static_cast<long>(width) * height <= (1L << 22), "depth.height", "width x height must be <= 2^22",
          height);
  require(std::isfinite(fov_horizontal) && fov_horizontal >= 0.0 && fov_horizontal <= 2.0 * std::numbers::pi,
          "depth.fov_horizontal", "must be in [0, 2 pi] rad", fov_horizontal);
  require(std::isfinite(fov_vertical) && fov_vertical >= 0.0 && fov_vertical <= std::numbers::pi,
          "depth.fov_vertical", "must be in [0, pi] rad", fov_vertical);
  require(std::isfinite(yaw), "depth.yaw", "must be finite", yaw);
  require(std::isfinite(max_range) && max_range > 0.0, "depth.max_range", "must be > 0", max_range);
  require(std::isfinite(range_noise) && range_noise >= 0.0, "depth.range_noise", "must be >= 0", range_noise);
  require(dropout >= 0.0 && dropout <= 1.0, "depth.dropout", "must be in [0, 1]", dropout);
  require(outlier_rate >= 0.0 && outlier_rate <= 1.0, "depth.outlier_rate", "must be in [0, 1]",
          outlier_rate);
}

double ray_polytope(const Vec3& p_W, const Vec3& d_W, const geometry::Polytope& obstacle,
                    const Vec3& offset_W) noexcept {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const geometry::HalfspaceMatrix& A = obstacle.A();
  const VecX& b = obstacle.b();
  const Vec3 q = p_W - offset_W;
  double t0 = 0.0;
  double t1 = kInf;
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    const double slack = b(i) - A.row(i).dot(q);  // a^T (q + t d) <= b  <=>  t (a^T d) <= slack
    const double rate = A.row(i).dot(d_W);
    if (std::abs(rate) < 1e-15) {
      if (slack < -1e-12) return kInf;  // parallel and outside
      continue;
    }
    const double t = slack / rate;
    if (rate > 0.0) {
      t1 = std::min(t1, t);
    } else {
      t0 = std::max(t0, t);
    }
    if (t0 > t1 + 1e-12) return kInf;  // the tolerance lets a ray meet a flat wall (rows n and -n)
  }
  return t0;
}

DepthSensor::DepthSensor(const DepthSensorOptions& options) : options_(options) {
  options_.validate();
  directions_.resize(static_cast<std::size_t>(options_.width) * static_cast<std::size_t>(options_.height));
  set_yaw(options_.yaw);
  points_.resize(directions_.size());
  rng_.seed(options_.seed);
  noise_ = std::normal_distribution<double>(0.0, options_.range_noise);
}

void DepthSensor::set_yaw(double yaw) noexcept {
  if (!std::isfinite(yaw)) return;
  options_.yaw = yaw;
  const int w = options_.width;
  const int h = options_.height;
  std::size_t n = 0;
  for (int r = 0; r < h; ++r) {
    const double el = h > 1 ? (r / (h - 1.0) - 0.5) * options_.fov_vertical : 0.0;
    for (int c = 0; c < w; ++c) {
      const double az = yaw + (w > 1 ? (c / (w - 1.0) - 0.5) * options_.fov_horizontal : 0.0);
      directions_[n++] = Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    }
  }
}

template <typename Get>
std::span<const Vec3> DepthSensor::cast(const Vec3& p_W, std::size_t count, Get get,
                                        std::span<const Vec3> offsets_W) noexcept {
  const double stray_min = std::min(0.5, 0.5 * options_.max_range);
  std::size_t n = 0;
  for (const Vec3& d : directions_) {
    if (unit_(rng_) < options_.dropout) {
      if (options_.nan_dropouts) points_[n++] = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    if (unit_(rng_) < options_.outlier_rate) {
      points_[n++] = p_W + (stray_min + unit_(rng_) * (options_.max_range - stray_min)) * d;
      continue;
    }
    double t = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < count; ++i) {
      const Vec3 offset = i < offsets_W.size() ? offsets_W[i] : Vec3::Zero();
      t = std::min(t, ray_polytope(p_W, d, get(i), offset));
    }
    if (t > options_.max_range) continue;
    const double noise = options_.range_noise > 0.0 ? noise_(rng_) : 0.0;
    points_[n++] = p_W + (t + noise) * d;
  }
  return {points_.data(), n};
}

std::span<const Vec3> DepthSensor::frame(const Vec3& p_W, std::span<const geometry::Polytope> obstacles,
                                         std::span<const Vec3> offsets_W) noexcept {
  return cast(
      p_W, obstacles.size(), [&](std::size_t i) -> const geometry::Polytope& { return obstacles[i]; },
      offsets_W);
}

std::span<const Vec3> DepthSensor::frame(const Vec3& p_W,
                                         std::span<const geometry::Polytope* const> obstacles,
                                         std::span<const Vec3> offsets_W) noexcept {
  return cast(
      p_W, obstacles.size(), [&](std::size_t i) -> const geometry::Polytope& { return *obstacles[i]; },
      offsets_W);
}

}  // namespace safeteleop::sim
