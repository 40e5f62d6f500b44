// A flight stepped one assistant cycle at a time: see include/safeteleop/flight/flight.hpp.
#include "safeteleop/flight/flight.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/seed.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/operator/human_model.hpp"
#include "safeteleop/operator/operator.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"
#include "safeteleop/sim/depth_sensor.hpp"
#include "safeteleop/sim/disturbance.hpp"
#include "safeteleop/sim/vehicle.hpp"

namespace safeteleop::flight {

void FlightOptions::validate() const {
  if (duration) require(std::isfinite(*duration) && *duration > 0.0, "duration", "must be > 0", *duration);
}

namespace {

// Seed tags of the random sources.
constexpr std::uint64_t kTagDisturbance = 1, kTagSensor = 2, kTagOperator = 3, kTagDepthSensor = 4,
                        kTagObstacle = 100;

/// `script:` of the scenario file: piecewise constant, a(t) = entry with the largest t_i <= t (0 before).
class StepScriptOperator final : public operators::Operator {
 public:
  StepScriptOperator(std::vector<io::ScriptEntry> script, const operators::AccelerationLimits& limits,
                     const operators::Goal& goal)
      : Operator(limits, goal), script_(std::move(script)) {}

 private:
  Vec3 do_command(double t, const State&) noexcept override {
    Vec3 a = Vec3::Zero();
    for (const io::ScriptEntry& e : script_) {
      if (e.t <= t) a = e.acceleration;
    }
    return a;
  }
  std::vector<io::ScriptEntry> script_;
};

std::unique_ptr<operators::Operator> make_operator(const io::OperatorSpec& spec, const assist::Box3& box,
                                                   const std::optional<io::GoalSpec>& goal_spec, double Ts,
                                                   std::uint64_t seed) {
  const operators::AccelerationLimits limits{box.lower, box.upper};
  operators::Goal goal;
  if (goal_spec) goal = {true, goal_spec->position, goal_spec->tolerance};
  switch (spec.model) {
    case io::OperatorModel::constant:
      return std::make_unique<operators::ConstantOperator>(operators::ConstantOptions{spec.constant}, limits,
                                                           goal);
    case io::OperatorModel::script:
      return std::make_unique<StepScriptOperator>(spec.script, limits, goal);
    case io::OperatorModel::pursuit: {
      operators::PursuitOptions o;
      o.path = spec.path;
      o.speed = spec.speed;
      o.sample_time = Ts;
      o.seed = seed;
      if (goal_spec) o.goal_tolerance = goal_spec->tolerance;
      const io::PursuitGains& g = spec.gains;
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
      set(o.integral_gain, g.integral_gain);
      set(o.integral_limit, g.integral_limit);
      return std::make_unique<operators::PursuitOperator>(o, limits);
    }
  }
  throw InvalidArgument("operator.model: unknown model");
}

sim::DisturbanceModel to_sim(io::DisturbanceModel m) {
  switch (m) {
    case io::DisturbanceModel::none:
      return sim::DisturbanceModel::kNone;
    case io::DisturbanceModel::random:
      return sim::DisturbanceModel::kRandom;
    case io::DisturbanceModel::worst_case:
      return sim::DisturbanceModel::kWorstCase;
    case io::DisturbanceModel::wind:
      return sim::DisturbanceModel::kWind;
  }
  return sim::DisturbanceModel::kNone;
}

}  // namespace

struct Flight::Impl {
  // ---- inputs (kept for reset) ----
  io::Scenario input;
  FlightOptions options;
  // ---- the flight as set up ----
  io::Scenario sc;
  std::uint64_t seed = 0;
  double h = 0.0, Ts = 0.0, radius = 0.0;
  std::vector<geometry::Polytope> obstacles;
  std::vector<std::string> names;
  bool obstacles_move = false;
  std::vector<std::optional<sim::ObstacleMotion>> motions;
  std::vector<assist::Obstacle> seen;
  std::unique_ptr<assist::Assistant> assistant;
  std::unique_ptr<sim::Vehicle> vehicle;
  std::unique_ptr<operators::Operator> pilot;
  Vec3 towards_nearest = Vec3::Zero();
  sim::DisturbanceOptions dist_options;
  std::unique_ptr<sim::Disturbance> disturbance;
  double resample_period = 0.0;
  std::unique_ptr<sim::SensorNoise> sensor;
  // `sensor:` (absent: nullptr, and the assistant gets `seen`)
  std::unique_ptr<sim::DepthSensor> depth;
  std::unique_ptr<region::SensorObstacles> sensed_shapes;
  std::vector<Vec3> depth_offsets;       // per true obstacle, its offset at the frame
  std::vector<assist::Obstacle> sensed;  // what the assistant gets: the latest frame's obstacles
  double depth_period = 0.0;
  double next_frame = 0.0;
  long frames = 0;
  long physics_steps = 0;  // bounded flights
  std::size_t cycles = 0;  // bounded flights
  // ---- where it is ----
  long j = 0;         // next physics step
  std::size_t k = 0;  // next cycle
  double clearance_now = 0.0;
  Vec3 a_assisted = Vec3::Zero();
  Vec3 w = Vec3::Zero();
  double next_resample = 0.0;
  double next_progress = 1.0;
  assist::Result last_result;
  bool stepped = false;
  // ---- records ----
  std::vector<io::LogRow> log;
  std::vector<io::ObstacleRow> obstacle_log;
  std::vector<Vec3> physics_positions;
  int vehicle_failures = 0;

  Impl(const io::Scenario& scenario_in, FlightOptions options_in)
      : input(scenario_in), options(std::move(options_in)) {
    options.validate();
    sc = input;
    if (options.method) sc.assist.method = *options.method;
    if (options.duration) sc.duration = *options.duration;
    seed = options.seed.value_or(sc.seed);
    sc.seed = seed;
    sc.assist.vehicle_radius = sc.vehicle.radius;
    require(std::isfinite(sc.assist.rate) && sc.assist.rate > 0.0, "assist.rate", "must be > 0",
            sc.assist.rate);
    require(std::isfinite(sc.physics.rate) && sc.physics.rate >= 500.0, "physics.rate", "must be >= 500 Hz",
            sc.physics.rate);
    require(std::isfinite(sc.duration) && sc.duration > 0.0, "duration", "must be > 0", sc.duration);

    // Without timing the run must not depend on wall time: lift the assistant's QP deadline (1000 s).
    if (!options.record_timing && sc.assist.deadline_us == 0.0) sc.assist.deadline_us = 1e9;
    h = 1.0 / sc.physics.rate;
    Ts = 1.0 / sc.assist.rate;
    require(Ts >= h * (1.0 - 1e-9), "assist.rate", "must not exceed physics.rate", sc.assist.rate);
    radius = sc.vehicle.radius;

    // ---- setup (allocates) ----
    const std::size_t n_obs = sc.obstacles.size();
    obstacles.reserve(n_obs);
    motions.resize(n_obs);
    for (std::size_t i = 0; i < n_obs; ++i) {
      const io::ObstacleSpec& spec = sc.obstacles[i];
      obstacles.push_back(io::make_polytope(spec));
      names.push_back(spec.name);
      if (spec.motion) {
        obstacles_move = true;
        motions[i].emplace(sim::ObstacleMotionOptions{spec.motion->velocity, spec.motion->acceleration_bound,
                                                      mix_seed(seed, kTagObstacle + i)});
      }
    }
    seen.resize(n_obs);
    for (std::size_t i = 0; i < n_obs; ++i) {
      seen[i].shape = &obstacles[i];
      seen[i].id = static_cast<int>(i);
      if (sc.obstacles[i].motion) {
        seen[i].Q_state = sc.obstacles[i].motion->Q_state;
        seen[i].Q_accel = sc.obstacles[i].motion->Q_accel;
      }
    }
    build_assistant();

    vehicle = sim::make_vehicle(sc.vehicle.model, sc.vehicle.initial);
    pilot = make_operator(sc.pilot, sc.assist.acceleration, sc.goal, Ts,
                          mix_seed(seed, sc.pilot.seed + kTagOperator));

    dist_options.model = to_sim(sc.disturbance.model);
    dist_options.set = geometry::Ellipsoid3(sc.disturbance.center, sc.disturbance.shape);
    dist_options.wind_W = sc.disturbance.acceleration;
    dist_options.seed = mix_seed(seed, sc.disturbance.seed + kTagDisturbance);
    disturbance = std::make_unique<sim::Disturbance>(
        dist_options, [this](double, const State&) { return towards_nearest; });
    resample_period = sc.disturbance.period;

    sim::SensorNoiseOptions noise_options;
    noise_options.enabled = !sc.sensor_noise.shape.isZero(0.0) || !sc.sensor_noise.center.isZero(0.0);
    noise_options.set = geometry::Ellipsoid6(sc.sensor_noise.center, sc.sensor_noise.shape);
    noise_options.seed = mix_seed(seed, sc.sensor_noise.seed + kTagSensor);
    sensor = std::make_unique<sim::SensorNoise>(noise_options);

    if (sc.sensor) {
      sim::DepthSensorOptions depth_options = sc.sensor->depth;
      depth_options.seed = mix_seed(seed, sc.sensor->depth.seed + kTagDepthSensor);
      depth = std::make_unique<sim::DepthSensor>(depth_options);
      sensed_shapes = std::make_unique<region::SensorObstacles>(sc.sensor->obstacles);
      depth_offsets.assign(n_obs, Vec3::Zero());
      sensed.reserve(static_cast<std::size_t>(sc.sensor->obstacles.max_obstacles));
      require(std::isfinite(sc.sensor->rate) && sc.sensor->rate > 0.0, "sensor.rate", "must be > 0",
              sc.sensor->rate);
      depth_period = 1.0 / sc.sensor->rate;
    }

    if (!options.endless) {
      physics_steps = static_cast<long>(std::llround(sc.duration / h));
      cycles = static_cast<std::size_t>(std::ceil(sc.duration / Ts - 1e-9));
      log.reserve(cycles);
      if (obstacles_move && options.record_obstacle_log) obstacle_log.reserve(cycles * n_obs);
      if (options.record_physics_positions)
        physics_positions.reserve(static_cast<std::size_t>(physics_steps / 10 + 2));
    }
    clearance_now = clearance_at(vehicle->state().p_W);
  }

  void build_assistant() {
    // Method none never looks at the obstacles (its step returns before the registry): no prepare().
    // With a `sensor:` the shapes come frame by frame (registered in step()): nothing to prepare.
    auto a = std::make_unique<assist::Assistant>(sc.assist);
    if (sc.assist.method != assist::Method::none && !sc.sensor) a->prepare(seen);
    assistant = std::move(a);
  }

  // Clearance to every true obstacle at the current offsets; also the direction to the nearest point.
  double clearance_at(const Vec3& p_W) noexcept {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
      const Vec3 offset = motions[i] ? motions[i]->translation_W() : Vec3::Zero();
      const geometry::PointDistance d = geometry::sphere_signed_distance(obstacles[i], p_W - offset, radius);
      if (d.distance < best) {
        best = d.distance;
        towards_nearest = d.nearest_W + offset - p_W;
      }
    }
    return best;
  }

  // One frame of the depth sensor from the true position against the true obstacles at their current
  // offsets, turned into the obstacles the assistant gets (allocation-free: every buffer reserved at setup).
  void sense(const Vec3& p_W) noexcept {
    for (std::size_t i = 0; i < motions.size(); ++i)
      depth_offsets[i] = motions[i] ? motions[i]->translation_W() : Vec3::Zero();
    const std::span<const Vec3> points = depth->frame(p_W, obstacles, depth_offsets);
    (void)sensed_shapes->update(points, p_W);
    sensed.clear();
    const std::span<const geometry::Polytope* const> shapes = sensed_shapes->obstacles();
    const std::span<const int> ids = sensed_shapes->ids();
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      assist::Obstacle o;
      o.shape = shapes[i];
      o.id = ids[i];
      sensed.push_back(o);
    }
    ++frames;
    next_frame = static_cast<double>(frames) * depth_period;
  }

  [[nodiscard]] bool finished() const noexcept {
    return !options.endless && (k >= cycles || j >= physics_steps);
  }
  [[nodiscard]] bool cycle_starts_at(long step) const noexcept {
    return (options.endless || k < cycles) &&
           static_cast<double>(step) * h >= static_cast<double>(k) * Ts - 1e-9;
  }

  const io::LogRow& step_cycle(const std::optional<Vec3>& a_operator_override) {
    require(!finished(), "step_cycle", "the flight has finished", static_cast<double>(k));
    // ---- the cycle at t_k (physics step j) ----
    {
      const double t = static_cast<double>(j) * h;
      const State truth = vehicle->state();
      const State observed = sensor->observe(truth);
      const Vec3 a_operator = a_operator_override ? *a_operator_override : pilot->command(t, observed);
      for (std::size_t i = 0; i < seen.size(); ++i) {
        if (motions[i]) {
          seen[i].offset_W = motions[i]->translation_W();
          seen[i].velocity_W = motions[i]->velocity_W();
          if (options.record_obstacle_log)
            obstacle_log.push_back({t, static_cast<int>(i), seen[i].offset_W, seen[i].velocity_W});
        }
      }
      if (depth && t >= next_frame - 1e-9) sense(truth.p_W);
      const std::span<const assist::Obstacle> given =
          depth ? std::span<const assist::Obstacle>(sensed) : std::span<const assist::Obstacle>(seen);
      const std::int64_t t0 = options.record_timing ? monotonic_ns() : 0;
      const assist::Result result = assistant->step(t, observed, a_operator, given);
      const std::int64_t t1 = options.record_timing ? monotonic_ns() : 0;
      a_assisted = result.a_assisted;
      last_result = result;
      stepped = true;
      io::LogRow row;
      row.t = t;
      row.state = truth;
      row.a_operator = a_operator;
      row.a_assisted = a_assisted;
      row.status = result.status;
      row.cycle_us = static_cast<double>(t1 - t0) * 1e-3;
      row.clearance = clearance_now;
      row.clearance_min = clearance_now;
      row.active_obstacles = result.active_obstacles;
      log.push_back(row);
      ++k;
    }
    // ---- physics steps up to the next cycle ----
    do {
      const double t = static_cast<double>(j) * h;
      if (options.record_physics_positions && j % 10 == 0) physics_positions.push_back(vehicle->state().p_W);
      if (dist_options.model != sim::DisturbanceModel::kRandom || t >= next_resample - 1e-12) {
        w = disturbance->sample(t, vehicle->state());
        if (resample_period > 0.0) next_resample = t + resample_period;
      }
      const sim::StepStatus status = vehicle->step(h, a_assisted, w);
      if (status == sim::StepStatus::kInvalidInput || status == sim::StepStatus::kDiverged)
        ++vehicle_failures;
      for (auto& m : motions) {
        if (m) (void)m->step(h);
      }
      clearance_now = clearance_at(vehicle->state().p_W);
      log.back().clearance_min = std::min(log.back().clearance_min, clearance_now);
      if (options.progress && t + h >= next_progress) {
        options.progress(t + h, sc.duration);
        next_progress += 1.0;
      }
      ++j;
    } while (!(!options.endless && j >= physics_steps) && !cycle_starts_at(j));
    return log.back();
  }
};

Flight::Flight(const io::Scenario& scenario, FlightOptions options)
    : impl_(std::make_unique<Impl>(scenario, std::move(options))) {}
Flight::~Flight() = default;
Flight::Flight(Flight&&) noexcept = default;
Flight& Flight::operator=(Flight&&) noexcept = default;

const io::LogRow& Flight::step_cycle(const std::optional<Vec3>& a_operator) {
  return impl_->step_cycle(a_operator);
}
bool Flight::finished() const noexcept { return impl_->finished(); }

void Flight::reset() {
  FlightOptions options = impl_->options;
  options.method = impl_->sc.assist.method;
  impl_ = std::make_unique<Impl>(impl_->input, std::move(options));
}

void Flight::set_method(assist::Method method) {
  Impl& s = *impl_;
  const assist::Method previous = s.sc.assist.method;
  s.sc.assist.method = method;
  try {
    s.build_assistant();
  } catch (...) {
    s.sc.assist.method = previous;
    throw;
  }
  s.options.method = method;
  s.last_result = assist::Result{};
  s.stepped = false;
}

const io::Scenario& Flight::scenario() const noexcept { return impl_->sc; }
std::uint64_t Flight::seed() const noexcept { return impl_->seed; }
assist::Method Flight::method() const noexcept { return impl_->sc.assist.method; }
double Flight::Ts() const noexcept { return impl_->Ts; }
double Flight::h() const noexcept { return impl_->h; }
const std::vector<geometry::Polytope>& Flight::obstacles() const noexcept { return impl_->obstacles; }
const std::vector<std::string>& Flight::obstacle_names() const noexcept { return impl_->names; }
bool Flight::obstacles_move() const noexcept { return impl_->obstacles_move; }
double Flight::t() const noexcept { return static_cast<double>(impl_->j) * impl_->h; }
std::size_t Flight::cycles() const noexcept { return impl_->k; }
State Flight::true_state() const noexcept { return impl_->vehicle->state(); }
double Flight::clearance() const noexcept { return impl_->clearance_now; }
Vec3 Flight::obstacle_offset(std::size_t i) const noexcept {
  if (i >= impl_->motions.size() || !impl_->motions[i]) return Vec3::Zero();
  return impl_->motions[i]->translation_W();
}
std::span<const assist::Obstacle> Flight::observed_obstacles() const noexcept { return impl_->seen; }
std::span<const assist::Obstacle> Flight::sensor_obstacles() const noexcept { return impl_->sensed; }
const region::SensorFrameReport* Flight::sensor_report() const noexcept {
  return impl_->frames > 0 ? &impl_->sensed_shapes->report() : nullptr;
}
long Flight::sensor_frames() const noexcept { return impl_->frames; }
const assist::Result& Flight::last_result() const noexcept { return impl_->last_result; }
const assist::Diagnostics* Flight::diagnostics() const noexcept {
  return impl_->stepped ? &impl_->assistant->diagnostics() : nullptr;
}
void Flight::fill_snapshot(SnapshotSets& sets) const {
  fill_snapshot_sets(impl_->assistant->diagnostics(), sets);
}
std::string Flight::dump_last_step() const {
  if (impl_->log.empty()) return {};
  return step_json(impl_->assistant->diagnostics(), impl_->log.back().t);
}
const std::vector<io::LogRow>& Flight::log() const noexcept { return impl_->log; }
const std::vector<io::ObstacleRow>& Flight::obstacle_log() const noexcept { return impl_->obstacle_log; }
const std::vector<Vec3>& Flight::physics_positions() const noexcept { return impl_->physics_positions; }
int Flight::vehicle_failures() const noexcept { return impl_->vehicle_failures; }

io::Summary Flight::summary() const {
  const Impl& s = *impl_;
  std::optional<io::SummaryGoal> goal;
  if (s.sc.goal) goal = io::SummaryGoal{s.sc.goal->position, s.sc.goal->tolerance};
  return io::summarize(s.log, s.sc.name, assist::to_string(s.sc.assist.method), s.seed,
                       static_cast<double>(s.j) * s.h, goal);
}

}  // namespace safeteleop::flight
