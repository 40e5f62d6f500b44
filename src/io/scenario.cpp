#include "safeteleop/io/scenario.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>
#include <unordered_set>

#include <yaml-cpp/yaml.h>
#include <Eigen/Eigenvalues>

#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/io/detail/sensor_yaml.hpp"
#include "safeteleop/io/detail/yaml_field.hpp"
#include "safeteleop/io/files.hpp"

namespace safeteleop::io {

using namespace yaml;  // Field, MapField, NameEntry, fail: detail/yaml_field.hpp

// ---------------------------------------------------------------------------------------------
// Names
// ---------------------------------------------------------------------------------------------
namespace {

// The method names are assist's (assist::to_string over assist::kAllMethods), plus the alias "default".
const std::array<NameEntry<assist::Method>, assist::kAllMethods.size() + 1>& method_names() {
  static const auto table = [] {
    std::array<NameEntry<assist::Method>, assist::kAllMethods.size() + 1> t{};
    for (std::size_t i = 0; i < assist::kAllMethods.size(); ++i)
      t[i] = {assist::to_string(assist::kAllMethods[i]), assist::kAllMethods[i]};
    t.back() = {"default", assist::kDefaultMethod};  // alias, written back under the method's own name
    return t;
  }();
  return table;
}
constexpr std::array<NameEntry<assist::Predictor>, 2> kPredictors{{
    {"hold", assist::Predictor::hold},
    {"decay", assist::Predictor::decay},
}};
// The tightening names are mpc's (mpc::to_string).
const std::array<NameEntry<mpc::TighteningKind>, 2>& tightening_names() {
  static const std::array<NameEntry<mpc::TighteningKind>, 2> table{{
      {mpc::to_string(mpc::TighteningKind::ellipsoidal), mpc::TighteningKind::ellipsoidal},
      {mpc::to_string(mpc::TighteningKind::exact), mpc::TighteningKind::exact},
  }};
  return table;
}
constexpr std::array<NameEntry<sim::VehicleModel>, 3> kVehicles{{
    {"double_integrator", sim::VehicleModel::kDoubleIntegrator},
    {"omnicopter", sim::VehicleModel::kOmnicopter},
    {"quadrotor", sim::VehicleModel::kQuadrotor},
}};
constexpr std::array<NameEntry<OperatorModel>, 3> kOperators{{
    {"constant", OperatorModel::constant},
    {"script", OperatorModel::script},
    {"pursuit", OperatorModel::pursuit},
}};
constexpr std::array<NameEntry<DisturbanceModel>, 4> kDisturbances{{
    {"none", DisturbanceModel::none},
    {"random", DisturbanceModel::random},
    {"worst_case", DisturbanceModel::worst_case},
    {"wind", DisturbanceModel::wind},
}};

template <typename E, std::size_t K>
const char* name_of(const std::array<NameEntry<E>, K>& table, E value) noexcept {
  for (const auto& entry : table) {
    if (entry.value == value) return entry.name.data();  // string literals: NUL-terminated
  }
  return "?";
}

}  // namespace

const char* to_string(GeometryKind kind) noexcept {
  switch (kind) {
    case GeometryKind::box:
      return "box";
    case GeometryKind::vertices:
      return "vertices";
    case GeometryKind::halfspaces:
      return "halfspaces";
    case GeometryKind::points:
      return "points";
  }
  return "?";
}
const char* to_string(OperatorModel model) noexcept { return name_of(kOperators, model); }
const char* to_string(DisturbanceModel model) noexcept { return name_of(kDisturbances, model); }
const char* vehicle_model_name(sim::VehicleModel model) noexcept { return name_of(kVehicles, model); }
const char* predictor_name(assist::Predictor predictor) noexcept { return name_of(kPredictors, predictor); }

std::string closest_key(std::string_view key, const std::vector<std::string_view>& allowed) {
  // Levenshtein distance, case-insensitive; ties go to the first allowed key.
  const auto lower = [](char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; };
  std::string best;
  std::size_t best_distance = 4;  // suggest only within 3 edits
  std::vector<std::size_t> previous, current;
  for (const std::string_view candidate : allowed) {
    previous.resize(candidate.size() + 1);
    current.resize(candidate.size() + 1);
    for (std::size_t j = 0; j <= candidate.size(); ++j) previous[j] = j;
    for (std::size_t i = 1; i <= key.size(); ++i) {
      current[0] = i;
      for (std::size_t j = 1; j <= candidate.size(); ++j) {
        const std::size_t substitution =
            previous[j - 1] + (lower(key[i - 1]) == lower(candidate[j - 1]) ? 0 : 1);
        current[j] = std::min({previous[j] + 1, current[j - 1] + 1, substitution});
      }
      std::swap(previous, current);
    }
    const std::size_t d = previous[candidate.size()];
    // Short keys: at most a third of the key may change, so "a" never suggests "b".
    if (d < best_distance && d < candidate.size() && d <= std::max<std::size_t>(1, candidate.size() / 3)) {
      best_distance = d;
      best = std::string(candidate);
    }
  }
  return best;
}

bool valid_utf8(std::string_view text) noexcept {
  std::size_t i = 0;
  const std::size_t n = text.size();
  while (i < n) {
    const auto c = static_cast<unsigned char>(text[i]);
    std::size_t len = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      len = 2;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (i + len > n) return false;
    for (std::size_t k = 1; k < len; ++k) {
      const auto d = static_cast<unsigned char>(text[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    // Overlong forms, surrogates, beyond U+10FFFF.
    if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) || cp > 0x10FFFF ||
        (cp >= 0xD800 && cp <= 0xDFFF)) {
      return false;
    }
    i += len;
  }
  return true;
}

bool valid_output_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > kMaxNameBytes || name == "." || name == ".." || !valid_utf8(name))
    return false;
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '/' || c == '\\' || u < 0x20 || u == 0x7f) return false;
  }
  return true;
}

geometry::Polytope make_polytope(const ObstacleSpec& obstacle) {
  switch (obstacle.kind) {
    case GeometryKind::box:
      return geometry::Polytope::box(obstacle.box_min, obstacle.box_max);
    case GeometryKind::vertices:
    case GeometryKind::points:
      return geometry::Polytope::from_vertices(std::span<const Vec3>(obstacle.points));
    case GeometryKind::halfspaces:
      return geometry::Polytope::from_halfspaces(obstacle.A, obstacle.b);
  }
  throw InvalidArgument("obstacle '" + obstacle.name + "': unknown geometry kind");
}

// ---------------------------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------------------------
namespace {

void check_box(const Field& lower_field, const Vec3& lower, const Vec3& upper) {
  static constexpr std::array<const char*, 3> kAxis = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    if (lower(i) > upper(i)) {
      lower_field.at(static_cast<std::size_t>(i))
          .fail(std::string("lower must be <= upper on axis ") + kAxis[static_cast<std::size_t>(i)] +
                " (upper " + fmt_double(upper(i)) + ")");
    }
  }
}

assist::Box3 parse_box(const Field& field) {
  const MapField m(field, {"lower", "upper"});
  const Field lower_field = m.required("lower");
  assist::Box3 box;
  box.lower = lower_field.as_vec3();
  box.upper = m.required("upper").as_vec3();
  check_box(lower_field, box.lower, box.upper);
  return box;
}

template <int N>
geometry::Ellipsoid<N> parse_ellipsoid(const Field& field) {
  const MapField m(field, {"center", "shape"});
  Vec<N> center = Vec<N>::Zero();
  if (auto f = m.optional("center")) center = f->template as_vec<N>();
  const Mat<N, N> shape = m.required("shape").template as_shape<N>();
  try {
    return geometry::Ellipsoid<N>(center, shape, field.path);
  } catch (const InvalidArgument& e) {
    fail_text(*field.ctx, field.node.Mark(), e.what());
  }
}

void parse_vehicle(const Field& field, Scenario& s) {
  const MapField m(field, {"model", "radius", "initial"});
  if (auto f = m.optional("model")) s.vehicle.model = f->as_enum(kVehicles);
  if (auto f = m.optional("radius")) s.vehicle.radius = f->as_positive();
  const MapField initial(m.required("initial"), {"position", "velocity"});
  s.vehicle.initial.p_W = initial.required("position").as_vec3();
  s.vehicle.initial.v_W = Vec3::Zero();
  if (auto f = initial.optional("velocity")) s.vehicle.initial.v_W = f->as_vec3();
}

void parse_assist(const Field& field, assist::Options& o) {
  const MapField m(
      field, {"method", "rate", "horizon", "safety_distance", "disturbance", "state_uncertainty", "predictor",
              "predictor_time_constant", "deadline_us", "max_obstacles", "max_vertices_per_obstacle",
              "max_halfspaces_per_obstacle", "brod_box_refinement", "tightening", "comfort_margin"});
  if (auto f = m.optional("method")) o.method = f->as_enum(method_names());
  if (auto f = m.optional("rate")) o.rate = f->as_positive();
  if (auto f = m.optional("horizon")) o.horizon = f->as_positive();
  if (auto f = m.optional("safety_distance")) o.safety_distance = f->as_nonnegative();
  if (auto f = m.optional("disturbance")) o.disturbance = parse_ellipsoid<3>(*f);
  if (auto f = m.optional("state_uncertainty")) o.state_uncertainty = parse_ellipsoid<6>(*f);
  if (auto f = m.optional("predictor")) o.predictor = f->as_enum(kPredictors);
  if (auto f = m.optional("predictor_time_constant")) o.predictor_time_constant = f->as_positive();
  if (auto f = m.optional("deadline_us")) o.deadline_us = f->as_nonnegative();
  if (auto f = m.optional("max_obstacles")) o.max_obstacles = f->as_int(1, 100000);
  if (auto f = m.optional("max_vertices_per_obstacle")) o.max_vertices_per_obstacle = f->as_int(4, 100000);
  if (auto f = m.optional("max_halfspaces_per_obstacle"))
    o.max_halfspaces_per_obstacle = f->as_int(4, 100000);
  if (auto f = m.optional("brod_box_refinement")) o.brod_box_refinement = f->as_bool();
  if (auto f = m.optional("tightening")) o.tightening = f->as_enum(tightening_names());
  if (auto f = m.optional("comfort_margin")) {
    o.comfort_margin = f->as_nonnegative();
    if (o.comfort_margin > 0.9)
      f->fail("must be in [0, 0.9] (share of the input box the backup plan keeps free)");
  }
  if (std::lround(o.horizon * o.rate) < 1) {
    const Field where = m.optional("horizon").value_or(m.self());
    where.fail("horizon * rate must give at least one step (rate " + fmt_double(o.rate) + " Hz)");
  }
}

MotionSpec parse_motion(const Field& field) {
  const MapField m(field, {"velocity", "acceleration_bound", "Q_state", "Q_accel"});
  MotionSpec motion;
  if (auto f = m.optional("velocity")) motion.velocity = f->as_vec3();
  if (auto f = m.optional("acceleration_bound")) motion.acceleration_bound = f->as_nonnegative_vec3();
  if (auto f = m.optional("Q_state")) motion.Q_state = f->as_shape<6>();
  if (auto f = m.optional("Q_accel")) motion.Q_accel = f->as_shape<3>();
  return motion;
}

ObstacleSpec parse_obstacle(const Field& field) {
  const MapField m(field, {"name", "box", "vertices", "halfspaces", "points", "motion"});
  ObstacleSpec o;
  const Field name_field = m.required("name");
  o.name = name_field.as_string();
  if (o.name.empty()) name_field.fail("must not be empty");
  int kinds = 0;
  for (const char* k : {"box", "vertices", "halfspaces", "points"}) kinds += m.has(k) ? 1 : 0;
  if (kinds == 0)
    m.self().fail_no_value("missing geometry: give exactly one of box, vertices, halfspaces, points");
  if (kinds > 1)
    m.self().fail_no_value("more than one geometry: give exactly one of box, vertices, halfspaces, points");

  // Never assign a YAML::Node (that overwrites the node it refers to): emplace.
  std::optional<Field> geometry_field;
  if (auto f = m.optional("box")) {
    geometry_field.emplace(*f);
    o.kind = GeometryKind::box;
    const MapField box(*f, {"min", "max"});
    const Field min_field = box.required("min");
    o.box_min = min_field.as_vec3();
    o.box_max = box.required("max").as_vec3();
    for (int i = 0; i < 3; ++i) {
      if (o.box_min(i) > o.box_max(i)) {
        min_field.at(static_cast<std::size_t>(i))
            .fail("min must be <= max (max " + fmt_double(o.box_max(i)) + ")");
      }
    }
  } else if (auto fv = m.optional("vertices")) {
    geometry_field.emplace(*fv);
    o.kind = GeometryKind::vertices;
    o.points = fv->as_points(3);
  } else if (auto fp = m.optional("points")) {
    geometry_field.emplace(*fp);
    o.kind = GeometryKind::points;
    o.points = fp->as_points(3);
  } else {
    const Field hf = m.required("halfspaces");
    geometry_field.emplace(hf);
    o.kind = GeometryKind::halfspaces;
    const MapField h(hf, {"A", "b"});
    const Field A_field = h.required("A");
    const Field b_field = h.required("b");
    A_field.expect_sequence(4, 10000);
    b_field.expect_sequence(1, 10000);
    if (A_field.node.size() != b_field.node.size()) {
      b_field.fail("must have as many entries as A has rows (" + std::to_string(A_field.node.size()) + ")");
    }
    const auto rows = static_cast<Eigen::Index>(A_field.node.size());
    o.A.resize(rows, 3);
    o.b.resize(rows);
    for (Eigen::Index i = 0; i < rows; ++i) {
      o.A.row(i) = A_field.at(static_cast<std::size_t>(i)).as_vec3().transpose();
      o.b(i) = b_field.at(static_cast<std::size_t>(i)).as_double();
    }
  }
  try {
    (void)make_polytope(o);
  } catch (const InvalidArgument& e) {
    // Polytope errors name their own field ("b", "A(2, 0)", "points[3]", "hi"): prefix the key path.
    const std::string sep = o.kind == GeometryKind::halfspaces ? "." : ": ";
    fail_text(*field.ctx, geometry_field->node.Mark(), geometry_field->path + sep + e.what());
  }
  if (auto f = m.optional("motion")) o.motion = parse_motion(*f);
  return o;
}

void parse_disturbance(const Field& field, DisturbanceSpec& d) {
  const MapField m(field, {"model", "center", "shape", "acceleration", "period", "seed"});
  d.model = m.required("model").as_enum(kDisturbances);
  const auto only_for = [&](std::string_view key, bool allowed, const char* models) {
    if (auto f = m.optional(key); f && !allowed) {
      f->fail_no_value("is only used with model: " + std::string(models));
    }
  };
  const bool ellipsoidal = d.model == DisturbanceModel::random || d.model == DisturbanceModel::worst_case;
  only_for("center", ellipsoidal, "random | worst_case");
  only_for("shape", ellipsoidal, "random | worst_case");
  only_for("period", d.model == DisturbanceModel::random, "random");
  only_for("acceleration", d.model == DisturbanceModel::wind, "wind");
  if (ellipsoidal) {
    if (auto f = m.optional("center")) d.center = f->as_vec3();
    d.shape = m.required("shape").as_shape<3>();
  }
  if (d.model == DisturbanceModel::random) {
    if (auto f = m.optional("period")) d.period = f->as_nonnegative();
  }
  if (d.model == DisturbanceModel::wind) d.acceleration = m.required("acceleration").as_vec3();
  if (auto f = m.optional("seed")) d.seed = f->as_uint64();
}

void parse_gains(const Field& field, PursuitGains& g) {
  const MapField m(field, {"hmi_gain", "near_gain", "near_preview", "far_gain", "far_lag", "far_preview",
                           "error_gain", "lead_time", "lag_time", "nms_frequency", "nms_damping", "noise_std",
                           "noise_bandwidth", "max_lead", "integral_gain", "integral_limit"});
  const auto positive = [&](std::string_view key, std::optional<double>& out) {
    if (auto f = m.optional(key)) out = f->as_positive();
  };
  const auto nonnegative = [&](std::string_view key, std::optional<double>& out) {
    if (auto f = m.optional(key)) out = f->as_nonnegative();
  };
  positive("hmi_gain", g.hmi_gain);
  nonnegative("near_gain", g.near_gain);
  nonnegative("near_preview", g.near_preview);
  nonnegative("far_gain", g.far_gain);
  nonnegative("far_lag", g.far_lag);
  nonnegative("far_preview", g.far_preview);
  positive("error_gain", g.error_gain);
  nonnegative("lead_time", g.lead_time);
  nonnegative("lag_time", g.lag_time);
  positive("nms_frequency", g.nms_frequency);
  positive("nms_damping", g.nms_damping);
  nonnegative("noise_std", g.noise_std);
  positive("noise_bandwidth", g.noise_bandwidth);
  positive("max_lead", g.max_lead);
  nonnegative("integral_gain", g.integral_gain);
  positive("integral_limit", g.integral_limit);
}

void parse_operator(const Field& field, OperatorSpec& op) {
  const MapField m(field, {"model", "constant", "script", "path", "speed", "gains", "seed"});
  op.model = m.required("model").as_enum(kOperators);
  const auto only_for = [&](std::string_view key, OperatorModel model) {
    if (auto f = m.optional(key); f && op.model != model) {
      f->fail_no_value(std::string("is only used with model: ") + to_string(model));
    }
  };
  only_for("constant", OperatorModel::constant);
  only_for("script", OperatorModel::script);
  only_for("path", OperatorModel::pursuit);
  only_for("speed", OperatorModel::pursuit);
  only_for("gains", OperatorModel::pursuit);
  switch (op.model) {
    case OperatorModel::constant:
      op.constant = m.required("constant").as_vec3();
      break;
    case OperatorModel::script: {
      const Field script = m.required("script");
      script.expect_sequence(1);
      for (std::size_t i = 0; i < script.node.size(); ++i) {
        const MapField entry(script.at(i), {"t", "acceleration"});
        const Field t_field = entry.required("t");
        ScriptEntry e;
        e.t = t_field.as_nonnegative();
        if (!op.script.empty() && !(e.t > op.script.back().t)) {
          t_field.fail("must be greater than the previous entry's t (" + fmt_double(op.script.back().t) +
                       ")");
        }
        e.acceleration = entry.required("acceleration").as_vec3();
        op.script.push_back(e);
      }
      break;
    }
    case OperatorModel::pursuit: {
      op.path = m.required("path").as_points(2);
      if (auto f = m.optional("speed")) op.speed = f->as_positive();
      if (auto f = m.optional("gains")) parse_gains(*f, op.gains);
      break;
    }
  }
  if (auto f = m.optional("seed")) op.seed = f->as_uint64();
}

/// Distance between two polytopes: distance of the origin to the hull of the Minkowski difference.
double polytope_distance(const geometry::Polytope& a, const geometry::Polytope& b) {
  geometry::VertexMatrix D(3, a.num_vertices() * b.num_vertices());
  Eigen::Index k = 0;
  for (int i = 0; i < a.num_vertices(); ++i) {
    for (int j = 0; j < b.num_vertices(); ++j) D.col(k++) = a.vertices().col(i) - b.vertices().col(j);
  }
  return geometry::nearest_point_in_hull(D, Vec3::Zero()).distance;
}

void parse_depth(const Field& field, sim::DepthSensorOptions& d) {
  const MapField m(field, {"width", "height", "fov_horizontal", "fov_vertical", "yaw", "max_range",
                           "range_noise", "dropout", "outlier_rate", "nan_dropouts", "seed"});
  auto probability = [](const Field& f) {
    const double p = f.as_double();
    if (!(p >= 0.0 && p <= 1.0)) f.fail("must be a probability in [0, 1]");
    return p;
  };
  if (auto f = m.optional("width")) d.width = f->as_int(1, 4096);
  if (auto f = m.optional("height")) d.height = f->as_int(1, 4096);
  if (auto f = m.optional("fov_horizontal")) d.fov_horizontal = f->as_nonnegative();
  if (auto f = m.optional("fov_vertical")) d.fov_vertical = f->as_nonnegative();
  if (auto f = m.optional("yaw")) d.yaw = f->as_double();
  if (auto f = m.optional("max_range")) d.max_range = f->as_positive();
  if (auto f = m.optional("range_noise")) d.range_noise = f->as_nonnegative();
  if (auto f = m.optional("dropout")) d.dropout = probability(*f);
  if (auto f = m.optional("outlier_rate")) d.outlier_rate = probability(*f);
  if (auto f = m.optional("nan_dropouts")) d.nan_dropouts = f->as_bool();
  if (auto f = m.optional("seed")) d.seed = f->as_uint64();
  try {
    d.validate();
  } catch (const InvalidArgument& e) {
    fail_text(*field.ctx, field.node.Mark(), std::string("sensor.") + e.what());
  }
}

/// `sensor:` (after `assist:`, whose rate and capacities it must fit).
SensorSpec parse_sensor(const Field& field, const assist::Options& assist) {
  const MapField m(field, {"rate", "depth", "obstacles"});
  SensorSpec spec;
  if (auto f = m.optional("rate")) {
    spec.rate = f->as_positive();
    if (spec.rate > assist.rate * (1.0 + 1e-12)) {
      f->fail("must be <= assist.rate (" + fmt_double(assist.rate) +
              " Hz): the assistant takes at most one frame a cycle");
    }
  }
  if (auto f = m.optional("depth")) parse_depth(*f, spec.depth);
  const long rays = static_cast<long>(spec.depth.width) * spec.depth.height;
  // the default capacity of a frame is the sensor's rays (not SensorObstaclesOptions' 10^5)
  spec.obstacles.max_points = static_cast<int>(rays);
  YAML::Mark max_obstacles_mark = field.node.Mark();
  if (auto f = m.optional("obstacles")) {
    yaml::parse_sensor_obstacles(*f, spec.obstacles);
    const YAML::Node& keys = f->node;  // const: a lookup never inserts
    if (spec.obstacles.max_points < rays) {
      fail(*field.ctx, keys["max_points"].Mark(), f->path + ".max_points",
           "must be >= the sensor's rays depth.width x depth.height = " + std::to_string(rays),
           std::to_string(spec.obstacles.max_points));
    }
    max_obstacles_mark = keys["max_obstacles"] ? keys["max_obstacles"].Mark() : keys.Mark();
  }
  if (spec.obstacles.max_obstacles > assist.max_obstacles) {
    fail(*field.ctx, max_obstacles_mark, "sensor.obstacles.max_obstacles",
         "must be <= assist.max_obstacles (" + std::to_string(assist.max_obstacles) + ")",
         std::to_string(spec.obstacles.max_obstacles));
  }
  if (assist.max_vertices_per_obstacle < region::SensorObstacles::kVertices ||
      assist.max_halfspaces_per_obstacle < region::SensorObstacles::kFaces) {
    fail(*field.ctx, field.node.Mark(), "sensor",
         "needs assist.max_vertices_per_obstacle >= " + std::to_string(region::SensorObstacles::kVertices) +
             " and assist.max_halfspaces_per_obstacle >= " + std::to_string(region::SensorObstacles::kFaces) +
             " (a sensor obstacle is a 10-face, 16-vertex prism)",
         std::to_string(assist.max_vertices_per_obstacle) + ", " +
             std::to_string(assist.max_halfspaces_per_obstacle));
  }
  return spec;
}

Scenario parse_root(const Context& ctx, const YAML::Node& root) {
  const Field root_field{&ctx, root, ""};
  if (!root.IsMap()) {
    fail(ctx, root.Mark(), "<root>", "a scenario file must be a map of keys, not " + kind_name(root),
         show(root));
  }
  const MapField m(root_field,
                   {"name", "description", "duration", "seed", "vehicle", "limits", "assist", "obstacles",
                    "disturbance", "operator", "sensor_noise", "physics", "goal", "sensor"});
  Scenario s;
  const Field name_field = m.required("name");
  s.name = name_field.as_string();
  if (s.name.empty()) name_field.fail("must not be empty");
  if (!valid_output_name(s.name)) {
    name_field.fail("is used as a directory name: at most " + std::to_string(kMaxNameBytes) +
                    " bytes, no '/', '\\' or control characters, not '.' or '..'");
  }
  if (auto f = m.optional("description")) s.description = f->as_string();
  const Field duration_field = m.required("duration");
  s.duration = duration_field.as_positive();
  if (s.duration > kMaxDuration) {
    duration_field.fail("must be <= " + fmt_double(kMaxDuration) +
                        " s (a run keeps its log in memory; fly longer flights in pieces)");
  }
  if (auto f = m.optional("seed")) s.seed = f->as_uint64();

  const Field vehicle_field = m.required("vehicle");
  parse_vehicle(vehicle_field, s);
  s.assist.vehicle_radius = s.vehicle.radius;

  if (auto f = m.optional("limits")) {
    const MapField limits(*f, {"acceleration", "velocity"});
    if (auto a = limits.optional("acceleration")) s.assist.acceleration = parse_box(*a);
    if (auto v = limits.optional("velocity")) s.assist.velocity = parse_box(*v);
  }
  if (auto f = m.optional("assist")) parse_assist(*f, s.assist);
  try {
    s.assist.validate();  // e.g. the horizon must be long enough to stop from the velocity limit
  } catch (const InvalidArgument& e) {
    m.optional("limits").value_or(m.optional("assist").value_or(m.self())).fail(e.what());
  }

  std::vector<YAML::Mark> obstacle_marks;
  if (auto f = m.optional("obstacles")) {
    if (!f->node.IsNull()) {
      f->expect_sequence(0);
      // The capacity first: a file with 10^5 obstacles is refused before any of them is parsed.
      if (f->node.size() > static_cast<std::size_t>(s.assist.max_obstacles)) {
        f->fail_no_value(std::to_string(f->node.size()) + " obstacles exceed assist.max_obstacles (" +
                         std::to_string(s.assist.max_obstacles) + ")");
      }
      std::unordered_set<std::string> names;
      s.obstacles.reserve(f->node.size());
      for (std::size_t i = 0; i < f->node.size(); ++i) {
        const Field of = f->at(i);
        ObstacleSpec o = parse_obstacle(of);
        if (!names.insert(o.name).second) {
          fail(ctx, of.node.Mark(), of.path + ".name", "duplicate obstacle name", o.name);
        }
        s.obstacles.push_back(std::move(o));
        obstacle_marks.push_back(of.node.Mark());
      }
    }
  }
  if (auto f = m.optional("disturbance")) parse_disturbance(*f, s.disturbance);
  parse_operator(m.required("operator"), s.pilot);
  if (auto f = m.optional("sensor_noise")) {
    const MapField n(*f, {"center", "shape", "seed"});
    if (auto c = n.optional("center")) s.sensor_noise.center = c->as_vec<6>();
    if (auto q = n.optional("shape")) s.sensor_noise.shape = q->as_shape<6>();
    if (auto seed = n.optional("seed")) s.sensor_noise.seed = seed->as_uint64();
  }
  if (auto f = m.optional("physics")) {
    const MapField p(*f, {"rate"});
    if (auto r = p.optional("rate")) {
      s.physics.rate = r->as_positive();
      if (s.physics.rate < 500.0) r->fail("must be >= 500 Hz (the vehicle models need a step <= 2 ms)");
      if (s.physics.rate > kMaxPhysicsRate) r->fail("must be <= " + fmt_double(kMaxPhysicsRate) + " Hz");
      if (s.duration * s.physics.rate > kMaxPhysicsSteps) {
        r->fail("with duration " + fmt_double(s.duration) + " s gives " +
                fmt_double(s.duration * s.physics.rate) + " physics steps, more than " +
                fmt_double(kMaxPhysicsSteps) +
                " (one hour at 1 kHz): shorten duration or lower physics.rate");
      }
    }
  }
  if (s.assist.rate > s.physics.rate) {
    fail(ctx, root.Mark(), "assist.rate",
         "must be <= physics.rate (" + fmt_double(s.physics.rate) +
             " Hz): the assistant runs between physics steps",
         fmt_double(s.assist.rate));
  }
  if (auto f = m.optional("goal")) {
    const MapField g(*f, {"position", "tolerance"});
    GoalSpec goal;
    goal.position = g.required("position").as_vec3();
    if (auto t = g.optional("tolerance")) goal.tolerance = t->as_positive();
    s.goal = goal;
  }

  if (auto f = m.optional("sensor")) s.sensor = parse_sensor(*f, s.assist);

  // ---- cross-field checks ----
  const MapField vehicle_map(vehicle_field, {"model", "radius", "initial"});
  const MapField initial_map(vehicle_map.required("initial"), {"position", "velocity"});
  const Field position_field = initial_map.required("position");
  std::vector<geometry::Polytope> shapes;
  shapes.reserve(s.obstacles.size());
  for (std::size_t i = 0; i < s.obstacles.size(); ++i) {
    const ObstacleSpec& o = s.obstacles[i];
    shapes.push_back(make_polytope(o));
    const geometry::Polytope& P = shapes.back();
    const std::string path = "obstacles[" + std::to_string(i) + "]";
    if (P.num_vertices() > s.assist.max_vertices_per_obstacle) {
      fail(ctx, obstacle_marks[i], path,
           "has more vertices than assist.max_vertices_per_obstacle (" +
               std::to_string(s.assist.max_vertices_per_obstacle) + ")",
           std::to_string(P.num_vertices()));
    }
    if (P.num_halfspaces() > s.assist.max_halfspaces_per_obstacle) {
      fail(ctx, obstacle_marks[i], path,
           "has more faces than assist.max_halfspaces_per_obstacle (" +
               std::to_string(s.assist.max_halfspaces_per_obstacle) + ")",
           std::to_string(P.num_halfspaces()));
    }
    const geometry::PointDistance d = geometry::distance(P, s.vehicle.initial.p_W);
    if (d.distance < s.vehicle.radius) {
      fail_text(ctx, position_field.node.Mark(),
                "vehicle.initial.position is inside obstacle '" + o.name +
                    "' inflated by the vehicle radius " + fmt_double(s.vehicle.radius) +
                    " m (distance to it " + fmt_double(d.distance) + " m, got " + show(position_field.node) +
                    ")");
    }
    if (d.distance < s.vehicle.radius + s.assist.safety_distance) {
      s.warnings.push_back("vehicle.initial.position is within the safety distance of obstacle '" + o.name +
                           "'");
    }
    if (s.goal && geometry::distance(P, s.goal->position).distance < s.vehicle.radius) {
      s.warnings.push_back("goal.position is inside obstacle '" + o.name +
                           "' inflated by the vehicle radius");
    }
  }
  // Touching pairs: sweep along x over the bounding boxes, so only pairs whose boxes overlap are
  // measured (n log n + the touching pairs, not n² distances).
  {
    std::vector<Vec3> lo(shapes.size()), hi(shapes.size());
    std::vector<std::size_t> order(shapes.size());
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      lo[i] = shapes[i].vertices().rowwise().minCoeff();
      hi[i] = shapes[i].vertices().rowwise().maxCoeff();
      order[i] = i;
    }
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return lo[a].x() < lo[b].x(); });
    constexpr double kTouch = 1e-9;
    std::vector<std::pair<std::size_t, std::size_t>> touching;
    for (std::size_t a = 0; a < order.size(); ++a) {
      const std::size_t i = order[a];
      for (std::size_t b = a + 1; b < order.size() && lo[order[b]].x() <= hi[i].x() + kTouch; ++b) {
        const std::size_t j = order[b];
        if ((lo[j].array() > hi[i].array() + kTouch).any() || (lo[i].array() > hi[j].array() + kTouch).any())
          continue;
        if (polytope_distance(shapes[i], shapes[j]) <= kTouch)
          touching.emplace_back(std::min(i, j), std::max(i, j));
      }
    }
    std::sort(touching.begin(), touching.end());
    for (const auto& [i, j] : touching) {
      s.warnings.push_back("obstacles '" + s.obstacles[i].name + "' and '" + s.obstacles[j].name +
                           "' touch or overlap (allowed)");
    }
  }
  const Vec3& v0 = s.vehicle.initial.v_W;
  if ((v0.array() < s.assist.velocity.lower.array()).any() ||
      (v0.array() > s.assist.velocity.upper.array()).any()) {
    s.warnings.push_back("vehicle.initial.velocity is outside limits.velocity");
  }
  for (std::string& w : s.assist.warnings()) s.warnings.push_back(std::move(w));
  // A start the assistant cannot save: the braking distance at full deceleration along the
  // initial velocity exceeds the distance to an obstacle ahead.
  if (v0.norm() > 0.0 && !shapes.empty()) {
    const Vec3 dir = v0.normalized();
    double a_brake = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 3; ++i) {
      if (std::abs(dir(i)) < 1e-12) continue;
      const double a = dir(i) > 0 ? -s.assist.acceleration.lower(i) : s.assist.acceleration.upper(i);
      a_brake = std::min(a_brake, std::max(a, 0.0) / std::abs(dir(i)));
    }
    const double stop =
        a_brake > 0.0 ? v0.squaredNorm() / (2.0 * a_brake) : std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      const geometry::PointDistance d = geometry::distance(shapes[i], s.vehicle.initial.p_W);
      const Vec3 towards = d.nearest_W - s.vehicle.initial.p_W;
      if (towards.dot(dir) > 0.0 && d.distance - s.vehicle.radius < stop) {
        s.warnings.push_back("vehicle.initial.velocity " + fmt_double(v0.norm()) + " m/s needs " +
                             fmt_double(stop) + " m to stop, obstacle '" + s.obstacles[i].name + "' is " +
                             fmt_double(d.distance - s.vehicle.radius) +
                             " m ahead: a collision may not be avoidable");
        break;
      }
    }
  }
  // A safety distance larger than the scene: every obstacle's inflation swallows the free space.
  if (s.assist.safety_distance > 10.0) {
    s.warnings.push_back("assist.safety_distance " + fmt_double(s.assist.safety_distance) +
                         " m is very large (obstacles are inflated by radius + safety distance)");
  }
  return s;
}

}  // namespace

Scenario parse_scenario(std::string_view yaml_text, std::string_view source_name) {
  const Context ctx{std::string(source_name)};
  // Before the YAML parser: a huge file (10^5 obstacles) is refused at once, not after a minute.
  if (yaml_text.size() > kMaxFileBytes) {
    fail_text(ctx, YAML::Mark::null_mark(),
              "the file has " + std::to_string(yaml_text.size()) + " bytes, more than a scenario may (" +
                  std::to_string(kMaxFileBytes) + ")");
  }
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    fail_text(ctx, e.mark, "malformed YAML: " + e.msg);
  }
  try {
    return parse_root(ctx, root);
  } catch (const YAML::Exception& e) {  // defensive: yaml-cpp conversions we did not foresee
    fail_text(ctx, e.mark, "invalid scenario: " + e.msg);
  }
}

Scenario load_scenario(const std::string& path) {
  return parse_scenario(read_input_file(path, kMaxFileBytes, "scenario"), path);
}

// ---------------------------------------------------------------------------------------------
// Writer
// ---------------------------------------------------------------------------------------------
namespace {

std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7f) {
          static constexpr char kHex[] = "0123456789abcdef";
          out += "\\x";
          out += kHex[u >> 4];
          out += kHex[u & 0xf];
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

template <typename Derived>
std::string fmt_vec(const Eigen::MatrixBase<Derived>& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) out += (i ? ", " : "") + fmt_double(v(i));
  return out + "]";
}

template <int N>
std::string fmt_shape(const Mat<N, N>& Q) {
  const Mat<N, N> off = Q - Mat<N, N>(Q.diagonal().asDiagonal());
  if ((off.array() == 0.0).all()) return fmt_vec(Q.diagonal());
  std::string out = "[";
  for (int i = 0; i < N; ++i) out += (i ? ", " : "") + fmt_vec(Q.row(i).transpose());
  return out + "]";
}

std::string fmt_points(const std::vector<Vec3>& points) {
  std::string out = "[";
  for (std::size_t i = 0; i < points.size(); ++i) out += (i ? ", " : "") + fmt_vec(points[i]);
  return out + "]";
}

}  // namespace

std::string write_scenario(const Scenario& s) {
  std::ostringstream out;
  const assist::Options& a = s.assist;
  out << "# written by safeteleop::io::write_scenario (docs/scenario-format.md)\n";
  out << "name: " << quoted(s.name) << "\n";
  out << "description: " << quoted(s.description) << "\n";
  out << "duration: " << fmt_double(s.duration) << "\n";
  out << "seed: " << s.seed << "\n";
  out << "vehicle:\n";
  out << "  model: " << vehicle_model_name(s.vehicle.model) << "\n";
  out << "  radius: " << fmt_double(s.vehicle.radius) << "\n";
  out << "  initial: { position: " << fmt_vec(s.vehicle.initial.p_W)
      << ", velocity: " << fmt_vec(s.vehicle.initial.v_W) << " }\n";
  out << "limits:\n";
  out << "  acceleration: { lower: " << fmt_vec(a.acceleration.lower)
      << ", upper: " << fmt_vec(a.acceleration.upper) << " }\n";
  out << "  velocity: { lower: " << fmt_vec(a.velocity.lower) << ", upper: " << fmt_vec(a.velocity.upper)
      << " }\n";
  out << "assist:\n";
  out << "  method: " << assist::to_string(a.method) << "\n";
  out << "  rate: " << fmt_double(a.rate) << "\n";
  out << "  horizon: " << fmt_double(a.horizon) << "\n";
  out << "  safety_distance: " << fmt_double(a.safety_distance) << "\n";
  out << "  disturbance: { center: " << fmt_vec(a.disturbance.center())
      << ", shape: " << fmt_shape<3>(a.disturbance.shape()) << " }\n";
  out << "  state_uncertainty: { center: " << fmt_vec(a.state_uncertainty.center())
      << ", shape: " << fmt_shape<6>(a.state_uncertainty.shape()) << " }\n";
  out << "  predictor: " << predictor_name(a.predictor) << "\n";
  out << "  predictor_time_constant: " << fmt_double(a.predictor_time_constant) << "\n";
  out << "  deadline_us: " << fmt_double(a.deadline_us) << "\n";
  out << "  max_obstacles: " << a.max_obstacles << "\n";
  out << "  max_vertices_per_obstacle: " << a.max_vertices_per_obstacle << "\n";
  out << "  max_halfspaces_per_obstacle: " << a.max_halfspaces_per_obstacle << "\n";
  out << "  brod_box_refinement: " << (a.brod_box_refinement ? "true" : "false") << "\n";
  out << "  tightening: " << mpc::to_string(a.tightening) << "\n";
  out << "  comfort_margin: " << fmt_double(a.comfort_margin) << "\n";
  if (s.obstacles.empty()) {
    out << "obstacles: []\n";
  } else {
    out << "obstacles:\n";
    for (const ObstacleSpec& o : s.obstacles) {
      out << "  - name: " << quoted(o.name) << "\n";
      switch (o.kind) {
        case GeometryKind::box:
          out << "    box: { min: " << fmt_vec(o.box_min) << ", max: " << fmt_vec(o.box_max) << " }\n";
          break;
        case GeometryKind::vertices:
          out << "    vertices: " << fmt_points(o.points) << "\n";
          break;
        case GeometryKind::points:
          out << "    points: " << fmt_points(o.points) << "\n";
          break;
        case GeometryKind::halfspaces: {
          out << "    halfspaces:\n      A: [";
          for (Eigen::Index i = 0; i < o.A.rows(); ++i)
            out << (i ? ", " : "") << fmt_vec(o.A.row(i).transpose());
          out << "]\n      b: " << fmt_vec(o.b) << "\n";
          break;
        }
      }
      if (o.motion) {
        out << "    motion:\n";
        out << "      velocity: " << fmt_vec(o.motion->velocity) << "\n";
        out << "      acceleration_bound: " << fmt_vec(o.motion->acceleration_bound) << "\n";
        out << "      Q_state: " << fmt_shape<6>(o.motion->Q_state) << "\n";
        out << "      Q_accel: " << fmt_shape<3>(o.motion->Q_accel) << "\n";
      }
    }
  }
  const DisturbanceSpec& d = s.disturbance;
  out << "disturbance:\n  model: " << to_string(d.model) << "\n";
  if (d.model == DisturbanceModel::random || d.model == DisturbanceModel::worst_case) {
    out << "  center: " << fmt_vec(d.center) << "\n  shape: " << fmt_shape<3>(d.shape) << "\n";
  }
  if (d.model == DisturbanceModel::random) out << "  period: " << fmt_double(d.period) << "\n";
  if (d.model == DisturbanceModel::wind) out << "  acceleration: " << fmt_vec(d.acceleration) << "\n";
  out << "  seed: " << d.seed << "\n";

  const OperatorSpec& op = s.pilot;
  out << "operator:\n  model: " << to_string(op.model) << "\n";
  switch (op.model) {
    case OperatorModel::constant:
      out << "  constant: " << fmt_vec(op.constant) << "\n";
      break;
    case OperatorModel::script:
      out << "  script:\n";
      for (const ScriptEntry& e : op.script) {
        out << "    - { t: " << fmt_double(e.t) << ", acceleration: " << fmt_vec(e.acceleration) << " }\n";
      }
      break;
    case OperatorModel::pursuit: {
      out << "  path: " << fmt_points(op.path) << "\n";
      out << "  speed: " << fmt_double(op.speed) << "\n";
      const PursuitGains& g = op.gains;
      const std::array<std::pair<const char*, const std::optional<double>*>, 16> gains{{
          {"hmi_gain", &g.hmi_gain},
          {"near_gain", &g.near_gain},
          {"near_preview", &g.near_preview},
          {"far_gain", &g.far_gain},
          {"far_lag", &g.far_lag},
          {"far_preview", &g.far_preview},
          {"error_gain", &g.error_gain},
          {"lead_time", &g.lead_time},
          {"lag_time", &g.lag_time},
          {"nms_frequency", &g.nms_frequency},
          {"nms_damping", &g.nms_damping},
          {"noise_std", &g.noise_std},
          {"noise_bandwidth", &g.noise_bandwidth},
          {"max_lead", &g.max_lead},
          {"integral_gain", &g.integral_gain},
          {"integral_limit", &g.integral_limit},
      }};
      std::string list;
      for (const auto& [key, value] : gains) {
        if (value->has_value())
          list += (list.empty() ? "" : ", ") + std::string(key) + ": " + fmt_double(**value);
      }
      if (!list.empty()) out << "  gains: { " << list << " }\n";
      break;
    }
  }
  out << "  seed: " << op.seed << "\n";
  out << "sensor_noise: { center: " << fmt_vec(s.sensor_noise.center)
      << ", shape: " << fmt_shape<6>(s.sensor_noise.shape) << ", seed: " << s.sensor_noise.seed << " }\n";
  out << "physics: { rate: " << fmt_double(s.physics.rate) << " }\n";
  if (s.goal) {
    out << "goal: { position: " << fmt_vec(s.goal->position)
        << ", tolerance: " << fmt_double(s.goal->tolerance) << " }\n";
  }
  if (s.sensor) {
    const sim::DepthSensorOptions& d = s.sensor->depth;
    const region::SensorObstaclesOptions& o = s.sensor->obstacles;
    out << "sensor:\n  rate: " << fmt_double(s.sensor->rate) << "\n";
    out << "  depth: { width: " << d.width << ", height: " << d.height
        << ", fov_horizontal: " << fmt_double(d.fov_horizontal)
        << ", fov_vertical: " << fmt_double(d.fov_vertical) << ", yaw: " << fmt_double(d.yaw)
        << ", max_range: " << fmt_double(d.max_range) << ", range_noise: " << fmt_double(d.range_noise)
        << ", dropout: " << fmt_double(d.dropout) << ", outlier_rate: " << fmt_double(d.outlier_rate)
        << ", nan_dropouts: " << (d.nan_dropouts ? "true" : "false") << ", seed: " << d.seed << " }\n";
    out << "  obstacles: { max_points: " << o.max_points << ", max_obstacles: " << o.max_obstacles
        << ", max_voxels: " << o.max_voxels << ", voxel_size: " << fmt_double(o.voxel_size)
        << ", ego_radius: " << fmt_double(o.ego_radius) << ", max_range: " << fmt_double(o.max_range)
        << ", min_points_per_voxel: " << o.min_points_per_voxel << ", confirm_window: " << o.confirm_window
        << ", confirm_frames: " << o.confirm_frames << ", keep_frames: " << o.keep_frames
        << ", link_voxels: " << o.link_voxels << ", chunk_size: " << fmt_double(o.chunk_size)
        << ", min_cluster_voxels: " << o.min_cluster_voxels << " }\n";
  }
  return out.str();
}

}  // namespace safeteleop::io
