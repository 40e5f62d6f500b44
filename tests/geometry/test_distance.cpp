// Point/sphere-to-polytope distance against a brute-force oracle, optimality, allocation-freedom.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "polytope_fixtures.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::geometry {
namespace {

Polytope random_polytope(std::mt19937_64& rng, int trial) {
  switch (trial % 5) {
    case 0: {
      const Vec3 lo = test::uniform_in_box(rng, 1.0);
      const Vec3 ext = test::uniform_in_box(rng, 1.0).cwiseAbs() + Vec3::Constant(0.05);
      return Polytope::box(lo, lo + ext);
    }
    case 1: {  // flat polygon (a wall) in a random plane
      const Vec3 n = test::unit_vector(rng);
      const Vec3 e1 = n.unitOrthogonal();
      const Vec3 e2 = n.cross(e1);
      std::vector<Vec3> pts;
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      for (int k = 0; k < 7; ++k) pts.push_back(0.3 * n + u(rng) * e1 + u(rng) * e2);
      return Polytope::from_vertices(pts);
    }
    default:
      return Polytope::from_vertices(test::random_cloud(rng, 4 + trial % 13, trial % 3));
  }
}

TEST(Distance, MatchesBruteForceOnTenThousandPairs) {
  std::mt19937_64 rng(424242);
  int pairs = 0;
  int outside = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const Polytope P = random_polytope(rng, trial);
    const VertexMatrix& V = P.vertices();
    for (int s = 0; s < 20; ++s, ++pairs) {
      // Mix of far points, near points and (for solids) inside points.
      const Vec3 p = s % 4 == 0 ? test::in_hull(rng, V) + 0.05 * test::unit_vector(rng)
                                : test::uniform_in_box(rng, s % 2 ? 1.5 : 4.0);
      const PointDistance d = distance(P, p);
      ASSERT_EQ(d.status, DistanceStatus::kOk);
      ASSERT_TRUE(std::isfinite(d.distance));
      // The nearest point lies in P, and |p - x*| is the distance.
      ASSERT_TRUE(P.contains(d.nearest_W, 1e-9)) << P.max_violation(d.nearest_W);
      ASSERT_NEAR((p - d.nearest_W).norm(), d.distance, 1e-12);
      // Optimality: (p - x*)^T (v_j - x*) <= tol for every vertex.
      for (Eigen::Index j = 0; j < V.cols(); ++j) {
        ASSERT_LE((p - d.nearest_W).dot(V.col(j) - d.nearest_W), 1e-10);
      }
      if (d.inside) {
        ASSERT_EQ(d.distance, 0.0);
        ASSERT_EQ(d.nearest_W, p);
        if (!P.is_flat()) {
          ASSERT_TRUE(test::brute_force_inside(V, p, 1e-9));
        }
      } else {
        const double oracle = test::brute_force_outside_distance(V, p);
        ASSERT_NEAR(d.distance, oracle, 1e-9) << "trial " << trial << " sample " << s;
        ++outside;
      }
    }
  }
  EXPECT_EQ(pairs, 10000);
  EXPECT_GT(outside, 7000);
}

TEST(Distance, SignedDistanceInsideIsPenetrationDepth) {
  std::mt19937_64 rng(17);
  // Box: analytic depth = distance to the nearest face.
  const Vec3 lo(-1, -0.5, 0), hi(2, 0.5, 1);
  const Polytope B = Polytope::box(lo, hi);
  for (int s = 0; s < 2000; ++s) {
    const Vec3 p = lo + (hi - lo).cwiseProduct(0.5 * (test::uniform_in_box(rng, 1.0) + Vec3::Ones()));
    const double depth = std::min((p - lo).minCoeff(), (hi - p).minCoeff());
    const PointDistance sd = signed_distance(B, p);
    ASSERT_NEAR(sd.distance, -depth, 1e-12);
    ASSERT_NEAR((sd.nearest_W - p).norm(), depth, 1e-12);
    ASSERT_NEAR(B.max_violation(sd.nearest_W), 0.0, 1e-12);
  }
  // Random solids: a ball of radius |sd| about p stays inside, and the witness is on the boundary.
  for (int trial = 0; trial < 100; ++trial) {
    const Polytope P = Polytope::from_vertices(test::random_cloud(rng, 8 + trial % 20, trial % 3));
    const Vec3 p = test::in_hull(rng, P.vertices());
    const PointDistance sd = signed_distance(P, p);
    ASSERT_LE(sd.distance, 0.0);
    ASSERT_TRUE(sd.inside);
    for (int k = 0; k < 200; ++k) ASSERT_TRUE(P.contains(p + (-sd.distance) * test::unit_vector(rng), 1e-9));
    ASSERT_NEAR(P.max_violation(sd.nearest_W), 0.0, 1e-9);
    ASSERT_NEAR((sd.nearest_W - p).norm(), -sd.distance, 1e-12);
    // Outside points: signed = unsigned distance.
    const Vec3 q = test::uniform_in_box(rng, 5.0);
    if (!P.contains(q, 0.0)) {
      ASSERT_NEAR(signed_distance(P, q).distance, distance(P, q).distance, 1e-15);
    }
  }
}

TEST(Distance, SphereDistanceAnalyticCases) {
  const Polytope B = Polytope::box(Vec3(-1, -1, -1), Vec3(1, 1, 1));
  EXPECT_NEAR(sphere_distance(B, Vec3(3, 0, 0), 0.5).distance, 1.5, 1e-12);
  EXPECT_NEAR(sphere_distance(B, Vec3(2, 2, 0), 0.5).distance, std::sqrt(2.0) - 0.5, 1e-12);
  EXPECT_NEAR(sphere_distance(B, Vec3(2, 2, 2), 0.0).distance, std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(sphere_distance(B, Vec3(1.2, 0, 0), 0.5).distance, -0.3, 1e-12);  // overlap
  EXPECT_NEAR(sphere_signed_distance(B, Vec3(0.5, 0, 0), 0.25).distance, -0.75, 1e-12);
  EXPECT_NEAR(sphere_distance(B, Vec3(0.5, 0, 0), 0.25).distance, -0.25, 1e-12);
  // A vertex query point.
  EXPECT_EQ(distance(B, Vec3(1, 1, 1)).distance, 0.0);
}

TEST(Distance, NonFiniteInputIsReportedNeverNaN) {
  const Polytope B = Polytope::box(Vec3(-1, -1, -1), Vec3(1, 1, 1));
  for (const Vec3& p : {Vec3(NAN, 0, 0), Vec3(0, INFINITY, 0)}) {
    for (const PointDistance& d : {distance(B, p), signed_distance(B, p), sphere_distance(B, p, 0.1)}) {
      EXPECT_EQ(d.status, DistanceStatus::kInvalidInput);
      EXPECT_EQ(d.distance, 0.0);
      EXPECT_TRUE(d.nearest_W.allFinite());
    }
  }
  EXPECT_EQ(sphere_distance(B, Vec3(3, 0, 0), NAN).status, DistanceStatus::kInvalidInput);
  EXPECT_EQ(sphere_distance(B, Vec3(3, 0, 0), -1.0).status, DistanceStatus::kInvalidInput);
}

TEST(Distance, QueriesAllocateNothing) {
  std::mt19937_64 rng(5);
  const Polytope B = Polytope::box(Vec3(0, 0, 0), Vec3(1, 2, 1));
  const Polytope P = Polytope::from_vertices(test::random_cloud(rng, 40, 1));
  std::vector<Vec3> queries;
  for (int k = 0; k < 1000; ++k) queries.push_back(test::uniform_in_box(rng, 3.0));
  double sum = 0.0;
  testing::AllocationScope scope;
  for (const Vec3& q : queries) {
    sum += distance(B, q).distance + signed_distance(B, q).distance + sphere_distance(P, q, 0.2).distance +
           sphere_signed_distance(P, q, 0.2).distance + nearest_point_in_hull(P.vertices(), q).distance;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace safeteleop::geometry
