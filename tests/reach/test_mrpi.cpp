// mRPI outer ellipsoid (7.12)-(7.26): stabilising sign of the thesis K, invariance A_K S (+) W in S by
// support functions in 2000 directions, long sampled error trajectories (2e5 states), tightness against
// the support of the truncated exact sum, stopping rule, bad input.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Eigenvalues>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/reach/mrpi.hpp"

namespace safeteleop::reach {
namespace {

using geometry::Ellipsoid3;

FeedbackGain thesis_gain() {
  FeedbackGain K;
  K << 2.02 * Mat3::Identity(), 2.81 * Mat3::Identity();  // Ch. 7 experiments
  return K;
}

template <int N>
Vec<N> unit_vector(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = g(rng);
  return v.normalized();
}

const Ellipsoid3 kW(Vec3::Zero(), Vec3(0.75, 0.75, 1.47).asDiagonal());  // (7.x) experiment Q_w
const Ellipsoid3 kWBiased(Vec3(0.1, -0.05, 0.0), Vec3(0.75, 0.75, 1.47).asDiagonal());

TEST(Mrpi, ThesisGainStabilisesOnlyWithTheMinusSign) {
  const double Ts = 0.033;
  const double rho_minus = closed_loop_spectral_radius(thesis_gain(), Ts);  // A_d - B_d K
  const double rho_plus = closed_loop_spectral_radius(-thesis_gain(), Ts);  // A_d + B_d K
  std::cout << "[mrpi] rho(A_d - B_d K) = " << rho_minus << ", rho(A_d + B_d K) = " << rho_plus << "\n";
  EXPECT_LT(rho_minus, 1.0);
  EXPECT_GT(rho_plus, 1.0);
  // Independent check: continuous poles of s^2 + 2.81 s + 2.02 have Re = -1.405, |z| ~ exp(-1.405 Ts).
  EXPECT_NEAR(rho_minus, std::exp(-1.405 * Ts), 2e-3);
  try {
    (void)mrpi_outer_ellipsoid(-thesis_gain(), kW);
    ADD_FAILURE() << "unstable K accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("K:"), std::string::npos) << e.what();
  }
}

void check_invariance(const MrpiResult& r, const Ellipsoid3& w, double Ts, int directions) {
  const Mat63 D = DoubleIntegrator::B_d(Ts);
  std::mt19937_64 rng(3);
  double worst = -1e300;
  for (int i = 0; i < directions; ++i) {
    const Vec6 l = unit_vector<6>(rng);
    // h_{A_K S}(l) = h_S(A_K' l); h_{W_d}(l) = h_W(D' l).
    const double lhs = r.set.support(r.A_K.transpose() * l) + w.support(D.transpose() * l);
    const double rhs = r.set.support(l);
    worst = std::max(worst, (lhs - rhs) / std::abs(rhs));
    ASSERT_LE(lhs, rhs + 1e-9 * std::abs(rhs)) << "direction " << l.transpose();
  }
  std::cout << "[mrpi] invariance: max (h_{A S + W} - h_S)/|h_S| over " << directions
            << " directions = " << worst << "\n";
}

TEST(Mrpi, InvariantBySupportFunctionsAndTight) {
  MrpiOptions opt;  // Ts = 33 ms, k_eps = 3000
  const MrpiResult r = mrpi_outer_ellipsoid(thesis_gain(), kW, opt);
  EXPECT_EQ(r.steps, 3000);
  EXPECT_LT(r.lambda, 1.0);
  EXPECT_GT(r.lambda, r.spectral_radius - 1e-12);
  EXPECT_LE(r.invariance_margin, 1.0);
  // E_L is contractive for the *shape* convention: A_K Q_L A_K' <= lambda^2 Q_L.
  const Mat6 gap = r.lambda * r.lambda * r.Q_L - r.A_K * r.Q_L * r.A_K.transpose();
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Mat6>(gap).eigenvalues().minCoeff(), -1e-12 * r.Q_L.norm());
  check_invariance(r, kW, opt.Ts, 2000);
  // Tightness: support of the mRPI itself ~ sum_{i<4000} sqrt(l' A^i Q_W A^i' l) (tail below 1e-30).
  const Mat63 D = DoubleIntegrator::B_d(opt.Ts);
  const Mat6 Q_W = D * kW.shape() * D.transpose();
  std::mt19937_64 rng(8);
  double mean = 0.0, max_ratio = 0.0, min_ratio = 1e300;
  for (int d = 0; d < 200; ++d) {
    const Vec6 l = unit_vector<6>(rng);
    Vec6 li = l;
    double h = 0.0;
    for (int i = 0; i < 4000; ++i) {
      h += std::sqrt(std::max(0.0, li.dot(Q_W * li)));
      li = r.A_K.transpose() * li;
    }
    const double ratio = std::sqrt(l.dot(r.set.shape() * l)) / h;
    mean += ratio / 200;
    max_ratio = std::max(max_ratio, ratio);
    min_ratio = std::min(min_ratio, ratio);
  }
  EXPECT_GE(min_ratio, 1.0 - 1e-9);
  EXPECT_LE(max_ratio, std::sqrt(6.0));
  std::cout << "[mrpi] h_S / h_mRPI mean " << mean << " max " << max_ratio
            << " (alpha = " << r.invariance_scale << ", lambda = " << r.lambda << ", mu = " << r.mu << ")\n";
}

TEST(Mrpi, LongSampledErrorTrajectoriesStayInside) {
  MrpiOptions opt;
  const MrpiResult r = mrpi_outer_ellipsoid(thesis_gain(), kWBiased, opt);
  check_invariance(r, kWBiased, opt.Ts, 1000);
  const Mat63 D = DoubleIntegrator::B_d(opt.Ts);
  const Eigen::LDLT<Mat6> ldlt(r.set.shape());
  const Eigen::SelfAdjointEigenSolver<Mat3> es(kWBiased.shape());
  const Mat3 Fw = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Mat6> es6(r.set.shape());
  const Mat6 Fs = es6.eigenvectors() * es6.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  long states = 0;
  for (int t = 0; t < 500; ++t) {
    // Start at 0 or anywhere in S (invariance), then 400 steps of extreme/interior/constant disturbances.
    Vec6 e = (t % 2 == 0) ? Vec6::Zero().eval() : (r.set.center() + Fs * unit_vector<6>(rng)).eval();
    const Vec3 constant = kWBiased.center() + Fw * unit_vector<3>(rng);
    for (int k = 0; k < 400; ++k) {
      Vec3 w;
      if (t % 3 == 0) {
        w = constant;
      } else {
        w = kWBiased.center() + Fw * ((t % 3 == 1 ? 1.0 : std::cbrt(u(rng))) * unit_vector<3>(rng));
      }
      e = r.A_K * e + D * w;  // (7.10) with A_K
      const Vec6 d = e - r.set.center();
      worst = std::max(worst, d.dot(ldlt.solve(d)));
      ++states;
    }
  }
  EXPECT_EQ(states, 200000);
  EXPECT_LE(worst, 1.0 + 1e-9);
  std::cout << "[mrpi] 2e5 sampled error states, max (e-c)'S^-1(e-c) = " << worst << "\n";
}

TEST(Mrpi, GrowthStoppingRuleStopsEarlyAndStaysSound) {
  MrpiOptions opt;
  opt.growth_tolerance = 1e-10;
  const MrpiResult early = mrpi_outer_ellipsoid(thesis_gain(), kW, opt);
  EXPECT_LT(early.steps, 3000);
  EXPECT_GT(early.steps, 10);
  check_invariance(early, kW, opt.Ts, 1000);
  const MrpiResult full = mrpi_outer_ellipsoid(thesis_gain(), kW);
  EXPECT_NEAR(early.set.volume() / full.set.volume(), 1.0, 1e-3);
  // A tiny k relies on the tail bound and the invariance certificate: still invariant.
  MrpiOptions tiny;
  tiny.k_epsilon = 5;
  const MrpiResult t = mrpi_outer_ellipsoid(thesis_gain(), kW, tiny);
  check_invariance(t, kW, tiny.Ts, 1000);
  EXPECT_GE(t.set.volume(), full.set.volume());
}

TEST(Mrpi, BadInputThrowsNamingTheField) {
  auto err = [](const FeedbackGain& K, const Ellipsoid3& w, const MrpiOptions& o) {
    try {
      (void)mrpi_outer_ellipsoid(K, w, o);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  MrpiOptions o;
  o.Ts = 0.0;
  EXPECT_NE(err(thesis_gain(), kW, o).find("Ts"), std::string::npos);
  o = {};
  o.k_epsilon = 0;
  EXPECT_NE(err(thesis_gain(), kW, o).find("k_epsilon"), std::string::npos);
  o = {};
  o.lambda = 0.5;  // below rho(A_K)
  EXPECT_NE(err(thesis_gain(), kW, o).find("lambda"), std::string::npos);
  FeedbackGain nan_k = thesis_gain();
  nan_k(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(err(nan_k, kW, {}).find("K("), std::string::npos);
  EXPECT_NE(err(FeedbackGain::Zero(), kW, {}).find("K:"), std::string::npos);  // rho = 1: not stable
  Ellipsoid3 bad;
  bad.set_unchecked(Vec3::Zero(), -Mat3::Identity());
  EXPECT_NE(err(thesis_gain(), bad, {}).find("disturbance.shape"), std::string::npos);
  EXPECT_EQ(err(thesis_gain(), kW, {}), "");
}

}  // namespace
}  // namespace safeteleop::reach
