// BROD (Ch. 4.2): undesirable set (4.12)-(4.13) and App. C.2, soundness of "cannot reach" against
// >= 1e5 sampled admissible input sequences, non-conservatism, agreement with the exact gauge check,
// allocation-free selection and setup validation.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/reach/brod.hpp"

namespace safeteleop::reach {
namespace {

using geometry::Ellipsoid3;
using geometry::Ellipsoid6;

Mat3 diag3(const Vec3& d) { return d.asDiagonal().toDenseMatrix(); }

// Loewner-John ellipsoid of an axis-aligned box (analytic): E(c, 3 diag(half^2)).
Ellipsoid3 box_ellipsoid(const Vec3& center, const Vec3& half) {
  return Ellipsoid3(center, 3.0 * diag3(half.cwiseAbs2()));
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

// Independent membership oracle for the undesirable set: (x - q)^T Q^-1 (x - q) <= 1 via LDLT.
bool in_ellipsoid(const Ellipsoid6& e, const Vec6& x) {
  const Vec6 d = x - e.center();
  return d.dot(e.shape().ldlt().solve(d)) <= 1.0;
}

// Thesis experiment (Ch. 4.5): input box b_u = [2, 0.3, 2], velocity box b_v = [1.5, 0.3, 1.5],
// 1.5 s horizon, eps = 0.04; three obstacles of different shapes.
struct Scene {
  Ellipsoid3 input = box_ellipsoid(Vec3::Zero(), Vec3(2.0, 0.3, 2.0));
  Ellipsoid3 velocity = box_ellipsoid(Vec3::Zero(), Vec3(1.5, 0.3, 1.5));
  std::vector<Ellipsoid3> obstacles{box_ellipsoid(Vec3(2.0, 0.8, 0.5), Vec3(0.4, 0.4, 0.7)),
                                    box_ellipsoid(Vec3(2.0, -0.9, 0.5), Vec3(0.3, 0.3, 0.7)),
                                    box_ellipsoid(Vec3(3.5, 0.0, 0.5), Vec3(0.5, 0.25, 0.7))};
};

BrodOptions thesis_options(int steps = 45, int directions = 1120) {
  BrodOptions o;
  o.epsilon = 0.04;
  o.reach.horizon = 1.5;
  o.reach.steps = steps;
  o.reach.direction_count = directions;
  return o;
}

// Samples states around the obstacles: positions in [-1, 5] x [-2.5, 2.5] x [-0.5, 1.5], velocities in
// the velocity box.
Vec6 sample_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> px(-1.0, 5.0), py(-2.5, 2.5), pz(-0.5, 1.5);
  std::uniform_real_distribution<double> vx(-1.5, 1.5), vy(-0.3, 0.3), vz(-1.5, 1.5);
  Vec6 x;
  x << px(rng), py(rng), pz(rng), vx(rng), vy(rng), vz(rng);
  return x;
}

// Simulates x[i+1] = A_d x[i] + B_d u[i] under an input policy and returns the first step at which
// x is in the undesirable set, or -1.
template <typename Policy>
int first_hit(const Vec6& x0, const Ellipsoid6& target, int steps, double dt, Policy&& policy) {
  Vec6 x = x0;
  if (in_ellipsoid(target, x)) return 0;
  const Mat6 Ad = DoubleIntegrator::A_d(dt);
  const Mat63 Bd = DoubleIntegrator::B_d(dt);
  for (int i = 0; i < steps; ++i) {
    x = Ad * x + Bd * policy(i, x);
    if (in_ellipsoid(target, x)) return i + 1;
  }
  return -1;
}

// Support point of the input ellipsoid in direction g (bang-bang extreme).
Vec3 input_extreme(const Ellipsoid3& U, const Vec3& g) {
  const double n = std::sqrt(g.dot(U.shape() * g));
  return n > 0.0 ? Vec3(U.center() + U.shape() * g / n) : U.center();
}

struct Attack {
  int sequences = 0;
  int hits = 0;
};

// A battery of admissible input sequences aimed at obstacle i from state x: random piecewise
// constant inside / on the boundary of the input ellipsoid, bang-bang towards the obstacle (from the
// current and from the drift-predicted position), and the extremal (bang-bang) control of the exact
// check's best direction for every step, which is the control that gets closest to the target.
Attack attack(const Vec6& x, const Ellipsoid6& target, const Ellipsoid3& input,
              const ExactBackwardCheck& exact, int steps, double dt, int random_sequences,
              std::mt19937_64& rng) {
  Attack a;
  const auto count = [&](int hit) {
    ++a.sequences;
    a.hits += hit >= 0 ? 1 : 0;
  };
  const Mat3 Lu = input.cholesky_factor();
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int r = 0; r < random_sequences; ++r) {
    const bool surface = r % 2 == 1;
    count(first_hit(x, target, steps, dt, [&](int, const Vec6&) {
      return Vec3(input.center() + Lu * random_in_unit_ball<3>(rng, surface));
    }));
  }
  const Vec3 q_pf = target.center().head<3>();
  for (int variant = 0; variant < 6; ++variant) {
    const double lead = variant * 0.25;  // aim from the position predicted `lead` s ahead
    count(first_hit(x, target, steps, dt, [&](int, const Vec6& s) {
      return input_extreme(input, q_pf - (s.head<3>() + lead * s.tail<3>()));
    }));
  }
  for (int k = 1; k <= steps; k += 2) {
    const GaugeResult g = exact.gauge(k, x, target.center(), false, 1e-6, 40);
    const Vec6 l = g.direction;
    if (l.squaredNorm() == 0.0) continue;
    count(first_hit(x, target, k, dt, [&](int i, const Vec6&) {
      const double s = (k - i - 0.5) * dt;  // time-to-go at the middle of interval i
      const Vec3 b = s * l.head<3>() + l.tail<3>();
      return input_extreme(input, -b);
    }));
  }
  (void)U;
  return a;
}

// ------------------------------------------------------------------------------------------------
TEST(UndesirableSet, MatchesEquations412And413) {
  const Ellipsoid3 obstacle = box_ellipsoid(Vec3(1.0, 2.0, 0.5), Vec3(0.5, 0.4, 0.7));
  const Ellipsoid3 velocity = box_ellipsoid(Vec3(0.1, 0.0, 0.0), Vec3(1.5, 0.3, 1.5));
  const Ellipsoid6 X = undesirable_set(obstacle, velocity, 0.04);
  EXPECT_EQ(X.center().head<3>(), obstacle.center());
  EXPECT_EQ(X.center().tail<3>(), velocity.center());
  EXPECT_TRUE((X.shape().topLeftCorner<3, 3>().isApprox(obstacle.shape() / 0.96, 1e-15)));
  EXPECT_TRUE((X.shape().bottomRightCorner<3, 3>().isApprox(velocity.shape() / 0.04, 1e-15)));
  EXPECT_EQ((X.shape().topRightCorner<3, 3>().norm()), 0.0);
}

// App. C.2: obstacle x velocity set is inside the undesirable set, for the ellipsoids and hence for
// the boxes they cover (corners of both boxes included); and the set is not much larger: points with
// p on the obstacle ellipsoid pushed 3 % outward and v at the centre are outside.
TEST(UndesirableSet, ContainsObstacleTimesVelocitySetAppendixC2) {
  std::mt19937_64 rng(21);
  const Vec3 o_half(0.5, 0.4, 0.7), v_half(1.5, 0.3, 1.5);
  const Ellipsoid3 obstacle = box_ellipsoid(Vec3(1.0, 2.0, 0.5), o_half);
  const Ellipsoid3 velocity = box_ellipsoid(Vec3::Zero(), v_half);
  for (const double eps : {0.04, 0.3, 0.9}) {
    const Ellipsoid6 X = undesirable_set(obstacle, velocity, eps);
    for (int n = 0; n < 20000; ++n) {
      const bool surface = n % 2 == 0;
      Vec6 x;
      x << obstacle.center() + obstacle.cholesky_factor() * random_in_unit_ball<3>(rng, surface),
          velocity.center() + velocity.cholesky_factor() * random_in_unit_ball<3>(rng, surface);
      EXPECT_TRUE(X.contains(x, 1e-12)) << "eps=" << eps;
    }
    for (int corner = 0; corner < 64; ++corner) {
      Vec6 x;
      for (int i = 0; i < 3; ++i) {
        x(i) = obstacle.center()(i) + ((corner >> i) & 1 ? 1.0 : -1.0) * o_half(i);
        x(3 + i) = ((corner >> (3 + i)) & 1 ? 1.0 : -1.0) * v_half(i);
      }
      EXPECT_TRUE(X.contains(x, 1e-12));
    }
    for (int n = 0; n < 1000; ++n) {
      Vec6 x;
      x << obstacle.center() +
               1.03 / std::sqrt(1.0 - eps) * obstacle.cholesky_factor() * random_in_unit_ball<3>(rng, true),
          velocity.center();
      EXPECT_FALSE(X.contains(x, 0.0));
    }
  }
}

// Soundness: a state declared unable to reach an obstacle never reaches its undesirable set at any
// sample time of the horizon under >= 1e5 sampled admissible input sequences; and the attack is strong
// enough to hit from most states the exact check calls reachable (the test can fail).
TEST(Brod, StatesDeclaredSafeNeverReachUnderSampledAdmissibleInputs) {
  const Scene scene;
  const BrodOptions opt = thesis_options();
  const BrodSelector brod(scene.obstacles, scene.velocity, scene.input, opt);
  ASSERT_EQ(brod.shape_count(), 3u);
  std::vector<ExactBackwardCheck> exact;
  for (std::size_t i = 0; i < brod.obstacle_count(); ++i) {
    exact.emplace_back(brod.undesirable(i), scene.input, opt.reach);
  }
  const double dt = opt.reach.horizon / opt.reach.steps;
  std::mt19937_64 rng(22);
  std::vector<int> first(brod.obstacle_count());
  int safe_pairs = 0, dangerous_pairs = 0, dangerous_hit = 0, exact_reachable = 0, exact_reachable_hit = 0;
  long sequences = 0;
  const int states = 900;
  for (int n = 0; n < states; ++n) {
    const Vec6 x = sample_state(rng);
    const BrodResult r = brod.select(x, first);
    ASSERT_EQ(r.status, BrodStatus::kOk);
    for (std::size_t i = 0; i < brod.obstacle_count(); ++i) {
      const Ellipsoid6 target = brod.undesirable(i);
      if (first[i] < 0) {
        ++safe_pairs;
        const Attack a = attack(x, target, scene.input, exact[i], opt.reach.steps, dt, 40, rng);
        sequences += a.sequences;
        EXPECT_EQ(a.hits, 0) << "state declared safe reaches obstacle " << i << ": x=" << x.transpose();
      } else {
        ++dangerous_pairs;
        const Attack a = attack(x, target, scene.input, exact[i], opt.reach.steps, dt, 4, rng);
        sequences += a.sequences;
        dangerous_hit += a.hits > 0 ? 1 : 0;
        // Strictly reachable per the exact gauge (2 % margin for the piecewise-constant attack).
        bool strictly = false;
        for (int k = 0; k <= opt.reach.steps && !strictly; ++k) {
          const GaugeResult g = exact[i].gauge(k, x, target.center(), false, 1e-6, 60);
          strictly = g.gauge_upper <= 0.98;
        }
        if (strictly) {
          ++exact_reachable;
          exact_reachable_hit += a.hits > 0 ? 1 : 0;
        }
      }
    }
  }
  EXPECT_GE(sequences, 100000);
  ASSERT_GT(safe_pairs, 300);
  ASSERT_GT(dangerous_pairs, 300);
  ASSERT_GT(exact_reachable, 100);
  EXPECT_GE(exact_reachable_hit, exact_reachable * 9 / 10);
  const double non_conservatism = static_cast<double>(dangerous_hit) / dangerous_pairs;
  EXPECT_GT(non_conservatism, 0.5);
  std::cout << "[brod soundness] sequences=" << sequences << " safe_pairs=" << safe_pairs
            << " dangerous_pairs=" << dangerous_pairs << " dangerous_with_sampled_hit=" << dangerous_hit
            << " (" << non_conservatism << ") exact_reachable(gauge<=0.98)=" << exact_reachable
            << " of_which_hit=" << exact_reachable_hit << "\n";
  RecordProperty("sequences", std::to_string(sequences));
  RecordProperty("non_conservatism", std::to_string(non_conservatism));
}

// Intersection of tight ellipsoids vs the exact gauge check: the tight test is an outer approximation,
// so it must flag every state the exact check finds reachable; report how often they disagree.
TEST(Brod, TightEllipsoidTestIsOuterToTheExactCheckAndRarelyDisagrees) {
  const Scene scene;
  for (const int directions : {1120, 140}) {
    const BrodOptions opt = thesis_options(45, directions);
    const BrodSelector brod(scene.obstacles, scene.velocity, scene.input, opt);
    std::vector<ExactBackwardCheck> exact;
    for (std::size_t i = 0; i < brod.obstacle_count(); ++i) {
      exact.emplace_back(brod.undesirable(i), scene.input, opt.reach);
    }
    std::mt19937_64 rng(23);
    int pairs = 0, tight_only = 0, exact_only = 0, undecided = 0, both = 0, steps_disagree = 0;
    for (int n = 0; n < 600; ++n) {
      const Vec6 x = sample_state(rng);
      for (std::size_t i = 0; i < brod.obstacle_count(); ++i) {
        ++pairs;
        const int tight = brod.first_reaching_step(i, x);
        int exact_first = -1;
        bool any_undecided = false;
        for (int k = 0; k <= opt.reach.steps; ++k) {
          const GaugeResult g = exact[i].gauge(k, x, brod.target_center(i), true, 1e-9, 100);
          if (g.verdict == ReachVerdict::kUndecided) any_undecided = true;
          if (g.verdict == ReachVerdict::kReachable) {
            exact_first = k;
            break;
          }
        }
        undecided += any_undecided ? 1 : 0;
        if (exact_first >= 0 && tight < 0) ++exact_only;
        if (exact_first < 0 && tight >= 0 && !any_undecided) ++tight_only;
        if (exact_first >= 0 && tight >= 0) {
          ++both;
          steps_disagree += tight != exact_first ? 1 : 0;
          EXPECT_LE(tight, exact_first);  // outer at every step
        }
      }
    }
    EXPECT_EQ(exact_only, 0) << "directions=" << directions;
    EXPECT_LE(undecided, pairs / 100);
    const double disagreement = static_cast<double>(tight_only) / pairs;
    EXPECT_LT(disagreement, directions >= 1000 ? 0.02 : 0.1) << "directions=" << directions;
    std::cout << "[brod vs exact] directions=" << directions << " pairs=" << pairs
              << " tight_dangerous_exact_safe=" << tight_only << " (" << disagreement << ") both=" << both
              << " first_step_differs=" << steps_disagree << " undecided=" << undecided << "\n";
    RecordProperty("disagreement_" + std::to_string(directions), std::to_string(disagreement));
  }
}

TEST(Brod, SharedShapesMovedObstaclesAndSelectionAgree) {
  const Scene scene;
  const BrodOptions opt = thesis_options(15, 200);
  std::vector<Ellipsoid3> twins{box_ellipsoid(Vec3(2.0, 0.8, 0.5), Vec3(0.4, 0.4, 0.7)),
                                box_ellipsoid(Vec3(-1.0, 0.0, 0.5), Vec3(0.4, 0.4, 0.7))};
  BrodSelector shared(twins, scene.velocity, scene.input, opt);
  EXPECT_EQ(shared.shape_count(), 1u);
  const std::vector<Ellipsoid3> moved{box_ellipsoid(Vec3(2.0, 0.8, 0.5), Vec3(0.4, 0.4, 0.7)),
                                      box_ellipsoid(Vec3(0.5, -1.0, 0.3), Vec3(0.4, 0.4, 0.7))};
  ASSERT_TRUE(shared.set_obstacle_center(1, Vec3(0.5, -1.0, 0.3)));
  EXPECT_FALSE(shared.set_obstacle_center(7, Vec3::Zero()));
  EXPECT_FALSE(shared.set_obstacle_center(0, Vec3(std::nan(""), 0.0, 0.0)));
  const BrodSelector rebuilt(moved, scene.velocity, scene.input, opt);
  std::mt19937_64 rng(24);
  std::vector<int> a(2), b(2);
  int dangerous = 0;
  for (int n = 0; n < 400; ++n) {
    const Vec6 x = sample_state(rng);
    const BrodResult ra = shared.select(x, a);
    const BrodResult rb = rebuilt.select(x, b);
    EXPECT_EQ(a, b);
    EXPECT_EQ(ra.dangerous_count, rb.dangerous_count);
    for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(a[i], shared.first_reaching_step(i, x));
    dangerous += ra.dangerous_count;
  }
  EXPECT_GT(dangerous, 0);
}

TEST(Brod, SelectAllocatesNothingAndReportsBadCalls) {
  const Scene scene;
  const BrodSelector brod(scene.obstacles, scene.velocity, scene.input, thesis_options(45, 1120));
  std::vector<int> first(brod.obstacle_count(), 99);
  std::vector<int> too_small(1);
  const Vec6 inside = (Vec6() << 2.0, 0.8, 0.5, 0.0, 0.0, 0.0).finished();
  const Vec6 approaching = (Vec6() << 1.0, 0.8, 0.5, 1.0, 0.0, 0.0).finished();
  const Vec6 far = (Vec6() << -20.0, 0.0, 0.0, -1.0, 0.0, 0.0).finished();
  Vec6 bad = Vec6::Zero();
  bad(4) = std::numeric_limits<double>::infinity();
  BrodResult r_inside, r_approach, r_far, r_bad, r_small;
  {
    testing::AllocationScope scope;
    r_inside = brod.select(inside, first);
    EXPECT_EQ(first[0], 0);
    r_approach = brod.select(approaching, first);
    EXPECT_GT(first[0], 0);
    r_far = brod.select(far, first);
    r_small = brod.select(far, too_small);
    r_bad = brod.select(bad, first);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(r_inside.status, BrodStatus::kOk);
  EXPECT_GE(r_inside.dangerous_count, 1);
  EXPECT_GE(r_approach.dangerous_count, 1);
  EXPECT_EQ(r_far.dangerous_count, 0);
  EXPECT_EQ(r_small.status, BrodStatus::kOutputTooSmall);
  EXPECT_EQ(r_bad.status, BrodStatus::kNonFiniteState);
  EXPECT_EQ(r_bad.dangerous_count, 3);
  for (const int f : first) EXPECT_EQ(f, 0);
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

TEST(Brod, BadSetupThrowsNamingTheField) {
  const Scene scene;
  BrodOptions ok = thesis_options(2, 4);
  for (const double eps : {0.0, 1.0, -0.1, 1.5, std::nan("")}) {
    expect_invalid([&] { (void)undesirable_set(scene.obstacles[0], scene.velocity, eps); }, "epsilon");
    BrodOptions o = ok;
    o.epsilon = eps;
    expect_invalid([&] { BrodSelector b(scene.obstacles, scene.velocity, scene.input, o); }, "epsilon");
  }
  std::vector<Ellipsoid3> obstacles = scene.obstacles;
  Mat3 Q = obstacles[1].shape();
  Q(2, 2) = -0.5;
  obstacles[1].set_unchecked(obstacles[1].center(), Q);
  expect_invalid([&] { BrodSelector b(obstacles, scene.velocity, scene.input, ok); }, "obstacles[1].shape");
  obstacles = scene.obstacles;
  obstacles[2].set_unchecked(Vec3(0.0, std::nan(""), 0.0), obstacles[2].shape());
  expect_invalid([&] { BrodSelector b(obstacles, scene.velocity, scene.input, ok); }, "obstacles[2].center");
  Ellipsoid3 bad_v;
  bad_v.set_unchecked(Vec3::Zero(), Mat3::Constant(std::nan("")));
  expect_invalid([&] { BrodSelector b(scene.obstacles, bad_v, scene.input, ok); }, "velocity.shape");
  expect_invalid([&] { (void)undesirable_set(scene.obstacles[0], bad_v, 0.04); }, "velocity.shape");
  expect_invalid([&] { BrodSelector b(scene.obstacles, scene.velocity, bad_v, ok); }, "input.shape");
  BrodOptions o = ok;
  o.reach.horizon = 0.0;
  expect_invalid([&] { BrodSelector b(scene.obstacles, scene.velocity, scene.input, o); }, "horizon");
  o = ok;
  o.reach.direction_count = 0;
  expect_invalid([&] { BrodSelector b(scene.obstacles, scene.velocity, scene.input, o); }, "direction_count");
}

}  // namespace
}  // namespace safeteleop::reach
