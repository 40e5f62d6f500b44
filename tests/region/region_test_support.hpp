#pragma once
// Shared helpers of the region/ tests: seeded samplers and random obstacles.

#include <cmath>
#include <random>

#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::region::test {

/// Uniform point in the unit ball of R^3.
inline Vec3 unit_ball_sample(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vec3 d(g(rng), g(rng), g(rng));
  while (d.norm() < 1e-12) d = Vec3(g(rng), g(rng), g(rng));
  return d.normalized() * std::cbrt(u(rng));
}

/// Uniform point in E(q, Q) (q + L u, L L^T = Q, u uniform in the unit ball).
inline Vec3 ellipsoid_sample(const geometry::Ellipsoid3& E, std::mt19937_64& rng) {
  return E.center() + E.cholesky_factor() * unit_ball_sample(rng);
}

/// Random box with extents in [0.2, 1.2] m centred at the origin.
inline geometry::Polytope random_box(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> e(0.1, 0.6);
  const Vec3 h(e(rng), e(rng), e(rng));
  return geometry::Polytope::box(-h, h);
}

/// Random convex polytope: hull of 12 points in a random ellipsoid-ish cloud about the origin.
inline geometry::Polytope random_hull(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> e(0.2, 0.8);
  const Vec3 s(e(rng), e(rng), e(rng));
  std::vector<Vec3> pts;
  for (int j = 0; j < 12; ++j) pts.push_back(unit_ball_sample(rng).cwiseProduct(s));
  return geometry::Polytope::from_vertices(pts);
}

/// Random positive-definite shape with semi-axes in [lo, hi].
inline Mat3 random_shape(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> ax(lo, hi);
  std::normal_distribution<double> g(0.0, 1.0);
  Mat3 M;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M(i, j) = g(rng);
  const Eigen::HouseholderQR<Mat3> qr(M);
  const Mat3 R = qr.householderQ();
  const Vec3 a(ax(rng), ax(rng), ax(rng));
  Mat3 Q = R * a.cwiseAbs2().asDiagonal() * R.transpose();
  return 0.5 * (Q + Q.transpose());
}

}  // namespace safeteleop::region::test
