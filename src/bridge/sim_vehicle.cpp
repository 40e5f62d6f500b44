#include "safeteleop/bridge/sim_vehicle.hpp"

#include <cmath>

#include "safeteleop/bridge/frames.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {
io::Scenario as_autopilot(io::Scenario scenario, double rate) {
  scenario.assist.rate = rate;
  scenario.assist.method = assist::Method::none;
  return scenario;
}
bool uses(std::uint16_t type_mask, std::uint16_t bits) noexcept { return (type_mask & bits) != bits; }
}  // namespace

void SimVehicleOptions::validate() const {
  require(std::isfinite(rate) && rate >= 1.0 && rate <= 1000.0, "sim.rate", "must be in [1, 1000] Hz", rate);
  require(std::isfinite(setpoint_timeout) && setpoint_timeout > 0.0, "sim.setpoint_timeout", "must be > 0",
          setpoint_timeout);
  require(std::isfinite(velocity_gain) && velocity_gain > 0.0, "sim.velocity_gain", "must be > 0",
          velocity_gain);
  require(std::isfinite(position_gain) && position_gain >= 0.0, "sim.position_gain", "must be >= 0",
          position_gain);
}

namespace {

/// The MAVLink side of an autopilot: SET_POSITION_TARGET_LOCAL_NED and COMMAND_LONG in; HEARTBEAT,
/// LOCAL_POSITION_NED (and ODOMETRY) out.
class MavlinkSimTransport final : public SimTransport {
 public:
  explicit MavlinkSimTransport(const SimVehicleOptions& options)
      : options_(options),
        socket_(options.listen, "sim.listen"),
        encoder_(options.system_id, options.component_id) {
    require(options.remote.valid(), "sim.remote", "must be set (where the state goes)");
  }

  void read(double now, AutopilotSetpoint& setpoint, double& received_at,
            SimVehicleCounters& counters) override {
    const std::uint64_t dropped_before = parser_.counters().dropped();
    (void)receive_frames(socket_, in_, parser_, [&](const mavlink::Frame& frame, const Endpoint&) {
      mavlink::SetPositionTargetLocalNed sp;
      mavlink::CommandLong cmd;
      if (mavlink::decode(frame, sp)) {
        if (sp.target_system != options_.system_id && sp.target_system != 0) return;
        if (sp.coordinate_frame != mavlink::kMavFrameLocalNed) return;  // the only frame this autopilot flies
        setpoint.acceleration = uses(sp.type_mask, mavlink::kIgnoreAcceleration);
        setpoint.velocity = uses(sp.type_mask, mavlink::kIgnoreVelocity);
        setpoint.position = uses(sp.type_mask, mavlink::kIgnorePosition);
        setpoint.a_W = enu_from_ned(Vec3(sp.afx, sp.afy, sp.afz));
        setpoint.v_W = enu_from_ned(Vec3(sp.vx, sp.vy, sp.vz));
        setpoint.p_W = enu_from_ned(Vec3(sp.x, sp.y, sp.z));
        received_at = now;
        if (setpoint.acceleration) {
          ++counters.acceleration_setpoints;
        } else if (setpoint.velocity) {
          ++counters.velocity_setpoints;
        } else if (setpoint.position) {
          ++counters.position_setpoints;
        }
      } else if (mavlink::decode(frame, cmd)) {
        if (cmd.target_system != options_.system_id) return;
        ++counters.commands;
        mavlink::CommandAck ack{cmd.command, 0};  // MAV_RESULT_ACCEPTED
        if (cmd.command == mavlink::kMavCmdComponentArmDisarm) {
          counters.armed = cmd.param[0] == 1.0F;
        } else if (cmd.command == mavlink::kMavCmdDoSetMode) {
          counters.custom_mode = static_cast<std::uint32_t>(cmd.param[1]);
        } else {
          ack.result = 3;  // MAV_RESULT_UNSUPPORTED
        }
        transmit(encoder_.encode(ack, out_), counters);
      }
    });
    counters.malformed += parser_.counters().dropped() - dropped_before;
  }

  void publish(double now, double t, const State& s, SimVehicleCounters& counters) override {
    if (now >= next_heartbeat_) {
      mavlink::Heartbeat hb;
      hb.type = mavlink::kMavTypeQuadrotor;
      hb.autopilot = mavlink::kMavAutopilotGeneric;
      hb.base_mode =
          static_cast<std::uint8_t>((counters.armed ? mavlink::kMavModeFlagSafetyArmed : 0) |
                                    (counters.custom_mode != 0 ? mavlink::kMavModeFlagCustomModeEnabled : 0));
      hb.custom_mode = counters.custom_mode;
      transmit(encoder_.encode(hb, out_), counters);
      next_heartbeat_ = now + 1.0;
    }
    const Vec3 p = ned_from_enu(s.p_W);
    const Vec3 v = ned_from_enu(s.v_W);
    mavlink::LocalPositionNed lp{static_cast<std::uint32_t>(std::llround(t * 1e3)),
                                 static_cast<float>(p.x()),
                                 static_cast<float>(p.y()),
                                 static_cast<float>(p.z()),
                                 static_cast<float>(v.x()),
                                 static_cast<float>(v.y()),
                                 static_cast<float>(v.z())};
    transmit(encoder_.encode(lp, out_), counters);
    if (options_.odometry) {
      mavlink::Odometry od;  // yaw 0: FRD body = NED, so the body velocity equals the NED velocity
      od.time_usec = static_cast<std::uint64_t>(std::llround(t * 1e6));
      od.x = lp.x;
      od.y = lp.y;
      od.z = lp.z;
      od.vx = lp.vx;
      od.vy = lp.vy;
      od.vz = lp.vz;
      od.pose_covariance[0] = std::nanf("");
      od.velocity_covariance[0] = std::nanf("");
      od.quality = 100;
      transmit(encoder_.encode(od, out_), counters);
    }
  }

  [[nodiscard]] std::string describe() const override {
    return "MAVLink system " + std::to_string(int(options_.system_id)) + " on " +
           socket_.local().to_string() + ", state to " + options_.remote.to_string();
  }

 private:
  void transmit(std::size_t bytes, SimVehicleCounters& counters) noexcept {
    if (socket_.send(std::span<const std::uint8_t>(out_.data(), bytes), options_.remote)) ++counters.sent;
  }

  SimVehicleOptions options_;
  UdpSocket socket_;
  mavlink::Parser parser_;
  mavlink::Encoder encoder_;
  mavlink::FrameBuffer out_{};
  std::array<std::uint8_t, 2048> in_{};
  double next_heartbeat_ = -1e300;
};

}  // namespace

std::unique_ptr<SimTransport> make_mavlink_sim_transport(const SimVehicleOptions& options) {
  return std::make_unique<MavlinkSimTransport>(options);
}

SimVehicle::SimVehicle(const io::Scenario& scenario, const SimVehicleOptions& options,
                       flight::FlightOptions flight_options, std::unique_ptr<SimTransport> transport)
    : options_((options.validate(), options)),
      flight_(as_autopilot(scenario, options.rate),
              [&] {
                flight_options.method = assist::Method::none;
                return flight_options;
              }()),
      transport_(std::move(transport)) {
  require(transport_ != nullptr, "sim", "a transport is required");
}

SimVehicle::SimVehicle(const io::Scenario& scenario, const SimVehicleOptions& options,
                       flight::FlightOptions flight_options)
    : SimVehicle(scenario, options, std::move(flight_options), make_mavlink_sim_transport(options)) {}

void SimVehicle::cycle(double now) {
  transport_->read(now, setpoint_, setpoint_at_, counters_);
  const State x = flight_.true_state();
  const bool fresh = now - setpoint_at_ <= options_.setpoint_timeout;
  const AutopilotSetpoint& sp = setpoint_;
  Vec3 a = -options_.velocity_gain * x.v_W;  // failsafe: brake to hover
  if (!fresh) {
    ++counters_.failsafe_cycles;
  } else if (sp.acceleration) {
    a = sp.a_W;
  } else if (sp.velocity) {
    a = options_.velocity_gain * (sp.v_W - x.v_W);
    if (sp.position) a += options_.position_gain * (sp.p_W - x.p_W);
  } else if (sp.position) {
    a = options_.position_gain * (sp.p_W - x.p_W) - options_.velocity_gain * x.v_W;
  }
  if (!a.allFinite()) a = -options_.velocity_gain * x.v_W;  // a NaN setpoint field: the failsafe
  command_W_ = a;
  (void)flight_.step_cycle(a);
  ++counters_.cycles;
  transport_->publish(now, flight_.t(), flight_.true_state(), counters_);
}

}  // namespace safeteleop::bridge
