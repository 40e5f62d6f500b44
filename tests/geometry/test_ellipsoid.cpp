// Ellipsoid calculus: support identities, projections against sampling, the Schur-complement
// form (C.8), volume, containment semantics, degenerate shapes and input validation.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"

namespace safeteleop::geometry {
namespace {

template <int N>
Vec<N> gaussian(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = n(rng);
  return v;
}

template <int N>
Vec<N> unit(std::mt19937_64& rng) {
  Vec<N> v = gaussian<N>(rng);
  return v / v.norm();
}

// Random PSD shape A A^T with A of rank `rank` (full rank when rank == N).
template <int N>
Mat<N, N> random_shape(std::mt19937_64& rng, int rank = N) {
  Mat<N, N> A;
  for (int j = 0; j < N; ++j) A.col(j) = j < rank ? gaussian<N>(rng) : Vec<N>::Zero();
  return A * A.transpose();
}

template <int N>
Ellipsoid<N> random_ellipsoid(std::mt19937_64& rng, int rank = N) {
  return Ellipsoid<N>(gaussian<N>(rng), random_shape<N>(rng, rank));
}

// Uniformly distributed sample of E: q + L s, s uniform in the unit ball (L L^T = Q exactly, also
// for singular Q, from the eigen-decomposition).
template <int N>
Vec<N> sample_in(const Ellipsoid<N>& E, std::mt19937_64& rng, bool boundary) {
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(E.shape());
  const Mat<N, N> L = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  Vec<N> s = unit<N>(rng);
  if (!boundary) s *= std::pow(std::uniform_real_distribution<double>(0.0, 1.0)(rng), 1.0 / N);
  return E.center() + L * s;
}

template <int N>
double quadratic_form(const Ellipsoid<N>& E, const Vec<N>& x) {
  const Vec<N> d = x - E.center();
  return d.dot(E.shape().ldlt().solve(d));
}

// ---- validation -----------------------------------------------------------------------------

TEST(Ellipsoid, RejectsNonFiniteAndBadShapesNamingTheField) {
  const Mat3 I = Mat3::Identity();
  auto message = [](auto&& make) {
    try {
      make();
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message([&] { Ellipsoid3(Vec3(0, std::nan(""), 0), I, "obstacle"); }).find("obstacle.center[1]"),
            std::string::npos);
  Mat3 bad = I;
  bad(2, 0) = bad(0, 2) = std::numeric_limits<double>::infinity();
  EXPECT_NE(message([&] { Ellipsoid3(Vec3::Zero(), bad, "input_set"); }).find("input_set.shape"),
            std::string::npos);
  Mat3 asym = I;
  asym(0, 1) = 0.5;
  EXPECT_NE(message([&] { Ellipsoid3(Vec3::Zero(), asym, "E"); }).find("E.shape: must be symmetric"),
            std::string::npos);
  EXPECT_NE(message([&] {
              Ellipsoid3(Vec3::Zero(), Vec3(1, -1e-3, 1).asDiagonal().toDenseMatrix(), "E");
            }).find("E.shape: must be positive semi-definite"),
            std::string::npos);
  EXPECT_NE(message([&] { (void)Ellipsoid3::ball(Vec3::Zero(), -1.0); }).find("ball.radius"),
            std::string::npos);
  EXPECT_NE(message([&] { (void)Ellipsoid3::ball(Vec3::Zero(), std::nan("")); }).find("ball.radius"),
            std::string::npos);
  EXPECT_NE(message([&] { (void)Ellipsoid3::ball(Vec3(std::nan(""), 0, 0), 1.0); }).find("ball.center[0]"),
            std::string::npos);
  EXPECT_NE(message([&] { (void)Ellipsoid3::ball(Vec3::Zero(), 1.0).scaled(-2.0); }).find("alpha"),
            std::string::npos);
  EXPECT_NE(message([&] { (void)Ellipsoid3::ball(Vec3::Zero(), 1.0).scaled(std::nan("")); }).find("alpha"),
            std::string::npos);
  // Semi-definite (flat) and zero shapes are valid.
  EXPECT_NO_THROW(Ellipsoid3(Vec3::Zero(), Vec3(1, 1, 0).asDiagonal().toDenseMatrix()));
  EXPECT_NO_THROW((void)Ellipsoid3::point(Vec3(1, 2, 3)));
}

TEST(Ellipsoid, ProjectInverseFormRejectsSingularOrNonFiniteInverseShape) {
  const Vec6 q = Vec6::Zero();
  Mat6 P = Mat6::Identity();
  P(4, 4) = 0.0;  // P_JJ singular for I = {0, 1, 2}
  EXPECT_THROW((void)project_inverse_form<3>(q, P, std::array<int, 3>{0, 1, 2}, "reach"), InvalidArgument);
  Ellipsoid3 out = Ellipsoid3::ball(Vec3::Ones(), 1.0);
  EXPECT_EQ((project_inverse_form<6, 3>(q, P, {0, 1, 2}, out)), ProjectionStatus::kNotPositiveDefinite);
  EXPECT_EQ(out.center(), Vec3::Ones());  // untouched on failure
  P(4, 4) = std::nan("");
  try {
    (void)project_inverse_form<3>(q, P, std::array<int, 3>{0, 1, 2}, "reach");
    ADD_FAILURE() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("reach.inverse_shape(4, 4)"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)project_inverse_form<3>(q, Mat6::Identity().eval(), std::array<int, 3>{0, 0, 2}),
               InvalidArgument);
}

// ---- support function -------------------------------------------------------------------------

template <int N, int R>
void check_affine_support(std::uint64_t seed, int rank) {
  std::mt19937_64 rng(seed);
  for (int trial = 0; trial < 200; ++trial) {
    const Ellipsoid<N> E = random_ellipsoid<N>(rng, rank);
    Mat<R, N> M;
    for (int i = 0; i < R; ++i) M.row(i) = gaussian<N>(rng).transpose();
    const Vec<R> c = gaussian<R>(rng);
    const Ellipsoid<R> image = E.template affine_image<R>(M, c);
    EXPECT_TRUE((image.shape() - image.shape().transpose()).norm() == 0.0);
    for (int k = 0; k < 10; ++k) {
      const Vec<R> l = gaussian<R>(rng);
      // h_{M E + c}(l) = h_E(M^T l) + l^T c
      const double expected = E.support(M.transpose() * l) + l.dot(c);
      EXPECT_NEAR(image.support(l), expected, 1e-10 * (1.0 + std::abs(expected)));
      // The support point of E mapped by M attains the image's support.
      const Vec<R> p = M * E.support_point(M.transpose() * l) + c;
      EXPECT_NEAR(l.dot(p), expected, 1e-9 * (1.0 + std::abs(expected)));
    }
  }
}

TEST(Ellipsoid, AffineImageSupportIdentity) {
  check_affine_support<3, 3>(1, 3);
  check_affine_support<6, 3>(2, 6);
  check_affine_support<3, 2>(3, 3);
  check_affine_support<2, 6>(4, 2);  // image is flat (rank 2 in R^6)
  check_affine_support<6, 6>(5, 2);  // flat source
}

TEST(Ellipsoid, SupportBoundsEverySampleAndIsAttained) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Ellipsoid6 E = random_ellipsoid<6>(rng, trial % 2 == 0 ? 6 : 3);
    const Vec6 l = gaussian<6>(rng);
    const double h = E.support(l);
    for (int s = 0; s < 200; ++s) EXPECT_LE(l.dot(sample_in(E, rng, false)), h + 1e-12 * (1 + std::abs(h)));
    const Vec6 x_star = E.support_point(l);
    EXPECT_NEAR(l.dot(x_star), h, 1e-10 * (1 + std::abs(h)));
    EXPECT_TRUE(E.contains(x_star));
  }
}

// ---- projection --------------------------------------------------------------------------------

TEST(Ellipsoid, ProjectionContainsProjectedSamplesAndExtremePointsTouchItsBoundary) {
  std::mt19937_64 rng(21);
  const std::array<int, 3> position{0, 1, 2};
  const std::array<int, 3> mixed{0, 2, 4};
  for (int trial = 0; trial < 40; ++trial) {
    const Ellipsoid6 E = random_ellipsoid<6>(rng, trial % 4 == 3 ? 4 : 6);
    for (const auto& idx : {position, mixed}) {
      const Ellipsoid3 shadow = E.project<3>(idx);
      auto pick = [&](const Vec6& x) { return Vec3(x(idx[0]), x(idx[1]), x(idx[2])); };
      for (int s = 0; s < 500; ++s) {  // 500 boundary + 500 interior samples per case
        EXPECT_TRUE(shadow.contains(pick(sample_in(E, rng, true)), 1e-9));
        EXPECT_TRUE(shadow.contains(pick(sample_in(E, rng, false)), 1e-9));
      }
      // Extreme points of E in directions lifted from R^3 project onto the shadow's boundary.
      for (int s = 0; s < 50; ++s) {
        const Vec3 l3 = gaussian<3>(rng);
        Vec6 l6 = Vec6::Zero();
        for (int i = 0; i < 3; ++i) l6(idx[i]) = l3(i);
        const Vec3 p = pick(E.support_point(l6));
        EXPECT_NEAR(l3.dot(p), shadow.support(l3), 1e-9 * (1 + std::abs(shadow.support(l3))));
        if (trial % 4 != 3) {
          EXPECT_NEAR(quadratic_form(shadow, p), 1.0, 1e-8);
        }
        EXPECT_FALSE(shadow.contains(shadow.center() + 1.01 * (p - shadow.center()), 1e-9));
      }
    }
  }
}

TEST(Ellipsoid, SchurComplementProjectionEqualsShapeProjection) {
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 300; ++trial) {
    const Ellipsoid6 E(gaussian<6>(rng), random_shape<6>(rng) + 1e-3 * Mat6::Identity());
    const Mat6 P = E.shape().inverse();
    const Mat6 P_sym = 0.5 * (P + P.transpose());
    for (const auto& idx :
         {std::array<int, 3>{0, 1, 2}, std::array<int, 3>{3, 4, 5}, std::array<int, 3>{5, 1, 3}}) {
      const Ellipsoid3 by_shape = E.project<3>(idx);
      const Ellipsoid3 by_schur = project_inverse_form<3>(E.center(), P_sym, idx);
      EXPECT_LE((by_schur.shape() - by_shape.shape()).norm(), 1e-7 * by_shape.shape().norm());
      EXPECT_EQ(by_schur.center(), by_shape.center());
    }
    const Ellipsoid2 a = E.project<2>({1, 4});
    const Ellipsoid2 b = project_inverse_form<2>(E.center(), P_sym, std::array<int, 2>{1, 4});
    EXPECT_LE((a.shape() - b.shape()).norm(), 1e-7 * a.shape().norm());
  }
}

TEST(Ellipsoid, ProjectInverseFormIsAllocationFree) {
  std::mt19937_64 rng(32);
  const Ellipsoid6 E(gaussian<6>(rng), random_shape<6>(rng) + Mat6::Identity());
  const Mat6 P = E.shape().inverse();
  Ellipsoid3 out;
  safeteleop::testing::AllocationScope scope;
  const auto status = project_inverse_form<6, 3>(E.center(), P, {0, 1, 2}, out);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(status, ProjectionStatus::kOk);
}

// ---- volume, scaling, box --------------------------------------------------------------------

TEST(Ellipsoid, VolumeOfAnalyticCases) {
  const double pi = std::numbers::pi;
  EXPECT_NEAR(Ellipsoid2::ball(Vec2::Zero(), 2.0).volume(), pi * 4.0, 1e-12);
  EXPECT_NEAR(Ellipsoid3::ball(Vec3::Ones(), 1.5).volume(), 4.0 / 3.0 * pi * 1.5 * 1.5 * 1.5, 1e-12);
  EXPECT_NEAR(Ellipsoid6::ball(Vec6::Zero(), 1.0).volume(), pi * pi * pi / 6.0, 1e-12);
  // Semi-axes a, b, c: 4/3 pi a b c, also after a rotation.
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Ellipsoid3 E(Vec3::Zero(), R * Vec3(1.0, 4.0, 0.25).asDiagonal() * R.transpose());
  EXPECT_NEAR(E.volume(), 4.0 / 3.0 * pi * 1.0 * 2.0 * 0.5, 1e-12);
  EXPECT_NEAR(E.scaled(2.0).volume(), 8.0 * E.volume(), 1e-12);
  EXPECT_EQ(Ellipsoid3(Vec3::Zero(), Vec3(1, 1, 0).asDiagonal().toDenseMatrix()).volume(), 0.0);
  EXPECT_EQ(Ellipsoid6::point(Vec6::Ones()).volume(), 0.0);
}

TEST(Ellipsoid, ScaledContainsScaledSamples) {
  std::mt19937_64 rng(41);
  const Ellipsoid3 E = random_ellipsoid<3>(rng);
  const Ellipsoid3 big = E.scaled(2.0);
  const Ellipsoid3 zero = E.scaled(0.0);
  EXPECT_EQ(zero.shape(), Mat3::Zero());
  for (int s = 0; s < 1000; ++s) {
    const Vec3 x = sample_in(E, rng, true);
    const Vec3 x2 = E.center() + 2.0 * (x - E.center());
    EXPECT_TRUE(big.contains(x2));
    EXPECT_FALSE(big.contains(E.center() + 2.02 * (x - E.center())));
  }
}

TEST(Ellipsoid, BoundingBoxIsTheSupportInCoordinateDirectionsAndTight) {
  std::mt19937_64 rng(51);
  for (int trial = 0; trial < 100; ++trial) {
    const Ellipsoid6 E = random_ellipsoid<6>(rng, 1 + trial % 6);
    const auto box = E.bounding_box();
    for (int i = 0; i < 6; ++i) {
      const Vec6 e = Vec6::Unit(i);
      EXPECT_NEAR(box.upper(i), E.support(e), 1e-12 * (1 + std::abs(box.upper(i))));
      EXPECT_NEAR(box.lower(i), -E.support(-e), 1e-12 * (1 + std::abs(box.lower(i))));
      EXPECT_NEAR(E.support_point(e)(i), box.upper(i), 1e-9 * (1 + std::abs(box.upper(i))));  // face touches
    }
    EXPECT_DOUBLE_EQ(E.max_coordinate_extent(), E.semi_extents().maxCoeff());
    for (int s = 0; s < 100; ++s) {
      const Vec6 x = sample_in(E, rng, true);
      EXPECT_TRUE((x.array() <= box.upper.array() + 1e-12).all() &&
                  (x.array() >= box.lower.array() - 1e-12).all());
    }
  }
}

// ---- containment -----------------------------------------------------------------------------

TEST(Ellipsoid, ContainsToleranceSemantics) {
  const Ellipsoid3 E(Vec3(1, 2, 3), Vec3(4.0, 1.0, 0.25).asDiagonal().toDenseMatrix());
  const Vec3 axis(2.0, 0.0, 0.0);
  EXPECT_TRUE(E.contains(E.center() + axis, 0.0));           // boundary, exact
  EXPECT_TRUE(E.contains(E.center() + axis * (1 + 1e-10)));  // within default tol
  EXPECT_FALSE(E.contains(E.center() + axis * (1 + 1e-8)));  // outside default tol
  EXPECT_TRUE(E.contains(E.center() + axis * (1 + 1e-8), 1e-7));
  EXPECT_FALSE(E.contains(E.center() + axis * (1 + 1e-12), 0.0));
  EXPECT_FALSE(E.contains(Vec3(std::nan(""), 2, 3)));
  EXPECT_TRUE(E.contains(E.center(), std::nan("")));  // NaN tol treated as 0

  // Flat disc of radius 1 in the x-y plane: thin skin ~ tol.
  const Ellipsoid3 disc(Vec3::Zero(), Vec3(1, 1, 0).asDiagonal().toDenseMatrix());
  EXPECT_TRUE(disc.contains(Vec3(0.6, 0.8, 0.0), 0.0));
  EXPECT_TRUE(disc.contains(Vec3(0.3, 0.2, 1e-12)));
  EXPECT_FALSE(disc.contains(Vec3(0.3, 0.2, 1e-6)));
  EXPECT_FALSE(disc.contains(Vec3(0.3, 0.2, 1e-12), 0.0));
  EXPECT_FALSE(disc.contains(Vec3(0.0, 1.001, 0.0)));
  // A rotated disc (eigenvector round-off) still contains its in-plane points with tol 0.
  const Mat3 R = Eigen::AngleAxisd(0.9, Vec3(1, -2, 0.5).normalized()).toRotationMatrix();
  const Ellipsoid3 tilted(Vec3::Ones(), R * Vec3(1, 0.25, 0).asDiagonal() * R.transpose());
  EXPECT_TRUE(tilted.contains(Vec3::Ones() + R * Vec3(0.5, 0.2, 0.0)));
  EXPECT_FALSE(tilted.contains(Vec3::Ones() + R * Vec3(0.5, 0.2, 1e-4)));
  // A point: only itself (up to tol).
  const Ellipsoid3 p = Ellipsoid3::point(Vec3(1, 1, 1));
  EXPECT_TRUE(p.contains(Vec3(1, 1, 1), 0.0));
  EXPECT_TRUE(p.contains(Vec3(1, 1, 1 + 1e-10)));
  EXPECT_FALSE(p.contains(Vec3(1, 1, 1 + 1e-6)));
}

TEST(Ellipsoid, ContainsAgreesWithQuadraticFormOnRandomPoints) {
  std::mt19937_64 rng(61);
  int inside = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // Full rank but anisotropic (axes ratio up to 1e4): both the Cholesky and the eigen path.
    Mat6 A = random_shape<6>(rng);
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(A);
    Vec6 lambda;
    for (int i = 0; i < 6; ++i) lambda(i) = std::pow(10.0, -8.0 * i / 5.0 + (trial % 2));
    const Ellipsoid6 E(gaussian<6>(rng),
                       eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose());
    for (int s = 0; s < 100; ++s) {
      const Vec6 x = E.center() + 1.2 * (sample_in(E, rng, false) - E.center());
      const double m = quadratic_form(E, x);
      if (std::abs(m - 1.0) < 1e-6) continue;  // too close to decide with the oracle's accuracy
      EXPECT_EQ(E.contains(x), m <= 1.0) << m;
      inside += m <= 1.0;
    }
  }
  EXPECT_GT(inside, 1000);  // both outcomes exercised
}

template <int N>
void check_contains_allocation_free(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Ellipsoid<N> E = random_ellipsoid<N>(rng);
  const Ellipsoid<N> flat = random_ellipsoid<N>(rng, N - 1);  // eigen path
  const Vec<N> x = gaussian<N>(rng);
  const Vec<N> l = gaussian<N>(rng);
  int count = 0;
  double sum = 0.0;
  safeteleop::testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    count += E.contains(x) + flat.contains(x, 0.0) + flat.contains(x);
    sum += E.support(l) + flat.support(l) + E.bounding_box().upper.sum() + E.volume();
    sum +=
        E.template project<1>({0}).shape()(0, 0) + E.cholesky_factor()(0, 0) + flat.cholesky_factor()(0, 0);
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_GE(count, 0);
}

TEST(Ellipsoid, RealTimeOperationsAreAllocationFree) {
  check_contains_allocation_free<2>(71);
  check_contains_allocation_free<3>(72);
  check_contains_allocation_free<6>(73);
}

// ---- degenerate shapes -------------------------------------------------------------------------

TEST(Ellipsoid, DegenerateShapesStayFinite) {
  std::mt19937_64 rng(81);
  const Ellipsoid6 point = Ellipsoid6::point(Vec6::Ones());
  const Ellipsoid6 flat = random_ellipsoid<6>(rng, 2);
  for (const Ellipsoid6* E : {&point, &flat}) {
    const Mat6 L = E->cholesky_factor();
    EXPECT_TRUE(L.allFinite());
    EXPECT_GT(std::abs(L.determinant()), 0.0);  // invertible
    EXPECT_LE((L * L.transpose() - E->shape()).norm(), 1e-10 * std::max(1.0, E->shape().norm()));
    EXPECT_TRUE(std::isfinite(E->support(gaussian<6>(rng))));
    EXPECT_EQ(E->volume(), 0.0);
    EXPECT_TRUE(E->project<3>({0, 1, 2}).shape().allFinite());
    EXPECT_TRUE(E->contains(E->support_point(gaussian<6>(rng))));
  }
  EXPECT_EQ(point.support_point(Vec6::Ones()), point.center());
  // Zero map: image is a point.
  const Ellipsoid3 image = flat.affine_image<3>(Mat36::Zero(), Vec3(1, 2, 3));
  EXPECT_EQ(image.shape(), Mat3::Zero());
  EXPECT_TRUE(image.contains(Vec3(1, 2, 3), 0.0));
  // Projection of a disc orthogonal to the projection plane is a segment.
  const Ellipsoid3 disc(Vec3::Zero(), Vec3(1, 0, 1).asDiagonal().toDenseMatrix());
  const Ellipsoid2 seg = disc.project<2>({0, 1});
  EXPECT_TRUE(seg.contains(Vec2(1.0, 0.0), 0.0));
  EXPECT_FALSE(seg.contains(Vec2(0.0, 1e-6)));
  // Cholesky factor of a full-rank shape is exact.
  const Ellipsoid3 full = random_ellipsoid<3>(rng);
  const Mat3 L = full.cholesky_factor();
  EXPECT_LE((L * L.transpose() - full.shape()).norm(), 1e-12 * full.shape().norm());
  EXPECT_EQ(L(0, 1), 0.0);
}

}  // namespace
}  // namespace safeteleop::geometry
