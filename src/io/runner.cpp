// The closed-loop scenario runner: see include/safeteleop/io/runner.hpp.
#include "safeteleop/io/runner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "runner_controller.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/operator/human_model.hpp"
#include "safeteleop/operator/operator.hpp"
#include "safeteleop/sim/disturbance.hpp"
#include "safeteleop/sim/vehicle.hpp"

namespace safeteleop::io {

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) noexcept {
  std::uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void RunOptions::validate() const {
  if (duration) require(std::isfinite(*duration) && *duration > 0.0, "duration", "must be > 0", *duration);
  require(snapshots >= 0, "snapshots", "must be >= 0", snapshots);
}

namespace {

// Seed tags of the random sources.
constexpr std::uint64_t kTagDisturbance = 1, kTagSensor = 2, kTagOperator = 3, kTagObstacle = 100;

/// Method `none`: a_assisted = a_operator clipped to the acceleration box.
class PassThrough final : public detail::Controller {
 public:
  explicit PassThrough(const assist::Box3& box) : box_(box) {}
  assist::Result step(double, const State&, const Vec3& a_operator,
                      std::span<const assist::Obstacle>) noexcept override {
    assist::Result r;
    r.a_assisted = a_operator.cwiseMax(box_.lower).cwiseMin(box_.upper);
    r.a_corrective = r.a_assisted - a_operator;
    r.status = assist::Status::inactive;
    return r;
  }
  std::string dump_last_step(double) const override { return {}; }

 private:
  assist::Box3 box_;
};

/// `script:` of the scenario file: piecewise constant, a(t) = entry with the largest t_i <= t (0 before).
class StepScriptOperator final : public operators::Operator {
 public:
  StepScriptOperator(std::vector<ScriptEntry> script, const operators::AccelerationLimits& limits,
                     const operators::Goal& goal)
      : Operator(limits, goal), script_(std::move(script)) {}

 private:
  Vec3 do_command(double t, const State&) noexcept override {
    Vec3 a = Vec3::Zero();
    for (const ScriptEntry& e : script_) {
      if (e.t <= t) a = e.acceleration;
    }
    return a;
  }
  std::vector<ScriptEntry> script_;
};

std::unique_ptr<operators::Operator> make_operator(const OperatorSpec& spec, const assist::Box3& box,
                                                   const std::optional<GoalSpec>& goal_spec, double Ts,
                                                   std::uint64_t seed) {
  const operators::AccelerationLimits limits{box.lower, box.upper};
  operators::Goal goal;
  if (goal_spec) goal = {true, goal_spec->position, goal_spec->tolerance};
  switch (spec.model) {
    case OperatorModel::constant:
      return std::make_unique<operators::ConstantOperator>(operators::ConstantOptions{spec.constant}, limits,
                                                           goal);
    case OperatorModel::script:
      return std::make_unique<StepScriptOperator>(spec.script, limits, goal);
    case OperatorModel::pursuit: {
      operators::PursuitOptions o;
      o.path = spec.path;
      o.speed = spec.speed;
      o.sample_time = Ts;
      o.seed = seed;
      if (goal_spec) o.goal_tolerance = goal_spec->tolerance;
      const PursuitGains& g = spec.gains;
      auto set = [](double& field, const std::optional<double>& value) {
        if (value) field = *value;
      };
      set(o.hmi_gain, g.hmi_gain);
      set(o.near_gain, g.near_gain);
      set(o.near_preview, g.near_preview);
      set(o.far_gain, g.far_gain);
      set(o.far_lag, g.far_lag);
      set(o.far_preview, g.far_preview);
      set(o.error_gain, g.error_gain);
      set(o.lead_time, g.lead_time);
      set(o.lag_time, g.lag_time);
      set(o.nms_frequency, g.nms_frequency);
      set(o.nms_damping, g.nms_damping);
      set(o.noise_std, g.noise_std);
      set(o.noise_bandwidth, g.noise_bandwidth);
      set(o.max_lead, g.max_lead);
      return std::make_unique<operators::PursuitOperator>(o, limits);
    }
  }
  throw InvalidArgument("operator.model: unknown model");
}

sim::DisturbanceModel to_sim(DisturbanceModel m) {
  switch (m) {
    case DisturbanceModel::none:
      return sim::DisturbanceModel::kNone;
    case DisturbanceModel::random:
      return sim::DisturbanceModel::kRandom;
    case DisturbanceModel::worst_case:
      return sim::DisturbanceModel::kWorstCase;
    case DisturbanceModel::wind:
      return sim::DisturbanceModel::kWind;
  }
  return sim::DisturbanceModel::kNone;
}

}  // namespace

RunOutput run_scenario(const Scenario& scenario_in, const RunOptions& options) {
  options.validate();
  RunOutput out;
  out.scenario = scenario_in;
  Scenario& sc = out.scenario;
  if (options.method) sc.assist.method = *options.method;
  if (options.duration) sc.duration = *options.duration;
  out.seed = options.seed.value_or(sc.seed);
  sc.seed = out.seed;
  sc.assist.vehicle_radius = sc.vehicle.radius;
  require(std::isfinite(sc.assist.rate) && sc.assist.rate > 0.0, "assist.rate", "must be > 0",
          sc.assist.rate);
  require(std::isfinite(sc.physics.rate) && sc.physics.rate >= 500.0, "physics.rate", "must be >= 500 Hz",
          sc.physics.rate);
  require(std::isfinite(sc.duration) && sc.duration > 0.0, "duration", "must be > 0", sc.duration);

  // Without timing the run must not depend on wall time: lift the assistant's QP deadline (1000 s).
  if (!options.record_timing && sc.assist.deadline_us == 0.0) sc.assist.deadline_us = 1e9;
  const double h = 1.0 / sc.physics.rate;
  const double Ts = 1.0 / sc.assist.rate;
  require(Ts >= h * (1.0 - 1e-9), "assist.rate", "must not exceed physics.rate", sc.assist.rate);
  const double radius = sc.vehicle.radius;

  // ---- setup (allocates) ----
  const std::size_t n_obs = sc.obstacles.size();
  out.obstacles.reserve(n_obs);
  std::vector<std::optional<sim::ObstacleMotion>> motions(n_obs);
  for (std::size_t i = 0; i < n_obs; ++i) {
    const ObstacleSpec& spec = sc.obstacles[i];
    out.obstacles.push_back(make_polytope(spec));
    out.obstacle_names.push_back(spec.name);
    if (spec.motion) {
      out.obstacles_move = true;
      motions[i].emplace(sim::ObstacleMotionOptions{spec.motion->velocity, spec.motion->acceleration_bound,
                                                    mix_seed(out.seed, kTagObstacle + i)});
    }
  }
  std::vector<assist::Obstacle> seen(n_obs);
  for (std::size_t i = 0; i < n_obs; ++i) {
    seen[i].shape = &out.obstacles[i];
    seen[i].id = static_cast<int>(i);
    if (sc.obstacles[i].motion) {
      seen[i].Q_state = sc.obstacles[i].motion->Q_state;
      seen[i].Q_accel = sc.obstacles[i].motion->Q_accel;
    }
  }

  std::unique_ptr<detail::Controller> controller;
  if (sc.assist.method == assist::Method::none) {
    controller = std::make_unique<PassThrough>(sc.assist.acceleration);
  } else {
    controller = detail::make_assistant_controller(sc.assist);
  }
  controller->prepare(seen);

  std::unique_ptr<sim::Vehicle> vehicle = sim::make_vehicle(sc.vehicle.model, sc.vehicle.initial);
  std::unique_ptr<operators::Operator> pilot = make_operator(
      sc.pilot, sc.assist.acceleration, sc.goal, Ts, mix_seed(out.seed, sc.pilot.seed + kTagOperator));

  // Clearance to every true obstacle at the current offsets; also the direction to the nearest point.
  Vec3 towards_nearest = Vec3::Zero();
  auto clearance_at = [&](const Vec3& p_W) noexcept {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n_obs; ++i) {
      const Vec3 offset = motions[i] ? motions[i]->translation_W() : Vec3::Zero();
      const geometry::PointDistance d =
          geometry::sphere_signed_distance(out.obstacles[i], p_W - offset, radius);
      if (d.distance < best) {
        best = d.distance;
        towards_nearest = d.nearest_W + offset - p_W;
      }
    }
    return best;
  };

  sim::DisturbanceOptions dist_options;
  dist_options.model = to_sim(sc.disturbance.model);
  dist_options.set = geometry::Ellipsoid3(sc.disturbance.center, sc.disturbance.shape);
  dist_options.wind_W = sc.disturbance.acceleration;
  dist_options.seed = mix_seed(out.seed, sc.disturbance.seed + kTagDisturbance);
  sim::Disturbance disturbance(dist_options,
                               [&towards_nearest](double, const State&) { return towards_nearest; });
  const double resample_period = sc.disturbance.period;

  sim::SensorNoiseOptions noise_options;
  noise_options.enabled = !sc.sensor_noise.shape.isZero(0.0) || !sc.sensor_noise.center.isZero(0.0);
  noise_options.set = geometry::Ellipsoid6(sc.sensor_noise.center, sc.sensor_noise.shape);
  noise_options.seed = mix_seed(out.seed, sc.sensor_noise.seed + kTagSensor);
  sim::SensorNoise sensor(noise_options);

  const auto physics_steps = static_cast<long>(std::llround(sc.duration / h));
  const auto cycles = static_cast<std::size_t>(std::ceil(sc.duration / Ts - 1e-9));
  out.log.reserve(cycles);
  if (out.obstacles_move) out.obstacle_log.reserve(cycles * n_obs);
  out.physics_positions_W.reserve(static_cast<std::size_t>(physics_steps / 10 + 2));
  std::vector<std::size_t> snapshot_cycles;
  for (int s = 0; s < options.snapshots; ++s) {
    snapshot_cycles.push_back(static_cast<std::size_t>(s + 1) * cycles /
                              static_cast<std::size_t>(options.snapshots + 1));
  }

  // ---- the loop ----
  double clearance_now = clearance_at(vehicle->state().p_W);
  Vec3 a_assisted = Vec3::Zero();
  Vec3 w = Vec3::Zero();
  double next_resample = 0.0;
  std::size_t k = 0;
  double next_progress = 1.0;
  for (long j = 0; j < physics_steps; ++j) {
    const double t = static_cast<double>(j) * h;
    if (k < cycles && t >= static_cast<double>(k) * Ts - 1e-9) {
      const State truth = vehicle->state();
      const State observed = sensor.observe(truth);
      const Vec3 a_operator = pilot->command(t, observed);
      for (std::size_t i = 0; i < n_obs; ++i) {
        if (motions[i]) {
          seen[i].offset_W = motions[i]->translation_W();
          seen[i].velocity_W = motions[i]->velocity_W();
          out.obstacle_log.push_back({t, static_cast<int>(i), seen[i].offset_W});
        }
      }
      const std::int64_t t0 = options.record_timing ? monotonic_ns() : 0;
      const assist::Result result = controller->step(t, observed, a_operator, seen);
      const std::int64_t t1 = options.record_timing ? monotonic_ns() : 0;
      a_assisted = result.a_assisted;
      LogRow row;
      row.t = t;
      row.state = truth;
      row.a_operator = a_operator;
      row.a_assisted = a_assisted;
      row.status = result.status;
      row.cycle_us = static_cast<double>(t1 - t0) * 1e-3;
      row.clearance = clearance_now;
      row.clearance_min = clearance_now;
      row.active_obstacles = result.active_obstacles;
      out.log.push_back(row);
      if (options.dump_steps) {
        std::string line = controller->dump_last_step(t);
        if (!line.empty()) out.steps_jsonl.push_back(std::move(line));
      }
      if (std::find(snapshot_cycles.begin(), snapshot_cycles.end(), k) != snapshot_cycles.end()) {
        Snapshot snap{t, truth.p_W, {}, {}};
        for (std::size_t i = 0; i < n_obs; ++i) snap.obstacle_offsets_W.push_back(seen[i].offset_W);
        controller->fill_snapshot(snap.sets);
        out.snapshots.push_back(std::move(snap));
      }
      ++k;
    }
    if (j % 10 == 0) out.physics_positions_W.push_back(vehicle->state().p_W);
    if (dist_options.model != sim::DisturbanceModel::kRandom || t >= next_resample - 1e-12) {
      w = disturbance.sample(t, vehicle->state());
      if (resample_period > 0.0) next_resample = t + resample_period;
    }
    const sim::StepStatus status = vehicle->step(h, a_assisted, w);
    if (status == sim::StepStatus::kInvalidInput || status == sim::StepStatus::kDiverged)
      ++out.vehicle_failures;
    for (auto& m : motions) {
      if (m) (void)m->step(h);
    }
    clearance_now = clearance_at(vehicle->state().p_W);
    out.log.back().clearance_min = std::min(out.log.back().clearance_min, clearance_now);
    if (options.progress && t + h >= next_progress) {
      options.progress(t + h, sc.duration);
      next_progress += 1.0;
    }
  }
  out.physics_positions_W.push_back(vehicle->state().p_W);

  std::optional<SummaryGoal> goal;
  if (sc.goal) goal = SummaryGoal{sc.goal->position, sc.goal->tolerance};
  out.summary = summarize(out.log, sc.name, method_name(sc.assist.method), out.seed,
                          static_cast<double>(physics_steps) * h, goal);
  return out;
}

}  // namespace safeteleop::io
