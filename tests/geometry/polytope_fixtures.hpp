#pragma once
// Seeded generators and brute-force oracles shared by the polytope tests (header-only).

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::geometry::test {

inline Vec3 uniform_in_box(std::mt19937_64& rng, double half) {
  std::uniform_real_distribution<double> u(-half, half);
  return Vec3(u(rng), u(rng), u(rng));
}

inline Vec3 unit_vector(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3 v;
  do {
    v = Vec3(g(rng), g(rng), g(rng));
  } while (v.norm() < 1e-6);
  return v.normalized();
}

/// Uniform point of the unit ball.
inline Vec3 in_unit_ball(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return unit_vector(rng) * std::cbrt(u(rng));
}

/// Random convex combination of the columns of V (flat Dirichlet weights).
inline Vec3 in_hull(std::mt19937_64& rng, const VertexMatrix& V) {
  std::exponential_distribution<double> e(1.0);
  Vec3 x = Vec3::Zero();
  double sum = 0.0;
  for (Eigen::Index j = 0; j < V.cols(); ++j) {
    const double w = e(rng);
    x += w * V.col(j);
    sum += w;
  }
  return x / sum;
}

/// Point cloud of one of several kinds: 0 uniform cube, 1 Gaussian, 2 on a sphere, 3 anisotropic and
/// offset far from the origin.
inline std::vector<Vec3> random_cloud(std::mt19937_64& rng, int n, int kind) {
  std::vector<Vec3> pts(static_cast<std::size_t>(n));
  std::normal_distribution<double> g(0.0, 1.0);
  for (auto& p : pts) {
    switch (kind) {
      case 0:
        p = uniform_in_box(rng, 1.0);
        break;
      case 1:
        p = Vec3(g(rng), g(rng), g(rng));
        break;
      case 2:
        p = 2.0 * unit_vector(rng);
        break;
      default:
        p = Vec3(50.0, -20.0, 3.0) + Vec3(3.0 * g(rng), 0.5 * g(rng), 0.1 * g(rng));
        break;
    }
  }
  return pts;
}

/// Distance from p to the segment [a, b] (closed form).
inline double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

/// Distance from p to the triangle (a, b, c): plane distance if the projection falls inside,
/// otherwise the nearest edge. Degenerate triangles fall back to their edges.
inline double triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const double edges =
      std::min({segment_distance(p, a, b), segment_distance(p, b, c), segment_distance(p, c, a)});
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  if (n2 <= 1e-24 * std::pow((b - a).squaredNorm() + (c - a).squaredNorm(), 2)) return edges;
  const Vec3 proj = p - n * (n.dot(p - a) / n2);
  // Barycentric signs: same orientation as n for each sub-triangle.
  const bool inside = n.dot((b - a).cross(proj - a)) >= 0.0 && n.dot((c - b).cross(proj - b)) >= 0.0 &&
                      n.dot((a - c).cross(proj - c)) >= 0.0;
  return inside ? std::min(edges, std::abs(n.dot(p - a)) / std::sqrt(n2)) : edges;
}

/// Brute-force distance from an OUTSIDE point to conv(V): min over all vertex triples (the nearest
/// point lies on a boundary facet, which is covered by triangles of its vertices; every triangle lies
/// in the polytope). O(n^3).
inline double brute_force_outside_distance(const VertexMatrix& V, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Index n = V.cols();
  for (Eigen::Index i = 0; i < n; ++i) {
    best = std::min(best, (V.col(i) - p).norm());
    for (Eigen::Index j = i + 1; j < n; ++j) {
      for (Eigen::Index k = j + 1; k < n; ++k) {
        best = std::min(best, triangle_distance(p, V.col(i), V.col(j), V.col(k)));
      }
    }
  }
  return best;
}

/// Brute-force membership: p lies in some tetrahedron of 4 vertices (barycentric coordinates >= -tol).
inline bool brute_force_inside(const VertexMatrix& V, const Vec3& p, double tol) {
  const Eigen::Index n = V.cols();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      for (Eigen::Index k = j + 1; k < n; ++k)
        for (Eigen::Index l = k + 1; l < n; ++l) {
          Mat3 M;
          M << V.col(j) - V.col(i), V.col(k) - V.col(i), V.col(l) - V.col(i);
          if (std::abs(M.determinant()) < 1e-12) continue;
          const Vec3 c = M.inverse() * (p - V.col(i));
          if (c.minCoeff() >= -tol && c.sum() <= 1.0 + tol) return true;
        }
  return false;
}

}  // namespace safeteleop::geometry::test
