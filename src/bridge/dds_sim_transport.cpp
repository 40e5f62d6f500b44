// The DDS transports of `sim-vehicle` (sim_vehicle.hpp): ROS 2 and PX4 uXRCE-DDS topics.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "dds_entities.hpp"
#include "safeteleop/bridge/frames.hpp"
#include "safeteleop/bridge/px4_links.hpp"
#include "safeteleop/bridge/sim_vehicle.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {

using AccelMsg = geometry_msgs_msg_dds__AccelStamped_;
using OdomMsg = nav_msgs_msg_dds__Odometry_;
using CloudMsg = sensor_msgs_msg_dds__PointCloud2_;
using FieldMsg = sensor_msgs_msg_dds__PointField_;

class Ros2SimTransport final : public SimTransport {
 public:
  Ros2SimTransport(std::shared_ptr<DdsParticipant> participant, const Ros2SimOptions& options)
      : participant_(std::move(participant)), options_(options) {
    require(participant_ != nullptr, "sim", "a DDS participant is required");
    accel_ = std::make_unique<dds::Reader<AccelMsg>>(
        *participant_, participant_->dds_topic(options_.accel_topic, "sim.accel_topic"), DdsQos::sensor,
        "sim.accel_topic");
    odom_topic_ = participant_->dds_topic(options_.odom_topic, "sim.odom_topic");
    odom_ = std::make_unique<dds::Writer<OdomMsg>>(*participant_, odom_topic_, DdsQos::reliable,
                                                   "sim.odom_topic");
    out_.header.frame_id = options_.world_frame.data();
    out_.child_frame_id = options_.body_frame.data();
    if (!options_.cloud_W.empty()) {
      require(std::isfinite(options_.cloud_rate) && options_.cloud_rate > 0.0, "sim.cloud_rate",
              "must be > 0", options_.cloud_rate);
      cloud_ = std::make_unique<dds::Writer<CloudMsg>>(
          *participant_, participant_->dds_topic(options_.cloud_topic, "sim.cloud_topic"), DdsQos::sensor,
          "sim.cloud_topic");
      cloud_data_.resize(options_.cloud_W.size() * 12);
      static char names[3][2] = {"x", "y", "z"};
      for (int i = 0; i < 3; ++i) fields_[i] = {names[i], static_cast<std::uint32_t>(4 * i), 7, 1};
      cloud_msg_.header.frame_id = options_.world_frame.data();
      cloud_msg_.height = 1;
      cloud_msg_.fields = {3, 3, fields_, false};
      cloud_msg_.point_step = 12;
      cloud_msg_.is_dense = true;
    }
    R_WB_ = enu_flu_from_yaw(options_.yaw);
    const Eigen::Quaterniond q(R_WB_);
    out_.pose.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  }

  void read(double now, AutopilotSetpoint& setpoint, double& received_at,
            SimVehicleCounters& counters) override {
    while (const AccelMsg* m = accel_->take()) {
      if (m->header.frame_id == nullptr ||
          std::strcmp(m->header.frame_id, options_.world_frame.c_str()) != 0) {
        ++counters.malformed;  // the only frame this autopilot flies
        continue;
      }
      setpoint = AutopilotSetpoint{};
      setpoint.acceleration = true;
      setpoint.a_W = Vec3(m->accel.linear.x, m->accel.linear.y, m->accel.linear.z);
      received_at = now;
      ++counters.acceleration_setpoints;
    }
  }

  void publish(double /*now*/, double t, const State& s, SimVehicleCounters& counters) override {
    out_.header.stamp = {static_cast<std::int32_t>(std::floor(t)),
                         static_cast<std::uint32_t>(std::llround((t - std::floor(t)) * 1e9) % 1000000000)};
    if (out_.header.stamp.sec == 0 && out_.header.stamp.nanosec == 0) out_.header.stamp.nanosec = 1;
    out_.pose.pose.position = {s.p_W.x(), s.p_W.y(), s.p_W.z()};
    const Vec3 v_B = R_WB_.transpose() * s.v_W;  // REP 105: the twist in the child (body) frame
    out_.twist.twist.linear = {v_B.x(), v_B.y(), v_B.z()};
    if (odom_->write(out_)) ++counters.sent;
    if (cloud_ && t >= next_cloud_) {
      next_cloud_ = t + 1.0 / options_.cloud_rate;
      std::size_t n = 0;
      const double range2 = options_.cloud_range * options_.cloud_range;
      for (const Vec3& q : options_.cloud_W) {
        if ((q - s.p_W).squaredNorm() > range2) continue;
        const float xyz[3] = {static_cast<float>(q.x()), static_cast<float>(q.y()),
                              static_cast<float>(q.z())};
        std::memcpy(cloud_data_.data() + 12 * n++, xyz, sizeof xyz);
      }
      cloud_msg_.header.stamp = out_.header.stamp;
      cloud_msg_.width = static_cast<std::uint32_t>(n);
      cloud_msg_.row_step = static_cast<std::uint32_t>(12 * n);
      cloud_msg_.data = {static_cast<std::uint32_t>(12 * n), static_cast<std::uint32_t>(12 * n),
                         cloud_data_.data(), false};
      if (cloud_->write(cloud_msg_)) ++counters.sent;
    }
  }

  [[nodiscard]] std::string describe() const override {
    return "ROS 2 on DDS domain " + std::to_string(participant_->options().domain_id) + ": state on " +
           odom_topic_ + ", setpoints from " +
           participant_->dds_topic(options_.accel_topic, "sim.accel_topic");
  }

 private:
  std::shared_ptr<DdsParticipant> participant_;
  Ros2SimOptions options_;
  std::string odom_topic_;
  std::unique_ptr<dds::Reader<AccelMsg>> accel_;
  std::unique_ptr<dds::Writer<OdomMsg>> odom_;
  OdomMsg out_{};
  Mat3 R_WB_ = Mat3::Identity();
  std::unique_ptr<dds::Writer<CloudMsg>> cloud_;
  CloudMsg cloud_msg_{};
  FieldMsg fields_[3]{};
  std::vector<std::uint8_t> cloud_data_;
  double next_cloud_ = 0.0;
};

using OdometryMsg = px4_msgs_msg_dds__VehicleOdometry_;
using SetpointMsg = px4_msgs_msg_dds__TrajectorySetpoint_;
using ControlModeMsg = px4_msgs_msg_dds__OffboardControlMode_;
using CommandMsg = px4_msgs_msg_dds__VehicleCommand_;
using ControlModeMsg14 = px4_v1_14_OffboardControlMode_;
using CommandMsg14 = px4_v1_14_VehicleCommand_;

bool finite3(const float (&v)[3]) noexcept {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}
Vec3 enu3(const float (&v)[3]) noexcept { return enu_from_ned(Vec3(v[0], v[1], v[2])); }

class Px4SimTransport final : public SimTransport {
 public:
  Px4SimTransport(std::shared_ptr<DdsParticipant> participant, const Px4SimOptions& options)
      : participant_(std::move(participant)), options_(options) {
    R_ned_frd_ = ned_frd_from_enu_flu(enu_flu_from_yaw(options_.yaw));
    require(participant_ != nullptr, "sim", "a DDS participant is required");
    DdsParticipant& p = *participant_;
    require(std::find(kPx4Versions.begin(), kPx4Versions.end(), options_.version) != kPx4Versions.end(),
            "--px4-version", "must be a PX4 release whose px4_msgs this build has: 1.14 ... 1.18",
            "'" + options_.version + "'");
    const std::string mode_topic = p.dds_topic("fmu/in/offboard_control_mode", "sim");
    const std::string command_topic = p.dds_topic("fmu/in/vehicle_command", "sim");
    if (px4_v1_14_layout(options_.version)) {
      mode_14_ = std::make_unique<dds::Reader<ControlModeMsg14>>(p, mode_topic, DdsQos::sensor, "sim");
      command_14_ = std::make_unique<dds::Reader<CommandMsg14>>(p, command_topic, DdsQos::sensor, "sim");
    } else {
      mode_ = std::make_unique<dds::Reader<ControlModeMsg>>(p, mode_topic, DdsQos::sensor, "sim");
      command_ = std::make_unique<dds::Reader<CommandMsg>>(p, command_topic, DdsQos::sensor, "sim");
    }
    setpoint_ = std::make_unique<dds::Reader<SetpointMsg>>(
        p, p.dds_topic("fmu/in/trajectory_setpoint", "sim"), DdsQos::sensor, "sim");
    odometry_ = std::make_unique<dds::Writer<OdometryMsg>>(p, p.dds_topic("fmu/out/vehicle_odometry", "sim"),
                                                           DdsQos::sensor, "sim");
  }

  void read(double now, AutopilotSetpoint& setpoint, double& received_at,
            SimVehicleCounters& counters) override {
    if (mode_) {
      while (const ControlModeMsg* m = mode_->take()) mode_msg_ = *m;
    } else {
      while (const ControlModeMsg14* m = mode_14_->take()) {
        mode_msg_ = ControlModeMsg{};
        mode_msg_.position = m->position;
        mode_msg_.velocity = m->velocity;
        mode_msg_.acceleration = m->acceleration;
      }
    }
    while (const SetpointMsg* m = setpoint_->take()) {
      // PX4: the control mode names the loops; NaN fields of the setpoint are not controlled.
      AutopilotSetpoint sp;
      sp.position = mode_msg_.position && finite3(m->position);
      sp.velocity = (mode_msg_.position || mode_msg_.velocity) && finite3(m->velocity);
      sp.acceleration = !sp.position && !sp.velocity && mode_msg_.acceleration && finite3(m->acceleration);
      sp.p_W = enu3(m->position);
      sp.v_W = sp.velocity ? enu3(m->velocity) : Vec3::Zero();
      sp.a_W = enu3(m->acceleration);
      if (!sp.position && !sp.velocity && !sp.acceleration) {
        ++counters.malformed;
        continue;
      }
      setpoint = sp;
      received_at = now;
      if (sp.acceleration) {
        ++counters.acceleration_setpoints;
      } else if (sp.velocity) {
        ++counters.velocity_setpoints;
      } else {
        ++counters.position_setpoints;
      }
    }
    const auto command = [&](const auto& c) {
      if (c.target_system != options_.system_id) return;
      ++counters.commands;
      if (c.command == kPx4CmdArmDisarm) {
        counters.armed = c.param1 == 1.0F;
      } else if (c.command == kPx4CmdDoSetMode) {
        counters.custom_mode = static_cast<std::uint32_t>(c.param2);
      }
    };
    if (command_) {
      while (const CommandMsg* c = command_->take()) command(*c);
    } else {
      while (const CommandMsg14* c = command_14_->take()) command(*c);
    }
  }

  void publish(double /*now*/, double t, const State& s, SimVehicleCounters& counters) override {
    OdometryMsg o{};
    o.timestamp = static_cast<std::uint64_t>(std::llround(t * 1e6)) + 1;  // PX4's boot clock [µs]
    o.timestamp_sample = o.timestamp;
    o.pose_frame = kPx4FrameNed;
    o.velocity_frame = options_.body_velocity ? kPx4FrameBodyFrd : kPx4FrameNed;
    const Vec3 p = ned_from_enu(s.p_W);
    const Vec3 v_ned = ned_from_enu(s.v_W);
    const Vec3 v = options_.body_velocity ? Vec3(R_ned_frd_.transpose() * v_ned) : v_ned;
    for (int i = 0; i < 3; ++i) {
      o.position[i] = static_cast<float>(p[i]);
      o.velocity[i] = static_cast<float>(v[i]);
      o.angular_velocity[i] = 0.0F;
    }
    const Eigen::Quaterniond q(R_ned_frd_);  // body FRD → NED, (w, x, y, z)
    o.q[0] = static_cast<float>(q.w());
    o.q[1] = static_cast<float>(q.x());
    o.q[2] = static_cast<float>(q.y());
    o.q[3] = static_cast<float>(q.z());
    o.quality = 100;
    if (odometry_->write(o)) ++counters.sent;
  }

  [[nodiscard]] std::string describe() const override {
    return "PX4 uXRCE-DDS topics (px4_msgs " + options_.version + ") on DDS domain " +
           std::to_string(participant_->options().domain_id) + ", " +
           participant_->dds_topic("fmu/out/vehicle_odometry", "sim");
  }

 private:
  std::shared_ptr<DdsParticipant> participant_;
  Px4SimOptions options_;
  Mat3 R_ned_frd_ = Mat3::Identity();
  std::unique_ptr<dds::Reader<ControlModeMsg>> mode_;
  std::unique_ptr<dds::Reader<SetpointMsg>> setpoint_;
  std::unique_ptr<dds::Reader<CommandMsg>> command_;
  std::unique_ptr<dds::Reader<ControlModeMsg14>> mode_14_;  // v1.14 layouts instead of mode_ / command_
  std::unique_ptr<dds::Reader<CommandMsg14>> command_14_;
  std::unique_ptr<dds::Writer<OdometryMsg>> odometry_;
  ControlModeMsg mode_msg_{};
};

}  // namespace

std::vector<Vec3> sensor_cloud(std::span<const geometry::Polytope> obstacles, double spacing,
                               std::size_t max_points) {
  require(std::isfinite(spacing) && spacing > 0.0, "sim.cloud_spacing", "must be > 0", spacing);
  std::vector<Vec3> points;
  for (const geometry::Polytope& P : obstacles) {
    const Vec3 lo = P.vertices().rowwise().minCoeff(), hi = P.vertices().rowwise().maxCoeff();
    const Eigen::Vector3i n = ((hi - lo) / spacing).array().ceil().cast<int>().cwiseMax(0);
    for (int i = 0; i <= n.x(); ++i)
      for (int j = 0; j <= n.y(); ++j)
        for (int k = 0; k <= n.z(); ++k) {
          const Vec3 q = (lo + spacing * Vec3(i, j, k)).cwiseMin(hi);
          // On or inside the surface, within one spacing of it: the shell a sensor sees.
          const double depth = (P.A() * q - P.b()).maxCoeff();
          if (depth <= 1e-9 && depth >= -spacing) points.push_back(q);
        }
  }
  if (points.size() > max_points) {
    std::vector<Vec3> thinned;
    thinned.reserve(max_points);
    for (std::size_t i = 0; i < max_points; ++i) thinned.push_back(points[i * points.size() / max_points]);
    points.swap(thinned);
  }
  return points;
}

std::unique_ptr<SimTransport> make_ros2_sim_transport(std::shared_ptr<DdsParticipant> participant,
                                                      const Ros2SimOptions& options) {
  return std::make_unique<Ros2SimTransport>(std::move(participant), options);
}

std::unique_ptr<SimTransport> make_px4_sim_transport(std::shared_ptr<DdsParticipant> participant,
                                                     const Px4SimOptions& options) {
  return std::make_unique<Px4SimTransport>(std::move(participant), options);
}

}  // namespace safeteleop::bridge
