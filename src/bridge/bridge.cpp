#include "safeteleop/bridge/bridge.hpp"

#include <algorithm>
#include <cmath>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/distance.hpp"

namespace safeteleop::bridge {

const char* to_string(StaleAction action) noexcept {
  switch (action) {
    case StaleAction::brake:
      return "brake";
    case StaleAction::hold:
      return "hold";
  }
  return "?";
}

const char* to_string(Mode mode) noexcept {
  switch (mode) {
    case Mode::waiting_for_state:
      return "waiting_for_state";
    case Mode::assisting:
      return "assisting";
    case Mode::pilot_lost:
      return "pilot_lost";
    case Mode::hold:
      return "hold";
    case Mode::state_stale:
      return "state_stale";
  }
  return "?";
}

void BridgeOptions::validate() const {
  require(std::isfinite(state_timeout) && state_timeout > 0.0, "bridge.state_timeout", "must be > 0",
          state_timeout);
  require(std::isfinite(pilot_timeout) && pilot_timeout > 0.0, "bridge.pilot_timeout", "must be > 0",
          pilot_timeout);
  require(std::isfinite(brake_time_constant) && brake_time_constant > 0.0, "bridge.brake_time_constant",
          "must be > 0", brake_time_constant);
  stick.validate("pilot.stick");
  hmi.validate();
}

Bridge::Bridge(const assist::Options& assist_options, std::vector<geometry::Polytope> map,
               const BridgeOptions& options, BridgeLinks links)
    : assistant_(assist_options),
      options_(options),
      pilot_(std::move(links.pilot)),
      vehicle_(std::move(links.vehicle)),
      obstacle_link_(std::move(links.obstacles)),
      status_(std::move(links.status)),
      map_(std::move(map)),
      hmi_([&] {
        operators::HmiOptions hmi = options.hmi;
        hmi.sample_time = 1.0 / assist_options.rate;
        return hmi;
      }()) {
  options_.validate();
  require(pilot_ != nullptr, "pilot", "a pilot link is required");
  require(vehicle_ != nullptr, "vehicle", "a vehicle link is required");
  options_.hmi.sample_time = 1.0 / assist_options.rate;
  require(static_cast<int>(map_.size()) <= assist_options.max_obstacles, "obstacles",
          "more obstacles than assist.max_obstacles", map_.size());
  // The sensor link's obstacles take the slots after the map's: capacity for all of them, never more.
  obstacles_.reserve(static_cast<std::size_t>(assist_options.max_obstacles));
  for (std::size_t i = 0; i < map_.size(); ++i) {
    assist::Obstacle o;
    o.shape = &map_[i];
    o.id = static_cast<int>(i);
    obstacles_.push_back(o);
  }
  assistant_.prepare(obstacles_);
  map_count_ = obstacles_.size();
  // Full deflection = the edge of the acceleration box on that side (the larger magnitude per axis).
  const assist::Box3& box = assist_options.acceleration;
  full_scale_ = box.upper.cwiseAbs().cwiseMax(box.lower.cwiseAbs());
}

Bridge::~Bridge() = default;

Vec3 Bridge::braking_command(const State& state) const noexcept {
  const assist::Box3& box = assistant_.options().acceleration;
  return (-state.v_W / options_.brake_time_constant).cwiseMax(box.lower).cwiseMin(box.upper);
}

double Bridge::clearance(const Vec3& p_W) const noexcept {
  double clearance = std::numeric_limits<double>::infinity();
  for (const assist::Obstacle& o : obstacles_)
    clearance = std::min(clearance, geometry::sphere_signed_distance(*o.shape, p_W - o.offset_W,
                                                                     assistant_.options().vehicle_radius)
                                        .distance);
  return clearance;
}

const CycleReport& Bridge::cycle(double now) noexcept {
  const std::int64_t started_ns = monotonic_ns();
  CycleReport& r = report_;
  r.t = now;
  r.cycle = counters_.cycles++;
  r.events = 0;
  r.assistant_ran = false;
  r.result = assist::Result{};
  r.a_operator.setZero();
  r.setpoint = Setpoint{};

  // 1. links
  const std::uint64_t state_samples = vehicle_sample_.samples;
  pilot_->poll(now, pilot_sample_);
  vehicle_->poll(now, vehicle_sample_);
  if (state_samples == 0 && vehicle_sample_.samples > 0) r.events |= kEventFirstState;
  obstacles_.resize(map_count_);  // within capacity: no allocation
  r.sensor_obstacles = 0;
  if (obstacle_link_ != nullptr) {
    const std::span<const assist::Obstacle> seen = obstacle_link_->poll(now, vehicle_sample_.state);
    // bridge.yaml checks that the sensor's max_obstacles fits beside the map; beyond it, dropped and counted.
    const std::size_t room = static_cast<std::size_t>(assistant_.options().max_obstacles) - map_count_;
    const std::size_t n = std::min(seen.size(), room);
    obstacles_.insert(obstacles_.end(), seen.begin(), seen.begin() + static_cast<std::ptrdiff_t>(n));
    counters_.sensor_obstacles_dropped += seen.size() - n;
    r.sensor_obstacles = static_cast<int>(n);
  }
  r.state_age = vehicle_sample_.samples == 0 ? std::numeric_limits<double>::infinity()
                                             : now - vehicle_sample_.t_received;
  r.pilot_age =
      pilot_sample_.samples == 0 ? std::numeric_limits<double>::infinity() : now - pilot_sample_.t_received;
  r.state = vehicle_sample_.state;

  // 2. the state
  const bool state_fresh = r.state_age <= options_.state_timeout;
  if (state_fresh != state_was_fresh_ && vehicle_sample_.samples > 0) {
    if (state_fresh) {
      r.events |= kEventStateRecovered;
    } else {
      r.events |= kEventStateLost;
      ++counters_.state_lost;
    }
  }
  state_was_fresh_ = state_fresh;
  const bool pilot_fresh = r.pilot_age <= options_.pilot_timeout;
  if (pilot_fresh != pilot_was_fresh_) {
    if (pilot_fresh) {
      r.events |= kEventPilotRecovered;
    } else {
      r.events |= kEventPilotLost;
      ++counters_.pilot_lost;
    }
  }
  pilot_was_fresh_ = pilot_fresh;

  if (vehicle_sample_.samples == 0) {
    r.mode = Mode::waiting_for_state;
  } else if (!state_fresh) {
    r.mode = Mode::state_stale;
    if (options_.on_stale_state == StaleAction::brake) {
      r.setpoint.kind = Setpoint::Kind::velocity;
      r.setpoint.v_W.setZero();
    } else {
      r.setpoint.kind = Setpoint::Kind::position;
      r.setpoint.p_W = vehicle_sample_.state.p_W;
    }
    assistant_.reset();  // its plan was made on state we no longer trust
  } else {
    // 3. the pilot's command
    if (!pilot_fresh) {
      r.mode = Mode::pilot_lost;
      r.a_operator = braking_command(r.state);
    } else if (pilot_sample_.hold) {
      r.mode = Mode::hold;
      r.a_operator = braking_command(r.state);
    } else {
      r.mode = Mode::assisting;
      if (pilot_sample_.acceleration) {
        r.a_operator = pilot_sample_.a_W;
      } else {
        const Vec3 shaped = options_.stick.apply(pilot_sample_.stick);
        r.a_operator = hmi_.map(shaped.cwiseProduct(full_scale_));
      }
    }
    // 4. the assistant
    r.result = assistant_.step(now, r.state, r.a_operator, obstacles_);
    r.assistant_ran = true;
    r.setpoint.kind = Setpoint::Kind::acceleration;
    r.setpoint.a_W = r.result.a_assisted;
  }

  // 5. out
  vehicle_->send(now, r.setpoint);  // kind none: only the link's heartbeat
  double cue = 0.0;
  if (r.assistant_ran && assist::is_obstacle_status(r.result.status)) {
    const double scale = full_scale_.norm();
    cue = scale > 0.0 ? std::min(1.0, r.result.a_corrective.norm() / scale) : 0.0;
  }
  pilot_->cue(cue);
  r.clearance =
      vehicle_sample_.samples == 0 ? std::numeric_limits<double>::infinity() : clearance(r.state.p_W);
  ++counters_.cycles_by_mode[static_cast<int>(r.mode)];
  r.cycle_us = static_cast<double>(monotonic_ns() - started_ns) * 1e-3;
  if (status_ != nullptr) status_->publish(r);
  return r;
}

}  // namespace safeteleop::bridge
