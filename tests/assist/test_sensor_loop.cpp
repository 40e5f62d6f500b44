// Sensor obstacles into the assistant, every cycle (issue 19, "sensor obstacles live"): a simulated depth
// camera (noise, dropouts as NaN points, speckle) sees a wall and a pillar; region::SensorObstacles turns
// each frame into obstacles that Assistant::step() gets in the same cycle, with the vehicle flown by the
// double integrator (3.28) and a pilot pushing full throttle at the wall. Checked: the whole cycle
// (SensorObstacles::update + building the list + Assistant::step) makes no heap allocation (operator new
// and malloc counted), for every method; and with the default method the vehicle never comes closer to
// the TRUE wall / pillar than its radius, nor (at the samples) to the obstacles it was given.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "closed_loop.hpp"
#include "malloc_counter.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"
#include "safeteleop/sim/depth_sensor.hpp"

namespace safeteleop::assist {
namespace {

struct SensorLoop {
  int cycles = 0;
  std::size_t allocations = 0;
  std::size_t mallocs = 0;
  double min_clearance_true = 1e300;    // distance to the true boxes − vehicle radius [m]
  double min_clearance_sensor = 1e300;  // at the samples, to the obstacles given that cycle [m]
  int max_obstacles = 0;
  long new_ids = 0;
  double final_x = 0.0;
  int non_finite = 0;
};

SensorLoop fly(Method method, int cycles) {
  const std::vector<std::pair<Vec3, Vec3>> boxes = {
      {Vec3(5.0, -3.0, 0.0), Vec3(5.3, 3.0, 3.0)},  // wall across the path
      {Vec3(2.5, 0.6, 0.0), Vec3(2.9, 1.0, 3.0)},   // pillar beside it
  };
  testing::Scene truth;
  std::vector<geometry::Polytope> world;
  for (const auto& [lo, hi] : boxes) {
    truth.add_box(lo, hi);
    world.push_back(geometry::Polytope::box(lo, hi));
  }
  sim::DepthSensorOptions cam;
  cam.width = 160;
  cam.height = 100;
  cam.dropout = 0.1;
  cam.nan_dropouts = true;
  cam.outlier_rate = 0.005;
  cam.range_noise = 0.02;
  cam.seed = 1919;
  sim::DepthSensor camera(cam);
  region::SensorObstaclesOptions so_opt;
  so_opt.max_points = cam.width * cam.height;
  region::SensorObstacles sensor(so_opt);
  Options opt;
  opt.method = method;
  opt.deadline_us = 1e9;  // deterministic
  Assistant assistant(opt);
  std::vector<Obstacle> list;
  list.reserve(static_cast<std::size_t>(so_opt.max_obstacles));
  State s = testing::at(Vec3(0.0, 0.0, 1.2));
  const double Ts = 1.0 / opt.rate;
  SensorLoop out;
  for (int k = 0; k < cycles; ++k) {
    const double t = k * Ts;
    const std::span<const Vec3> frame = camera.frame(s.p_W, world);  // the sensor, outside the counted cycle
    const Vec3 a_operator(opt.acceleration.upper.x(), 0.1, 0.0);
    Result r;
    {
      const testing::MallocScope m;
      const testing::AllocationScope a;
      (void)sensor.update(frame, s.p_W);
      list.clear();
      for (std::size_t i = 0; i < sensor.obstacles().size(); ++i) {
        Obstacle o;
        o.shape = sensor.obstacles()[i];
        o.id = sensor.ids()[i];
        list.push_back(o);
      }
      r = assistant.step(t, s, a_operator, list);
      out.allocations += a.allocations();
      out.mallocs += m.mallocs();
    }
    out.max_obstacles = std::max(out.max_obstacles, static_cast<int>(list.size()));
    out.new_ids += sensor.report().obstacles_new;
    if (!r.a_assisted.allFinite()) ++out.non_finite;
    const Vec6 x = DoubleIntegrator::step(s.stacked(), r.a_assisted, Ts);
    s.p_W = x.head<3>();
    s.v_W = x.tail<3>();
    out.min_clearance_true = std::min(out.min_clearance_true, truth.distance(s.p_W) - opt.vehicle_radius);
    for (const Obstacle& o : list) {
      out.min_clearance_sensor = std::min(out.min_clearance_sensor,
                                          geometry::distance(*o.shape, s.p_W).distance - opt.vehicle_radius);
    }
    ++out.cycles;
  }
  out.final_x = s.p_W.x();
  return out;
}

class SensorLoopTest : public ::testing::TestWithParam<Method> {};

TEST_P(SensorLoopTest, TheWholeCycleAllocatesNothing) {
  const SensorLoop r = fly(GetParam(), 90);
  EXPECT_EQ(r.allocations, 0u) << to_string(GetParam());
  EXPECT_EQ(r.mallocs, 0u) << to_string(GetParam());
  EXPECT_EQ(r.non_finite, 0);
  EXPECT_GE(r.max_obstacles, 2) << "the wall and the pillar were seen";
  EXPECT_GT(r.new_ids, 2) << "obstacles changed during the flight (registration in the cycle exercised)";
}
INSTANTIATE_TEST_SUITE_P(EveryMethod, SensorLoopTest, ::testing::ValuesIn(kAllMethods),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(SensorLoop, TheVehicleStaysOutOfTheWallAndThePillar) {
  const SensorLoop r = fly(kDefaultMethod, 240);  // 8 s at full throttle toward the wall
  EXPECT_EQ(r.allocations + r.mallocs, 0u);
  EXPECT_GE(r.min_clearance_true, 0.0) << "collision with the true geometry";
  EXPECT_GE(r.min_clearance_sensor, 0.0) << "inside an inflated sensor obstacle at a sample";
  EXPECT_GT(r.final_x, 3.0) << "the assistant stopped the vehicle far too early";
  std::printf(
      "sensor loop: min clearance true %.3f m, sensor %.3f m, final x %.2f m, obstacles <= %d, new ids %ld\n",
      r.min_clearance_true, r.min_clearance_sensor, r.final_x, r.max_obstacles, r.new_ids);
}

}  // namespace
}  // namespace safeteleop::assist
