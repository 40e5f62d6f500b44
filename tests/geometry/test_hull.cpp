// Convex hull: facet containment, extreme vertices, coplanar merging, flat clouds, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include "polytope_fixtures.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/hull.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::geometry {
namespace {

std::string error_of(auto&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "no exception";
}

TEST(Hull, BoxCornersWithFaceAndEdgePointsGiveSixFacetsAndEightVertices) {
  // 5x5x5 lattice on [0, 2]^3: corners, edge points, face points and interior points, twice.
  std::vector<Vec3> pts;
  for (int rep = 0; rep < 2; ++rep)
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j)
        for (int k = 0; k < 5; ++k) pts.emplace_back(0.5 * i, 0.5 * j, 0.5 * k);
  const Polytope P = Polytope::from_vertices(pts);
  EXPECT_FALSE(P.is_flat());
  ASSERT_EQ(P.num_halfspaces(), 6);
  ASSERT_EQ(P.num_vertices(), 8);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(P.A().row(i).cwiseAbs().maxCoeff(), 1.0, 1e-12);  // axis-aligned unit normals
    EXPECT_NEAR(P.A().row(i).norm(), 1.0, 1e-12);
  }
  for (int j = 0; j < 8; ++j) {
    for (int c = 0; c < 3; ++c) {
      const double x = P.vertices()(c, j);
      EXPECT_TRUE(std::abs(x) < 1e-12 || std::abs(x - 2.0) < 1e-12) << x;
    }
  }
}

TEST(Hull, RandomCloudsFacetsContainEveryPointAndEveryVertexIsExtreme) {
  std::mt19937_64 rng(20261213);
  std::uniform_int_distribution<int> size(4, 100);
  int clouds = 0;
  for (int trial = 0; trial < 240; ++trial) {
    const int kind = trial % 4;
    const std::vector<Vec3> pts = test::random_cloud(rng, size(rng), kind);
    const ConvexHull hull = convex_hull(pts);
    ASSERT_FALSE(hull.flat);
    const double scale = kind == 3 ? 60.0 : 4.0;
    // (1) Every input point satisfies every facet; rows are unit.
    for (Eigen::Index f = 0; f < hull.A.rows(); ++f) {
      ASSERT_NEAR(hull.A.row(f).norm(), 1.0, 1e-12);
      for (const Vec3& p : pts) ASSERT_LE(hull.A.row(f).dot(p) - hull.b(f), 1e-12 * scale);
    }
    // (2) Every vertex is an input point (an index) and extreme: its distance to the hull of the
    // other vertices is positive.
    const int nv = static_cast<int>(hull.vertex_indices.size());
    ASSERT_GE(nv, 4);
    for (int j = 0; j < nv; ++j) {
      VertexMatrix others(3, nv - 1);
      for (int k = 0, c = 0; k < nv; ++k)
        if (k != j) others.col(c++) = pts[static_cast<std::size_t>(hull.vertex_indices[k])];
      const Vec3& v = pts[static_cast<std::size_t>(hull.vertex_indices[j])];
      const PointDistance d = nearest_point_in_hull(others, v);
      ASSERT_EQ(d.status, DistanceStatus::kOk);
      ASSERT_GT(d.distance, 1e-9 * scale) << "vertex " << j << " of trial " << trial << " is not extreme";
    }
    // (3) Every input point lies in the hull of the vertices (nothing extreme was dropped).
    VertexMatrix V(3, nv);
    for (int j = 0; j < nv; ++j) V.col(j) = pts[static_cast<std::size_t>(hull.vertex_indices[j])];
    for (const Vec3& p : pts) ASSERT_LE(nearest_point_in_hull(V, p).distance, 1e-9 * scale);
    // (4) Points on a sphere are all extreme.
    if (kind == 2) {
      EXPECT_EQ(nv, static_cast<int>(pts.size()));
    }
    // (5) Each facet carries >= 3 vertices.
    for (Eigen::Index f = 0; f < hull.A.rows(); ++f) {
      int on = 0;
      for (int j = 0; j < nv; ++j) on += std::abs(hull.A.row(f).dot(V.col(j)) - hull.b(f)) <= 1e-8 * scale;
      ASSERT_GE(on, 3);
    }
    ++clouds;
  }
  EXPECT_EQ(clouds, 240);
}

TEST(Hull, DuplicatesAreMergedNotRejected) {
  std::vector<Vec3> pts;
  std::mt19937_64 rng(7);
  for (int k = 0; k < 8; ++k) {
    const Vec3 c((k & 1) ? 1.0 : -1.0, (k & 2) ? 1.0 : -1.0, (k & 4) ? 3.0 : 2.0);
    pts.push_back(c);
    pts.push_back(c);
    pts.push_back(c + 1e-13 * test::unit_vector(rng));
  }
  const Polytope P = Polytope::from_vertices(pts);
  EXPECT_EQ(P.num_vertices(), 8);
  EXPECT_EQ(P.num_halfspaces(), 6);
}

TEST(Hull, TetrahedronAndRotatedCubeFarFromOrigin) {
  const Polytope T = Polytope::from_vertices(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}});
  EXPECT_EQ(T.num_vertices(), 4);
  EXPECT_EQ(T.num_halfspaces(), 4);
  EXPECT_TRUE(T.contains(Vec3(0.2, 0.2, 0.2)));
  EXPECT_FALSE(T.contains(Vec3(0.4, 0.4, 0.4)));
  // A rotated unit cube at 1e3 m: still 6 facets and 8 vertices.
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Vec3> pts;
  for (int k = 0; k < 8; ++k)
    pts.push_back(Vec3(1e3, -2e3, 5e2) +
                  R * Vec3((k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5));
  const Polytope C = Polytope::from_vertices(pts);
  EXPECT_EQ(C.num_vertices(), 8);
  EXPECT_EQ(C.num_halfspaces(), 6);
}

TEST(Hull, CoplanarCloudIsAFlatPolygonWithTwoSidedPlaneAndEdgePlanes) {
  // A 2 m x 1 m wall in the tilted plane spanned by e1, e2 through c, plus interior points.
  const Vec3 e1 = Vec3(1, 1, 0).normalized();
  const Vec3 e2 = Vec3(0, 0, 1);
  const Vec3 c(3, 1, 0.5);
  std::vector<Vec3> pts = {
      c, c + 2 * e1, c + 2 * e1 + e2, c + e2, c + e1 + 0.5 * e2, c + 0.3 * e1, c + 2 * e1 + 0.4 * e2};
  const Polytope P = Polytope::from_vertices(pts);
  ASSERT_TRUE(P.is_flat());
  EXPECT_EQ(P.num_vertices(), 4);
  EXPECT_EQ(P.num_halfspaces(), 6);
  EXPECT_NEAR(std::abs(P.plane_normal().dot(Vec3(1, -1, 0).normalized())), 1.0, 1e-12);
  EXPECT_TRUE(P.contains(c + e1 + 0.5 * e2));
  EXPECT_FALSE(P.contains(c + e1 + 0.5 * e2 + 1e-6 * P.plane_normal()));
  EXPECT_FALSE(P.contains(c + 2.1 * e1 + 0.5 * e2));
  // The wall is an obstacle: distance from a point 0.3 m in front of its middle.
  const PointDistance d = distance(P, c + e1 + 0.5 * e2 + 0.3 * P.plane_normal());
  EXPECT_NEAR(d.distance, 0.3, 1e-12);
}

TEST(Hull, BadInputNamesTheField) {
  std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, NAN}};
  EXPECT_NE(error_of([&] { (void)Polytope::from_vertices(pts); }).find("points[3]"), std::string::npos);
  pts[3] = Vec3(INFINITY, 0, 0);
  EXPECT_NE(error_of([&] { (void)Polytope::from_vertices(pts); }).find("points[3]"), std::string::npos);
  const std::vector<Vec3> collinear = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  EXPECT_NE(error_of([&] { (void)Polytope::from_vertices(collinear); }).find("affinely independent"),
            std::string::npos);
  const std::vector<Vec3> same = {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}, {1, 2, 3}};
  EXPECT_NE(error_of([&] { (void)Polytope::from_vertices(same); }).find("points"), std::string::npos);
  const std::vector<Vec3> none;
  EXPECT_NE(error_of([&] { (void)Polytope::from_vertices(none); }).find("points"), std::string::npos);
}

}  // namespace
}  // namespace safeteleop::geometry
