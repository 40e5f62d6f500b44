// Deviation sets (6.8), (6.12)-(6.13) and the total input set (6.23)-(6.29): Monte Carlo containment
// (1e5 sampled disturbance sequences + initial errors), exact-support tightness, bad input.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/reach/deviation.hpp"

namespace safeteleop::reach {
namespace {

using geometry::Ellipsoid3;
using geometry::Ellipsoid6;

template <int N>
Vec<N> unit_vector(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = g(rng);
  return v.normalized();
}

template <int N>
Mat<N, N> factor_of(const Mat<N, N>& Q) {
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Q);
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

template <int N>
Vec<N> draw(const Vec<N>& q, const Mat<N, N>& F, bool surface, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return q + F * ((surface ? 1.0 : std::pow(u(rng), 1.0 / N)) * unit_vector<N>(rng));
}

double quad_form_inverse(const Mat6& Q, const Vec6& d) { return d.dot(Q.ldlt().solve(d)); }

// Ch. 6 experiment: Ts = 30 ms, 1.5 s, Q_w = diag(0.75, 0.19, 1.47) (6.50)-(6.52); a small bias q_w.
const Ellipsoid3 kDisturbance(Vec3(0.05, 0.0, -0.02), Vec3(0.75, 0.19, 1.47).asDiagonal());
const Ellipsoid6 kInitialError(Vec6::Zero(),
                               (Vec6() << 1e-4, 1e-4, 1e-4, 4e-4, 4e-4, 4e-4).finished().asDiagonal());

TEST(DeviationSets, MonteCarloContainmentAndTightness) {
  ForwardReachOptions opt;
  opt.Ts = 0.03;
  opt.N = 50;
  const DeviationSets dev(opt, kDisturbance, kInitialError);
  const Mat6 A = DoubleIntegrator::A_d(opt.Ts);
  const Mat63 D = DoubleIntegrator::B_d(opt.Ts);
  const Mat3 Fw = factor_of<3>(kDisturbance.shape());
  const Mat6 F0 = factor_of<6>(kInitialError.shape());
  std::vector<Eigen::LDLT<Mat6>> ldlt;
  for (int k = 1; k <= opt.N; ++k) ldlt.emplace_back(dev.ellipsoid(k).shape());
  std::mt19937_64 rng(99);
  double worst = 0.0, worst_position = 0.0;
  for (int t = 0; t < 100000; ++t) {
    Vec6 e = draw<6>(kInitialError.center(), F0, t % 2 == 0, rng);
    const Vec3 constant_w = draw<3>(kDisturbance.center(), Fw, true, rng);
    for (int k = 1; k <= opt.N; ++k) {
      const Vec3 w = (t % 3 == 0) ? constant_w : draw<3>(kDisturbance.center(), Fw, t % 3 == 1, rng);
      e = A * e + D * w;  // (6.8)
      const Vec6 d = e - dev.ellipsoid(k).center();
      worst = std::max(worst, d.dot(ldlt[static_cast<std::size_t>(k - 1)].solve(d)));
      const Vec3 dp = e.head<3>() - dev.position_ellipsoid(k).center();
      worst_position = std::max(worst_position, dp.dot(dev.position_ellipsoid(k).shape().ldlt().solve(dp)));
    }
  }
  EXPECT_LE(worst, 1.0 + 1e-9);
  EXPECT_LE(worst_position, 1.0 + 1e-9);
  // Tightness against the exact support of the ZOH deviation set at k = N.
  double mean = 0.0, max_ratio = 0.0, min_ratio = 1e300;
  for (int d = 0; d < 500; ++d) {
    const Vec6 l = unit_vector<6>(rng);
    Vec6 li = l;
    double h = 0.0;
    for (int i = 0; i < opt.N; ++i) {
      const Vec3 b = D.transpose() * li;
      h += std::sqrt(b.dot(kDisturbance.shape() * b));
      li = A.transpose() * li;
    }
    h += std::sqrt(li.dot(kInitialError.shape() * li));
    const double ratio = std::sqrt(l.dot(dev.ellipsoid(opt.N).shape() * l)) / h;
    mean += ratio / 500;
    max_ratio = std::max(max_ratio, ratio);
    min_ratio = std::min(min_ratio, ratio);
  }
  EXPECT_GE(min_ratio, 1.0 - 1e-9);
  EXPECT_LE(max_ratio, std::sqrt(6.0));
  std::cout << "[deviation] 1e5 trajectories x 50 steps, max measure " << worst << "; k=50 h_E/h_exact mean "
            << mean << " max " << max_ratio << "\n";
  // Centre follows the disturbance bias exactly.
  Vec6 c = kInitialError.center();
  for (int k = 0; k < opt.N; ++k) c = A * c + D * kDisturbance.center();
  EXPECT_LT((dev.ellipsoid(opt.N).center() - c).norm(), 1e-12);
  (void)quad_form_inverse;
}

TEST(DeviationSets, TotalInputSetContainsEverySumAndDominatesSupports) {
  const double Ts = 0.03;
  const Ellipsoid3 input(Vec3(0.5, 0.0, -0.3), (3.0 * Vec3(4.0, 0.25, 4.0)).asDiagonal());
  const Ellipsoid6 total = total_input_set(input, kDisturbance, Ts);
  const Mat63 B = DoubleIntegrator::B_d(Ts);
  const Mat3 Fu = factor_of<3>(input.shape()), Fw = factor_of<3>(kDisturbance.shape());
  // The total input set is flat (rank 3, in the range of B_d): test membership in input coordinates.
  const Eigen::Matrix<double, 3, 6> B_pinv = (B.transpose() * B).inverse() * B.transpose();
  const Mat3 Q3 = B_pinv * total.shape() * B_pinv.transpose();
  const Vec3 q3 = B_pinv * total.center();
  std::mt19937_64 rng(5);
  double worst = 0.0, off_range = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const Vec6 ut = B * draw<3>(input.center(), Fu, i % 2 == 0, rng) +
                    B * draw<3>(kDisturbance.center(), Fw, i % 3 == 0, rng);
    const Vec3 z = B_pinv * ut;
    off_range = std::max(off_range, (B * z - ut).norm());
    worst = std::max(worst, (z - q3).dot(Q3.ldlt().solve(z - q3)));
  }
  EXPECT_LE(worst, 1.0 + 1e-9);
  EXPECT_LE(off_range, 1e-12);
  for (int d = 0; d < 10000; ++d) {
    const Vec6 l = unit_vector<6>(rng);
    const double h = input.affine_image<6>(B, Vec6::Zero()).support(l) +
                     kDisturbance.affine_image<6>(B, Vec6::Zero()).support(l);
    ASSERT_GE(total.support(l), h - 1e-12);
  }
}

std::string deviation_error(const ForwardReachOptions& opt, const Ellipsoid3& w, const Ellipsoid6& e0) {
  try {
    const DeviationSets dev(opt, w, e0);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(DeviationSets, BadInputThrowsNamingTheField) {
  ForwardReachOptions opt;
  opt.Ts = -1.0;
  EXPECT_NE(deviation_error(opt, kDisturbance, kInitialError).find("Ts"), std::string::npos);
  opt = {};
  opt.N = -3;
  EXPECT_NE(deviation_error(opt, kDisturbance, kInitialError).find("N"), std::string::npos);
  Ellipsoid3 bad_w;
  bad_w.set_unchecked(Vec3::Zero(), -Mat3::Identity());
  EXPECT_NE(deviation_error({}, bad_w, kInitialError).find("disturbance.shape"), std::string::npos);
  Ellipsoid6 bad_e0;
  bad_e0.set_unchecked(Vec6::Constant(std::numeric_limits<double>::quiet_NaN()), Mat6::Identity());
  EXPECT_NE(deviation_error({}, kDisturbance, bad_e0).find("initial_error.center"), std::string::npos);
  EXPECT_THROW((void)total_input_set(kDisturbance, kDisturbance, 0.0), InvalidArgument);
  EXPECT_EQ(deviation_error({}, kDisturbance, kInitialError), "");
}

}  // namespace
}  // namespace safeteleop::reach
