#pragma once
// Point clouds as obstacles (the thesis's future-work item for on-board sensors). Setup-time only
// (allocating, throwing).
//
// kSingleHull: the whole cloud is one obstacle, its convex hull (geometry::Polytope::from_vertices).
// kClusters:   deterministic single-linkage Euclidean clustering: two points are in the same cluster iff
//              they are joined by a chain of points with consecutive distances <= cluster_radius [m]
//              (union-find over all pairs, O(n^2); clusters ordered by their smallest point index).
//              Clusters with fewer than min_cluster_points points are dropped as noise; each remaining
//              cluster becomes its convex hull. A cluster whose points do not span a plane (fewer than 3
//              affinely independent points: a single point or a segment) becomes the axis-aligned
//              bounding box of its points grown by degenerate_padding on every side.
// Flat clusters (a wall seen from one side) give flat polytopes, which geometry supports.

#include <span>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::region {

enum class PointCloudMode { kSingleHull, kClusters };

struct PointCloudOptions {
  PointCloudMode mode = PointCloudMode::kClusters;
  double cluster_radius = 0.2;       ///< [m] linkage distance, > 0
  int min_cluster_points = 1;        ///< clusters smaller than this are dropped, >= 1
  double degenerate_padding = 0.02;  ///< [m] half-width added around point/segment clusters, > 0
  /// Throws InvalidArgument naming the field.
  void validate() const;
};

/// Cluster labels (0..count-1, -1 for dropped points) for `points`, as described above.
/// Throws naming "points[i]" (non-finite) or the bad option field.
[[nodiscard]] std::vector<int> cluster_points(std::span<const Vec3> points, const PointCloudOptions& options,
                                              int* cluster_count = nullptr);

/// Obstacles (one polytope per cluster, or one hull). Throws naming "points" (empty), "points[i]"
/// (non-finite) or the bad option field.
[[nodiscard]] std::vector<geometry::Polytope> obstacles_from_point_cloud(
    std::span<const Vec3> points, const PointCloudOptions& options = {});

}  // namespace safeteleop::region
