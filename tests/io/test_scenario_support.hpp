#pragma once
// Shared helpers of the scenario tests: a valid base file with known line numbers, and a field-by-field
// equality check of two Scenarios (the round-trip oracle).

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "safeteleop/io/scenario.hpp"

namespace safeteleop::io::testing {

/// A valid scenario (the issue 5 example, flown at z = 0.5); one entry per line, line i+1 is base_lines()[i].
inline std::vector<std::string> base_lines() {
  return {
      "name: base",                                                            // 1
      "duration: 5.0",                                                         // 2
      "vehicle:",                                                              // 3
      "  model: double_integrator",                                            // 4
      "  radius: 0.3",                                                         // 5
      "  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }",             // 6
      "limits:",                                                               // 7
      "  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }",         // 8
      "  velocity: { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }",     // 9
      "assist:",                                                               // 10
      "  method: reach",                                                       // 11
      "  rate: 30",                                                            // 12
      "  horizon: 1.5",                                                        // 13
      "  safety_distance: 0.1",                                                // 14
      "  disturbance: { center: [0, 0, 0], shape: [0.75, 0.19, 1.47] }",       // 15
      "obstacles:",                                                            // 16
      "  - { name: a, box: { min: [1.0, 0.4, 0.0], max: [1.5, 1.0, 1.0] } }",  // 17
      "  - { name: b, vertices: [[2, -1, 0], [2.5, -1, 0], [2.2, -0.5, 0], [2, -1, 1], [2.5, -1, 1], [2.2, "
      "-0.5, 1]] }",  // 18
      "  - { name: c, halfspaces: { A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, "
      "-1]], "
      "b: [3.6, -3.2, 0.3, 0.3, 1.0, 0.0] } }",                                     // 19
      "  - name: d",                                                                // 20
      "    box: { min: [3, 1, 0], max: [3.4, 1.4, 1] }",                            // 21
      "    motion: { velocity: [0, -0.3, 0], acceleration_bound: [0.1, 0.1, 0] }",  // 22
      "disturbance:",                                                               // 23
      "  model: random",                                                            // 24
      "  shape: [0.75, 0.19, 1.47]",                                                // 25
      "  seed: 7",                                                                  // 26
      "operator:",                                                                  // 27
      "  model: pursuit",                                                           // 28
      "  path: [[0, 0, 0.5], [4, 0, 0.5]]",                                         // 29
      "  speed: 0.8",                                                               // 30
      "goal: { position: [4, 0, 0.5], tolerance: 0.3 }",                            // 31
  };
}

inline std::string join(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

inline std::vector<std::filesystem::path> shipped_scenarios() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::filesystem::path(SAFETELEOP_SOURCE_DIR) / "scenarios")) {
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

template <typename A, typename B>
bool same(const A& a, const B& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

/// Field-by-field exact equality (warnings excepted).
inline void expect_equal(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.description, b.description);
  EXPECT_EQ(a.duration, b.duration);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.vehicle.model, b.vehicle.model);
  EXPECT_EQ(a.vehicle.radius, b.vehicle.radius);
  EXPECT_TRUE(same(a.vehicle.initial.p_W, b.vehicle.initial.p_W));
  EXPECT_TRUE(same(a.vehicle.initial.v_W, b.vehicle.initial.v_W));
  const assist::Options& oa = a.assist;
  const assist::Options& ob = b.assist;
  EXPECT_EQ(oa.method, ob.method);
  EXPECT_EQ(oa.rate, ob.rate);
  EXPECT_EQ(oa.horizon, ob.horizon);
  EXPECT_TRUE(same(oa.acceleration.lower, ob.acceleration.lower));
  EXPECT_TRUE(same(oa.acceleration.upper, ob.acceleration.upper));
  EXPECT_TRUE(same(oa.velocity.lower, ob.velocity.lower));
  EXPECT_TRUE(same(oa.velocity.upper, ob.velocity.upper));
  EXPECT_EQ(oa.vehicle_radius, ob.vehicle_radius);
  EXPECT_EQ(oa.safety_distance, ob.safety_distance);
  EXPECT_TRUE(same(oa.disturbance.center(), ob.disturbance.center()));
  EXPECT_TRUE(same(oa.disturbance.shape(), ob.disturbance.shape()));
  EXPECT_TRUE(same(oa.state_uncertainty.center(), ob.state_uncertainty.center()));
  EXPECT_TRUE(same(oa.state_uncertainty.shape(), ob.state_uncertainty.shape()));
  EXPECT_EQ(oa.predictor, ob.predictor);
  EXPECT_EQ(oa.predictor_time_constant, ob.predictor_time_constant);
  EXPECT_EQ(oa.deadline_us, ob.deadline_us);
  EXPECT_EQ(oa.max_obstacles, ob.max_obstacles);
  EXPECT_EQ(oa.max_vertices_per_obstacle, ob.max_vertices_per_obstacle);
  EXPECT_EQ(oa.max_halfspaces_per_obstacle, ob.max_halfspaces_per_obstacle);
  EXPECT_EQ(oa.brod_box_refinement, ob.brod_box_refinement);
  EXPECT_EQ(oa.tightening, ob.tightening);
  EXPECT_EQ(a.obstacles.size(), b.obstacles.size());
  for (std::size_t i = 0; i < std::min(a.obstacles.size(), b.obstacles.size()); ++i) {
    SCOPED_TRACE("obstacle " + std::to_string(i));
    const ObstacleSpec& x = a.obstacles[i];
    const ObstacleSpec& y = b.obstacles[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_TRUE(same(x.box_min, y.box_min));
    EXPECT_TRUE(same(x.box_max, y.box_max));
    EXPECT_EQ(x.points.size(), y.points.size());
    for (std::size_t k = 0; k < std::min(x.points.size(), y.points.size()); ++k) {
      EXPECT_TRUE(same(x.points[k], y.points[k]));
    }
    EXPECT_TRUE(same(x.A, y.A));
    EXPECT_TRUE(same(x.b, y.b));
    EXPECT_EQ(x.motion.has_value(), y.motion.has_value());
    if (x.motion && y.motion) {
      EXPECT_TRUE(same(x.motion->velocity, y.motion->velocity));
      EXPECT_TRUE(same(x.motion->acceleration_bound, y.motion->acceleration_bound));
      EXPECT_TRUE(same(x.motion->Q_state, y.motion->Q_state));
      EXPECT_TRUE(same(x.motion->Q_accel, y.motion->Q_accel));
    }
  }
  EXPECT_EQ(a.disturbance.model, b.disturbance.model);
  EXPECT_TRUE(same(a.disturbance.center, b.disturbance.center));
  EXPECT_TRUE(same(a.disturbance.shape, b.disturbance.shape));
  EXPECT_TRUE(same(a.disturbance.acceleration, b.disturbance.acceleration));
  EXPECT_EQ(a.disturbance.period, b.disturbance.period);
  EXPECT_EQ(a.disturbance.seed, b.disturbance.seed);
  EXPECT_EQ(a.pilot.model, b.pilot.model);
  EXPECT_TRUE(same(a.pilot.constant, b.pilot.constant));
  EXPECT_EQ(a.pilot.script.size(), b.pilot.script.size());
  for (std::size_t k = 0; k < std::min(a.pilot.script.size(), b.pilot.script.size()); ++k) {
    EXPECT_EQ(a.pilot.script[k].t, b.pilot.script[k].t);
    EXPECT_TRUE(same(a.pilot.script[k].acceleration, b.pilot.script[k].acceleration));
  }
  EXPECT_EQ(a.pilot.path.size(), b.pilot.path.size());
  for (std::size_t k = 0; k < std::min(a.pilot.path.size(), b.pilot.path.size()); ++k) {
    EXPECT_TRUE(same(a.pilot.path[k], b.pilot.path[k]));
  }
  EXPECT_EQ(a.pilot.speed, b.pilot.speed);
  const PursuitGains& ga = a.pilot.gains;
  const PursuitGains& gb = b.pilot.gains;
  EXPECT_EQ(ga.hmi_gain, gb.hmi_gain);
  EXPECT_EQ(ga.near_gain, gb.near_gain);
  EXPECT_EQ(ga.near_preview, gb.near_preview);
  EXPECT_EQ(ga.far_gain, gb.far_gain);
  EXPECT_EQ(ga.far_lag, gb.far_lag);
  EXPECT_EQ(ga.far_preview, gb.far_preview);
  EXPECT_EQ(ga.error_gain, gb.error_gain);
  EXPECT_EQ(ga.lead_time, gb.lead_time);
  EXPECT_EQ(ga.lag_time, gb.lag_time);
  EXPECT_EQ(ga.nms_frequency, gb.nms_frequency);
  EXPECT_EQ(ga.nms_damping, gb.nms_damping);
  EXPECT_EQ(ga.noise_std, gb.noise_std);
  EXPECT_EQ(ga.noise_bandwidth, gb.noise_bandwidth);
  EXPECT_EQ(ga.max_lead, gb.max_lead);
  EXPECT_EQ(ga.integral_gain, gb.integral_gain);
  EXPECT_EQ(ga.integral_limit, gb.integral_limit);
  EXPECT_EQ(a.pilot.seed, b.pilot.seed);
  EXPECT_TRUE(same(a.sensor_noise.center, b.sensor_noise.center));
  EXPECT_TRUE(same(a.sensor_noise.shape, b.sensor_noise.shape));
  EXPECT_EQ(a.sensor_noise.seed, b.sensor_noise.seed);
  EXPECT_EQ(a.physics.rate, b.physics.rate);
  EXPECT_EQ(a.sensor.has_value(), b.sensor.has_value());
  if (a.sensor && b.sensor) {
    EXPECT_EQ(a.sensor->rate, b.sensor->rate);
    const sim::DepthSensorOptions& da = a.sensor->depth;
    const sim::DepthSensorOptions& db = b.sensor->depth;
    EXPECT_EQ(da.width, db.width);
    EXPECT_EQ(da.height, db.height);
    EXPECT_EQ(da.fov_horizontal, db.fov_horizontal);
    EXPECT_EQ(da.fov_vertical, db.fov_vertical);
    EXPECT_EQ(da.yaw, db.yaw);
    EXPECT_EQ(da.max_range, db.max_range);
    EXPECT_EQ(da.range_noise, db.range_noise);
    EXPECT_EQ(da.dropout, db.dropout);
    EXPECT_EQ(da.outlier_rate, db.outlier_rate);
    EXPECT_EQ(da.nan_dropouts, db.nan_dropouts);
    EXPECT_EQ(da.seed, db.seed);
    const region::SensorObstaclesOptions& oa2 = a.sensor->obstacles;
    const region::SensorObstaclesOptions& ob2 = b.sensor->obstacles;
    EXPECT_EQ(oa2.max_points, ob2.max_points);
    EXPECT_EQ(oa2.max_obstacles, ob2.max_obstacles);
    EXPECT_EQ(oa2.max_voxels, ob2.max_voxels);
    EXPECT_EQ(oa2.voxel_size, ob2.voxel_size);
    EXPECT_EQ(oa2.ego_radius, ob2.ego_radius);
    EXPECT_EQ(oa2.max_range, ob2.max_range);
    EXPECT_EQ(oa2.min_points_per_voxel, ob2.min_points_per_voxel);
    EXPECT_EQ(oa2.confirm_window, ob2.confirm_window);
    EXPECT_EQ(oa2.confirm_frames, ob2.confirm_frames);
    EXPECT_EQ(oa2.keep_frames, ob2.keep_frames);
    EXPECT_EQ(oa2.link_voxels, ob2.link_voxels);
    EXPECT_EQ(oa2.chunk_size, ob2.chunk_size);
    EXPECT_EQ(oa2.min_cluster_voxels, ob2.min_cluster_voxels);
  }
  EXPECT_EQ(a.goal.has_value(), b.goal.has_value());
  if (a.goal && b.goal) {
    EXPECT_TRUE(same(a.goal->position, b.goal->position));
    EXPECT_EQ(a.goal->tolerance, b.goal->tolerance);
  }
}

}  // namespace safeteleop::io::testing
