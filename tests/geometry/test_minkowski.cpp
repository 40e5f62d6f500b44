// Minkowski-sum outer ellipsoids (6.23)-(6.29), (B.22): support-function dominance, tightness in the
// beta direction, volume optimality against brute force, degenerate shapes, Monte Carlo containment.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/minkowski.hpp"

namespace safeteleop::geometry {
namespace {

template <int N>
Mat<N, N> random_pd(std::mt19937_64& rng, double min_eig = 0.05) {
  std::normal_distribution<double> g;
  Mat<N, N> A;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) A(i, j) = g(rng);
  return A * A.transpose() + min_eig * Mat<N, N>::Identity();
}

template <int N>
Vec<N> random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = g(rng);
  return v.normalized();
}

/// Symmetric square root factor (works for PSD, including singular shapes).
template <int N>
Mat<N, N> psd_factor(const Mat<N, N>& Q) {
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Q);
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

/// Point of E(q, Q): on the boundary if `surface`, else uniformly distributed inside.
template <int N>
Vec<N> sample_in(const Vec<N>& q, const Mat<N, N>& F, bool surface, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = surface ? 1.0 : std::pow(u(rng), 1.0 / N);
  return q + F * (r * random_unit<N>(rng));
}

/// Membership oracle via the eigen-decomposition of Q (handles flat ellipsoids): returns the value of
/// (x-q)' Q^+ (x-q), or +inf when x leaves the affine hull.
template <int N>
struct Membership {
  explicit Membership(const Ellipsoid<N>& e) : q(e.center()) {
    const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(e.shape());
    V = es.eigenvectors();
    const double lmax = std::max(es.eigenvalues().maxCoeff(), 1e-300);
    for (int i = 0; i < N; ++i) {
      const double l = es.eigenvalues()(i);
      inv(i) = l > 1e-13 * lmax ? 1.0 / l : 0.0;
    }
    null_tol = 1e-7 * std::sqrt(lmax);
  }
  double measure(const Vec<N>& x) const {
    const Vec<N> d = V.transpose() * (x - q);
    double m = 0.0;
    for (int i = 0; i < N; ++i) {
      if (inv(i) == 0.0) {
        if (std::abs(d(i)) > null_tol) return std::numeric_limits<double>::infinity();
      } else {
        m += d(i) * d(i) * inv(i);
      }
    }
    return m;
  }
  Vec<N> q;
  Mat<N, N> V;
  Vec<N> inv;
  double null_tol;
};

template <int N>
void expect_dominates(const Ellipsoid<N>& e1, const Ellipsoid<N>& e2, const Ellipsoid<N>& sum,
                      std::mt19937_64& rng, int directions) {
  for (int i = 0; i < directions; ++i) {
    const Vec<N> l = random_unit<N>(rng);
    const double lhs = sum.support(l);
    const double rhs = e1.support(l) + e2.support(l);
    ASSERT_GE(lhs, rhs - 1e-10 * (1.0 + std::abs(rhs))) << "direction " << l.transpose();
  }
}

TEST(Minkowski, SupportDominatesSumOfSupports6D) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    const Ellipsoid6 e1(random_unit<6>(rng), random_pd<6>(rng));
    const Ellipsoid6 e2(random_unit<6>(rng), 0.1 * random_pd<6>(rng));
    const auto r = minkowski_sum<6>(e1, e2);
    ASSERT_EQ(r.info.status, MinkowskiStatus::kConverged);
    EXPECT_TRUE(r.ellipsoid.center().isApprox(e1.center() + e2.center()));  // (6.23)
    expect_dominates<6>(e1, e2, r.ellipsoid, rng, 10000);
  }
}

TEST(Minkowski, SupportDominatesSumOfSupports3DAndTrace) {
  std::mt19937_64 rng(12);
  MinkowskiOptions trace;
  trace.criterion = MinkowskiCriterion::kTrace;
  for (int trial = 0; trial < 10; ++trial) {
    const Ellipsoid3 e1(Vec3::Zero(), random_pd<3>(rng));
    const Ellipsoid3 e2(Vec3::Ones(), random_pd<3>(rng));
    const auto v = minkowski_sum<3>(e1, e2);
    const auto t = minkowski_sum<3>(e1, e2, trace);
    expect_dominates<3>(e1, e2, v.ellipsoid, rng, 10000);
    expect_dominates<3>(e1, e2, t.ellipsoid, rng, 10000);
    // Each criterion wins on its own objective.
    EXPECT_LE(v.ellipsoid.volume(), t.ellipsoid.volume() * (1 + 1e-12));
    EXPECT_LE(t.ellipsoid.shape().trace(), v.ellipsoid.shape().trace() * (1 + 1e-12));
  }
}

/// Direction l with sqrt(l'Q1 l) = beta sqrt(l'Q2 l): built from the generalised eigenvectors of
/// (Q1, Q1 + Q2) computed here independently of the library (needs only Q1 + Q2 > 0).
template <int N>
bool beta_direction(const Mat<N, N>& Q1, const Mat<N, N>& Q2, double beta, Vec<N>& l) {
  const Eigen::GeneralizedSelfAdjointEigenSolver<Mat<N, N>> ges(Q1, Q1 + Q2);
  const auto& mu = ges.eigenvalues();  // v'Q1 v = mu, v'Q2 v = 1 - mu, ascending
  const double b2 = beta * beta;
  const double a = mu(N - 1) - b2 * (1.0 - mu(N - 1)), b = mu(0) - b2 * (1.0 - mu(0));
  if (!(a > 0.0 && b < 0.0)) return false;
  const double c2 = -b / (a - b);
  l = (std::sqrt(c2) * ges.eigenvectors().col(N - 1) + std::sqrt(1.0 - c2) * ges.eigenvectors().col(0))
          .normalized();
  return true;
}

TEST(Minkowski, TightInTheDirectionThatDefinesBeta) {
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 50; ++trial) {
    const Mat6 Q1 = random_pd<6>(rng), Q2 = 0.3 * random_pd<6>(rng);
    const Ellipsoid6 e1(Vec6::Zero(), Q1), e2(Vec6::Zero(), Q2);
    const auto r = minkowski_sum<6>(e1, e2);
    ASSERT_GT(r.info.beta, 0.0);
    Vec6 l;
    ASSERT_TRUE(beta_direction<6>(Q1, Q2, r.info.beta, l));
    const double h_sum = r.ellipsoid.support(l), h12 = e1.support(l) + e2.support(l);
    EXPECT_NEAR(h_sum, h12, 1e-9 * h12);
  }
}

TEST(Minkowski, BetaIsTheFixedPointOf627AndVolumeOptimalByBruteForce) {
  std::mt19937_64 rng(14);
  for (int trial = 0; trial < 10; ++trial) {
    const Mat6 Q1 = random_pd<6>(rng), Q2 = std::pow(10.0, trial % 5 - 2) * random_pd<6>(rng);
    const auto r = minkowski_sum<6>(Ellipsoid6(Vec6::Zero(), Q1), Ellipsoid6(Vec6::Zero(), Q2));
    const double beta = r.info.beta;
    // (6.27) with lambda_i = eig(Q1^-1 Q2), computed independently.
    const Eigen::GeneralizedSelfAdjointEigenSolver<Mat6> ges(Q2, Q1);
    double num = 0.0, den = 0.0;
    for (int i = 0; i < 6; ++i) {
      const double lam = ges.eigenvalues()(i);
      num += 1.0 / (1.0 + beta * lam);
      den += lam / (1.0 + beta * lam);
    }
    EXPECT_NEAR(std::sqrt(num / den), beta, 1e-9 * beta);
    // Brute force over 2000 log-spaced beta: none gives a smaller determinant.
    const double det_opt = r.ellipsoid.shape().determinant();
    for (int i = 0; i < 2000; ++i) {
      const double b = std::pow(10.0, -6.0 + 12.0 * i / 1999.0);
      EXPECT_GE(minkowski_shape<6>(Q1, Q2, b).determinant(), det_opt * (1 - 1e-10));
    }
  }
}

TEST(Minkowski, MonteCarloContainment) {
  std::mt19937_64 rng(15);
  const Mat6 Q1 = random_pd<6>(rng), Q2 = 0.5 * random_pd<6>(rng);
  const Ellipsoid6 e1(random_unit<6>(rng), Q1), e2(random_unit<6>(rng), Q2);
  const auto r = minkowski_sum<6>(e1, e2);
  const Membership<6> inside(r.ellipsoid);
  const Mat6 F1 = psd_factor<6>(Q1), F2 = psd_factor<6>(Q2);
  double worst = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const Vec6 x =
        sample_in<6>(e1.center(), F1, i % 2 == 0, rng) + sample_in<6>(e2.center(), F2, i % 3 == 0, rng);
    worst = std::max(worst, inside.measure(x));
  }
  EXPECT_LE(worst, 1.0 + 1e-9);
  std::cout << "[minkowski] 1e5 samples, max (x-q)'Q^-1(x-q) = " << worst << "\n";
}

TEST(Minkowski, FlatSummandsNeedNoRegularisation) {
  // B_d Q_u B_d^T is rank 3 in R^6 (6.25); A_d (.) A_d^T of it is another rank-3 shape; their sum spans R^6.
  const double Ts = 0.05;
  const Mat3 Q_u = Vec3(12.0, 0.75, 12.0).asDiagonal();
  const Mat63 B = DoubleIntegrator::B_d(Ts);
  const Mat6 A = DoubleIntegrator::A_d(Ts);
  const Mat6 Q1 = A * B * Q_u * B.transpose() * A.transpose(), Q2 = B * Q_u * B.transpose();
  const Ellipsoid6 e1(Vec6::Zero(), Q1), e2(Vec6::Zero(), Q2);
  const auto r = minkowski_sum<6>(e1, e2);
  EXPECT_EQ(r.info.status, MinkowskiStatus::kConverged);
  EXPECT_EQ(r.info.rank, 6);
  EXPECT_GT(r.ellipsoid.volume(), 0.0);
  std::mt19937_64 rng(16);
  expect_dominates<6>(e1, e2, r.ellipsoid, rng, 10000);
  Vec6 l;
  ASSERT_TRUE(beta_direction<6>(Q1, Q2, r.info.beta, l));
  EXPECT_NEAR(r.ellipsoid.support(l), e1.support(l) + e2.support(l), 1e-9 * r.ellipsoid.support(l));
  // Thesis regularisation (6.28)-(6.29) gives a (slightly) larger set.
  MinkowskiOptions reg;
  reg.regularisation = 1e-3;
  const auto rr = minkowski_sum<6>(e1, e2, reg);
  EXPECT_GT(rr.ellipsoid.volume(), r.ellipsoid.volume());
  expect_dominates<6>(e1, e2, rr.ellipsoid, rng, 2000);
}

TEST(Minkowski, CommonNullSpaceIsSolvedOnTheRange) {
  // Both summands flat in the last coordinate: the sum must stay flat there (no eps^2 inflation).
  std::mt19937_64 rng(17);
  Mat6 Q1 = Mat6::Zero(), Q2 = Mat6::Zero();
  Q1.topLeftCorner<5, 5>() = random_pd<5>(rng);
  Q2.topLeftCorner<5, 5>() = random_pd<5>(rng);
  const Ellipsoid6 e1(Vec6::Zero(), Q1), e2(Vec6::Ones(), Q2);
  const auto r = minkowski_sum<6>(e1, e2);
  EXPECT_EQ(r.info.rank, 5);
  EXPECT_EQ(r.ellipsoid.shape().row(5).cwiseAbs().maxCoeff(), 0.0);
  // beta satisfies (6.27) of the 5-D problem on the range.
  Mat<5, 5> A5 = Q1.topLeftCorner<5, 5>(), B5 = Q2.topLeftCorner<5, 5>();
  const Eigen::GeneralizedSelfAdjointEigenSolver<Mat<5, 5>> ges(B5, A5);
  double num = 0.0, den = 0.0;
  for (int i = 0; i < 5; ++i) {
    const double lam = ges.eigenvalues()(i);
    num += 1.0 / (1.0 + r.info.beta * lam);
    den += lam / (1.0 + r.info.beta * lam);
  }
  EXPECT_NEAR(std::sqrt(num / den), r.info.beta, 1e-9 * r.info.beta);
  expect_dominates<6>(e1, e2, r.ellipsoid, rng, 10000);
}

TEST(Minkowski, PointSummandIsAnExactShift) {
  std::mt19937_64 rng(18);
  const Mat6 Q = random_pd<6>(rng);
  const Ellipsoid6 e(Vec6::Ones(), Q);
  const Ellipsoid6 p = Ellipsoid6::point(Vec6::Constant(2.0));
  for (const auto& r : {minkowski_sum<6>(e, p), minkowski_sum<6>(p, e)}) {
    EXPECT_EQ(r.info.status, MinkowskiStatus::kExact);
    EXPECT_EQ(r.ellipsoid.shape(), Q);
    EXPECT_EQ(r.ellipsoid.center(), Vec6::Constant(3.0));
  }
}

TEST(Minkowski, ManySummandsDominateAndBeatPairwise) {
  std::mt19937_64 rng(19);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<Ellipsoid6> es;
    for (int i = 0; i < 6; ++i)
      es.emplace_back(random_unit<6>(rng), std::pow(2.0, i - 3) * random_pd<6>(rng));
    es.push_back(Ellipsoid6::point(Vec6::Ones()));  // exact shift
    const auto r = minkowski_sum<6>(std::span<const Ellipsoid6>(es));
    ASSERT_EQ(r.info.status, MinkowskiStatus::kConverged);
    for (int d = 0; d < 10000; ++d) {
      const Vec6 l = random_unit<6>(rng);
      double h = 0.0;
      for (const auto& e : es) h += e.support(l);
      ASSERT_GE(r.ellipsoid.support(l), h - 1e-10 * (1 + std::abs(h)));
    }
    // Sequential pairwise sums lie in the same family, so the (B.22) optimum is no larger.
    Ellipsoid6 seq = es[0];
    for (std::size_t i = 1; i < es.size(); ++i) seq = minkowski_sum<6>(seq, es[i]).ellipsoid;
    EXPECT_LE(r.ellipsoid.volume(), seq.volume() * (1 + 1e-9));
    MinkowskiOptions trace;
    trace.criterion = MinkowskiCriterion::kTrace;
    const auto t = minkowski_sum<6>(std::span<const Ellipsoid6>(es), trace);
    EXPECT_LE(r.ellipsoid.volume(), t.ellipsoid.volume() * (1 + 1e-9));
    // Stationarity: the returned shape reproduces itself under p_i = sqrt(tr(Q^-1 Q_i)).
    const Mat6 P = r.ellipsoid.shape().inverse();
    double sum_p = 0.0;
    Mat6 sum_q = Mat6::Zero();
    for (const auto& e : es) {
      if (e.shape().trace() == 0.0) continue;
      const double p = std::sqrt((P * e.shape()).trace());
      sum_p += p;
      sum_q += e.shape() / p;
    }
    EXPECT_LT((sum_p * sum_q - r.ellipsoid.shape()).norm(), 1e-6 * r.ellipsoid.shape().norm());
  }
}

TEST(Minkowski, TwoElementSpanMatchesPairOverload) {
  std::mt19937_64 rng(20);
  const std::array<Ellipsoid6, 2> es{Ellipsoid6(Vec6::Zero(), random_pd<6>(rng)),
                                     Ellipsoid6(Vec6::Ones(), random_pd<6>(rng))};
  const auto a = minkowski_sum<6>(std::span<const Ellipsoid6>(es));
  const auto b = minkowski_sum<6>(es[0], es[1]);
  EXPECT_TRUE(a.ellipsoid.shape().isApprox(b.ellipsoid.shape(), 1e-14));
}

TEST(Minkowski, AllocationFree) {
  std::mt19937_64 rng(21);
  const Ellipsoid6 e1(Vec6::Zero(), random_pd<6>(rng)), e2(Vec6::Ones(), random_pd<6>(rng));
  Mat6 flat = Mat6::Zero();
  flat.topLeftCorner<5, 5>() = random_pd<5>(rng);
  const Ellipsoid6 f1(Vec6::Zero(), flat);
  const std::array<Ellipsoid6, 4> many{e1, e2, f1, e1};
  const std::array<Mat6, 3> shapes{e1.shape(), e2.shape(), flat};
  Mat6 out;
  double guard = 0.0;
  {
    testing::AllocationScope scope;
    guard += minkowski_sum<6>(e1, e2).ellipsoid.shape()(0, 0);
    guard += minkowski_sum<6>(f1, f1).ellipsoid.shape()(0, 0);
    guard += minkowski_sum<6>(std::span<const Ellipsoid6>(many)).ellipsoid.shape()(0, 0);
    guard += static_cast<double>(minkowski_sum_shape<6>(shapes, {}, out).iterations);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_TRUE(std::isfinite(guard));
}

TEST(Minkowski, NonFiniteInputGivesStatusNotNaN) {
  Ellipsoid6 bad;
  Mat6 Q = Mat6::Identity();
  Q(2, 2) = std::numeric_limits<double>::quiet_NaN();
  bad.set_unchecked(Vec6::Zero(), Q);
  const auto r = minkowski_sum<6>(bad, Ellipsoid6::ball(Vec6::Zero(), 1.0));
  EXPECT_EQ(r.info.status, MinkowskiStatus::kNonFiniteInput);
  EXPECT_TRUE(r.ellipsoid.shape().allFinite());
  EXPECT_TRUE(r.ellipsoid.center().allFinite());
  const std::array<Ellipsoid6, 3> es{bad, bad, bad};
  const auto m = minkowski_sum<6>(std::span<const Ellipsoid6>(es));
  EXPECT_EQ(m.info.status, MinkowskiStatus::kNonFiniteInput);
  EXPECT_TRUE(m.ellipsoid.shape().allFinite());
}

TEST(Minkowski, OptionsValidationNamesTheField) {
  auto message = [](const MinkowskiOptions& o) {
    try {
      o.validate();
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  MinkowskiOptions o;
  o.tolerance = 0.0;
  EXPECT_NE(message(o).find("minkowski.tolerance"), std::string::npos);
  o = {};
  o.max_iterations = 0;
  EXPECT_NE(message(o).find("minkowski.max_iterations"), std::string::npos);
  o = {};
  o.regularisation = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(o).find("minkowski.regularisation"), std::string::npos);
  EXPECT_EQ(message(MinkowskiOptions{}), "");
}

}  // namespace
}  // namespace safeteleop::geometry
