// Forward reach sets (6.12)-(6.14), Algorithm 2 (5.2)-(5.5): Monte Carlo containment of sampled
// trajectories (1e5 per configuration), tightness against the exact support function of the reach set,
// continuous form containing the discrete one's samples, online update exactness and allocation-freedom.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/reach/forward.hpp"

namespace safeteleop::reach {
namespace {

using geometry::Ellipsoid3;
using geometry::Ellipsoid6;

template <int N>
Vec<N> random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = g(rng);
  return v.normalized();
}

template <int N>
Mat<N, N> psd_factor(const Mat<N, N>& Q) {
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Q);
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

template <int N>
Vec<N> sample_in(const Vec<N>& q, const Mat<N, N>& F, bool surface, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = surface ? 1.0 : std::pow(u(rng), 1.0 / N);
  return q + F * (r * random_unit<N>(rng));
}

/// (x-q)' Q^+ (x-q) with a flat-direction check (independent of Ellipsoid::contains).
template <int N>
struct Membership {
  Membership(const Vec<N>& center, const Mat<N, N>& Q) : q(center) {
    const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Q);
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

// Experiment-like data: Löwner-John ellipsoid of the input box |u| <= b_u = (2, 0.5, 2) m/s^2 is
// E(0, 3 diag(b_u^2)) (the John ellipsoid of a box is sqrt(n) times its inscribed ellipsoid).
Mat3 input_shape() { return (3.0 * Vec3(4.0, 0.25, 4.0)).asDiagonal(); }
const Vec3 kInputCenter(0.4, -0.1, 0.2);
const Vec6 kX0 = (Vec6() << 0.3, -0.2, 1.0, 0.5, 0.1, -0.2).finished();
Mat6 initial_shape() {
  return (Vec6() << 0.05 * 0.05, 0.04 * 0.04, 0.05 * 0.05, 0.1 * 0.1, 0.08 * 0.08, 0.1 * 0.1)
      .finished()
      .asDiagonal();
}

/// Exact support function (centred) of the ZOH reach set at step k:
/// h(l) = sqrt(l'A^k Q0 A^k' l) + sum_i sqrt(l'A^i B Q_u B'A^i' l).
double exact_support_discrete(const Mat6& Q0, const Mat3& Qu, double Ts, int k, const Vec6& l) {
  const Mat6 A = DoubleIntegrator::A_d(Ts);
  const Mat63 B = DoubleIntegrator::B_d(Ts);
  Vec6 li = l;  // (A^i)' l
  double h = 0.0;
  for (int i = 0; i < k; ++i) {
    const Vec3 b = B.transpose() * li;
    h += std::sqrt(b.dot(Qu * b));
    li = A.transpose() * li;
  }
  return h + std::sqrt(std::max(0.0, li.dot(Q0 * li)));
}

/// Exact support (centred) of the continuous-time reach set at t: sqrt(l'Phi Q0 Phi' l) +
/// int_0^t sqrt((s l_p + l_v)' Q_u (s l_p + l_v)) ds, by composite Simpson with 4000 intervals.
double exact_support_continuous(const Mat6& Q0, const Mat3& Qu, double t, const Vec6& l) {
  const Mat6 Phi = DoubleIntegrator::A_d(t);
  const Vec6 lt = Phi.transpose() * l;
  const Vec3 lp = l.head<3>(), lv = l.tail<3>();
  auto f = [&](double s) {
    const Vec3 b = s * lp + lv;
    return std::sqrt(b.dot(Qu * b));
  };
  const int n = 4000;
  const double h = t / n;
  double sum = f(0.0) + f(t);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(i * h);
  return std::sqrt(std::max(0.0, lt.dot(Q0 * lt))) + sum * h / 3.0;
}

struct Config {
  ForwardForm form;
  bool point_initial_set;
  const char* name;
};

class ForwardContainment : public ::testing::TestWithParam<Config> {};

// 1e5 sampled trajectories per configuration; each input sequence is one of: random extreme points of
// the input ellipsoid at every step, one constant extreme point (bang), random interior points, mixed.
// For the continuous form, half of the trajectories switch the input 4 times per sample interval (an
// admissible continuous-time input the ZOH model cannot produce).
// vol(E_position) / vol(hull of the samples) at k = N, measured (seed 1234): discrete point 3.40,
// discrete ellipsoid 2.44, continuous point 1.56, continuous ellipsoid 1.77. The bound sits above the
// worst; the John bound for a symmetric set in R^3 would allow 3^(3/2) = 5.2.
constexpr double kMaxVolumeRatio = 4.0;

TEST_P(ForwardContainment, EverySampledStateIsInsideItsStepEllipsoid) {
  const Config cfg = GetParam();
  ForwardReachOptions opt;
  opt.Ts = 0.0375;
  opt.N = 20;
  opt.form = cfg.form;
  const Mat6 Q0 = cfg.point_initial_set ? Mat6::Zero() : initial_shape();
  const ForwardReach reach(opt, input_shape(), Q0);
  auto sets = reach.make_sets();
  ASSERT_EQ(reach.update(kX0, kInputCenter, sets), ReachStatus::kOk);

  std::vector<Membership<6>> inside;
  std::vector<Membership<3>> inside_position;
  for (int k = 0; k <= opt.N; ++k) {
    inside.emplace_back(sets.center(k), reach.shape(k));
    const auto pe = reach.position_ellipsoid(sets, k);
    inside_position.emplace_back(pe.center(), pe.shape());
  }
  const Mat3 Fu = psd_factor<3>(input_shape());
  const Mat6 F0 = psd_factor<6>(Q0);
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> unif(0.0, 1.0);
  const int trajectories = 100000;
  const int sub = (cfg.form == ForwardForm::kContinuous) ? 4 : 1;
  // Tightness: max over samples of l'(x - q) in fixed directions, per reported step.
  const std::array<int, 3> report_steps{5, 10, 20};
  std::vector<Vec6> dirs;
  for (int i = 0; i < 200; ++i) dirs.push_back(random_unit<6>(rng));
  std::vector<double> sample_max(report_steps.size() * dirs.size(), 0.0);
  std::vector<Vec3> hull_points;  // positions at step N of every 20th trajectory (volume vs sampled hull)
  double worst = 0.0, worst_position = 0.0;
  for (int t = 0; t < trajectories; ++t) {
    const int kind = t % 4;
    Vec6 x = sample_in<6>(kX0, F0, t % 3 == 0, rng);
    const Vec3 bang = sample_in<3>(kInputCenter, Fu, true, rng);
    const bool fine = (cfg.form == ForwardForm::kContinuous) && (t % 2 == 1);
    for (int k = 0; k < opt.N; ++k) {
      const int pieces = fine ? sub : 1;
      for (int j = 0; j < pieces; ++j) {
        Vec3 u;
        if (kind == 0) {
          u = sample_in<3>(kInputCenter, Fu, true, rng);
        } else if (kind == 1) {
          u = bang;
        } else if (kind == 2) {
          u = sample_in<3>(kInputCenter, Fu, false, rng);
        } else {
          u = sample_in<3>(kInputCenter, Fu, unif(rng) < 0.5, rng);
        }
        x = DoubleIntegrator::step(x, u, opt.Ts / pieces);
      }
      const int step = k + 1;
      if (step == opt.N && t % 20 <= 1)
        hull_points.push_back(x.head<3>());  // random and constant-bang inputs
      worst = std::max(worst, inside[static_cast<std::size_t>(step)].measure(x));
      worst_position =
          std::max(worst_position, inside_position[static_cast<std::size_t>(step)].measure(x.head<3>()));
      for (std::size_t r = 0; r < report_steps.size(); ++r) {
        if (report_steps[r] != step) continue;
        for (std::size_t d = 0; d < dirs.size(); ++d) {
          auto& m = sample_max[r * dirs.size() + d];
          m = std::max(m, dirs[d].dot(x - sets.center(step)));
        }
      }
    }
  }
  EXPECT_LE(worst, 1.0 + 1e-9) << cfg.name;
  EXPECT_LE(worst_position, 1.0 + 1e-9) << cfg.name;

  // Not loose, by volume: the position ellipsoid of step N against the convex hull of 10000 sampled
  // positions (every 20th random-extreme and every 20th constant-bang trajectory, which reach the set's
  // boundary; inside the true reach set, so the hull under-estimates it), vol(hull) / vol(E) by
  // 20000 uniform points of E tested against the hull's H-form.
  {
    const geometry::Polytope hull = geometry::Polytope::from_vertices(std::span<const Vec3>(hull_points));
    const auto pe = reach.position_ellipsoid(sets, opt.N);
    const Mat3 L = psd_factor<3>(pe.shape());
    int in_hull = 0;
    const int n_mc = 20000;
    for (int i = 0; i < n_mc; ++i)
      in_hull += hull.contains(sample_in<3>(pe.center(), L, false, rng), 0.0) ? 1 : 0;
    const double ratio = static_cast<double>(n_mc) / std::max(1, in_hull);  // vol(E) / vol(hull)
    std::cout << "[forward " << cfg.name << "] k=" << opt.N << " vol(E_position) / vol(sampled hull) "
              << ratio << " (" << hull_points.size() << " hull points)\n";
    EXPECT_GE(ratio, 1.0) << cfg.name;  // the hull lies inside E (containment above)
    EXPECT_LE(ratio, kMaxVolumeRatio) << cfg.name;
  }

  // Report tightness: ellipsoid support vs (a) the max over samples, (b) the exact support of the set.
  for (std::size_t r = 0; r < report_steps.size(); ++r) {
    const int k = report_steps[r];
    double ratio_samples_mean = 0.0, ratio_exact_max = 0.0, ratio_exact_min = 1e300, ratio_exact_mean = 0.0;
    for (std::size_t d = 0; d < dirs.size(); ++d) {
      const Vec6& l = dirs[d];
      const double h = std::sqrt(l.dot(reach.shape(k) * l));
      const double exact = cfg.form == ForwardForm::kDiscrete
                               ? exact_support_discrete(Q0, input_shape(), opt.Ts, k, l)
                               : exact_support_continuous(Q0, input_shape(), k * opt.Ts, l);
      ratio_samples_mean += h / sample_max[r * dirs.size() + d] / dirs.size();
      ratio_exact_mean += h / exact / dirs.size();
      ratio_exact_max = std::max(ratio_exact_max, h / exact);
      ratio_exact_min = std::min(ratio_exact_min, h / exact);
    }
    // Outer: never below the exact support. Not loose: within the John bound sqrt(n) for symmetric sets.
    EXPECT_GE(ratio_exact_min, 1.0 - 1e-9) << cfg.name << " k=" << k;
    EXPECT_LE(ratio_exact_max, std::sqrt(6.0)) << cfg.name << " k=" << k;
    std::cout << "[forward " << cfg.name << "] k=" << k << " h_E/h_exact mean " << ratio_exact_mean << " max "
              << ratio_exact_max << "; h_E/max_samples mean " << ratio_samples_mean << "\n";
  }
}

INSTANTIATE_TEST_SUITE_P(Forms, ForwardContainment,
                         ::testing::Values(Config{ForwardForm::kDiscrete, true, "discrete_point"},
                                           Config{ForwardForm::kDiscrete, false, "discrete_ellipsoid"},
                                           Config{ForwardForm::kContinuous, true, "continuous_point"},
                                           Config{ForwardForm::kContinuous, false, "continuous_ellipsoid"}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(ForwardReach, ContinuousSetContainsTheDiscreteOnesSamplesAndExactSupport) {
  ForwardReachOptions opt;
  opt.N = 30;
  ForwardReachOptions copt = opt;
  copt.form = ForwardForm::kContinuous;
  const ForwardReach discrete(opt, input_shape(), initial_shape());
  const ForwardReach continuous(copt, input_shape(), initial_shape());
  std::mt19937_64 rng(77);
  for (int k = 1; k <= opt.N; ++k) {
    for (int d = 0; d < 500; ++d) {
      const Vec6 l = random_unit<6>(rng);
      // The ZOH reach set is a subset of the continuous-time one, so the continuous ellipsoid dominates
      // the exact ZOH support function in every direction.
      ASSERT_GE(std::sqrt(l.dot(continuous.shape(k) * l)),
                exact_support_discrete(initial_shape(), input_shape(), opt.Ts, k, l) * (1 - 1e-9));
    }
  }
  // Volumes: refining the pieces of p(.) can only help (and the iteration is reported converged).
  ForwardReachOptions coarse = copt;
  coarse.subintervals = 1;
  const ForwardReach c1(coarse, input_shape(), initial_shape());
  for (int k = 1; k <= opt.N; ++k) {
    EXPECT_EQ(continuous.setup_info(k).status, geometry::MinkowskiStatus::kConverged);
    EXPECT_LE(continuous.shape(k).determinant(), c1.shape(k).determinant() * (1 + 1e-9));
  }
}

TEST(ForwardReach, PointInitialSetFirstStepIsTheExactFlatImage) {
  ForwardReachOptions opt;
  const ForwardReach reach(opt, input_shape());
  const Mat63 B = DoubleIntegrator::B_d(opt.Ts);
  EXPECT_TRUE(reach.shape(0).isZero());
  EXPECT_TRUE(reach.shape(1).isApprox(B * input_shape() * B.transpose(), 1e-14));
  EXPECT_EQ(reach.setup_info(1).status, geometry::MinkowskiStatus::kExact);
}

TEST(ForwardReach, OnlineCentresAreTheNominalTrajectory) {
  ForwardReachOptions opt;
  opt.N = 45;
  opt.Ts = 1.5 / 45;
  const ForwardReach reach(opt, input_shape(), initial_shape());
  auto sets = reach.make_sets();
  ASSERT_EQ(reach.update(kX0, kInputCenter, sets), ReachStatus::kOk);
  Vec6 x = kX0;
  for (int k = 0; k <= opt.N; ++k) {
    EXPECT_LT((sets.center(k) - x).norm(), 1e-12) << k;
    EXPECT_LT((reach.position_ellipsoid(sets, k).center() - x.head<3>()).norm(), 1e-12);
    EXPECT_EQ(reach.position_shape(k), (reach.shape(k).topLeftCorner<3, 3>()));
    x = DoubleIntegrator::step(x, kInputCenter, opt.Ts);
  }
  // Sequence form with a time-varying operator command.
  std::vector<Vec3> commands;
  for (int k = 0; k < opt.N; ++k) commands.emplace_back(std::sin(0.1 * k), 0.2, -0.1 * k);
  ASSERT_EQ(reach.update(kX0, std::span<const Vec3>(commands), sets), ReachStatus::kOk);
  x = kX0;
  for (int k = 0; k < opt.N; ++k)
    x = DoubleIntegrator::step(x, commands[static_cast<std::size_t>(k)], opt.Ts);
  EXPECT_LT((sets.center(opt.N) - x).norm(), 1e-12);
}

TEST(ForwardReach, OnlineUpdateIsAllocationFree) {
  ForwardReachOptions opt;
  opt.N = 45;
  const ForwardReach reach(opt, input_shape(), initial_shape());
  auto sets = reach.make_sets();
  const std::vector<Vec3> commands(45, kInputCenter);
  double guard = 0.0;
  {
    testing::AllocationScope scope;
    EXPECT_EQ(reach.update(kX0, kInputCenter, sets), ReachStatus::kOk);
    EXPECT_EQ(reach.update(kX0, std::span<const Vec3>(commands), sets), ReachStatus::kOk);
    for (int k = 0; k <= opt.N; ++k) {
      guard += reach.ellipsoid(sets, k).support(Vec6::Ones());
      guard += reach.position_ellipsoid(sets, k).support(Vec3::Ones());
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_TRUE(std::isfinite(guard));
}

TEST(ForwardReach, OnlineBadInputReturnsStatusAndKeepsOutput) {
  ForwardReachOptions opt;
  const ForwardReach reach(opt, input_shape());
  auto sets = reach.make_sets();
  ASSERT_EQ(reach.update(kX0, kInputCenter, sets), ReachStatus::kOk);
  const Vec6 before = sets.center(opt.N);
  Vec6 bad = kX0;
  bad(3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(reach.update(bad, kInputCenter, sets), ReachStatus::kNonFiniteInput);
  EXPECT_EQ(reach.update(kX0, Vec3::Constant(std::numeric_limits<double>::infinity()), sets),
            ReachStatus::kNonFiniteInput);
  EXPECT_EQ(sets.center(opt.N), before);
  ForwardReachSets wrong(opt.N + 1);
  EXPECT_EQ(reach.update(kX0, kInputCenter, wrong), ReachStatus::kSizeMismatch);
  const std::vector<Vec3> short_commands(3, Vec3::Zero());
  EXPECT_EQ(reach.update(kX0, std::span<const Vec3>(short_commands), sets), ReachStatus::kSizeMismatch);
}

std::string setup_error(const ForwardReachOptions& opt, const Mat3& Qu, const Mat6& Q0) {
  try {
    const ForwardReach reach(opt, Qu, Q0);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(ForwardReach, BadSetupThrowsNamingTheField) {
  const ForwardReachOptions ok;
  ForwardReachOptions o = ok;
  o.Ts = 0.0;
  EXPECT_NE(setup_error(o, input_shape(), Mat6::Zero()).find("Ts"), std::string::npos);
  o.Ts = -0.1;
  EXPECT_NE(setup_error(o, input_shape(), Mat6::Zero()).find("Ts"), std::string::npos);
  o = ok;
  o.N = 0;
  EXPECT_NE(setup_error(o, input_shape(), Mat6::Zero()).find("N"), std::string::npos);
  o = ok;
  o.subintervals = 0;
  EXPECT_NE(setup_error(o, input_shape(), Mat6::Zero()).find("subintervals"), std::string::npos);
  Mat3 nan_u = input_shape();
  nan_u(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(setup_error(ok, nan_u, Mat6::Zero()).find("Q_u"), std::string::npos);
  EXPECT_NE(setup_error(ok, -input_shape(), Mat6::Zero()).find("Q_u.shape"), std::string::npos);
  Mat6 indefinite = initial_shape();
  indefinite(0, 0) = -1.0;
  EXPECT_NE(setup_error(ok, input_shape(), indefinite).find("Q_0.shape"), std::string::npos);
  EXPECT_EQ(setup_error(ok, input_shape(), initial_shape()), "");
}

}  // namespace
}  // namespace safeteleop::reach
