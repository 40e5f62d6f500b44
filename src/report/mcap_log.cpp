#include "safeteleop/report/mcap_log.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "safeteleop/assist/assistant.hpp"

namespace safeteleop::report {

namespace {

using nlohmann::json;

// ---- ROS 2 CDR (XCDR1, little endian): encapsulation 00 01 00 00, then each primitive aligned to its size
// relative to the first byte after the encapsulation ----
class Cdr {
 public:
  Cdr() { bytes_ = std::string("\x00\x01\x00\x00", 4); }
  void align(std::size_t n) {
    while ((bytes_.size() - 4) % n != 0) bytes_.push_back('\0');
  }
  void i32(std::int32_t v) { put(&v, 4); }
  void u32(std::uint32_t v) { put(&v, 4); }
  void f64(double v) { put(&v, 8); }
  void string(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    bytes_ += s;
    bytes_.push_back('\0');
  }
  void header(double t, const std::string& frame_id) {  // std_msgs/Header {Time stamp; string frame_id}
    const double sec = std::floor(t);
    i32(static_cast<std::int32_t>(sec));
    u32(static_cast<std::uint32_t>(std::llround((t - sec) * 1e9) % 1000000000LL));
    string(frame_id);
  }
  void vec3(const Vec3& v) {
    for (int i = 0; i < 3; ++i) f64(v(i));
  }
  [[nodiscard]] const std::string& bytes() const noexcept { return bytes_; }

 private:
  void put(const void* p, std::size_t n) {  // x86-64 and aarch64: little endian already
    align(n);
    bytes_.append(static_cast<const char*>(p), n);
  }
  std::string bytes_;
};

// ros2msg schema texts: the message, then each dependency after a line of 80 '=' and "MSG: pkg/Name".
const std::string kSeparator = std::string(80, '=') + "\n";
const std::string kTime = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const std::string kHeader = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
const std::string kVector3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
std::string accel_stamped_schema() {
  return "std_msgs/Header header\ngeometry_msgs/Accel accel\n" + kSeparator + kHeader + kSeparator + kTime +
         kSeparator +
         "MSG: geometry_msgs/Accel\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n" +
         kSeparator + kVector3;
}
std::string odometry_schema() {
  return "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
         "geometry_msgs/TwistWithCovariance twist\n" +
         kSeparator + kHeader + kSeparator + kTime + kSeparator +
         "MSG: geometry_msgs/PoseWithCovariance\ngeometry_msgs/Pose pose\nfloat64[36] covariance\n" +
         kSeparator +
         "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n" +
         kSeparator + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" + kSeparator +
         "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n" + kSeparator +
         "MSG: geometry_msgs/TwistWithCovariance\ngeometry_msgs/Twist twist\nfloat64[36] covariance\n" +
         kSeparator +
         "MSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n" +
         kSeparator + kVector3;
}

// ---- JSON schemas ----
json vec3_schema() {
  return {{"type", "object"},
          {"properties",
           {{"x", {{"type", "number"}}}, {"y", {{"type", "number"}}}, {"z", {{"type", "number"}}}}}};
}
json object_schema(const std::string& title, json properties) {
  return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
          {"title", title},
          {"type", "object"},
          {"properties", std::move(properties)}};
}
json scene_update_schema() {
  const json time = {{"type", "object"},
                     {"properties", {{"sec", {{"type", "integer"}}}, {"nsec", {{"type", "integer"}}}}}};
  const json color = {{"type", "object"},
                      {"properties",
                       {{"r", {{"type", "number"}}},
                        {"g", {{"type", "number"}}},
                        {"b", {{"type", "number"}}},
                        {"a", {{"type", "number"}}}}}};
  const json quaternion = {{"type", "object"},
                           {"properties",
                            {{"x", {{"type", "number"}}},
                             {"y", {{"type", "number"}}},
                             {"z", {{"type", "number"}}},
                             {"w", {{"type", "number"}}}}}};
  const json pose = {{"type", "object"},
                     {"properties", {{"position", vec3_schema()}, {"orientation", quaternion}}}};
  const json sphere = {{"type", "object"},
                       {"properties", {{"pose", pose}, {"size", vec3_schema()}, {"color", color}}}};
  const json triangles = {{"type", "object"},
                          {"properties",
                           {{"pose", pose},
                            {"points", {{"type", "array"}, {"items", vec3_schema()}}},
                            {"color", color},
                            {"colors", {{"type", "array"}, {"items", color}}},
                            {"indices", {{"type", "array"}, {"items", {{"type", "integer"}}}}}}}};
  const json line = {{"type", "object"},
                     {"properties",
                      {{"type", {{"type", "integer"}}},  // 0 line strip, 1 line loop, 2 line list
                       {"pose", pose},
                       {"thickness", {{"type", "number"}}},
                       {"scale_invariant", {{"type", "boolean"}}},
                       {"points", {{"type", "array"}, {"items", vec3_schema()}}},
                       {"color", color},
                       {"colors", {{"type", "array"}, {"items", color}}},
                       {"indices", {{"type", "array"}, {"items", {{"type", "integer"}}}}}}}};
  const json entity = {{"type", "object"},
                       {"properties",
                        {{"timestamp", time},
                         {"frame_id", {{"type", "string"}}},
                         {"id", {{"type", "string"}}},
                         {"lifetime", time},
                         {"frame_locked", {{"type", "boolean"}}},
                         {"spheres", {{"type", "array"}, {"items", sphere}}},
                         {"lines", {{"type", "array"}, {"items", line}}},
                         {"triangles", {{"type", "array"}, {"items", triangles}}}}}};
  return object_schema("foxglove.SceneUpdate", {{"deletions", {{"type", "array"}}},
                                                {"entities", {{"type", "array"}, {"items", entity}}}});
}

json v3(const Vec3& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }
json stamp(double t) {
  const double sec = std::floor(t);
  return {{"sec", static_cast<std::int64_t>(sec)}, {"nsec", std::llround((t - sec) * 1e9) % 1000000000LL}};
}
json identity_pose(const Vec3& p) {
  return {{"position", v3(p)}, {"orientation", {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 1}}}};
}

/// The hull of `P` as a triangle list (each face: its vertices in angular order, fanned).
std::vector<Vec3> hull_triangles(const geometry::Polytope& P) {
  std::vector<Vec3> out;
  const auto& V = P.vertices();
  for (int f = 0; f < P.num_halfspaces(); ++f) {
    const Vec3 a = P.A().row(f).transpose();
    const double scale = std::max(1.0, std::abs(P.b()(f)));
    std::vector<Vec3> face;
    for (int j = 0; j < V.cols(); ++j) {
      if (std::abs(a.dot(V.col(j)) - P.b()(f)) <= 1e-7 * scale) face.push_back(V.col(j));
    }
    if (face.size() < 3) continue;
    const Vec3 centre = std::accumulate(face.begin(), face.end(), Vec3(Vec3::Zero())) / double(face.size());
    const Vec3 n = a.normalized();
    const Vec3 u = (face[0] - centre).normalized();
    const Vec3 w = n.cross(u);
    std::sort(face.begin(), face.end(), [&](const Vec3& p, const Vec3& q) {
      return std::atan2((p - centre).dot(w), (p - centre).dot(u)) <
             std::atan2((q - centre).dot(w), (q - centre).dot(u));
    });
    for (std::size_t k = 1; k + 1 < face.size(); ++k) {
      out.push_back(face[0]);
      out.push_back(face[k]);
      out.push_back(face[k + 1]);
    }
  }
  return out;
}

json rgba(double r, double g, double b, double a) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }

json entity(double t, const std::string& id) {
  return {{"timestamp", stamp(t)},
          {"frame_id", "world"},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", false},
          {"spheres", json::array()},
          {"lines", json::array()},
          {"triangles", json::array()}};
}

Vec3 vec_of(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

json ellipsoid_sphere(const Vec3& c, const Mat3& Q, const json& color) {
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(0.5 * (Q + Q.transpose()));
  Mat3 R = eig.eigenvectors();
  if (R.determinant() < 0) R.col(2) = -R.col(2);
  const Eigen::Quaterniond q(R);
  return {{"pose",
           {{"position", v3(c)}, {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}}},
          {"size", v3(2.0 * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt())},
          {"color", color}};
}

/// The sets' entities: the plan (a line strip), the step-1 half-spaces (1.5 m squares on their planes,
/// nearest the vehicle), the reach ellipsoids and the tube sets (spheres scaled and turned to each
/// ellipsoid's axes).
void add_sets(json& entities, double t, const Vec3& p_W, const SceneSets* sets) {
  json plan = entity(t, "plan");
  json planes = entity(t, "halfspaces");
  json reach = entity(t, "reach");
  json tube = entity(t, "tube");
  if (sets != nullptr && sets->plan.size() >= 2) {
    json points = json::array();
    for (const Vec3& q : sets->plan) points.push_back(v3(q));
    plan["lines"].push_back({{"type", 0},
                             {"pose", identity_pose(Vec3::Zero())},
                             {"thickness", 0.03},
                             {"scale_invariant", false},
                             {"points", points},
                             {"color", rgba(0.1, 0.5, 1.0, 1.0)},
                             {"colors", json::array()},
                             {"indices", json::array()}});
  }
  if (sets != nullptr && !sets->planes.empty()) {
    json points = json::array();
    for (const auto& [a, b] : sets->planes) {
      const Vec3 centre = p_W - (a.dot(p_W) - b) * a;  // the plane's point nearest the vehicle
      const Vec3 u =
          (std::abs(a.z()) < 0.9 ? a.cross(Vec3::UnitZ()) : a.cross(Vec3::UnitX())).normalized() * 0.75;
      const Vec3 w = a.cross(u);
      const Vec3 c00 = centre - u - w, c10 = centre + u - w, c11 = centre + u + w, c01 = centre - u + w;
      for (const Vec3& q : {c00, c10, c11, c00, c11, c01}) points.push_back(v3(q));
    }
    planes["triangles"].push_back({{"pose", identity_pose(Vec3::Zero())},
                                   {"points", points},
                                   {"color", rgba(0.9, 0.2, 0.2, 0.35)},
                                   {"colors", json::array()},
                                   {"indices", json::array()}});
  }
  if (sets != nullptr) {
    for (const auto& [c, Q] : sets->reach)
      reach["spheres"].push_back(ellipsoid_sphere(c, Q, rgba(0.3, 0.8, 0.4, 0.2)));
    for (const auto& [c, Q] : sets->tube)
      tube["spheres"].push_back(ellipsoid_sphere(c, Q, rgba(0.25, 0.8, 0.8, 0.25)));
  }
  entities.push_back(plan);
  entities.push_back(planes);
  entities.push_back(reach);
  entities.push_back(tube);
}

Mat3 mat3_of(const json& rows) {
  Mat3 Q;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      Q(i, j) = rows.at(static_cast<std::size_t>(i)).at(static_cast<std::size_t>(j)).get<double>();
  return Q;
}

}  // namespace

SceneSets SceneSets::from_step(const json& step) {
  SceneSets out;
  if (!step.is_object()) return out;
  for (const json& q : step.value("planned_p", json::array())) out.plan.push_back(vec_of(q));
  const json halfspaces = step.value("halfspaces", json::array());
  if (!halfspaces.empty()) {
    for (const json& h : halfspaces[0].value("halfspaces", json::array())) {
      const Vec3 a = vec_of(h["a"]);
      const double n = a.norm();
      if (n > 0.0) out.planes.emplace_back(a / n, (h["b"].get<double>() - h["margin"].get<double>()) / n);
    }
  }
  const auto pick = [](const json& list, std::vector<std::pair<Vec3, Mat3>>& into) {
    if (list.size() < 2) return;
    const std::size_t N = list.size() - 1;
    for (const std::size_t k : {N / 4, N / 2, 3 * N / 4, N})
      into.emplace_back(vec_of(list[k]["center"]), mat3_of(list[k]["shape"]));
  };
  pick(step.value("reach", json::array()), out.reach);
  pick(step.value("rpi", json::array()), out.tube);
  return out;
}

FoxgloveScene::FoxgloveScene(const std::vector<geometry::Polytope>& obstacles, std::vector<std::string> names,
                             double vehicle_radius)
    : names_(std::move(names)), radius_(vehicle_radius) {
  for (const geometry::Polytope& P : obstacles) hulls_.push_back(hull_triangles(P));
  for (std::size_t i = names_.size(); i < hulls_.size(); ++i)
    names_.push_back("obstacle" + std::to_string(i));
}

std::string FoxgloveScene::schema() { return scene_update_schema().dump(); }

std::string FoxgloveScene::update(double t, const Vec3& p_W, bool acting, std::span<const Vec3> offsets,
                                  const SceneSets* sets) const {
  json entities = json::array();
  json vehicle = entity(t, "vehicle");
  vehicle["spheres"].push_back({{"pose", identity_pose(p_W)},
                                {"size", v3(Vec3::Constant(2.0 * radius_))},
                                {"color", acting ? rgba(0.95, 0.45, 0.2, 0.9) : rgba(0.2, 0.6, 0.2, 0.9)}});
  entities.push_back(vehicle);
  for (std::size_t i = 0; i < hulls_.size(); ++i) {
    const Vec3 offset = i < offsets.size() ? offsets[i] : Vec3::Zero();
    json points = json::array();
    for (const Vec3& p : hulls_[i]) points.push_back(v3(p + offset));
    json e = entity(t, names_[i]);
    e["triangles"].push_back({{"pose", identity_pose(Vec3::Zero())},
                              {"points", points},
                              {"color", rgba(0.55, 0.55, 0.6, 0.8)},
                              {"colors", json::array()},
                              {"indices", json::array()}});
    entities.push_back(e);
  }
  add_sets(entities, t, p_W, sets);
  return json{{"deletions", json::array()}, {"entities", entities}}.dump();
}

std::string cdr_accel_stamped(double t, const std::string& frame_id, const Vec3& linear) {
  Cdr c;
  c.header(t, frame_id);
  c.vec3(linear);
  c.vec3(Vec3::Zero());
  return c.bytes();
}

std::string cdr_odometry(double t, const std::string& frame_id, const std::string& child_frame_id,
                         const State& state) {
  Cdr c;
  c.header(t, frame_id);
  c.string(child_frame_id);
  c.vec3(state.p_W);
  for (const double q : {0.0, 0.0, 0.0, 1.0}) c.f64(q);
  for (int i = 0; i < 36; ++i) c.f64(0.0);
  c.vec3(
      state.v_W);  // twist.linear, in child_frame_id per REP 147; here the world-aligned body (no attitude)
  c.vec3(Vec3::Zero());
  for (int i = 0; i < 36; ++i) c.f64(0.0);
  return c.bytes();
}

std::uint64_t write_mcap(const flight::RunOutput& run, const std::string& path,
                         io::McapCompression compression) {
  io::McapOptions options;
  options.compression = compression;
  io::McapWriter w(path, options);
  const auto vec_props = [] { return vec3_schema(); };
  const auto s_state = w.add_schema(
      "safeteleop.State", "jsonschema",
      object_schema("safeteleop.State",
                    {{"t", {{"type", "number"}}}, {"position", vec_props()}, {"velocity", vec_props()}})
          .dump());
  const auto s_command = w.add_schema(
      "safeteleop.Command", "jsonschema",
      object_schema("safeteleop.Command",
                    {{"a_operator", vec_props()}, {"a_assisted", vec_props()}, {"a_corrective", vec_props()}})
          .dump());
  const auto s_status =
      w.add_schema("safeteleop.Status", "jsonschema",
                   object_schema("safeteleop.Status", {{"status", {{"type", "string"}}},
                                                       {"clearance", {{"type", "number"}}},
                                                       {"clearance_min", {{"type", "number"}}},
                                                       {"active_obstacles", {{"type", "integer"}}},
                                                       {"cycle_us", {{"type", "number"}}}})
                       .dump());
  const auto s_scene = w.add_schema("foxglove.SceneUpdate", "jsonschema", FoxgloveScene::schema());
  const auto s_odom = w.add_schema("nav_msgs/msg/Odometry", "ros2msg", odometry_schema());
  const auto s_accel = w.add_schema("geometry_msgs/msg/AccelStamped", "ros2msg", accel_stamped_schema());
  const auto c_state = w.add_channel("/safeteleop/state", "json", s_state);
  const auto c_command = w.add_channel("/safeteleop/command", "json", s_command);
  const auto c_status = w.add_channel("/safeteleop/status", "json", s_status);
  const auto c_scene = w.add_channel("/safeteleop/scene", "json", s_scene);
  const std::map<std::string, std::string> qos = {{"offered_qos_profiles", ""}};
  const auto c_odom = w.add_channel("/safeteleop/odometry", "cdr", s_odom, qos);
  const auto c_accel = w.add_channel("/safeteleop/accel_assisted", "cdr", s_accel, qos);
  const auto c_accel_op = w.add_channel("/safeteleop/accel_operator", "cdr", s_accel, qos);

  const FoxgloveScene scene(run.obstacles, run.obstacle_names, run.scenario.vehicle.radius);
  std::size_t obstacle_row = 0;
  std::vector<Vec3> offsets(run.obstacles.size(), Vec3::Zero());
  for (const io::LogRow& row : run.log) {
    const auto t_ns = static_cast<std::uint64_t>(std::llround(std::max(row.t, 0.0) * 1e9));
    w.write(c_state, t_ns,
            json{{"t", row.t}, {"position", v3(row.state.p_W)}, {"velocity", v3(row.state.v_W)}}.dump());
    w.write(c_command, t_ns,
            json{{"a_operator", v3(row.a_operator)},
                 {"a_assisted", v3(row.a_assisted)},
                 {"a_corrective", v3(row.a_assisted - row.a_operator)}}
                .dump());
    w.write(
        c_status, t_ns,
        json{{"status", assist::to_string(row.status)},
             {"clearance", std::isfinite(row.clearance) ? json(row.clearance) : json(nullptr)},
             {"clearance_min", std::isfinite(row.clearance_min) ? json(row.clearance_min) : json(nullptr)},
             {"active_obstacles", row.active_obstacles},
             {"cycle_us", row.cycle_us}}
            .dump());
    while (obstacle_row < run.obstacle_log.size() && run.obstacle_log[obstacle_row].t <= row.t + 1e-12) {
      const io::ObstacleRow& o = run.obstacle_log[obstacle_row++];
      if (o.obstacle >= 0 && static_cast<std::size_t>(o.obstacle) < offsets.size())
        offsets[static_cast<std::size_t>(o.obstacle)] = o.offset_W;
    }
    const std::size_t cycle = static_cast<std::size_t>(&row - run.log.data());
    SceneSets sets;
    if (cycle < run.steps_jsonl.size()) {
      const json step = json::parse(run.steps_jsonl[cycle], nullptr, false);
      if (step.is_object() && std::abs(step.value("t", -1.0) - row.t) < 1e-9)
        sets = SceneSets::from_step(step);
    }
    w.write(c_scene, t_ns,
            scene.update(row.t, row.state.p_W, assist::is_obstacle_status(row.status), offsets, &sets));
    w.write(c_odom, t_ns, cdr_odometry(row.t, "world", "base_link", row.state));
    w.write(c_accel, t_ns, cdr_accel_stamped(row.t, "world", row.a_assisted));
    w.write(c_accel_op, t_ns, cdr_accel_stamped(row.t, "world", row.a_operator));
  }
  w.close();
  return w.message_count();
}

}  // namespace safeteleop::report
