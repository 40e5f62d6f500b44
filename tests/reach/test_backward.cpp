// Backward reach sets by tight external ellipsoids (App. B.3, C.1): closed forms against quadrature,
// containment of true backward-reachable states, tightness, the exact gauge check, allocation-free
// online calls, and setup validation.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/reach/backward.hpp"

namespace safeteleop::reach {
namespace {

using geometry::Ellipsoid3;
using geometry::Ellipsoid6;

// Composite 8-point Gauss-Legendre on [a, b]: an independent oracle for the closed forms.
template <typename F>
double gauss_legendre(F&& f, double a, double b, int panels) {
  static constexpr double x[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                  -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                  0.7966664774136267,  0.9602898564975363};
  static constexpr double w[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                  0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                  0.2223810344533745, 0.1012285362903763};
  double sum = 0.0;
  const double h = (b - a) / panels;
  for (int p = 0; p < panels; ++p) {
    const double mid = a + (p + 0.5) * h;
    for (int i = 0; i < 8; ++i) sum += w[i] * f(mid + 0.5 * h * x[i]);
  }
  return 0.5 * h * sum;
}

// Exact support function of Z(tau) - q_z by quadrature: sqrt(l'Q_f l) + int_0^tau sqrt(b'Q_u b).
double exact_support(const Mat6& Q_f, const Mat3& Q_u, const Vec6& l, double tau) {
  const Vec3 lp = l.head<3>();
  const Vec3 lv = l.tail<3>();
  const double integral = gauss_legendre(
      [&](double s) {
        const Vec3 b = s * lp + lv;
        return std::sqrt(std::max(0.0, b.dot(Q_u * b)));
      },
      0.0, tau, 400);
  return std::sqrt(std::max(0.0, l.dot(Q_f * l))) + integral;
}

Mat3 random_spd3(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::uniform_real_distribution<double> E(lo, hi);
  Mat3 A;
  for (int i = 0; i < 9; ++i) A(i) = U(rng);
  const Eigen::HouseholderQR<Mat3> qr(A);
  const Mat3 R = qr.householderQ();
  const Vec3 ev(E(rng), E(rng), E(rng));
  return R * ev.asDiagonal() * R.transpose();
}

Vec6 random_unit6(std::mt19937_64& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  Vec6 g;
  for (int i = 0; i < 6; ++i) g(i) = N(rng);
  return g.normalized();
}

template <int N>
Vec<N> random_in_unit_ball(std::mt19937_64& rng, bool on_surface) {
  std::normal_distribution<double> G(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Vec<N> g;
  for (int i = 0; i < N; ++i) g(i) = G(rng);
  g.normalize();
  return on_surface ? g : Vec<N>(g * std::pow(U(rng), 1.0 / N));
}

// Thesis-like configuration (Ch. 4.5): Loewner-John ellipsoids of boxes are E(c, 3 diag(half^2)).
struct Config {
  Ellipsoid3 input;
  Ellipsoid6 target;
};
Config thesis_config(const Vec3& input_center = Vec3::Zero(), const Vec6& target_center = Vec6::Zero()) {
  const double eps = 0.04;
  const Vec3 u_half(2.0, 0.3, 2.0);
  const Vec3 v_half(1.5, 0.3, 1.5);
  const Vec3 o_half(0.5, 0.5, 0.7);  // obstacle half extents inflated by the vehicle radius
  Config c;
  c.input = Ellipsoid3(input_center, 3.0 * u_half.cwiseAbs2().asDiagonal().toDenseMatrix());
  Mat6 Q = Mat6::Zero();
  Q.topLeftCorner<3, 3>() = 3.0 * o_half.cwiseAbs2().asDiagonal().toDenseMatrix() / (1.0 - eps);
  Q.bottomRightCorner<3, 3>() = 3.0 * v_half.cwiseAbs2().asDiagonal().toDenseMatrix() / eps;
  c.target = Ellipsoid6(target_center, Q);
  return c;
}

Vec3 random_input(std::mt19937_64& rng, const Ellipsoid3& U, bool on_surface) {
  return U.center() + U.cholesky_factor() * random_in_unit_ball<3>(rng, on_surface);
}

// ------------------------------------------------------------------------------------------------
TEST(RootQuadraticIntegrals, ClosedFormsMatchQuadratureForReachDirections) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> T_dist(0.01, 3.0);
  int checked = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Mat3 Q_u = random_spd3(rng, 0.05, 5.0);
    const Vec6 l = random_unit6(rng);
    const double T = T_dist(rng);
    const double c1 = l.head<3>().dot(Q_u * l.head<3>());
    const double c2 = 2.0 * l.head<3>().dot(Q_u * l.tail<3>());
    const double c3 = l.tail<3>().dot(Q_u * l.tail<3>());
    const auto q = [&](double s) { return (c1 * s + c2) * s + c3; };
    // Keep integrands that Gauss-Legendre resolves (no near-double root in [0, T]) and the regime
    // where the c1 > 0 closed forms are documented to be accurate.
    double qmin = std::min(q(0.0), q(T));
    const double sv = -c2 / (2.0 * c1);
    if (sv > 0.0 && sv < T) qmin = std::min(qmin, q(sv));
    if (qmin < 1e-3 * (c1 * T * T + c3) || c1 * T * T < 1e-4 * (c3 + std::abs(c2) * T)) continue;
    const auto r = root_quadratic_integrals(c1, c2, c3, T);
    ASSERT_TRUE(r.has_value());
    const double h = gauss_legendre([&](double s) { return std::sqrt(q(s)); }, 0.0, T, 200);
    const double J11 = gauss_legendre([&](double s) { return s * s / std::sqrt(q(s)); }, 0.0, T, 200);
    const double J12 = gauss_legendre([&](double s) { return s / std::sqrt(q(s)); }, 0.0, T, 200);
    const double J22 = gauss_legendre([&](double s) { return 1.0 / std::sqrt(q(s)); }, 0.0, T, 200);
    EXPECT_NEAR(r->h, h, 1e-9 * std::abs(h)) << "c=" << c1 << "," << c2 << "," << c3 << " T=" << T;
    EXPECT_NEAR(r->J11, J11, 1e-9 * std::abs(J11));
    EXPECT_NEAR(r->J12, J12, 1e-9 * std::max(std::abs(J12), std::abs(J11) + std::abs(J22)));
    EXPECT_NEAR(r->J22, J22, 1e-9 * std::abs(J22));
    ++checked;
  }
  EXPECT_GT(checked, 1500);
}

TEST(RootQuadraticIntegrals, DegenerateBranchesOfAppendixC1) {
  const double T = 1.3;
  struct Case {
    double c1, c2, c3;
  };
  // c1 = 0 with c2 > 0 and c2 < 0 (thesis' second case), c1 = c2 = 0 (third case), perfect square
  // with the root outside [0, T] (the "4 c1 c3 - c2^2 = 0" case of J22).
  for (const Case& c : {Case{0.0, 2.5, 0.7}, Case{0.0, -0.5, 0.7}, Case{0.0, 0.0, 2.0}, Case{1.5, -6.0, 6.0},
                        Case{2.0, 4.0, 2.0}, Case{0.0, 3.0, 0.0}}) {
    const auto q = [&](double s) { return (c.c1 * s + c.c2) * s + c.c3; };
    const auto r = root_quadratic_integrals(c.c1, c.c2, c.c3, T);
    ASSERT_TRUE(r.has_value()) << c.c1 << " " << c.c2 << " " << c.c3;
    // c3 = 0 has an integrable 1/sqrt(s) end-point singularity: substitute s = t^2.
    const auto integral = [&](auto&& f) {
      return gauss_legendre([&](double t) { return 2.0 * t * f(t * t); }, 0.0, std::sqrt(T), 2000);
    };
    const double h = integral([&](double s) { return std::sqrt(q(s)); });
    const double J11 = integral([&](double s) { return s * s / std::sqrt(q(s)); });
    const double J12 = integral([&](double s) { return s / std::sqrt(q(s)); });
    const double J22 = integral([&](double s) { return 1.0 / std::sqrt(q(s)); });
    EXPECT_NEAR(r->h, h, 1e-9 * h);
    EXPECT_NEAR(r->J11, J11, 1e-9 * J11);
    EXPECT_NEAR(r->J12, J12, 1e-9 * J12);
    EXPECT_NEAR(r->J22, J22, 1e-9 * J22);
  }
  // Not integrable / not admissible: double root inside, negative quadratic, c1 < 0, NaN, T < 0.
  EXPECT_FALSE(root_quadratic_integrals(1.0, -1.0, 0.25, T).has_value());
  EXPECT_FALSE(root_quadratic_integrals(1.0, -2.0, 0.5, T).has_value());
  EXPECT_FALSE(root_quadratic_integrals(-1.0, 0.0, 1.0, T).has_value());
  EXPECT_FALSE(root_quadratic_integrals(0.0, -1.0, 1.0, T).has_value());
  EXPECT_FALSE(root_quadratic_integrals(std::nan(""), 0.0, 1.0, T).has_value());
  EXPECT_FALSE(root_quadratic_integrals(1.0, 0.0, 1.0, -1.0).has_value());
  const auto zero = root_quadratic_integrals(1.0, 0.0, 1.0, 0.0);
  ASSERT_TRUE(zero.has_value());
  EXPECT_EQ(zero->h, 0.0);
}

TEST(TightExternalShape, TouchesTheExactSupportAlongItsDirectionAndBoundsItElsewhere) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> tau_dist(0.02, 1.5);
  const Config c = thesis_config();
  double worst_touch = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const Vec6 l = random_unit6(rng);
    const double tau = tau_dist(rng);
    const TightShape t = tight_external_shape(c.target.shape(), c.input.shape(), l, tau);
    const double rho_l = exact_support(c.target.shape(), c.input.shape(), l, tau);
    worst_touch = std::max(worst_touch, std::abs(t.support - rho_l) / rho_l);
    for (int m = 0; m < 50; ++m) {
      const Vec6 n = random_unit6(rng);
      const double ellipsoid_support = std::sqrt(n.dot(t.shape * n));
      EXPECT_GE(ellipsoid_support, exact_support(c.target.shape(), c.input.shape(), n, tau) * (1.0 - 1e-9));
    }
  }
  EXPECT_LT(worst_touch, 1e-4);  // <= 1e-4 loss only in the constant-weight regime
}

TEST(BackwardReach, CenterIsTheStateDrivenToTheTargetCenterByTheCenterInput) {
  const Config c = thesis_config(Vec3(0.3, -0.1, 0.2), (Vec6() << 1.0, 2.0, 0.5, 0.4, -0.2, 0.1).finished());
  BackwardReachOptions opt;
  opt.steps = 15;
  opt.direction_count = 50;
  const BackwardReach reach(c.target, c.input, opt);
  const double dt = opt.horizon / opt.steps;
  for (int k = 0; k <= opt.steps; ++k) {
    Vec6 x = reach.center(k);
    for (int i = 0; i < k; ++i) x = DoubleIntegrator::step(x, c.input.center(), dt);
    EXPECT_LT((x - c.target.center()).norm(), 1e-12) << "k=" << k;
  }
}

// Every tight ellipsoid contains the true backward reach set: states obtained by integrating
// backwards from target samples with admissible piecewise-constant inputs are inside all of them.
TEST(BackwardReach, EveryTightEllipsoidContainsSampledBackwardReachableStates) {
  const Config c = thesis_config(Vec3(0.2, 0.0, -0.1), (Vec6() << 2.0, -1.0, 0.5, 0.3, 0.0, -0.2).finished());
  BackwardReachOptions opt;  // the thesis' 45 steps x 1120 directions
  const BackwardReach reach(c.target, c.input, opt);
  const double dt = opt.horizon / opt.steps;
  const Mat6 Ad_inv = DoubleIntegrator::A_d(-dt);
  const Mat63 Bd = DoubleIntegrator::B_d(dt);
  const Mat6 Lf = c.target.cholesky_factor();
  std::mt19937_64 rng(13);
  std::uniform_int_distribution<int> k_dist(1, opt.steps);
  std::uniform_int_distribution<int> kind_dist(0, 2);
  const int samples = 6000;
  double worst = 0.0;
  double closest_to_boundary = 0.0;
  for (int n = 0; n < samples; ++n) {
    const int k = k_dist(rng);
    const int kind = kind_dist(rng);
    Vec6 x;
    if (kind == 2) {
      // Extremal: target support point and the bang-bang input of a direction l (midpoint rule),
      // which lands next to the boundary of W(tau_k) where the tight ellipsoid along l touches.
      const Vec6 l = reach.direction(k, std::uniform_int_distribution<int>(0, opt.direction_count - 1)(rng));
      x = c.target.center() + c.target.shape() * l / std::sqrt(l.dot(c.target.shape() * l));
      for (int i = 0; i < k; ++i) {
        const double s =
            (i + 0.5) * dt;  // time-to-go at the middle of the interval ending i steps before t_f
        const Vec3 b = s * l.head<3>() + l.tail<3>();
        const Vec3 u = c.input.center() - c.input.shape() * b / std::sqrt(b.dot(c.input.shape() * b));
        x = Ad_inv * (x - Bd * u);
      }
    } else {
      x = c.target.center() + Lf * random_in_unit_ball<6>(rng, kind == 1);
      for (int i = 0; i < k; ++i) x = Ad_inv * (x - Bd * random_input(rng, c.input, kind == 1));
    }
    const double m = reach.max_normalized_distance(k, x, c.target.center());
    worst = std::max(worst, m);
    if (kind == 2) closest_to_boundary = std::max(closest_to_boundary, m);
    EXPECT_TRUE(reach.contains(k, x)) << "k=" << k << " m=" << m;
    EXPECT_GE(reach.first_reaching_step(x), 0);
    EXPECT_LE(reach.first_reaching_step(x), k);
  }
  EXPECT_LE(worst, 1.0 + 1e-9);
  // Not vacuous: extremal samples come close to the boundary of some tight ellipsoid.
  EXPECT_GT(closest_to_boundary, 0.97);
  RecordProperty("max_normalized_distance", std::to_string(worst));
}

// Points just outside a tight ellipsoid along its own direction are excluded, points of Z just inside
// are included: the stored ellipsoids are tight (B.23) and the test is sound.
TEST(BackwardReach, ExactBoundaryPointsAreInsideAndPushedOutPointsAreExcluded) {
  const Config c = thesis_config();
  BackwardReachOptions opt;
  opt.steps = 9;
  opt.direction_count = 200;
  const BackwardReach reach(c.target, c.input, opt);
  const Mat6& Q_f = c.target.shape();
  const Mat3& Q_u = c.input.shape();
  int excluded = 0;
  int tested = 0;
  for (int k = 1; k <= opt.steps; ++k) {
    const double tau = reach.time_to_go(k);
    for (int j = 0; j < opt.direction_count; j += 7) {
      const Vec6 l = reach.direction(k, j);
      // Exact support point of Z(tau) - q_z along l (quadrature, independent of the closed forms):
      // z(l) = Q_f l / p0 + int [s; 1] (x) Q_u b(s) / |b(s)|_{Q_u} ds.
      Vec6 z = Q_f * l / std::sqrt(l.dot(Q_f * l));
      for (int i = 0; i < 6; ++i) {
        z(i) += gauss_legendre(
            [&](double s) {
              const Vec3 b = s * l.head<3>() + l.tail<3>();
              const Vec3 w = Q_u * b / std::sqrt(b.dot(Q_u * b));
              return i < 3 ? s * w(i) : w(i - 3);
            },
            0.0, tau, 400);
      }
      for (const double alpha : {0.999, 1.001}) {
        Vec6 y = reach.center(k);  // build x with y = Phi x = q_z + alpha z
        const Vec6 q_z = (Vec6() << y.head<3>() + tau * y.tail<3>(), y.tail<3>()).finished();
        const Vec6 yz = q_z + alpha * z;
        const Vec6 x = (Vec6() << yz.head<3>() - tau * yz.tail<3>(), yz.tail<3>()).finished();
        if (alpha < 1.0) {
          EXPECT_TRUE(reach.contains(k, x)) << "k=" << k << " j=" << j;
        } else {
          ++tested;
          excluded += reach.contains(k, x) ? 0 : 1;
        }
      }
    }
  }
  // The tight ellipsoid along l touches Z at z(l); only the constant-weight regime (<= 1e-4 looser)
  // may keep a 1.001-scaled point inside.
  EXPECT_GE(excluded, tested * 95 / 100);
}

TEST(ExactBackwardCheck, BracketsTheGaugeOfExactBoundaryPoints) {
  const Config c = thesis_config(Vec3(0.1, 0.0, 0.0), (Vec6() << 1.0, 0.0, 0.0, 0.5, 0.0, 0.0).finished());
  BackwardReachOptions opt;
  opt.steps = 10;
  const ExactBackwardCheck exact(c.target, c.input, opt);
  const Mat6& Q_f = c.target.shape();
  const Mat3& Q_u = c.input.shape();
  std::mt19937_64 rng(14);
  int reachable = 0;
  int unreachable = 0;
  for (int trial = 0; trial < 150; ++trial) {
    const int k = 1 + trial % opt.steps;
    const double tau = exact.time_to_go(k);
    const Vec6 l = random_unit6(rng);
    Vec6 z = Q_f * l / std::sqrt(l.dot(Q_f * l));
    for (int i = 0; i < 6; ++i) {
      z(i) += gauss_legendre(
          [&](double s) {
            const Vec3 b = s * l.head<3>() + l.tail<3>();
            const Vec3 w = Q_u * b / std::sqrt(b.dot(Q_u * b));
            return i < 3 ? s * w(i) : w(i - 3);
          },
          0.0, tau, 400);
    }
    const Vec3 qu = c.input.center();
    const Vec6 q_z = c.target.center() - (Vec6() << 0.5 * tau * tau * qu, tau * qu).finished();
    for (const double alpha : {0.5, 0.98, 1.02, 1.7}) {
      const Vec6 yz = q_z + alpha * z;  // gauge exactly alpha
      const Vec6 x = (Vec6() << yz.head<3>() - tau * yz.tail<3>(), yz.tail<3>()).finished();
      const GaugeResult g = exact.gauge(k, x, c.target.center(), /*stop_at_verdict=*/false, 1e-8, 200);
      EXPECT_LE(g.gauge_lower, alpha * (1.0 + 1e-7)) << "k=" << k << " alpha=" << alpha;
      EXPECT_GE(g.gauge_upper, alpha * (1.0 - 1e-7)) << "k=" << k << " alpha=" << alpha;
      const GaugeResult v = exact.gauge(k, x);
      if (alpha < 1.0) {
        EXPECT_NE(v.verdict, ReachVerdict::kUnreachable);
        reachable += v.verdict == ReachVerdict::kReachable ? 1 : 0;
      } else {
        EXPECT_NE(v.verdict, ReachVerdict::kReachable);
        unreachable += v.verdict == ReachVerdict::kUnreachable ? 1 : 0;
      }
    }
  }
  // The bracket decides almost every case 2 % away from the boundary.
  EXPECT_GE(reachable, 290);
  EXPECT_GE(unreachable, 290);
}

TEST(BackwardReach, OnlineCallsAllocateNothing) {
  const Config c = thesis_config();
  BackwardReachOptions opt;
  opt.steps = 12;
  opt.direction_count = 100;
  const BackwardReach reach(c.target, c.input, opt);
  const ExactBackwardCheck exact(c.target, c.input, opt);
  const Vec6 inside = (Vec6() << 0.2, 0.1, 0.0, 0.0, 0.0, 0.0).finished();
  const Vec6 far = (Vec6() << 30.0, 0.0, 0.0, 0.0, 0.0, 0.0).finished();
  const Vec6 near = (Vec6() << 2.5, 0.0, 0.0, -1.0, 0.0, 0.0).finished();
  int sink = 0;
  double dsink = 0.0;
  {
    testing::AllocationScope scope;
    for (const Vec6& x : {inside, far, near}) {
      sink += reach.first_reaching_step(x);
      sink += reach.contains(5, x) ? 1 : 0;
      dsink += reach.max_normalized_distance(7, x, c.target.center());
      sink += exact.first_reaching_step(x);
      dsink += exact.gauge(6, x, c.target.center(), false).gauge_upper;
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(reach.first_reaching_step(inside), 0);
  EXPECT_EQ(reach.first_reaching_step(far), -1);
  EXPECT_EQ(exact.first_reaching_step(far), -1);
  EXPECT_GT(reach.first_reaching_step(near), 0);
  EXPECT_TRUE(std::isfinite(dsink));
  (void)sink;
}

TEST(BackwardReach, NonFiniteStateIsConservativelyReachable) {
  const Config c = thesis_config();
  BackwardReachOptions opt;
  opt.steps = 3;
  opt.direction_count = 10;
  const BackwardReach reach(c.target, c.input, opt);
  Vec6 x = Vec6::Zero();
  x(2) = std::nan("");
  EXPECT_EQ(reach.first_reaching_step(x), 0);
  EXPECT_TRUE(reach.contains(2, x));
  EXPECT_FALSE(reach.contains(-1, Vec6::Zero()));
  EXPECT_FALSE(reach.contains(4, Vec6::Zero()));
}

template <typename F>
void expect_invalid(F&& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one naming " << field;
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(BackwardReach, BadSetupThrowsNamingTheField) {
  const Config c = thesis_config();
  BackwardReachOptions ok;
  ok.steps = 2;
  ok.direction_count = 4;
  Ellipsoid6 nan_target;
  Vec6 q = Vec6::Zero();
  q(3) = std::nan("");
  nan_target.set_unchecked(q, c.target.shape());
  expect_invalid([&] { BackwardReach r(nan_target, c.input, ok); }, "target.center");
  Ellipsoid6 non_psd;
  Mat6 Q = c.target.shape();
  Q(0, 0) = -1.0;
  non_psd.set_unchecked(Vec6::Zero(), Q);
  expect_invalid([&] { BackwardReach r(non_psd, c.input, ok); }, "target.shape");
  Ellipsoid3 bad_input;
  Mat3 Qu = c.input.shape();
  Qu(0, 1) = 5.0;  // asymmetric
  bad_input.set_unchecked(Vec3::Zero(), Qu);
  expect_invalid([&] { BackwardReach r(c.target, bad_input, ok); }, "input.shape");
  Ellipsoid3 inf_input;
  inf_input.set_unchecked(Vec3(0.0, std::numeric_limits<double>::infinity(), 0.0), c.input.shape());
  expect_invalid([&] { ExactBackwardCheck r(c.target, inf_input, ok); }, "input.center");
  for (const double h : {0.0, -1.0, std::nan("")}) {
    BackwardReachOptions o = ok;
    o.horizon = h;
    expect_invalid([&] { BackwardReach r(c.target, c.input, o); }, "horizon");
  }
  BackwardReachOptions o = ok;
  o.direction_count = 0;
  expect_invalid([&] { BackwardReach r(c.target, c.input, o); }, "direction_count");
  o = ok;
  o.steps = 0;
  expect_invalid([&] { BackwardReach r(c.target, c.input, o); }, "steps");
  expect_invalid([&] { (void)unit_sphere_directions(0, 1); }, "direction_count");
}

TEST(BackwardReach, DegenerateShapesStayExternalAndFinite) {
  // A flat target (no extent in z, no velocity spread in y) and an input set without y authority.
  Mat6 Qf = Mat6::Zero();
  Qf.diagonal() << 0.3, 0.3, 0.0, 4.0, 0.0, 4.0;
  Mat3 Qu = Mat3::Zero();
  Qu.diagonal() << 4.0, 0.0, 4.0;
  const Ellipsoid6 target(Vec6::Zero(), Qf);
  const Ellipsoid3 input(Vec3::Zero(), Qu);
  BackwardReachOptions opt;
  opt.steps = 6;
  opt.direction_count = 120;
  const BackwardReach reach(target, input, opt);
  const double dt = opt.horizon / opt.steps;
  std::mt19937_64 rng(15);
  for (int n = 0; n < 500; ++n) {
    const int k = 1 + n % opt.steps;
    Vec6 x = target.center() + target.cholesky_factor() * random_in_unit_ball<6>(rng, true);
    x(2) = 0.0;  // exactly on the flat target
    x(4) = 0.0;
    for (int i = 0; i < k; ++i) {
      Vec3 u = random_input(rng, input, true);
      u(1) = 0.0;
      x = DoubleIntegrator::A_d(-dt) * (x - DoubleIntegrator::B_d(dt) * u);
    }
    const double m = reach.max_normalized_distance(k, x, target.center());
    EXPECT_TRUE(std::isfinite(m));
    EXPECT_LE(m, 1.0 + 1e-9);
  }
  // y is frozen (no y velocity in the target, no y input): y = 1 m cannot reach |y| <= sqrt(0.3) m.
  EXPECT_EQ(reach.first_reaching_step((Vec6() << 0.0, 1.0, 0.0, 0.0, 0.0, 0.0).finished()), -1);
  EXPECT_GE(reach.first_reaching_step((Vec6() << 0.0, 0.0, 0.5, 0.0, 0.0, 0.0).finished()), 1);
}

}  // namespace
}  // namespace safeteleop::reach
