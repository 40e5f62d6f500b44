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
  require(remote.valid(), "sim.remote", "must be set (where the state goes)");
}

SimVehicle::SimVehicle(const io::Scenario& scenario, const SimVehicleOptions& options,
                       flight::FlightOptions flight_options)
    : options_((options.validate(), options)),
      flight_(as_autopilot(scenario, options.rate),
              [&] {
                flight_options.method = assist::Method::none;
                return flight_options;
              }()),
      socket_(options.listen, "sim.listen"),
      encoder_(options.system_id, options.component_id) {}

void SimVehicle::transmit(std::size_t bytes) noexcept {
  if (socket_.send(std::span<const std::uint8_t>(out_.data(), bytes), options_.remote)) ++counters_.sent;
}

void SimVehicle::read(double now) {
  const std::uint64_t dropped_before = parser_.counters().dropped();
  (void)receive_frames(socket_, in_, parser_, [&](const mavlink::Frame& frame, const Endpoint&) {
    mavlink::SetPositionTargetLocalNed sp;
    mavlink::CommandLong cmd;
    if (mavlink::decode(frame, sp)) {
      if (sp.target_system != options_.system_id && sp.target_system != 0) return;
      if (sp.coordinate_frame != mavlink::kMavFrameLocalNed) return;  // the only frame this autopilot flies
      setpoint_ = sp;
      setpoint_at_ = now;
      if (uses(sp.type_mask, mavlink::kIgnoreAcceleration)) {
        ++counters_.acceleration_setpoints;
      } else if (uses(sp.type_mask, mavlink::kIgnoreVelocity)) {
        ++counters_.velocity_setpoints;
      } else if (uses(sp.type_mask, mavlink::kIgnorePosition)) {
        ++counters_.position_setpoints;
      }
    } else if (mavlink::decode(frame, cmd)) {
      if (cmd.target_system != options_.system_id) return;
      ++counters_.commands;
      mavlink::CommandAck ack{cmd.command, 0};  // MAV_RESULT_ACCEPTED
      if (cmd.command == mavlink::kMavCmdComponentArmDisarm) {
        counters_.armed = cmd.param[0] == 1.0F;
      } else if (cmd.command == mavlink::kMavCmdDoSetMode) {
        counters_.custom_mode = static_cast<std::uint32_t>(cmd.param[1]);
      } else {
        ack.result = 3;  // MAV_RESULT_UNSUPPORTED
      }
      transmit(encoder_.encode(ack, out_));
    }
  });
  counters_.malformed += parser_.counters().dropped() - dropped_before;
}

void SimVehicle::cycle(double now) {
  read(now);
  const State x = flight_.true_state();
  const bool fresh = now - setpoint_at_ <= options_.setpoint_timeout;
  const mavlink::SetPositionTargetLocalNed& sp = setpoint_;
  Vec3 a = -options_.velocity_gain * x.v_W;  // failsafe: brake to hover
  if (!fresh) {
    ++counters_.failsafe_cycles;
  } else if (uses(sp.type_mask, mavlink::kIgnoreAcceleration)) {
    a = enu_from_ned(Vec3(sp.afx, sp.afy, sp.afz));
  } else if (uses(sp.type_mask, mavlink::kIgnoreVelocity)) {
    a = options_.velocity_gain * (enu_from_ned(Vec3(sp.vx, sp.vy, sp.vz)) - x.v_W);
    if (uses(sp.type_mask, mavlink::kIgnorePosition))
      a += options_.position_gain * (enu_from_ned(Vec3(sp.x, sp.y, sp.z)) - x.p_W);
  } else if (uses(sp.type_mask, mavlink::kIgnorePosition)) {
    a = options_.position_gain * (enu_from_ned(Vec3(sp.x, sp.y, sp.z)) - x.p_W) -
        options_.velocity_gain * x.v_W;
  }
  if (!a.allFinite()) a = -options_.velocity_gain * x.v_W;  // a NaN setpoint field: the failsafe
  command_W_ = a;
  (void)flight_.step_cycle(a);
  ++counters_.cycles;

  if (now >= next_heartbeat_) {
    mavlink::Heartbeat hb;
    hb.type = mavlink::kMavTypeQuadrotor;
    hb.autopilot = mavlink::kMavAutopilotGeneric;
    hb.base_mode =
        static_cast<std::uint8_t>((counters_.armed ? mavlink::kMavModeFlagSafetyArmed : 0) |
                                  (counters_.custom_mode != 0 ? mavlink::kMavModeFlagCustomModeEnabled : 0));
    hb.custom_mode = counters_.custom_mode;
    transmit(encoder_.encode(hb, out_));
    next_heartbeat_ = now + 1.0;
  }
  const State s = flight_.true_state();
  const Vec3 p = ned_from_enu(s.p_W);
  const Vec3 v = ned_from_enu(s.v_W);
  const double t = flight_.t();
  mavlink::LocalPositionNed lp{static_cast<std::uint32_t>(std::llround(t * 1e3)),
                               static_cast<float>(p.x()),
                               static_cast<float>(p.y()),
                               static_cast<float>(p.z()),
                               static_cast<float>(v.x()),
                               static_cast<float>(v.y()),
                               static_cast<float>(v.z())};
  transmit(encoder_.encode(lp, out_));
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
    transmit(encoder_.encode(od, out_));
  }
}

}  // namespace safeteleop::bridge
