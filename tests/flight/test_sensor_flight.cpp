// A scenario's `sensor:` section (issue 19): the assistant sees the wall only through the simulated depth
// camera (sim::DepthSensor -> region::SensorObstacles -> Assistant::step), flying full forward into it. The
// checks are independent of the flight's own clearance: the exact distance of the vehicle's sphere to the
// true wall box (clamping), at every logged cycle and every recorded physics position.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/flight/flight.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

const std::string kFile = std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/sensor/wall-depth-camera.yaml";

/// Exact Euclidean distance from p to the axis-aligned box [lo, hi] (0 inside).
double box_distance(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (p - p.cwiseMax(lo).cwiseMin(hi)).norm();
}

struct Flown {
  double min_clearance = std::numeric_limits<double>::infinity();  // independent, over log and physics
  double final_x = 0.0;
  long frames = 0;
  int max_sensed = 0;
  std::size_t cycles = 0;
  bool summary_collided = true;
};

Flown fly(const io::Scenario& s, std::optional<assist::Method> method = std::nullopt) {
  FlightOptions o;
  o.record_timing = false;
  o.method = method;
  Flight f(s, o);
  const io::ObstacleSpec& wall = s.obstacles.at(0);
  Flown out;
  while (!f.finished()) {
    (void)f.step_cycle();
    out.max_sensed = std::max(out.max_sensed, static_cast<int>(f.sensor_obstacles().size()));
  }
  for (const io::LogRow& r : f.log()) {
    out.min_clearance =
        std::min(out.min_clearance, box_distance(r.state.p_W, wall.box_min, wall.box_max) - s.vehicle.radius);
  }
  for (const Vec3& p : f.physics_positions())
    out.min_clearance =
        std::min(out.min_clearance, box_distance(p, wall.box_min, wall.box_max) - s.vehicle.radius);
  out.final_x = f.true_state().p_W.x();
  out.frames = f.sensor_frames();
  out.cycles = f.log().size();
  out.summary_collided = f.summary().collided;
  return out;
}

TEST(SensorFlight, FullForwardIntoAWallSeenOnlyByTheDepthCameraDoesNotCollide) {
  const io::Scenario s = io::load_scenario(kFile);
  ASSERT_TRUE(s.sensor.has_value());
  ASSERT_EQ(s.obstacles.size(), 1u);
  const Flown r = fly(s);
  std::printf(
      "sensor flight: min clearance to the true wall %.4f m, final x %.3f m, %ld frames, %zu cycles, "
      "up to %d sensor obstacles\n",
      r.min_clearance, r.final_x, r.frames, r.cycles, r.max_sensed);
  EXPECT_GT(r.min_clearance, 0.0) << "the vehicle's sphere touched the true wall";
  EXPECT_FALSE(r.summary_collided);
  // progress: from x = 0 towards the wall's face at x = 4.0 (the sphere's contact at 3.7 m)
  EXPECT_GT(r.final_x, 2.5) << "the assistant must stay out of the way until the wall is near";
  // frames at 15 Hz over 8 s (t = 0, 1/15, ...), and the assistant got sensor obstacles
  EXPECT_EQ(r.frames, 120);
  EXPECT_GE(r.max_sensed, 1);
}

// The same flight without assistance hits the wall: the test above can fail (the wall is in the way).
TEST(SensorFlight, WithoutAssistanceTheSameFlightHitsTheWall) {
  const io::Scenario s = io::load_scenario(kFile);
  const Flown r = fly(s, assist::Method::none);
  EXPECT_LT(r.min_clearance, 0.0);
  EXPECT_TRUE(r.summary_collided);
}

// The sensor path changes what the assistant sees: with the true wall instead (section removed) the log
// differs, and both stay clear of the wall.
TEST(SensorFlight, TheSectionReplacesTheTrueObstacles) {
  io::Scenario s = io::load_scenario(kFile);
  const Flown sensed = fly(s);
  s.sensor.reset();
  const Flown truth = fly(s);
  EXPECT_EQ(truth.frames, 0);
  EXPECT_EQ(truth.max_sensed, 0);
  EXPECT_GT(truth.min_clearance, 0.0);
  EXPECT_NE(sensed.final_x, truth.final_x);
  std::printf("true wall: min clearance %.4f m, final x %.3f m; sensed: %.4f m, %.3f m\n",
              truth.min_clearance, truth.final_x, sensed.min_clearance, sensed.final_x);
}

// The camera is seeded: the same seed gives the same frames (points used and voxels seen, frame by frame),
// another depth seed other ones.
TEST(SensorFlight, TheCameraIsSeeded) {
  io::Scenario s = io::load_scenario(kFile);
  s.duration = 2.0;
  const auto frames = [](const io::Scenario& sc) {
    FlightOptions o;
    o.record_timing = false;
    Flight f(sc, o);
    std::vector<int> seen;
    while (!f.finished()) {
      (void)f.step_cycle();
      const region::SensorFrameReport* r = f.sensor_report();
      if (r == nullptr) continue;
      seen.push_back(r->points_used);
      seen.push_back(r->points_invalid);
      seen.push_back(r->voxels_occupied);
    }
    return seen;
  };
  const std::vector<int> a = frames(s);
  ASSERT_EQ(a.size(), 3u * 60u);
  EXPECT_EQ(a, frames(s));
  s.sensor->depth.seed += 1;
  EXPECT_NE(a, frames(s));
}

// After the first cycles (the log reserved for the duration), a cycle with a depth frame, the clustering
// and the assistant's step makes no heap allocation.
TEST(SensorFlight, CyclesWithFramesAllocateNothing) {
  io::Scenario s = io::load_scenario(kFile);
  s.duration = 4.0;
  FlightOptions o;
  o.record_timing = false;
  o.record_physics_positions = false;
  Flight f(s, o);
  for (int k = 0; k < 3; ++k) (void)f.step_cycle();
  std::size_t allocations = 0;
  const long frames_before = f.sensor_frames();
  while (!f.finished()) {
    const testing::AllocationScope a;
    (void)f.step_cycle();
    allocations += a.allocations();
  }
  EXPECT_GT(f.sensor_frames() - frames_before, 50);
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace safeteleop::flight
