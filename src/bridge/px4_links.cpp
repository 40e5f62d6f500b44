#include "safeteleop/bridge/px4_links.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dds_entities.hpp"
#include "safeteleop/bridge/frames.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {
using OdometryMsg = px4_msgs_msg_dds__VehicleOdometry_;
using SetpointMsg = px4_msgs_msg_dds__TrajectorySetpoint_;
using ControlModeMsg = px4_msgs_msg_dds__OffboardControlMode_;
using CommandMsg = px4_msgs_msg_dds__VehicleCommand_;
using ControlModeMsg14 = px4_v1_14_OffboardControlMode_;
using CommandMsg14 = px4_v1_14_VehicleCommand_;
constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

void put(float (&out)[3], const Vec3& v) noexcept {
  for (int i = 0; i < 3; ++i) out[i] = static_cast<float>(v[i]);
}
void put_nan(float (&out)[3]) noexcept { std::fill(out, out + 3, kNan); }
}  // namespace

void Px4Options::validate() const {
  require(std::find(kPx4Versions.begin(), kPx4Versions.end(), version) != kPx4Versions.end(),
          "vehicle.px4_version", "must be a px4_msgs layout this build knows: 1.14 or 1.15",
          "'" + version + "'");
  require(std::isfinite(command_delay) && command_delay >= 0.0, "vehicle.command_delay", "must be >= 0",
          command_delay);
  require(std::isfinite(restart_threshold) && restart_threshold > 0.0, "vehicle.restart_threshold",
          "must be > 0", restart_threshold);
  require(target_system >= 1, "vehicle.target_system", "must be in [1, 255]", int{target_system});
  require(!px4_v1_14_layout(version) || source_component <= 255, "vehicle.source_component",
          "must be in [0, 255] for PX4 1.14 (a uint8 there)", int{source_component});
  check_ros_topic_name(odometry_topic, "vehicle.odometry_topic");
  check_ros_topic_name(setpoint_topic, "vehicle.setpoint_topic");
  check_ros_topic_name(control_mode_topic, "vehicle.control_mode_topic");
  check_ros_topic_name(command_topic, "vehicle.command_topic");
}

struct Px4VehicleLink::Impl {
  std::shared_ptr<DdsParticipant> participant;
  std::unique_ptr<dds::Reader<OdometryMsg>> odometry;
  std::unique_ptr<dds::Writer<SetpointMsg>> setpoint;
  std::unique_ptr<dds::Writer<ControlModeMsg>> control_mode;
  std::unique_ptr<dds::Writer<CommandMsg>> command;
  // v1.14 layouts (px4_v1_14_layout): these instead of the two above
  std::unique_ptr<dds::Writer<ControlModeMsg14>> control_mode_14;
  std::unique_ptr<dds::Writer<CommandMsg14>> command_14;
  [[nodiscard]] bool has_command() const noexcept { return command || command_14; }
};

Px4VehicleLink::Px4VehicleLink(std::shared_ptr<DdsParticipant> participant, const Px4Options& options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  options_.validate();
  require(participant != nullptr, "vehicle", "a DDS participant is required");
  DdsParticipant& p = *participant;
  impl_->odometry = std::make_unique<dds::Reader<OdometryMsg>>(
      p, p.dds_topic(options_.odometry_topic, "vehicle.odometry_topic"), DdsQos::sensor,
      "vehicle.odometry_topic");
  impl_->setpoint = std::make_unique<dds::Writer<SetpointMsg>>(
      p, p.dds_topic(options_.setpoint_topic, "vehicle.setpoint_topic"), options_.command_qos,
      "vehicle.setpoint_topic");
  const bool v1_14 = px4_v1_14_layout(options_.version);
  const std::string mode_topic = p.dds_topic(options_.control_mode_topic, "vehicle.control_mode_topic");
  if (v1_14) {
    impl_->control_mode_14 = std::make_unique<dds::Writer<ControlModeMsg14>>(
        p, mode_topic, options_.command_qos, "vehicle.control_mode_topic");
  } else {
    impl_->control_mode = std::make_unique<dds::Writer<ControlModeMsg>>(p, mode_topic, options_.command_qos,
                                                                        "vehicle.control_mode_topic");
  }
  if (options_.offboard || options_.arm) {
    const std::string command_topic = p.dds_topic(options_.command_topic, "vehicle.command_topic");
    if (v1_14) {
      impl_->command_14 = std::make_unique<dds::Writer<CommandMsg14>>(p, command_topic, DdsQos::reliable,
                                                                      "vehicle.command_topic");
    } else {
      impl_->command = std::make_unique<dds::Writer<CommandMsg>>(p, command_topic, DdsQos::reliable,
                                                                 "vehicle.command_topic");
    }
  }
  impl_->participant = std::move(participant);
}

Px4VehicleLink::~Px4VehicleLink() = default;
int Px4VehicleLink::matched_state() const noexcept { return impl_->odometry->matched(); }
int Px4VehicleLink::matched_setpoint() const noexcept { return impl_->setpoint->matched(); }

void Px4VehicleLink::poll(double now, VehicleSample& newest) noexcept {
  while (const OdometryMsg* m = impl_->odometry->take()) {
    ++counters_.datagrams;
    if (m->pose_frame != kPx4FrameNed ||
        (m->velocity_frame != kPx4FrameNed && m->velocity_frame != kPx4FrameBodyFrd)) {
      ++counters_.wrong_frame;
      continue;
    }
    const Vec3 p_ned(m->position[0], m->position[1], m->position[2]);
    Vec3 v_ned(m->velocity[0], m->velocity[1], m->velocity[2]);
    if (m->velocity_frame == kPx4FrameBodyFrd) {
      const Mat3 R = rotation_from_quaternion({m->q[0], m->q[1], m->q[2], m->q[3]});  // FRD body → NED
      if (R.isZero()) {
        ++counters_.invalid_values;
        continue;
      }
      v_ned = R * v_ned;
    }
    if (!p_ned.allFinite() || !v_ned.allFinite()) {
      ++counters_.invalid_values;
      continue;
    }
    const double sample_us =
        static_cast<double>(m->timestamp_sample != 0 ? m->timestamp_sample : m->timestamp);
    if (last_sample_us_ != kNever) {
      if (sample_us == last_sample_us_) {
        ++counters_.duplicates;
        continue;
      }
      if (sample_us < last_sample_us_) {
        if ((last_sample_us_ - sample_us) * 1e-6 <= options_.restart_threshold) {
          ++counters_.out_of_order;
          continue;
        }
        ++counters_.restarts;  // the vehicle rebooted: its clock starts again
      }
    }
    last_sample_us_ = sample_us;
    newest.state.p_W = enu_from_ned(p_ned);
    newest.state.v_W = enu_from_ned(v_ned);
    newest.t_received = now;
    ++newest.samples;
    ++counters_.accepted;
  }
}

namespace {
template <typename C>
C command_message(const Px4Options& o, std::uint32_t command, float param1, float param2) noexcept {
  C c{};
  c.timestamp = dds::px4_now_us();
  c.command = command;
  c.param1 = param1;
  c.param2 = param2;
  c.target_system = o.target_system;
  c.target_component = o.target_component;
  c.source_system = o.source_system;
  c.source_component = static_cast<decltype(c.source_component)>(o.source_component);  // uint8 in v1.14
  c.from_external = true;
  return c;
}
}  // namespace

void Px4VehicleLink::send_command(std::uint32_t command, float param1, float param2) noexcept {
  const bool ok =
      impl_->command_14
          ? impl_->command_14->write(command_message<CommandMsg14>(options_, command, param1, param2))
          : impl_->command->write(command_message<CommandMsg>(options_, command, param1, param2));
  if (ok) {
    ++counters_.sent;
    ++commands_sent_;
  } else {
    ++counters_.send_failures;
  }
}

void Px4VehicleLink::send(double now, const Setpoint& setpoint) noexcept {
  if (setpoint.kind == Setpoint::Kind::none) {
    streaming_since_ = kNever;
    return;
  }
  const std::uint64_t stamp = dds::px4_now_us();
  ControlModeMsg mode{};  // the v1.14 message is written from it (its first six fields)
  mode.timestamp = stamp;
  SetpointMsg sp{};
  sp.timestamp = stamp;
  put_nan(sp.position);
  put_nan(sp.velocity);
  put_nan(sp.acceleration);
  put_nan(sp.jerk);
  sp.yaw = kNan;
  sp.yawspeed = kNan;
  switch (setpoint.kind) {
    case Setpoint::Kind::acceleration:
      mode.acceleration = true;
      put(sp.acceleration, ned_from_enu(setpoint.a_W));
      break;
    case Setpoint::Kind::velocity:
      mode.velocity = true;
      put(sp.velocity, ned_from_enu(setpoint.v_W));
      break;
    case Setpoint::Kind::position:
      mode.position = true;
      put(sp.position, ned_from_enu(setpoint.p_W));
      break;
    case Setpoint::Kind::none:
      break;
  }
  bool ok = false;
  if (impl_->control_mode_14) {
    ControlModeMsg14 m14{};
    m14.timestamp = mode.timestamp;
    m14.position = mode.position;
    m14.velocity = mode.velocity;
    m14.acceleration = mode.acceleration;
    ok = impl_->control_mode_14->write(m14);
  } else {
    ok = impl_->control_mode->write(mode);
  }
  ok = ok && impl_->setpoint->write(sp);
  if (ok) {
    counters_.sent += 2;
  } else {
    ++counters_.send_failures;
  }
  if (streaming_since_ == kNever) streaming_since_ = now;
  if (impl_->has_command() && now - streaming_since_ >= options_.command_delay) {
    if (options_.offboard && !mode_sent_) {
      send_command(kPx4CmdDoSetMode, 1.0F, 6.0F);  // custom mode, PX4 main mode 6 = offboard
      mode_sent_ = true;
    } else if (options_.arm && !arm_sent_) {
      send_command(kPx4CmdArmDisarm, 1.0F, 0.0F);
      arm_sent_ = true;
    }
  }
}

}  // namespace safeteleop::bridge
