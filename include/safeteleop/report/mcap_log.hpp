#pragma once
// flight.mcap: a run as an MCAP file for Foxglove / Lichtblick (docs/mcap.md).
// Channels (log time = the cycle's time t, ns from the start of the run):
//   /safeteleop/state     json  safeteleop.State      {t, position, velocity}: the true state [m, m/s], W
//   (ENU) /safeteleop/command   json  safeteleop.Command    {a_operator, a_assisted, a_corrective} [m/s²]
//   /safeteleop/status    json  safeteleop.Status     {status, clearance, clearance_min, active_obstacles,
//   cycle_us} /safeteleop/scene     json  foxglove.SceneUpdate  every cycle: the vehicle (a sphere of its
//   radius), the
//                                                     obstacles (their hull as triangles, at their offsets)
//                                                     and, when run.steps_jsonl holds the cycle, the
//                                                     assistant's plan, step-1 half-spaces and reach
//                                                     ellipsoids (k = N/4 … N)
//   /safeteleop/odometry  cdr   nav_msgs/msg/Odometry            the state again, for ROS 2 tools (ros2msg
//   schema) /safeteleop/accel_assisted, /safeteleop/accel_operator
//                         cdr   geometry_msgs/msg/AccelStamped   the commands, for ROS 2 tools
// Frame "world" = W. Throws InvalidArgument naming the path when the file cannot be written.

#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/mcap.hpp"

namespace safeteleop::report {

/// The assistant's sets of one cycle, as a scene draws them.
struct SceneSets {
  std::vector<Vec3> plan;                       ///< p[0..N] of the plan applied
  std::vector<std::pair<Vec3, double>> planes;  ///< step-1 half-spaces a·p <= b (margins applied), |a| = 1
  std::vector<std::pair<Vec3, Mat3>> reach;     ///< position reach ellipsoids E(c, Q) (k = N/4, N/2, 3N/4, N)
  std::vector<std::pair<Vec3, Mat3>> tube;      ///< deviation / mRPI (tube) sets E(c, Q), same steps
  /// From a steps.jsonl line (flight::step_json); empty parts for what the cycle did not have.
  [[nodiscard]] static SceneSets from_step(const nlohmann::json& step);
};

/// The foxglove.SceneUpdate of one cycle as JSON text (flight.mcap's /safeteleop/scene and serve's live
/// Foxglove view): the vehicle (a sphere of its radius, orange while `acting`: an obstacle decides the
/// command), each obstacle's hull as triangles at its offset, and with `sets` (a steps.jsonl line of the
/// cycle) the plan, step-1 half-spaces and reach ellipsoids. Frame "world".
class FoxgloveScene {
 public:
  FoxgloveScene(const std::vector<geometry::Polytope>& obstacles, std::vector<std::string> names,
                double vehicle_radius);
  [[nodiscard]] std::string update(double t, const Vec3& p_W, bool acting, std::span<const Vec3> offsets,
                                   const SceneSets* sets = nullptr) const;
  /// The JSON schema (jsonschema encoding) of the messages update() writes.
  [[nodiscard]] static std::string schema();

 private:
  std::vector<std::vector<Vec3>> hulls_;
  std::vector<std::string> names_;
  double radius_;
};

/// Writes `run` to `path` (see above); returns the number of messages.
std::uint64_t write_mcap(const flight::RunOutput& run, const std::string& path,
                         io::McapCompression compression = io::McapCompression::zstd);

/// XCDR1 little-endian encodings of the ROS 2 messages above (exposed for tests).
[[nodiscard]] std::string cdr_accel_stamped(double t, const std::string& frame_id, const Vec3& linear);
[[nodiscard]] std::string cdr_odometry(double t, const std::string& frame_id,
                                       const std::string& child_frame_id, const State& state);

}  // namespace safeteleop::report
