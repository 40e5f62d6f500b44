#include "safeteleop/region/point_cloud.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <Eigen/Eigenvalues>

#include "safeteleop/core/error.hpp"

namespace safeteleop::region {
namespace {

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<std::size_t>(i)] != i) {
    auto& p = parent[static_cast<std::size_t>(i)];
    p = parent[static_cast<std::size_t>(p)];  // path halving
    i = p;
  }
  return i;
}

void check_points(std::span<const Vec3> points) {
  require(!points.empty(), "points", "must not be empty", points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    require_finite("points[" + std::to_string(i) + "]", points[i]);
  }
}

// Affine rank of the cluster >= 2 (spans at least a plane)?
bool spans_plane(std::span<const Vec3> pts) {
  Vec3 lo = pts[0];
  Vec3 hi = pts[0];
  for (const Vec3& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double scale = std::max((hi - lo).norm(), 1e-300);
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Mat3 S = Mat3::Zero();
  for (const Vec3& p : pts) S += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(S, Eigen::EigenvaluesOnly);
  const Vec3 ev = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
  return ev(1) > 1e-9 * scale * std::sqrt(static_cast<double>(pts.size()));
}

geometry::Polytope cluster_obstacle(std::span<const Vec3> pts, double padding) {
  if (pts.size() >= 3 && spans_plane(pts)) return geometry::Polytope::from_vertices(pts);
  Vec3 lo = pts[0];
  Vec3 hi = pts[0];
  for (const Vec3& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Vec3 pad = Vec3::Constant(padding);
  return geometry::Polytope::box(lo - pad, hi + pad);
}

}  // namespace

void PointCloudOptions::validate() const {
  require(std::isfinite(cluster_radius) && cluster_radius > 0.0, "cluster_radius", "must be finite and > 0",
          cluster_radius);
  require(min_cluster_points >= 1, "min_cluster_points", "must be >= 1", min_cluster_points);
  require(std::isfinite(degenerate_padding) && degenerate_padding > 0.0, "degenerate_padding",
          "must be finite and > 0", degenerate_padding);
}

std::vector<int> cluster_points(std::span<const Vec3> points, const PointCloudOptions& options,
                                int* cluster_count) {
  options.validate();
  check_points(points);
  const int n = static_cast<int>(points.size());
  std::vector<int> parent(points.size());
  std::iota(parent.begin(), parent.end(), 0);
  const double r2 = options.cluster_radius * options.cluster_radius;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if ((points[static_cast<std::size_t>(i)] - points[static_cast<std::size_t>(j)]).squaredNorm() > r2)
        continue;
      const int ri = find_root(parent, i);
      const int rj = find_root(parent, j);
      if (ri != rj)
        parent[static_cast<std::size_t>(std::max(ri, rj))] = std::min(ri, rj);  // root = smallest index
    }
  }
  std::vector<int> size(points.size(), 0);
  for (int i = 0; i < n; ++i) ++size[static_cast<std::size_t>(find_root(parent, i))];
  std::vector<int> label_of_root(points.size(), -1);
  std::vector<int> labels(points.size(), -1);
  int count = 0;
  for (int i = 0; i < n; ++i) {  // ascending index: clusters ordered by their smallest point index
    const int r = find_root(parent, i);
    if (size[static_cast<std::size_t>(r)] < options.min_cluster_points) continue;
    auto& lr = label_of_root[static_cast<std::size_t>(r)];
    if (lr < 0) lr = count++;
    labels[static_cast<std::size_t>(i)] = lr;
  }
  if (cluster_count != nullptr) *cluster_count = count;
  return labels;
}

std::vector<geometry::Polytope> obstacles_from_point_cloud(std::span<const Vec3> points,
                                                           const PointCloudOptions& options) {
  options.validate();
  check_points(points);
  std::vector<geometry::Polytope> out;
  if (options.mode == PointCloudMode::kSingleHull) {
    out.push_back(cluster_obstacle(points, options.degenerate_padding));
    return out;
  }
  int count = 0;
  const std::vector<int> labels = cluster_points(points, options, &count);
  std::vector<std::vector<Vec3>> clusters(static_cast<std::size_t>(count));
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (labels[i] >= 0) clusters[static_cast<std::size_t>(labels[i])].push_back(points[i]);
  }
  out.reserve(clusters.size());
  for (const auto& c : clusters) out.push_back(cluster_obstacle(c, options.degenerate_padding));
  return out;
}

}  // namespace safeteleop::region
