// Tests of mpc/formulation.hpp, mpc/tightening.hpp and mpc/tube.hpp.
#include <gtest/gtest.h>

#include <random>

#include "safeteleop/geometry/inflation.hpp"
#include "safeteleop/mpc/formulation.hpp"
#include "safeteleop/mpc/tightening.hpp"
#include "safeteleop/mpc/tube.hpp"

namespace safeteleop::mpc {
namespace {

TEST(Formulation, PerMethodChoicesMatchTheThesis) {
  EXPECT_EQ(Formulation::svm().region, RegionKind::svm);
  EXPECT_FALSE(Formulation::svm().terminal_zero_velocity);
  EXPECT_EQ(Formulation::brod().region, RegionKind::brod);
  EXPECT_EQ(Formulation::reach().region, RegionKind::reach);
  EXPECT_EQ(Formulation::robust().robustness, Robustness::deviation);
  EXPECT_TRUE(Formulation::terminal().terminal_zero_velocity);
  EXPECT_DOUBLE_EQ(Formulation::terminal().weight_first, 1000.0);  // (7.4)
  EXPECT_DOUBLE_EQ(Formulation::terminal().weight_last, 1.0);
  EXPECT_EQ(Formulation::tube().robustness, Robustness::tube);
  EXPECT_EQ(Formulation::guarded().region, RegionKind::reach);
  EXPECT_EQ(Formulation::guarded().robustness, Robustness::tube);
  EXPECT_TRUE(Formulation::guarded().terminal_zero_velocity);
  EXPECT_STREQ(to_string(RegionKind::reach), "reach");
}

// Oracle: geometry::pontryagin_offsets (6.44) and Monte Carlo: z on the tightened plane plus any y in E
// stays in the nominal half-space, and the margin is attained (tight) by the support point.
TEST(Tightening, RowMarginIsTheSupportFunction) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Vec3 a(g(rng), g(rng), g(rng));
    a.normalize();
    const Vec3 q(g(rng), g(rng), g(rng));
    Mat3 L;
    for (int i = 0; i < 9; ++i) L(i) = g(rng);
    const Mat3 Q = L * L.transpose();
    const double m = ellipsoid_row_margin(a, q, Q);
    geometry::HalfspaceMatrix A(1, 3);
    A.row(0) = a.transpose();
    VecX b = VecX::Constant(1, 2.0), out(1);
    ASSERT_EQ(geometry::pontryagin_offsets(A, b, q, L, out), geometry::InflationStatus::kOk);
    EXPECT_NEAR(2.0 - m, out(0), 1e-9);
    for (int s = 0; s < 50; ++s) {  // samples of E(q, Q): q + L x, |x| <= 1
      Vec3 x(g(rng), g(rng), g(rng));
      x /= std::max(1.0, x.norm());
      EXPECT_LE(a.dot(q + L * x), m + 1e-9);
    }
    const Vec3 top = q + Q * a / std::sqrt(a.dot(Q * a));
    EXPECT_NEAR(a.dot(top), m, 1e-9);
  }
}

TEST(Tightening, BoxCollapsesInsteadOfInverting) {
  Vec3 lo, hi;
  tighten_box(Vec3(-1, -1, -1), Vec3(1, 1, 1), Vec3(0.5, 2.0, 0.0), lo, hi);
  EXPECT_DOUBLE_EQ(lo.x(), -0.5);
  EXPECT_DOUBLE_EQ(hi.x(), 0.5);
  EXPECT_DOUBLE_EQ(lo.y(), 0.0);
  EXPECT_DOUBLE_EQ(hi.y(), 0.0);
  EXPECT_DOUBLE_EQ(hi.z(), 1.0);
}

// Tube: simulate the error system e+ = (A_d − B_d K) e + B_d w with w on the boundary of W; every
// error stays in S, and K e stays within the input margin (7.27).
TEST(Tube, ErrorsStayInTheRpiSetAndInputMarginCoversKe) {
  const double Ts = 1.0 / 30.0;
  const geometry::Ellipsoid3 W(Vec3::Zero(), Vec3(0.3, 0.2, 0.4).asDiagonal().toDenseMatrix());
  const Tube tube = make_tube(thesis_tube_gain(), W, Ts, 45);
  EXPECT_LT(tube.spectral_radius, 1.0);
  ASSERT_TRUE(tube.tightening.active);
  Mat6 A = Mat6::Identity();
  A.topRightCorner<3, 3>() = Ts * Mat3::Identity();
  Mat63 B;
  B.topRows<3>() = 0.5 * Ts * Ts * Mat3::Identity();
  B.bottomRows<3>() = Ts * Mat3::Identity();
  const Mat6 AK = A - B * tube.K;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const Mat3 Lw = W.cholesky_factor();
  for (int run = 0; run < 20; ++run) {
    Vec6 e = Vec6::Zero();
    for (int k = 0; k < 500; ++k) {
      Vec3 x(g(rng), g(rng), g(rng));
      x.normalize();
      e = AK * e + B * (Lw * x);
      ASSERT_TRUE(tube.contains_error(e, 1e-9)) << run << " " << k;
      const Vec3 Ke = tube.K * e;
      EXPECT_LE((Ke.cwiseAbs() - tube.tightening.input_margin).maxCoeff(), 1e-9);
    }
  }
  // the thesis's sign u = ū + K e is not stabilising: rejected
  EXPECT_THROW((void)make_tube(-thesis_tube_gain(), W, Ts, 45), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::mpc
