#pragma once
// Exact Euclidean distance between a point (or a sphere) and a convex polytope, with the nearest point.
//
// V-form: the nearest point x* of conv{v_j} to p is p + z*, z* the minimum-norm point of
// conv{v_j - p}, computed with Wolfe's finite algorithm (1976; corral of <= 4 affinely independent
// vertices in R^3, affine sub-problems solved in closed form with fixed-size matrices). The result
// satisfies the optimality condition (p - x*)^T (v_j - x*) <= 1e-12 * max_j |v_j - p|^2 for all j.
// Points inside the H-form (max_i a_i^T p - b_i <= 0) return distance 0 and x* = p at once.
// The signed distance is negative inside: -min_i (b_i - a_i^T p), exact because the rows are unit
// norm and non-redundant (penetration depth). All calls are noexcept and allocation-free.
// Non-finite input: status kInvalidInput, distance 0 (conservatively "in contact"), x* = centroid;
// the outputs are never NaN.

#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::geometry {

enum class DistanceStatus {
  kOk,             ///< converged (optimality condition holds)
  kMaxIterations,  ///< iteration cap hit (rounding trouble); result is a feasible point of P
  kInvalidInput,   ///< non-finite point/radius or empty vertex set
};

struct PointDistance {
  double distance = 0.0;          ///< |p - x*| >= 0 [m] (for spheres: |c - x*| - r, may be < 0)
  Vec3 nearest_W = Vec3::Zero();  ///< x*, the point of P nearest to p (p itself when inside)
  bool inside = false;            ///< p in P (H-form test, zero tolerance)
  int iterations = 0;             ///< Wolfe major + minor iterations
  DistanceStatus status = DistanceStatus::kOk;
};

/// Minimum-norm point of conv{V_j - p} (V: 3 x n, n >= 1): the nearest point of the hull of the
/// columns of V to p, for ANY point set (no hull needed). noexcept, allocation-free.
[[nodiscard]] PointDistance nearest_point_in_hull(const Eigen::Ref<const VertexMatrix>& V,
                                                  const Vec3& p_W) noexcept;

/// Exact distance from p to P and the nearest point (0 and p when inside).
[[nodiscard]] PointDistance distance(const Polytope& P, const Vec3& p_W) noexcept;

/// Signed distance: distance(P, p) outside, -min_i (b_i - a_i^T p) inside (penetration depth; 0 for
/// a flat polytope). `nearest_W` is the nearest boundary point (inside: p projected on the nearest
/// facet plane).
[[nodiscard]] PointDistance signed_distance(const Polytope& P, const Vec3& p_W) noexcept;

/// Sphere (centre c, radius r >= 0) vs polytope: distance = distance(P, c) - r (< 0: overlap; when
/// the centre is inside this is -r, use sphere_signed_distance for the depth). `nearest_W` = x*.
[[nodiscard]] PointDistance sphere_distance(const Polytope& P, const Vec3& centre_W, double radius) noexcept;

/// Exact signed distance of the sphere: signed_distance(P, c) - r (negative = penetration depth).
[[nodiscard]] PointDistance sphere_signed_distance(const Polytope& P, const Vec3& centre_W,
                                                   double radius) noexcept;

}  // namespace safeteleop::geometry
