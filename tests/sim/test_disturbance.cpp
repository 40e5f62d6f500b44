#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/sim/disturbance.hpp"

namespace st = safeteleop;
namespace sim = safeteleop::sim;
using st::geometry::Ellipsoid3;
using st::geometry::Ellipsoid6;

namespace {
Ellipsoid3 rotated_ellipsoid() {
  const st::Mat3 R = Eigen::AngleAxisd(0.6, st::Vec3(1, -1, 2).normalized()).toRotationMatrix();
  const st::Mat3 Q = R * st::Vec3(0.75, 0.19, 1.47).asDiagonal() * R.transpose();
  return Ellipsoid3(st::Vec3(0.1, -0.2, 0.05), Q);
}
/// Mahalanobis radius of x in E(q, Q), computed with an independent LU solve.
double radius(const Ellipsoid3& e, const st::Vec3& x) {
  const st::Vec3 d = x - e.center();
  return std::sqrt(d.dot(e.shape().fullPivLu().solve(d)));
}
}  // namespace

TEST(Disturbance, RandomSamplesAreUniformInsideTheEllipsoid) {
  sim::DisturbanceOptions o;
  o.model = sim::DisturbanceModel::kRandom;
  o.set = rotated_ellipsoid();
  o.seed = 42;
  sim::Disturbance w(o);
  const int n = 20000;
  int inner = 0;
  double r_max = 0.0;
  st::Vec3 mean = st::Vec3::Zero();
  for (int k = 0; k < n; ++k) {
    const st::Vec3 x = w.sample(0.0, {});
    ASSERT_TRUE(o.set.contains(x, 1e-9));
    const double r = radius(o.set, x);
    ASSERT_LE(r, 1.0 + 1e-9);
    r_max = std::max(r_max, r);
    if (r <= 0.5) ++inner;
    mean += x / n;
  }
  // Uniform in volume: P(r <= 1/2) = 1/8 (binomial std 0.0023 for n = 20000), the set is filled.
  EXPECT_NEAR(static_cast<double>(inner) / n, 0.125, 0.012);
  EXPECT_GT(r_max, 0.99);
  EXPECT_LT((mean - o.set.center()).norm(), 0.03);
}

TEST(Disturbance, WorstCaseIsTheSupportPointTowardsTheGivenDirection) {
  sim::DisturbanceOptions o;
  o.model = sim::DisturbanceModel::kWorstCase;
  o.set = rotated_ellipsoid();
  st::Vec3 dir(1.0, 0.3, -0.2);
  sim::Disturbance w(o, [&dir](double, const st::State&) { return dir; });
  std::mt19937_64 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    dir = st::Vec3(N(rng), N(rng), N(rng));
    const st::Vec3 x = w.sample(0.0, {});
    EXPECT_NEAR(radius(o.set, x), 1.0, 1e-9);           // on the boundary
    EXPECT_NEAR(dir.dot(x), o.set.support(dir), 1e-9);  // maximises dir^T w
  }
  dir.setZero();
  EXPECT_EQ(w.sample(0.0, {}), o.set.center());            // no direction -> centre
  EXPECT_THROW(sim::Disturbance{o}, st::InvalidArgument);  // worst_case without callback
}

TEST(Disturbance, NoneAndWind) {
  sim::DisturbanceOptions o;
  EXPECT_EQ(sim::Disturbance(o).sample(1.0, {}), st::Vec3::Zero());
  o.model = sim::DisturbanceModel::kWind;
  o.wind_W = st::Vec3(0.3, -0.1, 0.0);
  sim::Disturbance w(o);
  EXPECT_EQ(w.sample(0.0, {}), o.wind_W);
  EXPECT_EQ(w.sample(5.0, {}), o.wind_W);
  EXPECT_EQ(sim::parse_disturbance_model("worst_case"), sim::DisturbanceModel::kWorstCase);
  try {
    (void)sim::parse_disturbance_model("gusty");
    FAIL();
  } catch (const st::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("disturbance.model"), std::string::npos);
  }
}

TEST(Disturbance, DeterministicForASeedAndAllocationFree) {
  sim::DisturbanceOptions o;
  o.model = sim::DisturbanceModel::kRandom;
  o.set = rotated_ellipsoid();
  o.seed = 9;
  sim::Disturbance a(o), b(o);
  o.seed = 10;
  sim::Disturbance c(o);
  bool differs = false;
  st::testing::AllocationScope scope;
  for (int k = 0; k < 100; ++k) {
    const st::Vec3 xa = a.sample(0.0, {});
    ASSERT_EQ(xa, b.sample(0.0, {}));
    differs = differs || (xa != c.sample(0.0, {}));
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(differs);
  a.reset();
  b.reset();
  EXPECT_EQ(a.sample(0.0, {}), b.sample(0.0, {}));
}

TEST(SensorNoise, ObservationsStayInsideTheNoiseEllipsoid) {
  sim::SensorNoiseOptions o;
  o.enabled = true;
  st::Vec6 diag;
  diag << 0.05 * 0.05, 0.02 * 0.02, 0.03 * 0.03, 0.1 * 0.1, 0.05 * 0.05, 0.08 * 0.08;
  o.set = Ellipsoid6(st::Vec6::Zero(), diag.asDiagonal());
  o.seed = 3;
  sim::SensorNoise noise(o);
  const st::State truth{st::Vec3(1, 2, 3), st::Vec3(0.5, 0, 0)};
  double r_max = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const st::State seen = noise.observe(truth);
    const st::Vec6 n = seen.stacked() - truth.stacked();
    const double r = std::sqrt((n.array().square() / diag.array()).sum());
    ASSERT_LE(r, 1.0 + 1e-9);
    r_max = std::max(r_max, r);
  }
  EXPECT_GT(r_max, 0.95);
  o.enabled = false;
  EXPECT_EQ(sim::SensorNoise(o).observe(truth).stacked(), truth.stacked());
}

TEST(ObstacleMotion, ConstantVelocityPlusBoundedAcceleration) {
  sim::ObstacleMotionOptions o;
  o.velocity_W = st::Vec3(0.0, -0.3, 0.0);
  sim::ObstacleMotion still(o);
  for (int k = 0; k < 300; ++k) ASSERT_TRUE(still.step(1.0 / 30.0));
  EXPECT_LT((still.translation_W() - st::Vec3(0.0, -3.0, 0.0)).norm(), 1e-12);  // exactly v t

  o.acceleration_bound = st::Vec3(0.1, 0.1, 0.0);
  o.seed = 5;
  sim::ObstacleMotion m(o), m2(o);
  double t = 0.0;
  for (int k = 0; k < 300; ++k) {
    ASSERT_TRUE(m.step(1.0 / 30.0));
    ASSERT_TRUE(m2.step(1.0 / 30.0));
    t += 1.0 / 30.0;
    ASSERT_LE(m.acceleration_W().cwiseAbs().maxCoeff(), 0.1);
    // |d - v0 t| <= a_max t^2 / 2 per axis (integral of a bounded acceleration).
    const st::Vec3 dev = (m.translation_W() - o.velocity_W * t).cwiseAbs();
    for (int i = 0; i < 3; ++i) ASSERT_LE(dev(i), 0.5 * o.acceleration_bound(i) * t * t + 1e-12);
    ASSERT_EQ(m.translation_W(), m2.translation_W());  // deterministic for a seed
  }
  EXPECT_EQ(m.translation_W().z(), 0.0);
  EXPECT_GT((m.translation_W() - o.velocity_W * t).norm(), 1e-4);  // it did wander
  EXPECT_FALSE(m.step(-1.0));
  o.acceleration_bound.x() = -1.0;
  EXPECT_THROW(sim::ObstacleMotion{o}, st::InvalidArgument);
}
