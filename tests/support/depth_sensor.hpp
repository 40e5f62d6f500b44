#pragma once
// A simulated depth sensor for tests and benchmarks (header-only, core types only): rays on a regular
// width x height grid over a horizontal / vertical field of view, yawed with the vehicle, cast against
// axis-aligned boxes (slab method); the first hit within max_range gives a point, moved along the ray by
// Gaussian range noise. A ray drops out (no point, or a NaN point when nan_dropouts) with probability
// dropout; with probability outlier_rate a ray returns a speckle at a uniform range instead.
// out is cleared and refilled (no allocation once its capacity holds width x height points).

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "safeteleop/core/types.hpp"

namespace safeteleop::testing {

struct SensorBox {
  Vec3 lo;
  Vec3 hi;
};

struct DepthSensorModel {
  int width = 400;
  int height = 250;             ///< width x height = 10^5 rays
  double fov_horizontal = 1.5;  ///< [rad]
  double fov_vertical = 1.0;    ///< [rad]
  double max_range = 15.0;      ///< [m]
  double range_noise = 0.01;    ///< sigma [m]
  double dropout = 0.05;        ///< probability per ray
  double outlier_rate = 0.001;  ///< probability per ray
  bool nan_dropouts = false;    ///< a dropout gives a NaN point (as many drivers do) instead of none
};

/// Distance along unit `d` from `p` to the box, or +inf.
inline double ray_box(const Vec3& p, const Vec3& d, const SensorBox& b) {
  double t0 = 0.0;
  double t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d(i)) < 1e-15) {
      if (p(i) < b.lo(i) || p(i) > b.hi(i)) return std::numeric_limits<double>::infinity();
      continue;
    }
    double a = (b.lo(i) - p(i)) / d(i);
    double c = (b.hi(i) - p(i)) / d(i);
    if (a > c) std::swap(a, c);
    t0 = std::max(t0, a);
    t1 = std::min(t1, c);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0;
}

inline void depth_frame(const DepthSensorModel& m, const std::vector<SensorBox>& world, const Vec3& p_W,
                        double yaw, std::mt19937_64& rng, std::vector<Vec3>& out) {
  out.clear();
  std::normal_distribution<double> noise(0.0, m.range_noise);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int r = 0; r < m.height; ++r) {
    const double el = m.height > 1 ? (r / (m.height - 1.0) - 0.5) * m.fov_vertical : 0.0;
    for (int c = 0; c < m.width; ++c) {
      const double az = yaw + (m.width > 1 ? (c / (m.width - 1.0) - 0.5) * m.fov_horizontal : 0.0);
      const Vec3 d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      if (unit(rng) < m.dropout) {
        if (m.nan_dropouts) out.push_back(Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));
        continue;
      }
      if (unit(rng) < m.outlier_rate) {
        out.push_back(p_W + (0.5 + unit(rng) * (m.max_range - 0.5)) * d);
        continue;
      }
      double t = std::numeric_limits<double>::infinity();
      for (const SensorBox& b : world) t = std::min(t, ray_box(p_W, d, b));
      if (t > m.max_range) continue;
      out.push_back(p_W + (t + noise(rng)) * d);
    }
  }
}

}  // namespace safeteleop::testing
