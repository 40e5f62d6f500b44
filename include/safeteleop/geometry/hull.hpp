#pragma once
// Robust 3-D convex hull of a point cloud (setup-time; allocates).
//
// Algorithm: deduplicate (relative tolerance), pick an initial tetrahedron from extreme points, then
// insert the remaining points farthest-first (incremental hull, visibility by signed plane distance
// with the relative tolerance eps = 1e-9 * (bounding-box diagonal + max |coordinate|)); triangles
// whose unit normals agree within 1e-8 are merged into one facet (a box gives 6 facets), the facet
// offset is refitted as max_j n^T p_j over ALL input points so every input point satisfies every facet
// to rounding. A hull point is a vertex iff it lies (within eps) on >= 3 facets with linearly
// independent normals. Coplanar clouds give a flat polygon (Andrew's monotone chain in the plane).

#include <span>
#include <vector>

#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::geometry {

struct ConvexHull {
  HalfspaceMatrix A;                 ///< unit outward facet normals (m x 3)
  VecX b;                            ///< facet offsets: A x <= b
  std::vector<int> vertex_indices;   ///< indices into the input of the hull's vertices
  bool flat = false;                 ///< planar input: A starts with the two-sided plane (n, -n)
  Vec3 plane_normal = Vec3::Zero();  ///< n when flat
  double tolerance = 0.0;            ///< eps used (m)
};

/// Convex hull of `points`. Throws InvalidArgument for a non-finite point ("points[i]: must be
/// finite"), an empty input, and for fewer than 3 affinely independent points (collinear or
/// coincident: "points: ... affinely independent").
[[nodiscard]] ConvexHull convex_hull(std::span<const Vec3> points);

}  // namespace safeteleop::geometry
