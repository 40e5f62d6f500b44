// Polytope: H <-> V conversions, redundancy, bad half-space sets, queries, real-time enumeration.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "polytope_fixtures.hpp"
#include "safeteleop/geometry/distance.hpp"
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

// Every column of X is within tol of some column of Y.
bool covered(const VertexMatrix& X, const VertexMatrix& Y, double tol) {
  for (Eigen::Index i = 0; i < X.cols(); ++i) {
    double best = INFINITY;
    for (Eigen::Index j = 0; j < Y.cols(); ++j) best = std::min(best, (X.col(i) - Y.col(j)).norm());
    if (best > tol) return false;
  }
  return true;
}

HalfspaceMatrix box_rows() {
  HalfspaceMatrix A(6, 3);
  A << 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1;
  return A;
}

TEST(Polytope, BoxFactoryHasSixRowsEightVertices) {
  const Polytope P = Polytope::box(Vec3(-1, 0, 2), Vec3(1, 3, 2.5));
  EXPECT_EQ(P.num_halfspaces(), 6);
  EXPECT_EQ(P.num_vertices(), 8);
  EXPECT_TRUE(P.contains(Vec3(0, 1.5, 2.2)));
  EXPECT_FALSE(P.contains(Vec3(0, 1.5, 2.6)));
  EXPECT_TRUE(P.centroid().isApprox(Vec3(0, 1.5, 2.25)));
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(P.max_violation(P.vertices().col(j)), 0.0, 1e-15);
  const Polytope Q = P.translated(Vec3(1, 1, 1));
  EXPECT_TRUE(Q.contains(Vec3(1, 2.5, 3.2)));
  EXPECT_FALSE(Q.contains(Vec3(0, 1.5, 2.2)));
  EXPECT_TRUE(Q.centroid().isApprox(Vec3(1, 2.5, 3.25)));
}

TEST(Polytope, FromHalfspacesNormalisesAndDropsRedundantAndDuplicateRows) {
  HalfspaceMatrix A(10, 3);
  VecX b(10);
  A.topRows(6) = box_rows();
  b.head(6) << 1, 2, 3, 1, 2, 3;
  A.row(6) << 2, 0, 0;  // duplicate of x <= 1, scaled
  b(6) = 2;
  A.row(7) << 1, 1, 0;  // redundant: x + y <= 10
  b(7) = 10;
  A.row(8) << 0, 0, 0;  // zero row, trivially true
  b(8) = 1;
  A.row(9) << 0, 0, 5;  // duplicate of z <= 3
  b(9) = 15;
  const Polytope P = Polytope::from_halfspaces(A, b);
  EXPECT_EQ(P.num_halfspaces(), 6);
  EXPECT_EQ(P.num_vertices(), 8);
  for (int i = 0; i < P.num_halfspaces(); ++i) EXPECT_NEAR(P.A().row(i).norm(), 1.0, 1e-15);
  EXPECT_TRUE(covered(P.vertices(), Polytope::box(Vec3(-1, -2, -3), Vec3(1, 2, 3)).vertices(), 1e-12));
}

TEST(Polytope, RoundTripsVtoHtoVandHtoVtoH) {
  std::mt19937_64 rng(99);
  for (int trial = 0; trial < 120; ++trial) {
    const auto pts = test::random_cloud(rng, 6 + trial % 30, trial % 4);
    const Polytope P = Polytope::from_vertices(pts);
    const double scale = trial % 4 == 3 ? 60.0 : 4.0;
    const Polytope H = Polytope::from_halfspaces(P.A(), P.b());
    ASSERT_EQ(H.num_vertices(), P.num_vertices()) << trial;
    ASSERT_EQ(H.num_halfspaces(), P.num_halfspaces()) << trial;
    EXPECT_TRUE(covered(H.vertices(), P.vertices(), 1e-8 * scale));
    EXPECT_TRUE(covered(P.vertices(), H.vertices(), 1e-8 * scale));
    // H -> V -> H: the hull of the enumerated vertices gives the same facets.
    const Polytope back = Polytope::from_vertices(H.vertices());
    ASSERT_EQ(back.num_halfspaces(), H.num_halfspaces());
    for (int i = 0; i < H.num_halfspaces(); ++i) {
      double best = INFINITY;
      for (int k = 0; k < back.num_halfspaces(); ++k) {
        best = std::min(best,
                        (back.A().row(k) - H.A().row(i)).norm() + std::abs(back.b()(k) - H.b()(i)) / scale);
      }
      EXPECT_LT(best, 1e-8) << "facet " << i << " of trial " << trial;
    }
  }
}

TEST(Polytope, FlatHalfspaceSetIsAPolygon) {
  HalfspaceMatrix A = box_rows();
  VecX b(6);
  b << 1, 1, 0.5, 1, 1, -0.5;  // z in [0.5, 0.5]
  const Polytope P = Polytope::from_halfspaces(A, b);
  EXPECT_TRUE(P.is_flat());
  EXPECT_EQ(P.num_vertices(), 4);
  EXPECT_TRUE(P.contains(Vec3(0.3, -0.2, 0.5)));
  EXPECT_FALSE(P.contains(Vec3(0.3, -0.2, 0.51)));
}

TEST(Polytope, RejectsUnboundedEmptyAndBadHalfspaceSets) {
  HalfspaceMatrix A = box_rows();
  VecX b(6);
  b << 1, 1, 1, 1, 1, 1;
  // Unbounded: drop -z <= 1.
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(A.topRows(5), b.head(5)); }).find("unbounded"),
            std::string::npos);
  // Unbounded cone at the origin: x, y, z <= 0... and x + y + z >= -1 is bounded, without it not.
  HalfspaceMatrix C(3, 3);
  C.setIdentity();
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(C, VecX::Zero(3)); }).find("unbounded"),
            std::string::npos);
  // Empty: x <= -2 and -x <= 1.
  VecX be = b;
  be(0) = -2;
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(A, be); }).find("empty"), std::string::npos);
  // A zero row with negative offset: empty, named.
  HalfspaceMatrix Az(7, 3);
  Az.topRows(6) = A;
  Az.row(6).setZero();
  VecX bz(7);
  bz << b, -1;
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(Az, bz); }).find("b[6]"), std::string::npos);
  // Non-finite entries are named.
  HalfspaceMatrix An = A;
  An(1, 2) = NAN;
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(An, b); }).find("A(1, 2)"), std::string::npos);
  VecX bn = b;
  bn(4) = INFINITY;
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(A, bn); }).find("b[4]"), std::string::npos);
  // Size mismatch.
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(A, b.head(5)); }).find("b"), std::string::npos);
  // A segment: x, y pinned.
  VecX bs(6);
  bs << 0, 0, 1, 0, 0, 1;
  EXPECT_NE(error_of([&] { (void)Polytope::from_halfspaces(A, bs); }).find("segment"), std::string::npos);
  // Box errors.
  EXPECT_NE(error_of([&] { (void)Polytope::box(Vec3(0, 0, 0), Vec3(1, -1, 1)); }).find("hi"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)Polytope::box(Vec3(0, 0, NAN), Vec3(1, 1, 1)); }).find("lo[2]"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)Polytope::box(Vec3(0, 0, 0), Vec3(1, 0, 0)); }).find("segment"),
            std::string::npos);
  EXPECT_TRUE(Polytope::box(Vec3(0, 0, 0), Vec3(1, 1, 0)).is_flat());
}

TEST(Polytope, EnumerateVerticesIsAllocationFreeAndReportsCapacity) {
  const Polytope P =
      Polytope::from_vertices(test::random_cloud(*std::make_unique<std::mt19937_64>(5), 30, 1));
  VertexMatrix out(3, 200);
  VertexEnumerationResult r;
  {
    testing::AllocationScope scope;
    r = enumerate_vertices(P.A(), P.b(), 1e-9, out);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  ASSERT_EQ(r.status, VertexEnumerationStatus::kOk);
  ASSERT_EQ(r.count, P.num_vertices());
  EXPECT_TRUE(covered(out.leftCols(r.count), P.vertices(), 1e-8));
  VertexMatrix small(3, 3);
  EXPECT_EQ(enumerate_vertices(P.A(), P.b(), 1e-9, small).status, VertexEnumerationStatus::kCapacityExceeded);
  VecX bad = P.b();
  bad(0) = NAN;
  EXPECT_EQ(enumerate_vertices(P.A(), bad, 1e-9, out).status, VertexEnumerationStatus::kInvalidInput);
}

// assign_consistent overwrites in place (the storage is reused: same data pointers) with data of the same
// sizes, and refuses (returns false, unchanged) any other sizes.
TEST(Polytope, AssignConsistentReusesTheStorageAndChecksTheSizes) {
  Polytope P = Polytope::box(Vec3::Zero(), Vec3::Ones());
  const Polytope Q = Polytope::box(Vec3(1.0, 2.0, 3.0), Vec3(2.0, 4.0, 3.5));
  const double* A_data = P.A().data();
  const double* V_data = P.vertices().data();
  ASSERT_TRUE(P.assign_consistent(Q.A(), Q.b(), Q.vertices(), false));
  EXPECT_EQ(P.A(), Q.A());
  EXPECT_EQ(P.b(), Q.b());
  EXPECT_EQ(P.vertices(), Q.vertices());
  EXPECT_EQ(P.A().data(), A_data);
  EXPECT_EQ(P.vertices().data(), V_data);
  EXPECT_TRUE(P.contains(Vec3(1.5, 3.0, 3.2)));
  EXPECT_FALSE(P.contains(Vec3(0.5, 0.5, 0.5)));
  const Polytope T =
      Polytope::from_vertices(std::vector<Vec3>{Vec3::Zero(), Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()});
  EXPECT_FALSE(P.assign_consistent(T.A(), T.b(), T.vertices(), false));
  EXPECT_EQ(P.b(), Q.b()) << "unchanged after a refused assignment";
}

TEST(Polytope, ContainsIsAllocationFreeAndAgreesWithBruteForce) {
  std::mt19937_64 rng(3);
  const Polytope P = Polytope::from_vertices(test::random_cloud(rng, 12, 0));
  int inside = 0;
  testing::AllocationScope scope;
  for (int s = 0; s < 2000; ++s) {
    const Vec3 p = test::uniform_in_box(rng, 1.2);
    const bool c = P.contains(p, 0.0);
    const double margin = std::abs(P.max_violation(p));
    if (margin > 1e-9) {
      ASSERT_EQ(c, test::brute_force_inside(P.vertices(), p, 0.0)) << p.transpose();
    }
    inside += c;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_GT(inside, 50);
}

}  // namespace
}  // namespace safeteleop::geometry
