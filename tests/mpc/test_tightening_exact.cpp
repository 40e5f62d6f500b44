// Exact support-function tightening (mpc/tightening_exact.hpp): never above the ellipsoidal margin,
// attained by an explicitly simulated worst-case disturbance sequence (independent propagation with
// the 6-D A_d, B_d), and never exceeded by sampled disturbance sequences.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/mpc/tightening_exact.hpp"
#include "safeteleop/mpc/tube.hpp"
#include "safeteleop/reach/deviation.hpp"

namespace safeteleop::mpc {
namespace {

Mat3 random_psd(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> g(0.0, 1.0);
  Mat3 M;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M(i, j) = g(rng);
  return scale * (M * M.transpose() + 0.05 * Mat3::Identity());
}

Vec3 unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

// Support point of E(q, Q) in direction d (the point of E maximising d' x).
Vec3 support_point(const geometry::Ellipsoid3& E, const Vec3& d) {
  const double s = std::sqrt(d.dot(E.shape() * d));
  return s > 0.0 ? Vec3(E.center() + E.shape() * d / s) : E.center();
}

TEST(ExactTightening, RobustIsBelowEllipsoidalAndAttainedByTheWorstSequence) {
  std::mt19937_64 rng(5151);
  const double Ts = 1.0 / 30.0;
  const int N = 45;
  const Mat6 A = DoubleIntegrator::A_d(Ts);
  const Mat63 B = DoubleIntegrator::B_d(Ts);
  double ratio_sum = 0.0;
  int ratios = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const geometry::Ellipsoid3 W(0.02 * unit(rng), random_psd(rng, 0.05));
    const geometry::Ellipsoid6 X0;  // exact state (the X0 term is checked below)
    reach::ForwardReachOptions fo;
    fo.Ts = Ts;
    fo.N = N;
    const reach::DeviationSets dev(fo, W, X0);
    const Tightening ell = deviation_tightening(dev);
    Tightening ex = deviation_tightening(dev);
    make_exact_deviation(ex, Ts, W, X0);
    for (int k = 1; k <= N; k += 4) {
      const Vec3 a = unit(rng);
      const double m_ex = ex.row_margin(a, k);
      const double m_ell = ell.row_margin(a, k);
      EXPECT_LE(m_ex, m_ell * (1 + 1e-9) + 1e-12) << "k " << k;
      // worst sequence: every w_j the support point of W along a (all coefficients are positive)
      Vec6 e = Vec6::Zero();
      for (int j = 0; j < k; ++j) e = A * e + B * support_point(W, a);
      EXPECT_NEAR(a.dot(e.head<3>()), m_ex, 1e-12 + 1e-9 * std::abs(m_ex)) << "k " << k;
      if (k == N) {
        ratio_sum += m_ell / m_ex;
        ++ratios;
      }
    }
  }
  EXPECT_GT(ratio_sum / ratios, 1.05);  // the ellipsoidal margin is genuinely larger
}

TEST(ExactTightening, RobustInitialUncertaintyTermIsTheSupportOfAkX0) {
  const double Ts = 0.05;
  Mat6 Q0 = Mat6::Identity() * 1e-4;
  Q0(0, 3) = Q0(3, 0) = 5e-5;
  const geometry::Ellipsoid6 X0(Vec6::Zero(), Q0);
  const geometry::Ellipsoid3 W(Vec3::Zero(), Mat3::Zero());
  reach::ForwardReachOptions fo;
  fo.Ts = Ts;
  fo.N = 20;
  const reach::DeviationSets dev(fo, W, X0);
  Tightening ex = deviation_tightening(dev);
  make_exact_deviation(ex, Ts, W, X0);
  const Mat6 A = DoubleIntegrator::A_d(Ts);
  Mat6 Ak = Mat6::Identity();
  for (int k = 0; k <= 20; ++k) {
    const Vec3 a(1.0, 0.0, 0.0);
    Vec6 row = Vec6::Zero();
    row.head<3>() = a;
    const Vec6 g = Ak.transpose() * row;  // h_{A^k X0}([a;0]) = h_X0(A^k' [a; 0])
    EXPECT_NEAR(ex.row_margin(a, k), std::sqrt(g.dot(Q0 * g)), 1e-14);
    Ak = A * Ak;
  }
}

TEST(ExactTightening, TubeIsBelowEllipsoidalAttainedAndNeverExceededBySamples) {
  std::mt19937_64 rng(6161);
  const double Ts = 1.0 / 30.0;
  const int N = 45;
  const reach::FeedbackGain K = thesis_tube_gain();
  const Mat6 Phi = DoubleIntegrator::A_d(Ts) - DoubleIntegrator::B_d(Ts) * K;  // u = ū − K e
  const Mat63 B = DoubleIntegrator::B_d(Ts);
  const geometry::Ellipsoid3 W(Vec3::Zero(), Vec3(0.3, 0.2, 0.3).cwiseAbs2().asDiagonal());
  const Tube tube = make_tube(K, W, Ts, N, 3000);
  Tightening ex = tube.tightening;
  make_exact_tube(ex, K, Ts, W);
  std::printf("[tightening] tube position margin x: ellipsoidal %.5f exact %.5f (ratio %.3f)\n",
              tube.tightening.row_margin(Vec3::UnitX(), 1), ex.row_margin(Vec3::UnitX(), 1),
              tube.tightening.row_margin(Vec3::UnitX(), 1) / ex.row_margin(Vec3::UnitX(), 1));
  for (int trial = 0; trial < 30; ++trial) {
    const Vec3 a = unit(rng);
    const double m_ex = ex.row_margin(a, 5);
    EXPECT_LE(m_ex, tube.tightening.row_margin(a, 5) * (1 + 1e-9));
    // worst sequence over 3000 steps: w_m the support point along sign(p_m) a, applied m steps ago
    Vec6 e = Vec6::Zero();
    Mat6 Phi_m = Mat6::Identity();
    for (int m = 0; m < 3000; ++m) {
      const double p_m = Vec6(Phi_m * B * Vec3::UnitX())(0);
      e += Phi_m * B * support_point(W, p_m >= 0.0 ? a : Vec3(-a));
      Phi_m = Phi * Phi_m;
    }
    EXPECT_NEAR(a.dot(e.head<3>()), m_ex, 1e-9 * (1 + m_ex));
    // random sequences inside W: never above the exact margin
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int s = 0; s < 20; ++s) {
      Vec6 es = Vec6::Zero();
      for (int j = 0; j < 600; ++j) {
        Vec3 w(u(rng), u(rng), u(rng));
        if (w.norm() > 1.0) w.normalize();
        es = Phi * es + B * (W.center() + W.cholesky_factor() * w);
      }
      EXPECT_LE(a.dot(es.head<3>()), m_ex + 1e-12);
    }
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(ex.velocity_margin(i), tube.tightening.velocity_margin(i) * (1 + 1e-9));
    EXPECT_LE(ex.input_margin(i), tube.tightening.input_margin(i) * (1 + 1e-9));
    EXPECT_GT(ex.input_margin(i), 0.0);
  }
  // a gain that is not [k_p I, k_v I] is refused, naming the field
  reach::FeedbackGain coupled = K;
  coupled(0, 1) = 0.5;
  EXPECT_THROW(make_exact_tube(ex, coupled, Ts, W), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::mpc
