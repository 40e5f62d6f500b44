#include "safeteleop/bridge/mavlink_links.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "safeteleop/bridge/frames.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {

/// Frames missing between two sequence numbers of one sender (0 when in order; none counted backwards).
int sequence_gap(int last, std::uint8_t seq) noexcept {
  if (last < 0) return 0;
  const int d = (static_cast<int>(seq) - last + 256) % 256;
  return d >= 1 && d < 128 ? d - 1 : 0;
}

void count_parser_drops(const mavlink::ParserCounters& before, const mavlink::ParserCounters& after,
                        LinkCounters& counters) noexcept {
  counters.malformed += after.dropped() - after.unknown_id - (before.dropped() - before.unknown_id);
  counters.unknown += after.unknown_id - before.unknown_id;
}

bool finite(std::initializer_list<float> values) noexcept {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

}  // namespace

const char* to_string(StateMessage message) noexcept {
  return message == StateMessage::odometry ? "odometry" : "local_position_ned";
}

const char* to_string(ModeRequest mode) noexcept {
  switch (mode) {
    case ModeRequest::none:
      return "none";
    case ModeRequest::px4_offboard:
      return "px4_offboard";
    case ModeRequest::ardupilot_guided:
      return "ardupilot_guided";
  }
  return "?";
}

void MavlinkVehicleOptions::validate() const {
  require(std::isfinite(heartbeat_period) && heartbeat_period > 0.0, "vehicle.heartbeat_period",
          "must be > 0", heartbeat_period);
  require(std::isfinite(command_delay) && command_delay >= 0.0, "vehicle.command_delay", "must be >= 0",
          command_delay);
  require(std::isfinite(restart_threshold) && restart_threshold > 0.0, "vehicle.restart_threshold",
          "must be > 0", restart_threshold);
  require(target_system != 0, "vehicle.target_system", "must be in [1, 255] (0 is broadcast)",
          int(target_system));
}

MavlinkVehicleLink::MavlinkVehicleLink(const MavlinkVehicleOptions& options)
    : options_((options.validate(), options)),
      socket_(options.listen, "vehicle.listen"),
      remote_(options.remote),
      encoder_(options.system_id, options.component_id) {}

void MavlinkVehicleLink::poll(double now, VehicleSample& newest) noexcept {
  const mavlink::ParserCounters before = parser_.counters();
  counters_.datagrams +=
      receive_frames(socket_, in_, parser_, [&](const mavlink::Frame& frame, const Endpoint& from) {
        if (frame.header.sysid != options_.target_system) {
          ++counters_.wrong_target;
          return;
        }
        if (!remote_.valid()) remote_ = from;  // learn where the autopilot listens
        handle(now, frame, newest);
      });
  count_parser_drops(before, parser_.counters(), counters_);
}

void MavlinkVehicleLink::handle(double now, const mavlink::Frame& frame, VehicleSample& newest) noexcept {
  if (frame.header.compid == options_.target_component) {
    counters_.sequence_gaps += static_cast<std::uint64_t>(sequence_gap(last_seq_, frame.header.seq));
    last_seq_ = frame.header.seq;
  }
  mavlink::Heartbeat hb;
  mavlink::LocalPositionNed lp;
  mavlink::Odometry od;
  mavlink::CommandAck ack;
  if (mavlink::decode(frame, hb)) {
    status_.last_heartbeat = now;
    status_.armed = (hb.base_mode & mavlink::kMavModeFlagSafetyArmed) != 0;
    status_.custom_mode = hb.custom_mode;
    status_.autopilot = hb.autopilot;
  } else if (mavlink::decode(frame, lp)) {
    if (options_.state != StateMessage::local_position_ned) return;
    if (!finite({lp.x, lp.y, lp.z, lp.vx, lp.vy, lp.vz})) {
      ++counters_.invalid_values;
      return;
    }
    State s;
    s.p_W = enu_from_ned(Vec3(lp.x, lp.y, lp.z));
    s.v_W = enu_from_ned(Vec3(lp.vx, lp.vy, lp.vz));
    accept_state(now, 1e-3 * lp.time_boot_ms, s, newest);
  } else if (mavlink::decode(frame, od)) {
    if (options_.state != StateMessage::odometry) return;
    if (!finite({od.x, od.y, od.z, od.vx, od.vy, od.vz}) || od.frame_id != mavlink::kMavFrameLocalNed ||
        (od.child_frame_id != mavlink::kMavFrameBodyFrd && od.child_frame_id != mavlink::kMavFrameLocalNed)) {
      ++counters_.invalid_values;
      return;
    }
    Vec3 v_ned(od.vx, od.vy, od.vz);
    if (od.child_frame_id == mavlink::kMavFrameBodyFrd) {
      const Mat3 R = rotation_from_quaternion(od.q);  // FRD body → NED
      if (R.isZero()) {
        ++counters_.invalid_values;
        return;
      }
      v_ned = R * v_ned;
    }
    State s;
    s.p_W = enu_from_ned(Vec3(od.x, od.y, od.z));
    s.v_W = enu_from_ned(v_ned);
    accept_state(now, 1e-6 * static_cast<double>(od.time_usec), s, newest);
  } else if (mavlink::decode(frame, ack)) {
    if (ack.command == status_.last_command) {
      status_.last_ack_result = ack.result;
      if (ack.result == 0) {  // MAV_RESULT_ACCEPTED
        if (ack.command == mavlink::kMavCmdDoSetMode) mode_done_ = true;
        if (ack.command == mavlink::kMavCmdComponentArmDisarm) arm_done_ = true;
      }
    }
  } else {
    ++counters_.unknown;  // a message we know but do not use here (e.g. SET_POSITION_TARGET echoed)
  }
}

void MavlinkVehicleLink::accept_state(double now, double vehicle_time, const State& state,
                                      VehicleSample& newest) noexcept {
  if (last_vehicle_time_ != kNever) {
    const bool silent = now - last_accepted_at_ > options_.restart_threshold;
    if (vehicle_time == last_vehicle_time_ && !silent) {
      ++counters_.duplicates;
      return;
    }
    if (vehicle_time < last_vehicle_time_) {
      if (!silent && last_vehicle_time_ - vehicle_time <= options_.restart_threshold) {
        ++counters_.out_of_order;
        return;
      }
      ++counters_.restarts;  // the autopilot (or its clock) restarted
    }
  }
  last_vehicle_time_ = vehicle_time;
  last_accepted_at_ = now;
  newest.state = state;
  newest.t_received = now;
  ++newest.samples;
  ++counters_.accepted;
}

void MavlinkVehicleLink::transmit(std::size_t bytes) noexcept {
  if (socket_.send(std::span<const std::uint8_t>(out_.data(), bytes), remote_)) {
    ++counters_.sent;
  } else {
    ++counters_.send_failures;
  }
}

void MavlinkVehicleLink::request_commands(double now) noexcept {
  if (now < next_command_) return;
  const bool want_mode = options_.mode != ModeRequest::none && !mode_done_;
  const bool want_arm = options_.arm && !arm_done_ && !want_mode;  // the mode first, then arming
  if (!want_mode && !want_arm) return;
  mavlink::CommandLong cmd;
  cmd.target_system = options_.target_system;
  cmd.target_component = options_.target_component;
  if (want_mode) {
    cmd.command = mavlink::kMavCmdDoSetMode;
    cmd.param[0] = mavlink::kMavModeFlagCustomModeEnabled;
    cmd.param[1] = options_.mode == ModeRequest::px4_offboard ? 6.0F : 4.0F;
  } else {
    cmd.command = mavlink::kMavCmdComponentArmDisarm;
    cmd.param[0] = 1.0F;
  }
  cmd.confirmation = static_cast<std::uint8_t>(std::min(status_.commands_sent, 255));
  transmit(encoder_.encode(cmd, out_));
  status_.last_command = cmd.command;
  status_.last_ack_result = 255;
  ++status_.commands_sent;
  next_command_ = now + 1.0;  // repeated every second until acknowledged
}

void MavlinkVehicleLink::send(double now, const Setpoint& setpoint) noexcept {
  if (!remote_.valid()) return;  // nobody to send to yet
  if (now >= next_heartbeat_) {
    mavlink::Heartbeat hb;  // an onboard controller, no autopilot of its own
    transmit(encoder_.encode(hb, out_));
    next_heartbeat_ = now + options_.heartbeat_period;
  }
  if (setpoint.kind == Setpoint::Kind::none) return;
  mavlink::SetPositionTargetLocalNed sp;
  sp.time_boot_ms = static_cast<std::uint32_t>(std::max(0.0, now) * 1e3);
  sp.target_system = options_.target_system;
  sp.target_component = options_.target_component;
  sp.coordinate_frame = mavlink::kMavFrameLocalNed;
  sp.x = sp.y = sp.z = sp.vx = sp.vy = sp.vz = sp.afx = sp.afy = sp.afz = 0.0F;
  sp.yaw = sp.yaw_rate = 0.0F;
  const auto put = [](const Vec3& v_W, float& x, float& y, float& z) {  // ENU in, NED on the wire
    const Vec3 v = ned_from_enu(v_W);
    x = static_cast<float>(v.x());
    y = static_cast<float>(v.y());
    z = static_cast<float>(v.z());
  };
  switch (setpoint.kind) {
    case Setpoint::Kind::acceleration:
      put(setpoint.a_W, sp.afx, sp.afy, sp.afz);
      sp.type_mask = mavlink::kTypeMaskAccelerationOnly;
      break;
    case Setpoint::Kind::velocity:
      put(setpoint.v_W, sp.vx, sp.vy, sp.vz);
      sp.type_mask = mavlink::kTypeMaskVelocityOnly;
      break;
    case Setpoint::Kind::position:
      put(setpoint.p_W, sp.x, sp.y, sp.z);
      sp.type_mask = mavlink::kTypeMaskPositionOnly;
      break;
    case Setpoint::Kind::none:
      break;
  }
  transmit(encoder_.encode(sp, out_));
  if (setpoint.kind == Setpoint::Kind::acceleration) {
    if (streaming_since_ == kNever) streaming_since_ = now;
    if (now - streaming_since_ >= options_.command_delay) request_commands(now);
  } else {
    streaming_since_ = kNever;
  }
}

// ---- pilot ----

void MavlinkPilotOptions::validate() const {
  for (const auto& [field, a] : {std::pair{"pilot.axes.forward", forward}, std::pair{"pilot.axes.left", left},
                                 std::pair{"pilot.axes.up", up}}) {
    require(a.axis == 'x' || a.axis == 'y' || a.axis == 'z' || a.axis == 'r', field,
            "must be one of x, y, z, r", std::string(1, a.axis));
  }
  require(std::isfinite(throttle_min) && throttle_min >= -1000.0 && throttle_min < 1000.0,
          "pilot.throttle_min", "must be in [-1000, 1000)", throttle_min);
  require(std::isfinite(throttle_centre) && throttle_centre > throttle_min && throttle_centre < 1000.0,
          "pilot.throttle_centre", "must be in (throttle_min, 1000)", throttle_centre);
  require(hold_button >= -1 && hold_button <= 15, "pilot.hold_button", "must be in [-1, 15] (-1 = none)",
          hold_button);
  require(std::isfinite(heartbeat_period) && heartbeat_period > 0.0, "pilot.heartbeat_period", "must be > 0",
          heartbeat_period);
}

MavlinkPilotLink::MavlinkPilotLink(const MavlinkPilotOptions& options)
    : options_((options.validate(), options)),
      socket_(options.listen, "pilot.listen"),
      remote_(options.remote),
      encoder_(options.system_id, options.component_id) {}

Vec3 MavlinkPilotLink::stick_of(const mavlink::ManualControl& m, const MavlinkPilotOptions& o) noexcept {
  const auto axis = [&](const ManualAxis& a) {
    double raw = 0.0;
    double centre = 0.0;
    double low = -1000.0;
    switch (a.axis) {
      case 'x':
        raw = m.x;
        break;
      case 'y':
        raw = m.y;
        break;
      case 'z':
        raw = m.z;
        centre = o.throttle_centre;
        low = o.throttle_min;
        break;
      default:
        raw = m.r;
        break;
    }
    if (raw == mavlink::kManualAxisInvalid) return 0.0;  // INT16_MAX: axis not sent
    const double half = raw >= centre ? 1000.0 - centre : centre - low;
    const double h = std::clamp((raw - centre) / half, -1.0, 1.0);
    return a.negate ? -h : h;
  };
  return {axis(o.forward), axis(o.left), axis(o.up)};
}

void MavlinkPilotLink::poll(double now, PilotSample& newest) noexcept {
  const mavlink::ParserCounters before = parser_.counters();
  counters_.datagrams +=
      receive_frames(socket_, in_, parser_, [&](const mavlink::Frame& frame, const Endpoint& from) {
        mavlink::ManualControl mc;
        if (!mavlink::decode(frame, mc)) {
          if (frame.info->id != mavlink::MessageId::heartbeat) ++counters_.unknown;
          if (!remote_.valid()) remote_ = from;
          return;
        }
        if (mc.target != options_.system_id && mc.target != 0) {
          ++counters_.wrong_target;
          return;
        }
        if (!remote_.valid()) remote_ = from;
        if (last_seq_ >= 0) {
          const int d = (static_cast<int>(frame.header.seq) - last_seq_ + 256) % 256;
          const bool silent = now - newest.t_received > 0.5;
          if (d == 0 && !silent) {
            ++counters_.duplicates;
            return;
          }
          if (d >= 128 && !silent) {
            ++counters_.out_of_order;
            return;
          }
          if (d >= 128 || (d == 0 && silent)) ++counters_.restarts;
          if (d > 1 && d < 128) counters_.sequence_gaps += static_cast<std::uint64_t>(d - 1);
        }
        last_seq_ = frame.header.seq;
        newest.stick = stick_of(mc, options_);
        const auto buttons = static_cast<std::uint32_t>(mc.buttons);
        newest.hold = options_.hold_button >= 0 && ((buttons >> options_.hold_button) & 1U) != 0;
        newest.t_received = now;
        ++newest.samples;
        ++counters_.accepted;
      });
  count_parser_drops(before, parser_.counters(), counters_);
  if (remote_.valid() && now >= next_heartbeat_) {
    mavlink::Heartbeat hb;  // we look like a vehicle to the ground station
    hb.type = mavlink::kMavTypeQuadrotor;
    hb.autopilot = mavlink::kMavAutopilotGeneric;
    const std::size_t bytes = encoder_.encode(hb, out_);
    if (socket_.send(std::span<const std::uint8_t>(out_.data(), bytes), remote_)) {
      ++counters_.sent;
    } else {
      ++counters_.send_failures;
    }
    next_heartbeat_ = now + options_.heartbeat_period;
  }
}

}  // namespace safeteleop::bridge
