#pragma once
// Scenario files (YAML): what `safeteleop run` flies. The format is documented, key by key, in
// docs/scenario-format.md; the contract of issue 5 is fixed (keys may be added, none changed).
//
// A Scenario is plain data: the assistant's Options (filled from `limits:` and `assist:`), the
// obstacles as geometry specs (box | vertices | halfspaces | points) with optional motion, and
// plain specs of the operator, the simulated disturbance, the sensor noise, the physics rate and an
// optional goal. Turning the specs into sim/operator objects is the runner's job.
//
// Loading (parse_scenario / load_scenario) validates everything once and throws InvalidArgument
// with a message of the form
//     <source>:<line>:<column>: <key path>: <what is wrong> (got <value>)
// e.g. "lab.yaml:14:30: obstacles[2].halfspaces.b: must be finite (got .nan)". Errors: malformed
// YAML, unknown keys (with a "did you mean" suggestion), missing required keys, wrong types,
// NaN/Inf, negative radius/rate/duration/tolerance, lower > upper, matrices that are not symmetric
// positive semi-definite, degenerate/unbounded/empty obstacle geometry (the Polytope error, prefixed
// with the key path), duplicate obstacle names, and an initial position inside an obstacle inflated by
// the vehicle radius ("vehicle.initial.position is inside obstacle 'a' ...").
// Obstacles that touch or overlap each other are ALLOWED (real maps are made of touching boxes):
// they are reported in Scenario::warnings, never printed by the library (the CLI prints them).
// Capacities (assist.max_obstacles) are checked before any obstacle is parsed; the touch check
// compares only obstacles whose bounding boxes overlap.
//
// write_scenario() emits a file that parse_scenario() reads back into an equal Scenario (doubles
// in shortest round-trip form, every field written), so campaign failures are replayable.
// Units: SI (m, s, m/s, m/s², Hz); frame: world W, z up.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"
#include "safeteleop/sim/depth_sensor.hpp"
#include "safeteleop/sim/vehicle.hpp"

namespace safeteleop::io {

/// `vehicle:` — the simulated vehicle. Its radius also fills assist::Options::vehicle_radius.
struct VehicleSpec {
  sim::VehicleModel model = sim::VehicleModel::kDoubleIntegrator;
  double radius = 0.3;  ///< m, > 0
  State initial{};      ///< `initial: { position, velocity }` [m, m/s]
};

/// How an obstacle's geometry was given in the file (kept so the writer writes it back the same way).
enum class GeometryKind : std::uint8_t {
  box,         ///< `box: { min: [..], max: [..] }`
  vertices,    ///< `vertices: [[x, y, z], ...]`, convex hull
  halfspaces,  ///< `halfspaces: { A: [[..], ...], b: [..] }`, A x <= b, must be bounded
  points,      ///< `points: [[x, y, z], ...]`, a point cloud taken as a vertex set (convex hull)
};

/// `motion:` of a moving obstacle (Ch. 6): the true motion in the simulator is the constant
/// `velocity` plus a random acceleration bounded componentwise by `acceleration_bound`; the assistant
/// is told the uncertainty shapes Q_state (of [offset; velocity], (6.51)) and Q_accel ((6.52)).
struct MotionSpec {
  Vec3 velocity = Vec3::Zero();            ///< m/s
  Vec3 acceleration_bound = Vec3::Zero();  ///< m/s², >= 0 per axis
  Mat6 Q_state = Mat6::Zero();             ///< [m², m²/s²], symmetric PSD (6 diagonal numbers or 6x6)
  Mat3 Q_accel = Mat3::Zero();             ///< [m²/s⁴], symmetric PSD (3 diagonal numbers or 3x3)
};

struct ObstacleSpec {
  std::string name;  ///< unique, non-empty
  GeometryKind kind = GeometryKind::box;
  Vec3 box_min = Vec3::Zero();       ///< kind == box
  Vec3 box_max = Vec3::Zero();       ///< kind == box
  std::vector<Vec3> points;          ///< kind == vertices | points
  geometry::HalfspaceMatrix A;       ///< kind == halfspaces (as written, not normalised)
  VecX b;                            ///< kind == halfspaces
  std::optional<MotionSpec> motion;  ///< absent: static
};

/// The true geometry (at offset 0) of an obstacle spec. Throws InvalidArgument (the Polytope error).
[[nodiscard]] geometry::Polytope make_polytope(const ObstacleSpec& obstacle);

/// `operator:` — who flies. The parameter names of the Ch. 3 model are those of docs/scenario-format.md;
/// an unset gain means "the operator model's documented default".
enum class OperatorModel : std::uint8_t {
  constant,  ///< a_h(t) = `constant` [m/s²]
  script,    ///< piecewise constant: a_h(t) = acceleration of the last entry with t_i <= t (0 before)
  pursuit,   ///< the Ch. 3 human model (3.10)-(3.11) following `path` at `speed`
};

struct ScriptEntry {
  double t = 0.0;                    ///< s, strictly increasing, >= 0
  Vec3 acceleration = Vec3::Zero();  ///< m/s²
};

/// Optional parameters of the Ch. 3 operator model (3.10)-(3.11) and HMI (3.14); the names are those
/// of operators::PursuitOptions (operator/human_model.hpp). Unset = that struct's documented default.
struct PursuitGains {
  std::optional<double> hmi_gain;         ///< k_m [1/s] (3.14), > 0
  std::optional<double> near_gain;        ///< k_n [s] (3.10), >= 0
  std::optional<double> near_preview;     ///< tau_n [s], >= 0
  std::optional<double> far_gain;         ///< k_f (3.10), >= 0
  std::optional<double> far_lag;          ///< T_f [s], >= 0
  std::optional<double> far_preview;      ///< tau_f [s], >= 0
  std::optional<double> error_gain;       ///< k_e (3.11), > 0
  std::optional<double> lead_time;        ///< T_1 [s], >= 0
  std::optional<double> lag_time;         ///< T_2 [s], >= 0
  std::optional<double> nms_frequency;    ///< omega_nms [rad/s], > 0
  std::optional<double> nms_damping;      ///< zeta_nms, > 0
  std::optional<double> noise_std;        ///< remnant standard deviation, >= 0
  std::optional<double> noise_bandwidth;  ///< omega_n [rad/s], > 0
  std::optional<double> max_lead;         ///< [m], how far the reference may run ahead, > 0
  std::optional<double> integral_gain;    ///< k_i [1/s], adaptation (re-centring), >= 0
  std::optional<double> integral_limit;   ///< [m of handle], anti-windup of the adaptation, > 0
};

struct OperatorSpec {
  OperatorModel model = OperatorModel::constant;
  Vec3 constant = Vec3::Zero();     ///< model == constant
  std::vector<ScriptEntry> script;  ///< model == script (at least one entry)
  std::vector<Vec3> path;           ///< model == pursuit (at least two waypoints) [m]
  double speed = 0.8;               ///< model == pursuit, desired speed along the path [m/s], > 0
  PursuitGains gains;               ///< model == pursuit
  std::uint64_t seed = 0;           ///< operator noise seed
};

/// `disturbance:` — what the simulator applies (the truth, not what the assistant assumes).
enum class DisturbanceModel : std::uint8_t {
  none,        ///< w = 0
  random,      ///< w uniform in E(center, shape), resampled every `period` s
  worst_case,  ///< the boundary point of E(center, shape) pushing towards the nearest obstacle
  wind,        ///< constant w = `acceleration`
};

struct DisturbanceSpec {
  DisturbanceModel model = DisturbanceModel::none;
  Vec3 center = Vec3::Zero();        ///< m/s²
  Mat3 shape = Mat3::Zero();         ///< m²/s⁴, symmetric PSD
  Vec3 acceleration = Vec3::Zero();  ///< m/s², model == wind
  double period = 0.0;               ///< s, resampling period of `random`; 0 = every physics step
  std::uint64_t seed = 0;
};

/// `sensor_noise:` — noise n on the state [p; v] the assistant sees, uniform in E(center, shape)
/// (mirrors sim::SensorNoiseOptions; zero shape and center = exact measurements).
struct SensorNoiseSpec {
  Vec6 center = Vec6::Zero();  ///< [m, m/s]
  Mat6 shape = Mat6::Zero();   ///< [m², m²/s²], symmetric PSD (6 diagonal numbers or 6x6)
  std::uint64_t seed = 0;
};

/// `sensor:` — the assistant sees its obstacles through a simulated depth sensor (sim::DepthSensor, cast
/// against the true obstacles at their current offsets from the true vehicle position) turned into convex
/// obstacles by region::SensorObstacles, frame by frame, INSTEAD of being given the true obstacles; the true
/// obstacles still decide the clearance and collisions of the log. Absent: the assistant gets the true
/// obstacles (every scenario without the section flies exactly as before).
struct SensorSpec {
  double rate = 15.0;                        ///< frames per second [Hz], in (0, assist.rate]
  sim::DepthSensorOptions depth;             ///< `depth:` the rays, noise, dropout, stray points, seed
  region::SensorObstaclesOptions obstacles;  ///< `obstacles:` (io/detail/sensor_yaml.hpp, as the bridge's)
};

/// `physics:` — the simulator's integration rate.
struct PhysicsSpec {
  double rate = 1000.0;  ///< Hz, >= 500 (sim::Vehicle requires a step <= 2 ms)
};

/// `goal:` — for time_to_goal: reached when |p - position| <= tolerance.
struct GoalSpec {
  Vec3 position = Vec3::Zero();  ///< m
  double tolerance = 0.3;        ///< m, > 0
};

struct Scenario {
  std::string name;         ///< required, non-empty
  std::string description;  ///< optional
  double duration = 10.0;   ///< s, > 0 (required)
  std::uint64_t seed = 0;   ///< run seed (optional)
  VehicleSpec vehicle;
  /// `limits:` fill acceleration/velocity, `assist:` the rest; vehicle_radius = vehicle.radius.
  assist::Options assist;
  std::vector<ObstacleSpec> obstacles;
  DisturbanceSpec disturbance;
  OperatorSpec pilot;  ///< the `operator:` key (`operator` is a C++ keyword)
  SensorNoiseSpec sensor_noise;
  PhysicsSpec physics;
  std::optional<GoalSpec> goal;
  std::optional<SensorSpec> sensor;  ///< `sensor:` (absent: the assistant gets the true obstacles)
  /// Non-fatal findings of the loader (e.g. "obstacles 'a' and 'b' touch or overlap"); not written.
  std::vector<std::string> warnings;
};

/// Bounds the loader enforces (a run keeps its whole log in memory: these keep it under ~200 MB and
/// the runtime under minutes). docs/scenario-format.md lists them.
inline constexpr double kMaxDuration = 3600.0;      ///< s, `duration` and `--duration`
inline constexpr double kMaxPhysicsRate = 10000.0;  ///< Hz, `physics.rate`
inline constexpr double kMaxPhysicsSteps = 3.6e6;   ///< duration · physics.rate (one hour at 1 kHz)
inline constexpr std::size_t kMaxNameBytes = 128;   ///< `name` (used in output paths)
/// Bytes of a scenario file. 64 obstacles at the vertex limit as write_scenario() writes them take
/// ~0.1 MB; yaml-cpp needs ~130 bytes of memory a byte of text before the loader can count anything,
/// so 1 MiB keeps a refused file under ~150 MB and a second (4 MiB: 540 MB, 2.8 s).
inline constexpr std::size_t kMaxFileBytes = 1u << 20;

/// True when `name` can be a directory name: 1..kMaxNameBytes bytes, valid UTF-8, no '/', '\\',
/// control character, not "." or "..". The loader requires it of `name`.
[[nodiscard]] bool valid_output_name(std::string_view name) noexcept;
/// True when `text` is valid UTF-8 (every string of a scenario must be: it goes into JSON).
[[nodiscard]] bool valid_utf8(std::string_view text) noexcept;

/// Parses YAML text; `source_name` (a file name) prefixes every error message. Throws InvalidArgument.
[[nodiscard]] Scenario parse_scenario(std::string_view yaml_text,
                                      std::string_view source_name = "<scenario>");
/// Reads and parses a file (throws InvalidArgument naming the path if it cannot be read).
[[nodiscard]] Scenario load_scenario(const std::string& path);
/// YAML text that parse_scenario() reads back into an equal Scenario (warnings excepted).
[[nodiscard]] std::string write_scenario(const Scenario& scenario);

/// Names used in the files (also for the writer and the CLI). Method and status names are assist's own
/// (assist::to_string, assist::parse_method, assist::parse_status).
[[nodiscard]] const char* to_string(GeometryKind kind) noexcept;
[[nodiscard]] const char* to_string(OperatorModel model) noexcept;
[[nodiscard]] const char* to_string(DisturbanceModel model) noexcept;
[[nodiscard]] const char* vehicle_model_name(sim::VehicleModel model) noexcept;
[[nodiscard]] const char* predictor_name(assist::Predictor predictor) noexcept;

/// The allowed key closest to `key` by edit distance ("" when none is within 3 edits) — for
/// "did you mean" messages.
[[nodiscard]] std::string closest_key(std::string_view key, const std::vector<std::string_view>& allowed);

}  // namespace safeteleop::io
