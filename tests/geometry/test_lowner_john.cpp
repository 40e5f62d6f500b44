// Löwner-John ellipsoid: analytic cases, affine invariance, containment over many random clouds,
// optimality against an independent reference Khachiyan implementation, certificate validity,
// affinely dependent sets, invalid input and the allocation-free workspace.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "alloc_counter.hpp"
#include "safeteleop/geometry/lowner_john.hpp"

namespace safeteleop::geometry {
namespace {

template <int N>
using Cloud = std::vector<Vec<N>>;

template <int N>
Vec<N> gaussian(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = n(rng);
  return v;
}

template <int N>
Mat<N, N> random_rotation(std::mt19937_64& rng) {
  Mat<N, N> A;
  for (int j = 0; j < N; ++j) A.col(j) = gaussian<N>(rng);
  const Eigen::HouseholderQR<Mat<N, N>> qr(A);
  return qr.householderQ() * Mat<N, N>::Identity();
}

template <int N>
Cloud<N> box_vertices(const Vec<N>& half, const Vec<N>& centre) {
  Cloud<N> out;
  for (int mask = 0; mask < (1 << N); ++mask) {
    Vec<N> v;
    for (int i = 0; i < N; ++i) v(i) = centre(i) + ((mask >> i) & 1 ? half(i) : -half(i));
    out.push_back(v);
  }
  return out;
}

// Random cloud of several kinds: gaussian, uniform in a box, anisotropic, with duplicates.
template <int N>
Cloud<N> random_cloud(std::mt19937_64& rng, int m) {
  const int kind = static_cast<int>(rng() % 4);
  Cloud<N> out;
  Mat<N, N> A = Mat<N, N>::Identity();
  if (kind == 2) {
    for (int i = 0; i < N; ++i) A.col(i) *= std::pow(10.0, -3.0 * i / std::max(1, N - 1));
    A = random_rotation<N>(rng) * A;
  }
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const Vec<N> offset = 10.0 * gaussian<N>(rng);
  for (int i = 0; i < m; ++i) {
    Vec<N> v;
    if (kind == 1) {
      for (int a = 0; a < N; ++a) v(a) = uni(rng);
    } else {
      v = gaussian<N>(rng);
    }
    out.push_back(offset + A * v);
    if (kind == 3 && i + 1 < m && rng() % 3 == 0) out.push_back(out.back()), ++i;  // duplicate
  }
  return out;
}

// log det of a symmetric positive definite matrix from its Cholesky factor (2 sum log L_ii): accurate
// relative to each eigenvalue, unlike the cofactor determinant of an ill-conditioned shape (the
// anisotropic clouds here have condition numbers ~1e6). NaN if M is not positive definite.
template <typename Matrix>
double log_det_spd(const Matrix& M) {
  const Eigen::MatrixXd dense = M;
  const Eigen::LLT<Eigen::MatrixXd> llt(dense);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::quiet_NaN();
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

template <int N>
double log_volume_ratio(const Ellipsoid<N>& a, const Ellipsoid<N>& b) {  // log(vol a / vol b)
  return 0.5 * (log_det_spd(a.shape()) - log_det_spd(b.shape()));
}

// Independent oracle: Khachiyan's method (1996) on the lifted points with Wolfe-Atwood away steps
// (without them the method converges sublinearly and cannot certify 1e-9 in a practical number of
// iterations), M recomputed from scratch every iteration with dynamic-size Eigen, in the input
// coordinates (no whitening, no rank-one updates). Its bounds are valid for ANY weights (weak
// duality: det(N S_u) <= det Q* <= det(kappa S_u)), so they do not depend on this code converging;
// only their tightness does, and that is asserted by the caller.
struct Bounds {
  double log_det_lower;
  double log_det_upper;
};
template <int N>
Bounds reference_khachiyan(const Cloud<N>& pts, double tol, int max_iterations) {
  const int m = static_cast<int>(pts.size());
  Eigen::MatrixXd Z(N + 1, m);
  for (int i = 0; i < m; ++i) Z.col(i) << pts[static_cast<std::size_t>(i)], 1.0;
  Eigen::VectorXd u = Eigen::VectorXd::Constant(m, 1.0 / m);
  const double d = N + 1;
  Eigen::VectorXd omega(m);
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::MatrixXd M = Z * u.asDiagonal() * Z.transpose();
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(M);
    for (int i = 0; i < m; ++i) omega(i) = Z.col(i).dot(ldlt.solve(Z.col(i)));
    Eigen::Index j = 0;
    const double w = omega.maxCoeff(&j);
    if (w <= (1.0 + tol) * d) break;
    Eigen::Index i_away = -1;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (u(i) > 0.0 && (i_away < 0 || omega(i) < omega(i_away))) i_away = i;
    }
    const double w_away = omega(i_away);
    if (u(i_away) < 1.0 && d - w_away > w - d) {  // away step: shrink the least useful weight
      const double alpha_max = u(i_away) / (1.0 - u(i_away));
      const double alpha =
          w_away > 1.0 ? std::min(alpha_max, (d - w_away) / (d * (w_away - 1.0))) : alpha_max;
      u *= 1.0 + alpha;
      u(i_away) = alpha == alpha_max ? 0.0 : std::max(0.0, u(i_away) - alpha);
    } else {
      const double step = (w - d) / (d * (w - 1.0));
      u *= 1.0 - step;
      u(j) += step;
    }
    u /= u.sum();
  }
  Eigen::MatrixXd X(N, m);
  for (int i = 0; i < m; ++i) X.col(i) = pts[static_cast<std::size_t>(i)];
  const Eigen::VectorXd c = X * u;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(N, N);
  for (int i = 0; i < m; ++i) S += u(i) * (X.col(i) - c) * (X.col(i) - c).transpose();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  double kappa = 0.0;
  for (int i = 0; i < m; ++i) kappa = std::max(kappa, (X.col(i) - c).dot(ldlt.solve(X.col(i) - c)));
  const double log_det_S = log_det_spd(S);
  return {N * std::log(double(N)) + log_det_S, N * std::log(kappa) + log_det_S};
}

// ---- analytic cases -----------------------------------------------------------------------

template <int N>
void check_box(const Vec<N>& half, const Vec<N>& centre) {
  const auto result = lowner_john_ellipsoid<N>(box_vertices<N>(half, centre), {.tolerance = 1e-9});
  EXPECT_EQ(result.status, LownerJohnStatus::kConverged);
  EXPECT_EQ(result.affine_dimension, N);
  const Mat<N, N> expected = static_cast<double>(N) * half.cwiseProduct(half).asDiagonal().toDenseMatrix();
  EXPECT_LE((result.ellipsoid.shape() - expected).norm(), 1e-6 * expected.norm()) << result.ellipsoid.shape();
  EXPECT_LE((result.ellipsoid.center() - centre).norm(), 1e-9 * (1.0 + half.norm()));
  EXPECT_LE(result.volume_gap, 1e-8);
}

TEST(LownerJohn, BoxGivesSemiAxesSqrtNTimesHalfWidths) {
  check_box<2>(Vec2(1.0, 0.3), Vec2(5.0, -1.0));
  check_box<3>(Vec3(2.0, 0.3, 2.0), Vec3::Zero());  // the input box of Ch. 4
  check_box<3>(Vec3(1.0, 2.0, 0.5), Vec3(1, 2, 3));
  Vec6 b_u;
  b_u << 2, 0.3, 2, 1.5, 0.3, 1.5;
  check_box<6>(b_u, Vec6::Zero());  // 64 vertices
}

template <int N>
void check_simplex(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  // Regular simplex: e_1..e_{N+1} in R^{N+1} projected onto the hyperplane sum = 1, expressed in
  // an orthonormal basis of that hyperplane, then rotated, scaled and translated.
  Eigen::MatrixXd basis = Eigen::MatrixXd::Identity(N + 1, N + 1);
  basis.col(0).setConstant(1.0);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
  const Eigen::MatrixXd Qfull = qr.householderQ();
  const Mat<N, N> R = random_rotation<N>(rng);
  const double scale = 0.5 + (rng() % 100) / 25.0;
  const Vec<N> t = gaussian<N>(rng);
  Cloud<N> pts;
  for (int i = 0; i <= N; ++i) {
    const Eigen::VectorXd e = Eigen::VectorXd::Unit(N + 1, i);
    Vec<N> y = Qfull.rightCols(N).transpose() * e;
    pts.push_back(t + scale * (R * y));
  }
  const double radius = (pts[0] - t).norm();  // centroid is t
  const auto result = lowner_john_ellipsoid<N>(pts, {.tolerance = 1e-10});
  EXPECT_EQ(result.status, LownerJohnStatus::kConverged);
  const Mat<N, N> ball = radius * radius * Mat<N, N>::Identity();
  EXPECT_LE((result.ellipsoid.shape() - ball).norm(), 1e-7 * ball.norm());
  EXPECT_LE((result.ellipsoid.center() - t).norm(), 1e-8 * (1 + t.norm()));
}

TEST(LownerJohn, RegularSimplexGivesCircumscribedBall) {
  for (std::uint64_t s = 0; s < 5; ++s) {
    check_simplex<2>(100 + s);
    check_simplex<3>(200 + s);
    check_simplex<6>(300 + s);
  }
}

TEST(LownerJohn, AffineInvariance) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 100; ++trial) {
    const Cloud<3> pts = random_cloud<3>(rng, 6 + trial % 20);
    Mat3 M =
        Mat3::Identity() + 0.8 * random_rotation<3>(rng) * Vec3(gaussian<3>(rng).cwiseAbs()).asDiagonal();
    if (std::abs(M.determinant()) < 0.1) M += Mat3::Identity();
    const Vec3 c = gaussian<3>(rng);
    Cloud<3> mapped;
    for (const auto& p : pts) mapped.push_back(M * p + c);
    const LownerJohnOptions tight{.tolerance = 1e-11};
    const auto a = lowner_john_ellipsoid<3>(pts, tight);
    const auto b = lowner_john_ellipsoid<3>(mapped, tight);
    ASSERT_EQ(a.status, LownerJohnStatus::kConverged);
    ASSERT_EQ(b.status, LownerJohnStatus::kConverged);
    const Ellipsoid3 image = a.ellipsoid.affine_image<3>(M, c);
    EXPECT_LE((image.shape() - b.ellipsoid.shape()).norm(), 1e-6 * b.ellipsoid.shape().norm());
    EXPECT_LE((image.center() - b.ellipsoid.center()).norm(),
              1e-6 * std::sqrt(b.ellipsoid.shape().norm()) + 1e-9 * b.ellipsoid.center().norm());
  }
}

// ---- containment ---------------------------------------------------------------------------------

template <int N>
void check_containment(std::uint64_t seed, int clouds, int max_points) {
  std::mt19937_64 rng(seed);
  LownerJohnSolver<N> solver(2 * max_points + 2, {.tolerance = 1e-6});
  LownerJohnResult<N> result;
  int converged = 0;
  for (int trial = 0; trial < clouds; ++trial) {
    const Cloud<N> pts = random_cloud<N>(rng, N + 1 + static_cast<int>(rng() % (max_points - N)));
    solver.solve(pts, result);
    ASSERT_NE(result.status, LownerJohnStatus::kInvalidInput);
    converged += result.status == LownerJohnStatus::kConverged;
    EXPECT_LE(result.epsilon, 1e-6 + 1e-12);
    for (const auto& p : pts) EXPECT_TRUE(result.ellipsoid.contains(p, 0.0)) << "cloud " << trial;
    // Some point lies on the boundary: the final scaling is not loose.
    double on_boundary = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Vec<N> dpt = pts[i] - result.ellipsoid.center();
      const double q = dpt.dot(result.ellipsoid.shape().ldlt().solve(dpt));
      on_boundary = std::max(on_boundary, q);
    }
    EXPECT_GT(on_boundary, 1.0 - 1e-6);  // some point touches the boundary
  }
  EXPECT_EQ(converged, clouds);
}

TEST(LownerJohn, ContainsEveryInputPointOfManyRandomClouds) {
  check_containment<3>(1001, 1000, 40);  // 1000 clouds in R^3
  check_containment<2>(1002, 300, 30);
  check_containment<6>(1003, 300, 80);
}

// ---- optimality ------------------------------------------------------------------------------

template <int N>
void check_against_reference(std::uint64_t seed, int clouds) {
  std::mt19937_64 rng(seed);
  double worst_excess = 0.0;
  int compared = 0;
  for (int trial = 0; trial < clouds; ++trial) {
    const Cloud<N> pts = random_cloud<N>(rng, N + 2 + static_cast<int>(rng() % 8));
    // Duplicates can leave fewer than N + 1 affinely independent points (a flat set, whose
    // N-dimensional volume is 0: covered by the degenerate-input tests below).
    Eigen::MatrixXd centred(N, static_cast<Eigen::Index>(pts.size()));
    for (std::size_t i = 0; i < pts.size(); ++i) centred.col(static_cast<Eigen::Index>(i)) = pts[i] - pts[0];
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred);
    if (svd.singularValues()(N - 1) <= 1e-9 * svd.singularValues()(0)) continue;
    ++compared;
    const Bounds ref = reference_khachiyan<N>(pts, 1e-9, 200000);
    ASSERT_LE(ref.log_det_upper - ref.log_det_lower, 1e-5) << "reference not tight enough";
    for (const double tol : {1e-2, 1e-4, 1e-8}) {
      const auto r = lowner_john_ellipsoid<N>(pts, {.tolerance = tol});
      ASSERT_EQ(r.status, LownerJohnStatus::kConverged);
      const double log_det = log_det_spd(r.ellipsoid.shape());
      // Never below the optimum (>= the reference's dual bound) ...
      EXPECT_GE(log_det, ref.log_det_lower - 1e-9);
      // ... and within the reported gap of it: vol/vol* - 1 <= gap with vol* <= vol(ref).
      const double log_vol_excess = 0.5 * (log_det - ref.log_det_upper);
      EXPECT_LE(log_vol_excess, std::log1p(r.volume_gap) + 1e-9) << "tol " << tol;
      EXPECT_LE(r.epsilon, tol);
      worst_excess = std::max(worst_excess, log_vol_excess);
    }
  }
  EXPECT_GE(compared, clouds / 2);
  EXPECT_GT(worst_excess, 1e-6);  // the loose solves are genuinely looser than the tight ones ...
  EXPECT_LT(worst_excess, 0.05);  // ... but not by much
}

TEST(LownerJohn, VolumeWithinReportedGapOfAnIndependentReference) {
  check_against_reference<2>(2001, 60);
  check_against_reference<3>(2002, 60);
}

TEST(LownerJohn, ReportedGapBoundsTheTrueExcessAtEveryIterationCap) {
  std::mt19937_64 rng(3001);
  for (int trial = 0; trial < 50; ++trial) {
    const Cloud<3> pts = random_cloud<3>(rng, 30);
    const auto best = lowner_john_ellipsoid<3>(pts, {.tolerance = 1e-12});
    ASSERT_EQ(best.status, LownerJohnStatus::kConverged);
    for (const int cap : {1, 3, 10, 30}) {
      const auto r = lowner_john_ellipsoid<3>(pts, {.tolerance = 1e-12, .max_iterations = cap});
      ASSERT_NE(r.status, LownerJohnStatus::kInvalidInput);
      EXPECT_LE(r.iterations, cap);
      for (const auto& p : pts) EXPECT_TRUE(r.ellipsoid.contains(p, 0.0));
      const double excess = std::expm1(log_volume_ratio(r.ellipsoid, best.ellipsoid));
      EXPECT_GE(excess, -1e-9);
      EXPECT_LE(excess, r.volume_gap * (1 + 1e-9) + 1e-9);
      EXPECT_NEAR(r.volume_gap, std::pow(r.containment_scale, 1.5) - 1.0, 1e-12 * (1 + r.volume_gap));
    }
  }
}

// Toward-only Khachiyan steps converge sublinearly: measured here, about 2.5e7 iterations for 1e-7 on
// these 40-point clouds against about 100 with away steps. The comparison is therefore made at 1e-4,
// where both converge, with the certified gaps as the tolerance.
TEST(LownerJohn, AwayStepsMatchTowardOnlyStepsAndAreTaken) {
  std::mt19937_64 rng(3101);
  int away_total = 0;
  long iterations_away = 0;
  long iterations_toward = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const Cloud<3> pts = random_cloud<3>(rng, 40);
    const auto with_away = lowner_john_ellipsoid<3>(pts, {.tolerance = 1e-4});
    const auto toward = lowner_john_ellipsoid<3>(pts, {.tolerance = 1e-4, .use_away_steps = false});
    ASSERT_EQ(with_away.status, LownerJohnStatus::kConverged);
    ASSERT_EQ(toward.status, LownerJohnStatus::kConverged);
    EXPECT_EQ(toward.away_steps, 0);
    away_total += with_away.away_steps;
    iterations_away += with_away.iterations;
    iterations_toward += toward.iterations;
    // Both lie within their certified gap above the same optimum.
    EXPECT_LE(std::abs(log_volume_ratio(with_away.ellipsoid, toward.ellipsoid)),
              std::log1p(with_away.volume_gap) + std::log1p(toward.volume_gap) + 1e-12);
  }
  EXPECT_GT(away_total, 0);
  EXPECT_LT(10 * iterations_away, iterations_toward);  // the point of away steps
}

// ---- degenerate and invalid input ---------------------------------------------------------------

TEST(LownerJohn, DuplicatedBoxVerticesGiveTheBoxEllipsoid) {
  Cloud<3> pts = box_vertices<3>(Vec3(1.0, 0.5, 2.0), Vec3(0.1, 0.2, 0.3));
  const Cloud<3> once = pts;
  for (int r = 0; r < 3; ++r) pts.insert(pts.end(), once.begin(), once.begin() + 5 + r);
  const auto result = lowner_john_ellipsoid<3>(pts, {.tolerance = 1e-9});
  EXPECT_EQ(result.status, LownerJohnStatus::kConverged);
  const Mat3 expected = 3.0 * Vec3(1.0, 0.25, 4.0).asDiagonal().toDenseMatrix();
  EXPECT_LE((result.ellipsoid.shape() - expected).norm(), 1e-6 * expected.norm());
}

TEST(LownerJohn, PlanarPointsGiveTheFlatEllipsoidOfTheirPlane) {
  std::mt19937_64 rng(4001);
  for (int trial = 0; trial < 50; ++trial) {
    // A 2-D cloud, solved in R^2, and the same cloud embedded in a rotated plane of R^3.
    const Cloud<2> flat = random_cloud<2>(rng, 4 + trial % 10);
    const Mat3 R = random_rotation<3>(rng);
    const Vec3 t = gaussian<3>(rng);
    Cloud<3> pts;
    for (const auto& p : flat) pts.push_back(t + R * Vec3(p(0), p(1), 0.0));
    const auto r2 = lowner_john_ellipsoid<2>(flat, {.tolerance = 1e-10});
    const auto r3 = lowner_john_ellipsoid<3>(pts, {.tolerance = 1e-10});
    ASSERT_EQ(r3.status, LownerJohnStatus::kConverged);
    EXPECT_EQ(r3.affine_dimension, 2);
    for (const auto& p : pts) EXPECT_TRUE(r3.ellipsoid.contains(p));
    // Embedded 2-D answer: R [Q2 0; 0 tiny] R^T, centre t + R [c2; 0].
    Mat3 embedded = Mat3::Zero();
    embedded.topLeftCorner<2, 2>() = r2.ellipsoid.shape();
    embedded = R * embedded * R.transpose();
    const double size = embedded.norm();
    EXPECT_LE((r3.ellipsoid.shape() - embedded).norm(), 1e-5 * size) << "trial " << trial;
    const Vec3 c3 = t + R * Vec3(r2.ellipsoid.center()(0), r2.ellipsoid.center()(1), 0.0);
    EXPECT_LE((r3.ellipsoid.center() - c3).norm(), 1e-6 * std::sqrt(size));
    // Thin in the normal direction: semi-axis along the normal << in-plane size.
    const Vec3 normal = R.col(2);
    // The shape is positive semi-definite (eigenvalues >= -eps |Q|) and its semi-axis along the
    // normal is tiny; the quadratic form itself may round to -1e-20, hence the max.
    const double lambda_min = Eigen::SelfAdjointEigenSolver<Mat3>(r3.ellipsoid.shape()).eigenvalues()(0);
    EXPECT_GE(lambda_min, -1e-15 * size) << "trial " << trial;
    EXPECT_LE(std::sqrt(std::max(0.0, normal.dot(r3.ellipsoid.shape() * normal))), 1e-4 * std::sqrt(size));
    EXPECT_EQ(r3.ellipsoid.volume() < 1e-6 * r2.ellipsoid.volume() * std::sqrt(size), true);
  }
  // Exactly planar (z = 0 exactly): exact zero thickness.
  Cloud<3> square;
  for (const auto& v : box_vertices<2>(Vec2(1.0, 2.0), Vec2::Zero())) square.push_back(Vec3(v(0), v(1), 0.0));
  const auto r = lowner_john_ellipsoid<3>(square, {.tolerance = 1e-10});
  EXPECT_EQ(r.affine_dimension, 2);
  EXPECT_EQ(r.ellipsoid.shape()(2, 2), 0.0);
  EXPECT_NEAR(r.ellipsoid.shape()(0, 0), 2.0, 1e-8);
  EXPECT_NEAR(r.ellipsoid.shape()(1, 1), 8.0, 1e-8);
  for (const auto& p : square) EXPECT_TRUE(r.ellipsoid.contains(p, 0.0));
}

TEST(LownerJohn, CollinearCoincidentAndSinglePoints) {
  // Collinear: the segment between the extreme points.
  Cloud<3> line;
  const Vec3 dir = Vec3(1, 2, 2) / 3.0;
  for (const double s : {-1.0, 0.5, 3.0, 2.0, -1.0}) line.push_back(Vec3(1, 1, 1) + s * dir);
  const auto seg = lowner_john_ellipsoid<3>(line);
  EXPECT_EQ(seg.affine_dimension, 1);
  EXPECT_LE((seg.ellipsoid.center() - (Vec3(1, 1, 1) + 1.0 * dir)).norm(), 1e-6);
  EXPECT_NEAR(seg.ellipsoid.support(dir) - seg.ellipsoid.center().dot(dir), 2.0, 1e-6);
  for (const auto& p : line) EXPECT_TRUE(seg.ellipsoid.contains(p));
  // Coincident points and a single point: the point itself.
  const auto same = lowner_john_ellipsoid<6>(Cloud<6>(5, Vec6::Constant(0.25)));
  EXPECT_EQ(same.affine_dimension, 0);
  EXPECT_EQ(same.status, LownerJohnStatus::kConverged);
  EXPECT_EQ(same.ellipsoid.shape(), Mat6::Zero());
  EXPECT_EQ(same.ellipsoid.center(), Vec6::Constant(0.25));
  const auto one = lowner_john_ellipsoid<2>(Cloud<2>{Vec2(3, 4)});
  EXPECT_EQ(one.ellipsoid.center(), Vec2(3, 4));
  EXPECT_EQ(one.ellipsoid.volume(), 0.0);
}

TEST(LownerJohn, InvalidInputThrowsAtSetupAndReturnsStatusInSolve) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message([] { (void)lowner_john_ellipsoid<3>(Cloud<3>{}); }).find("points"), std::string::npos);
  Cloud<3> bad = box_vertices<3>(Vec3::Ones(), Vec3::Zero());
  bad[5](1) = std::nan("");
  EXPECT_NE(message([&] { (void)lowner_john_ellipsoid<3>(bad); }).find("points[5][1]"), std::string::npos);
  EXPECT_NE(message([] { LownerJohnSolver<3> s(0); }).find("capacity"), std::string::npos);
  EXPECT_NE(message([] { LownerJohnSolver<3> s(8, {.tolerance = 0.0}); }).find("tolerance"),
            std::string::npos);
  EXPECT_NE(message([] { LownerJohnSolver<3> s(8, {.max_iterations = 0}); }).find("max_iterations"),
            std::string::npos);
  EXPECT_NE(message([] { LownerJohnSolver<3> s(8, {.refresh_interval = -1}); }).find("refresh_interval"),
            std::string::npos);
  EXPECT_NE(
      message([] { LownerJohnSolver<3> s(8, {.affine_rank_tolerance = 1.0}); }).find("affine_rank_tolerance"),
      std::string::npos);

  LownerJohnSolver<3> solver(8);
  LownerJohnResult<3> result;
  EXPECT_EQ(solver.solve(bad, result), LownerJohnStatus::kInvalidInput);
  EXPECT_EQ(result.ellipsoid.shape(), Mat3::Zero());
  EXPECT_TRUE(result.ellipsoid.center().allFinite());
  Cloud<3> too_many(9, Vec3::Zero());
  EXPECT_EQ(solver.solve(too_many, result), LownerJohnStatus::kInvalidInput);
  EXPECT_EQ(solver.solve(std::span<const Vec3>{}, result), LownerJohnStatus::kInvalidInput);
  // The solver stays usable after a rejected call.
  EXPECT_EQ(solver.solve(box_vertices<3>(Vec3::Ones(), Vec3::Zero()), result), LownerJohnStatus::kConverged);
}

template <int N>
void check_allocation_free(std::uint64_t seed, int max_points) {
  std::mt19937_64 rng(seed);
  std::vector<Cloud<N>> clouds;
  for (int i = 0; i < 20; ++i) clouds.push_back(random_cloud<N>(rng, N + 1 + i % (max_points - N)));
  clouds.push_back(box_vertices<N>(Vec<N>::Ones(), Vec<N>::Zero()));
  Cloud<N> planar = clouds[0];
  for (auto& p : planar) p(N - 1) = 0.0;
  clouds.push_back(planar);
  typename LownerJohnSolver<N>::Points as_matrix(N, max_points);
  for (int i = 0; i < max_points; ++i) as_matrix.col(i) = gaussian<N>(rng);
  LownerJohnSolver<N> solver(std::max<int>(max_points, 1 << N));
  LownerJohnResult<N> result;
  int converged = 0;
  safeteleop::testing::AllocationScope scope;
  for (const auto& c : clouds) converged += solver.solve(c, result) == LownerJohnStatus::kConverged;
  converged += solver.solve(as_matrix, result) == LownerJohnStatus::kConverged;
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(converged, static_cast<int>(clouds.size()) + 1);
}

TEST(LownerJohn, SolveIsAllocationFreeAfterSetup) {
  check_allocation_free<2>(5001, 12);
  check_allocation_free<3>(5002, 40);
  check_allocation_free<6>(5003, 64);
}

}  // namespace
}  // namespace safeteleop::geometry
