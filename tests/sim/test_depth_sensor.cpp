// The simulated depth sensor (sim/depth_sensor.hpp): exact ray casting against polytopes (boxes, rotated
// hulls, flat walls, moving ones at their offset), range noise statistics, dropout, stray points, seeding,
// validation and no allocation per frame.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/sim/depth_sensor.hpp"

namespace safeteleop::sim {
namespace {

using geometry::Polytope;

DepthSensorOptions exact(int width, int height) {
  DepthSensorOptions o;
  o.width = width;
  o.height = height;
  o.range_noise = 0.0;
  o.dropout = 0.0;
  o.outlier_rate = 0.0;
  return o;
}

TEST(RayPolytope, DistancesToABoxAFlatWallAndFromInside) {
  const Polytope box = Polytope::box(Vec3(2, -1, 0), Vec3(3, 1, 2));
  EXPECT_DOUBLE_EQ(ray_polytope(Vec3(0, 0, 1), Vec3::UnitX(), box), 2.0);
  EXPECT_DOUBLE_EQ(ray_polytope(Vec3(0, 0, 1), Vec3::UnitX(), box, Vec3(0.5, 0, 0)), 2.5);
  EXPECT_TRUE(std::isinf(ray_polytope(Vec3(0, 0, 1), -Vec3::UnitX(), box)));
  EXPECT_TRUE(std::isinf(ray_polytope(Vec3(0, 0, 1), Vec3::UnitY(), box)));
  EXPECT_EQ(ray_polytope(Vec3(2.5, 0, 1), Vec3::UnitX(), box), 0.0);  // inside
  // 45 degrees onto the face x = 2: range 2 sqrt(2)
  const Vec3 d = Vec3(1, 1, 0).normalized();
  EXPECT_NEAR(ray_polytope(Vec3(0, -2, 1), d, box), 2.0 * std::numbers::sqrt2, 1e-12);
  const Polytope wall = Polytope::box(Vec3(4, -1, 0), Vec3(4, 1, 2));  // zero thickness
  EXPECT_NEAR(ray_polytope(Vec3(0, 0, 1), Vec3::UnitX(), wall), 4.0, 1e-12);
}

TEST(DepthSensor, NoiseFreePointsLieOnTheObstacleSurfaces) {
  const std::vector<Polytope> world = {
      Polytope::box(Vec3(5, -3, 0), Vec3(5.3, 3, 3)),
      Polytope::from_vertices(std::vector<Vec3>{Vec3(2, 0.5, 0), Vec3(2.4, 0.9, 0), Vec3(2.0, 1.3, 0),
                                                Vec3(2, 0.5, 2), Vec3(2.4, 0.9, 2), Vec3(2.0, 1.3, 2)}),
  };
  DepthSensor cam(exact(80, 30));
  const Vec3 p(0, 0, 1.2);
  const std::span<const Vec3> pts = cam.frame(p, world);
  ASSERT_GT(pts.size(), 1000u);
  int on_prism = 0;
  for (const Vec3& q : pts) {
    const double v0 = world[0].max_violation(q);
    const double v1 = world[1].max_violation(q);
    EXPECT_NEAR(std::min(std::abs(v0), std::abs(v1)), 0.0, 1e-9);
    EXPECT_LE(std::min(v0, v1), 1e-9);
    EXPECT_LE((q - p).norm(), cam.options().max_range + 1e-9);
    if (std::abs(v1) < 1e-9) ++on_prism;
  }
  EXPECT_GT(on_prism, 10);
}

TEST(DepthSensor, MovingObstaclesAreSeenAtTheirOffset) {
  const std::vector<Polytope> world = {Polytope::box(Vec3(3, -0.2, 0.8), Vec3(3.4, 0.2, 1.6))};
  DepthSensor cam(exact(1, 1));
  const Vec3 p(0, 0, 1.2);
  const std::vector<Vec3> offset = {Vec3(1.5, 0, 0)};
  const std::span<const Vec3> pts = cam.frame(p, world, offset);
  ASSERT_EQ(pts.size(), 1u);
  EXPECT_NEAR(pts[0].x(), 4.5, 1e-12);
  const std::vector<Vec3> away = {Vec3(0, 5, 0)};
  EXPECT_TRUE(cam.frame(p, world, away).empty());
}

TEST(DepthSensor, RangeNoiseHasTheGivenStandardDeviation) {
  const std::vector<Polytope> world = {Polytope::box(Vec3(4, -50, -50), Vec3(4.5, 50, 50))};
  DepthSensorOptions o = exact(200, 50);
  o.fov_horizontal = 0.0;  // every ray straight ahead: range 4
  o.fov_vertical = 0.0;
  o.range_noise = 0.05;
  o.seed = 3;
  DepthSensor cam(o);
  const std::span<const Vec3> pts = cam.frame(Vec3::Zero(), world);
  ASSERT_EQ(pts.size(), 10000u);
  double sum = 0.0, sq = 0.0;
  for (const Vec3& q : pts) {
    const double e = q.x() - 4.0;  // the range along +x
    sum += e;
    sq += e * e;
  }
  const double mean = sum / 1e4;
  const double sd = std::sqrt(sq / 1e4 - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4.0 * 0.05 / 100.0);  // 4 standard errors
  EXPECT_NEAR(sd, 0.05, 0.05 * 0.04);
}

TEST(DepthSensor, DropoutAndStrayPoints) {
  const std::vector<Polytope> world = {Polytope::box(Vec3(4, -50, -50), Vec3(4.5, 50, 50))};
  DepthSensorOptions o = exact(100, 100);
  o.dropout = 0.3;
  o.seed = 9;
  {
    DepthSensor cam(o);
    const double n = static_cast<double>(cam.frame(Vec3::Zero(), world).size());
    EXPECT_NEAR(n / 1e4, 0.7, 4.0 * std::sqrt(0.21 / 1e4));
  }
  o.nan_dropouts = true;
  {
    DepthSensor cam(o);
    const std::span<const Vec3> pts = cam.frame(Vec3::Zero(), world);
    EXPECT_EQ(pts.size(), 10000u);
    int nans = 0;
    for (const Vec3& q : pts) nans += q.hasNaN() ? 1 : 0;
    EXPECT_NEAR(nans / 1e4, 0.3, 4.0 * std::sqrt(0.21 / 1e4));
  }
  o.dropout = 0.0;
  o.outlier_rate = 1.0;  // every ray a stray point, at a range in [0.5, max_range], not on the wall
  {
    DepthSensor cam(o);
    const std::span<const Vec3> pts = cam.frame(Vec3::Zero(), world);
    EXPECT_EQ(pts.size(), 10000u);
    int on_wall = 0;
    for (const Vec3& q : pts) {
      EXPECT_GE(q.norm(), 0.5 - 1e-12);
      EXPECT_LE(q.norm(), o.max_range + 1e-12);
      on_wall += std::abs(world[0].max_violation(q)) < 1e-9 ? 1 : 0;
    }
    EXPECT_LT(on_wall, 10);
  }
}

TEST(DepthSensor, SeededAndTurnable) {
  const std::vector<Polytope> world = {Polytope::box(Vec3(3, -2, 0), Vec3(3.3, 2, 3))};
  DepthSensorOptions o;
  o.width = 40;
  o.height = 20;
  o.seed = 4;
  DepthSensor a(o), b(o);
  const std::span<const Vec3> pa = a.frame(Vec3(0, 0, 1), world);
  const std::vector<Vec3> first(pa.begin(), pa.end());
  const std::span<const Vec3> pb = b.frame(Vec3(0, 0, 1), world);
  ASSERT_EQ(first.size(), pb.size());
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(first[i], pb[i]);
  o.seed = 5;
  DepthSensor c(o);
  const std::span<const Vec3> pc = c.frame(Vec3(0, 0, 1), world);
  bool differs = pc.size() != first.size();
  for (std::size_t i = 0; !differs && i < first.size(); ++i) differs = !(first[i] == pc[i]);
  EXPECT_TRUE(differs);
  // turned away (yaw pi): the wall behind is not seen
  DepthSensor d(exact(40, 20));
  EXPECT_FALSE(d.frame(Vec3(0, 0, 1), world).empty());
  d.set_yaw(std::numbers::pi);
  EXPECT_TRUE(d.frame(Vec3(0, 0, 1), world).empty());
}

TEST(DepthSensor, FramesAllocateNothing) {
  const std::vector<Polytope> world = {Polytope::box(Vec3(3, -2, 0), Vec3(3.3, 2, 3)),
                                       Polytope::box(Vec3(-5, -5, -0.2), Vec3(5, 5, 0))};
  DepthSensorOptions o;
  o.nan_dropouts = true;
  DepthSensor cam(o);
  std::vector<const Polytope*> pointers = {&world[0], &world[1]};
  const std::vector<Vec3> offsets = {Vec3(0.1, 0, 0), Vec3::Zero()};
  std::size_t points = 0;
  const testing::AllocationScope a;
  for (int f = 0; f < 3; ++f) {
    cam.set_yaw(0.1 * f);
    points += cam.frame(Vec3(0, 0, 1), world, offsets).size();
    points += cam.frame(Vec3(0, 0, 1), std::span<const Polytope* const>(pointers)).size();
  }
  EXPECT_EQ(a.allocations(), 0u);
  EXPECT_GT(points, 0u);
}

TEST(DepthSensor, OptionsAreValidatedNamingTheField) {
  const auto message = [](DepthSensorOptions o) {
    try {
      DepthSensor cam(o);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  DepthSensorOptions o;
  o.width = 0;
  EXPECT_NE(message(o).find("depth.width"), std::string::npos);
  o = {};
  o.max_range = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(o).find("depth.max_range"), std::string::npos);
  o = {};
  o.dropout = -0.1;
  EXPECT_NE(message(o).find("depth.dropout"), std::string::npos);
  o = {};
  o.range_noise = -1.0;
  EXPECT_NE(message(o).find("depth.range_noise"), std::string::npos);
  o = {};
  o.fov_vertical = 4.0;
  EXPECT_NE(message(o).find("depth.fov_vertical"), std::string::npos);
  EXPECT_EQ(message(DepthSensorOptions{}), "no error");
}

}  // namespace
}  // namespace safeteleop::sim
