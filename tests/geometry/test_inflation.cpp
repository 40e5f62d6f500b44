// Inflation (4.5), (6.38) and Pontryagin tightening (6.44), (7.27): Monte Carlo containment, tightness
// on the faces, real-time variants allocation-free.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "polytope_fixtures.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/inflation.hpp"

namespace safeteleop::geometry {
namespace {

template <int N>
Ellipsoid<N> random_ellipsoid(std::mt19937_64& rng, double size, double centre) {
  std::normal_distribution<double> g(0.0, 1.0);
  Mat<N, N> M;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) M(i, j) = g(rng);
  Mat<N, N> Q = size * size * (M * M.transpose() / N + 0.05 * Mat<N, N>::Identity());
  Vec<N> q;
  for (int i = 0; i < N; ++i) q(i) = centre * g(rng);
  return Ellipsoid<N>(q, Q);
}

template <int N>
Vec<N> in_ellipsoid(std::mt19937_64& rng, const Ellipsoid<N>& E, bool boundary) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vec<N> w;
  for (int i = 0; i < N; ++i) w(i) = g(rng);
  w.normalize();
  if (!boundary) w *= std::pow(u(rng), 1.0 / N);
  return E.center() + E.cholesky_factor() * w;
}

// Maximiser of a^T y over E: q + Q a / sqrt(a^T Q a).
Vec3 support_point(const Ellipsoid3& E, const Vec3& a) {
  return E.center() + E.shape() * a / std::sqrt(a.dot(E.shape() * a));
}

TEST(Inflation, SphereInflationContainsMinkowskiSumAndIsTightOnFaces) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> radius(0.05, 0.6);
  int samples = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const Polytope P = trial % 3 == 0
                           ? Polytope::box(Vec3(0, 0, 0), Vec3(1, 0.4, 1))
                           : Polytope::from_vertices(test::random_cloud(rng, 5 + trial % 20, trial % 3));
    const double R = radius(rng);
    const Polytope I = inflate(P, R);
    ASSERT_EQ(I.num_halfspaces(), P.num_halfspaces());  // outward shifts keep every facet
    for (int s = 0; s < 2000; ++s, ++samples) {
      const Vec3 x =
          test::in_hull(rng, P.vertices()) + R * (s % 2 ? test::unit_vector(rng) : test::in_unit_ball(rng));
      ASSERT_TRUE(I.contains(x, 1e-9)) << I.max_violation(x);
      // The inflated obstacle is at least as large as P (+) B: the distance test agrees.
      ASSERT_LE(distance(P, x).distance, R + 1e-9);
    }
    // Tight on faces: v + R a_i lies on facet i of the inflated polytope, for a vertex v on facet i.
    for (int i = 0; i < P.num_halfspaces(); ++i) {
      Eigen::Index on = 0;
      (P.A().row(i) * P.vertices()).maxCoeff(&on);
      const Vec3 x = P.vertices().col(on) + R * P.A().row(i).transpose();
      ASSERT_NEAR(I.A().row(i).dot(x), I.b()(i), 1e-12);
    }
    // The returned vertex set spans the inflated H-form: every vertex is feasible and the vertex
    // hull contains P's vertices pushed out along each facet normal.
    for (int j = 0; j < I.num_vertices(); ++j) ASSERT_LE(I.max_violation(I.vertices().col(j)), 1e-9);
  }
  EXPECT_EQ(samples, 120000);
  // A box inflated by R: 6 facets, 8 vertices at the corners of the grown box.
  const Polytope Bi = inflate(Polytope::box(Vec3(0, 0, 0), Vec3(1, 2, 3)), 0.5);
  EXPECT_EQ(Bi.num_vertices(), 8);
  EXPECT_NEAR(Bi.vertices().row(0).minCoeff(), -0.5, 1e-12);
  EXPECT_NEAR(Bi.vertices().row(2).maxCoeff(), 3.5, 1e-12);
  // A flat wall inflated by R becomes a slab of thickness 2R.
  const Polytope wall = Polytope::box(Vec3(0, 0, 0), Vec3(1, 0, 1));
  const Polytope slab = inflate(wall, 0.2);
  EXPECT_FALSE(slab.is_flat());
  EXPECT_TRUE(slab.contains(Vec3(0.5, 0.19, 0.5)));
  EXPECT_FALSE(slab.contains(Vec3(0.5, 0.21, 0.5)));
}

TEST(Inflation, EllipsoidInflationContainsMinkowskiSumAndIsTightOnFaces) {
  std::mt19937_64 rng(12);
  int samples = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const Polytope P = Polytope::from_vertices(test::random_cloud(rng, 5 + trial % 25, trial % 3));
    const Ellipsoid3 E = random_ellipsoid<3>(rng, 0.3, 0.5);
    const Polytope I = inflate(P, E);  // (6.38)
    for (int s = 0; s < 2000; ++s, ++samples) {
      const Vec3 x = test::in_hull(rng, P.vertices()) + in_ellipsoid<3>(rng, E, s % 2 == 0);
      ASSERT_TRUE(I.contains(x, 1e-9)) << I.max_violation(x);
    }
    for (int i = 0; i < P.num_halfspaces(); ++i) {
      Eigen::Index on = 0;
      (P.A().row(i) * P.vertices()).maxCoeff(&on);
      const Vec3 x = P.vertices().col(on) + support_point(E, P.A().row(i).transpose());
      ASSERT_NEAR(P.A().row(i).dot(x), I.b()(i), 1e-9);  // the bound is attained: tight
    }
  }
  EXPECT_EQ(samples, 120000);
}

TEST(Inflation, PontryaginInnerApproximationPlusEllipsoidStaysInside) {
  std::mt19937_64 rng(13);
  int samples = 0;
  int nonempty = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const Polytope P = Polytope::from_vertices(test::random_cloud(rng, 8 + trial % 25, trial % 2));
    const Ellipsoid3 E = random_ellipsoid<3>(rng, 0.15, 0.05);
    const std::optional<Polytope> Z = pontryagin_difference(P, E);  // (6.44)
    if (!Z) continue;
    ++nonempty;
    for (int s = 0; s < 2000; ++s, ++samples) {
      const Vec3 x = test::in_hull(rng, Z->vertices()) + in_ellipsoid<3>(rng, E, s % 2 == 0);
      ASSERT_TRUE(P.contains(x, 1e-9)) << P.max_violation(x);
    }
    // Exact in H-form: a vertex of Z on a facet plus E's support point in that normal touches P.
    for (int i = 0; i < Z->num_halfspaces(); ++i) {
      Eigen::Index on = 0;
      (Z->A().row(i) * Z->vertices()).maxCoeff(&on);
      const Vec3 a = Z->A().row(i).transpose();
      const Vec3 x = Z->vertices().col(on) + support_point(E, a);
      ASSERT_NEAR(P.max_violation(x), 0.0, 1e-9);
    }
  }
  EXPECT_GE(nonempty, 40);
  EXPECT_GE(samples, 80000);
  // Too large an ellipsoid: empty.
  const Polytope B = Polytope::box(Vec3(0, 0, 0), Vec3(1, 1, 1));
  EXPECT_FALSE(pontryagin_difference(B, Ellipsoid3::ball(Vec3(0.5, 0.5, 0.5), 0.6)).has_value());
  const auto Zb = pontryagin_difference(B, Ellipsoid3::ball(Vec3(0.1, 0, 0), 0.25));
  ASSERT_TRUE(Zb.has_value());
  EXPECT_EQ(Zb->num_vertices(), 8);
  // Analytic: x in [0 - 0.1 + 0.25, 1 - 0.1 - 0.25] = [0.15, 0.65]; y, z in [0.25, 0.75].
  EXPECT_TRUE(Zb->contains(Vec3(0.15, 0.25, 0.75), 1e-12));
  EXPECT_TRUE(Zb->contains(Vec3(0.65, 0.75, 0.25), 1e-12));
  EXPECT_FALSE(Zb->contains(Vec3(0.14, 0.5, 0.5), 1e-12));
  EXPECT_FALSE(Zb->contains(Vec3(0.66, 0.5, 0.5), 1e-12));
  EXPECT_FALSE(Zb->contains(Vec3(0.4, 0.24, 0.5), 1e-12));
}

TEST(Inflation, Proposition3TightensStateAndInputPolytopesOfAnyDimension) {
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // State constraints (6.43)-style box in R^6, tightened by E in R^6 (K = I).
  const Vec6 bound(3, 3, 2, 1.5, 0.5, 1.5);
  MatX A_x(12, 6);
  A_x << Mat6::Identity(), -Mat6::Identity();
  VecX b_x(12);
  b_x << bound, bound;
  const Ellipsoid6 S = random_ellipsoid<6>(rng, 0.1, 0.02);
  VecX b_z(12);
  ASSERT_EQ(tighten_offsets(A_x, b_x, S, b_z), InflationStatus::kOk);
  // Input constraints |u| <= 3 tightened by K S, K = -[2.02 I, 2.81 I] (Ch. 7 experiment).
  Eigen::Matrix<double, 3, 6> K;
  K << -2.02 * Mat3::Identity(), -2.81 * Mat3::Identity();
  MatX A_u(6, 3);
  A_u << Mat3::Identity(), -Mat3::Identity();
  VecX b_u = VecX::Constant(6, 3.0);
  VecX b_ubar(6);
  ASSERT_EQ(tighten_offsets(A_u, b_u, K, S, b_ubar), InflationStatus::kOk);
  int samples = 0;
  for (int s = 0; s < 100000; ++s, ++samples) {
    // z uniform in the tightened box (it is a box: rows i and i + 6 bound coordinate i).
    Vec6 z;
    for (int i = 0; i < 6; ++i) z(i) = -b_z(i + 6) + (b_z(i) + b_z(i + 6)) * u01(rng);
    const Vec6 e = in_ellipsoid<6>(rng, S, s % 2 == 0);
    ASSERT_LE(((A_x * (z + e)) - b_x).maxCoeff(), 1e-12);
    Vec3 ubar;
    for (int i = 0; i < 3; ++i) ubar(i) = -b_ubar(i + 3) + (b_ubar(i) + b_ubar(i + 3)) * u01(rng);
    ASSERT_LE(((A_u * (ubar + K * e)) - b_u).maxCoeff(), 1e-12);
  }
  EXPECT_EQ(samples, 100000);
  // Tight: for each row the worst e attains the bound with z on the tightened face.
  for (int i = 0; i < 6; ++i) {
    const Vec3 a = A_u.row(i).transpose();
    const Vec6 g = K.transpose() * a;  // a^T K e maximised by e* = q + Q g / sqrt(g^T Q g)
    const Vec6 e_star = S.center() + S.shape() * g / std::sqrt(g.dot(S.shape() * g));
    EXPECT_NEAR(b_ubar(i) + a.dot(K * e_star), b_u(i), 1e-12);
  }
  // The K = I overload equals the general one with K = I.
  VecX b_z2(12);
  ASSERT_EQ(tighten_offsets(A_x, b_x, MatX::Identity(6, 6), S, b_z2), InflationStatus::kOk);
  EXPECT_LT((b_z - b_z2).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(Inflation, RealTimeVariantsAllocateNothingAndMatchSetup) {
  std::mt19937_64 rng(15);
  const Polytope P = Polytope::box(Vec3(-1, -1, 0), Vec3(1, 1, 2));
  const Ellipsoid3 E = random_ellipsoid<3>(rng, 0.2, 0.1);
  const Mat3 L = E.cholesky_factor();
  VecX b1(6), b2(6), b3(6), b4(6);
  VertexMatrix V(3, 32);
  const MatX A6 = MatX::Identity(6, 6);
  const VecX b6 = VecX::Ones(6);
  const MatX K = MatX::Identity(6, 6);
  const Ellipsoid6 S = random_ellipsoid<6>(rng, 0.05, 0.01);
  VecX b6_out(6);
  VertexEnumerationResult r;
  {
    testing::AllocationScope scope;
    for (int k = 0; k < 100; ++k) {
      ASSERT_EQ(inflate_offsets(P.A(), P.b(), 0.3, b1), InflationStatus::kOk);
      ASSERT_EQ(inflate_offsets(P.A(), P.b(), E, b2), InflationStatus::kOk);
      ASSERT_EQ(inflate_offsets(P.A(), P.b(), E.center(), L, b2), InflationStatus::kOk);
      ASSERT_EQ(pontryagin_offsets(P.A(), P.b(), E, b3), InflationStatus::kOk);
      ASSERT_EQ(tighten_offsets(A6, b6, K, S, b6_out), InflationStatus::kOk);
      ASSERT_EQ(tighten_offsets(A6, b6, S, b6_out), InflationStatus::kOk);
      r = enumerate_vertices(P.A(), b2, 1e-9, V);
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_LT((b1 - inflate(P, 0.3).b()).cwiseAbs().maxCoeff(), 1e-15);
  const Polytope I = inflate(P, E);
  EXPECT_LT((b2 - I.b()).cwiseAbs().maxCoeff(), 1e-15);
  ASSERT_EQ(r.status, VertexEnumerationStatus::kOk);
  EXPECT_EQ(r.count, I.num_vertices());
  // Bad input: status, b_out untouched.
  b4.setConstant(7.0);
  EXPECT_EQ(inflate_offsets(P.A(), P.b(), NAN, b4), InflationStatus::kInvalidInput);
  EXPECT_EQ(inflate_offsets(P.A(), P.b(), -0.1, b4), InflationStatus::kInvalidInput);
  EXPECT_EQ(inflate_offsets(P.A(), P.b().head(5), 0.1, b4), InflationStatus::kSizeMismatch);
  EXPECT_EQ(tighten_offsets(A6, b6, MatX::Identity(6, 5), S.center(), S.cholesky_factor(), b6_out),
            InflationStatus::kSizeMismatch);
  EXPECT_TRUE((b4.array() == 7.0).all());
}

TEST(Inflation, InflateIntoGivesTheNumbersOfInflateWithoutAllocating) {
  // The cycle's registration (issue 19) relies on it: the same H-form rows, offsets and vertices (in the
  // same order, bit for bit) as the allocating inflate(), for boxes, flat-free random hulls and radii.
  std::mt19937_64 rng(1919);
  std::uniform_real_distribution<double> radius(0.0, 0.6);
  InflationWorkspace ws(32);
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Polytope P = trial % 4 == 0
                           ? Polytope::box(test::uniform_in_box(rng, 3.0),
                                           test::uniform_in_box(rng, 3.0).cwiseAbs() + Vec3::Constant(5.0))
                           : Polytope::from_vertices(test::random_cloud(rng, 4 + trial % 13, trial % 3));
    if (P.is_flat() || P.num_halfspaces() > 32) continue;
    const double r = trial % 10 == 0 ? 0.0 : radius(rng);
    const Polytope U = r > 0.0 ? inflate(P, r) : P;
    InflationStatus st;
    {
      safeteleop::testing::AllocationScope scope;
      st = inflate_into(P, r, ws);
      EXPECT_EQ(scope.allocations(), 0u);
    }
    ASSERT_EQ(st, InflationStatus::kOk) << trial;
    ASSERT_EQ(ws.A().rows(), U.A().rows()) << trial;
    ASSERT_EQ(ws.V().cols(), U.vertices().cols()) << trial;
    EXPECT_TRUE(ws.A() == U.A()) << trial;
    EXPECT_TRUE(ws.b() == U.b()) << trial;
    EXPECT_TRUE(ws.V() == U.vertices()) << trial;
    ++compared;
  }
  EXPECT_GE(compared, 150);
  // too many faces for the workspace, a bad radius: a status, nothing written
  EXPECT_EQ(inflate_into(Polytope::box(Vec3::Zero(), Vec3::Ones()), -1.0, ws),
            InflationStatus::kInvalidInput);
  InflationWorkspace small(4);
  EXPECT_EQ(inflate_into(Polytope::box(Vec3::Zero(), Vec3::Ones()), 0.1, small),
            InflationStatus::kSizeMismatch);
  EXPECT_THROW(InflationWorkspace(3), InvalidArgument);
}

TEST(Inflation, SetupErrorsNameTheField) {
  const Polytope P = Polytope::box(Vec3(0, 0, 0), Vec3(1, 1, 1));
  try {
    (void)inflate(P, -0.5);
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("-0.5"), std::string::npos);
  }
  EXPECT_THROW((void)inflate(P, NAN), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::geometry
