// Campaign scenario generator and the feasible-start rule: see include/safeteleop/campaign/generator.hpp and
// docs/safety.md (the families, their parameter ranges and the rule are documented there).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "internal.hpp"
#include "safeteleop/campaign/generator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/seed.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/mpc/tube.hpp"

namespace safeteleop::campaign {

namespace {

constexpr std::array<CampaignFamily, kCampaignFamilyCount> kFamilies = {
    CampaignFamily::corridor,       CampaignFamily::l_turn,          CampaignFamily::pillar_forest,
    CampaignFamily::gap_wide,       CampaignFamily::gap_narrow,      CampaignFamily::wall_head_on,
    CampaignFamily::overhead_beam,  CampaignFamily::moving_crossing, CampaignFamily::moving_approaching,
    CampaignFamily::other_vehicles, CampaignFamily::disturbance,     CampaignFamily::sensor_noise,
    CampaignFamily::open_field,
};

}  // namespace

const char* to_string(CampaignFamily family) noexcept {
  switch (family) {
    case CampaignFamily::corridor:
      return "corridor";
    case CampaignFamily::l_turn:
      return "l_turn";
    case CampaignFamily::pillar_forest:
      return "pillar_forest";
    case CampaignFamily::gap_wide:
      return "gap_wide";
    case CampaignFamily::gap_narrow:
      return "gap_narrow";
    case CampaignFamily::wall_head_on:
      return "wall_head_on";
    case CampaignFamily::overhead_beam:
      return "overhead_beam";
    case CampaignFamily::moving_crossing:
      return "moving_crossing";
    case CampaignFamily::moving_approaching:
      return "moving_approaching";
    case CampaignFamily::other_vehicles:
      return "other_vehicles";
    case CampaignFamily::disturbance:
      return "disturbance";
    case CampaignFamily::sensor_noise:
      return "sensor_noise";
    case CampaignFamily::open_field:
      return "open_field";
  }
  return "?";
}

CampaignFamily parse_family(std::string_view text, std::string_view field) {
  std::string names;
  for (const CampaignFamily f : kFamilies) {
    if (text == to_string(f)) return f;
    names += std::string(names.empty() ? "" : ", ") + to_string(f);
  }
  throw InvalidArgument(std::string(field) + ": unknown family '" + std::string(text) +
                        "' (expected one of " + names + ")");
}

std::vector<CampaignFamily> all_families() { return {kFamilies.begin(), kFamilies.end()}; }

const char* to_string(CampaignPilot pilot) noexcept {
  switch (pilot) {
    case CampaignPilot::full_acceleration:
      return "full_acceleration";
    case CampaignPilot::random_stick:
      return "random_stick";
    case CampaignPilot::pursuit:
      return "pursuit";
  }
  return "?";
}

bool is_guaranteed_method(assist::Method method) noexcept {
  return method == assist::Method::terminal || method == assist::Method::tube ||
         method == assist::Method::guarded;
}

void CampaignOptions::validate() const {
  require(runs >= 0, "--runs", "must be >= 0", runs);
  require(!methods.empty(), "--methods", "at least one method", 0);
  require(std::isfinite(duration) && duration > 0.0 && duration <= 600.0, "--duration",
          "must be in (0, 600] s", duration);
}

std::uint64_t campaign_run_seed(std::uint64_t campaign_seed, std::int64_t index) noexcept {
  return mix_seed(campaign_seed, static_cast<std::uint64_t>(index));
}

namespace detail {

double Rng::uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

std::uint64_t Rng::next() noexcept { return splitmix64_next(state_); }

int Rng::integer(int lo, int hi) noexcept {
  const auto span = static_cast<std::uint64_t>(hi - lo + 1);
  return lo + static_cast<int>(next() % span);
}

Margins margins_of(const io::Scenario& s) {
  Margins m;
  m.Ts = 1.0 / s.assist.rate;
  m.N = static_cast<int>(std::round(s.assist.horizon * s.assist.rate));
  m.T = m.N * m.Ts;
  const io::DisturbanceSpec& d = s.disturbance;
  for (int i = 0; i < 3; ++i) {
    switch (d.model) {
      case io::DisturbanceModel::none:
        break;
      case io::DisturbanceModel::random:
      case io::DisturbanceModel::worst_case:
        m.w(i) = std::abs(d.center(i)) + std::sqrt(std::max(0.0, d.shape(i, i)));
        break;
      case io::DisturbanceModel::wind:
        m.w(i) = std::abs(d.acceleration(i));
        break;
    }
    m.noise_p(i) = std::abs(s.sensor_noise.center(i)) + std::sqrt(std::max(0.0, s.sensor_noise.shape(i, i)));
    m.noise_v(i) =
        std::abs(s.sensor_noise.center(i + 3)) + std::sqrt(std::max(0.0, s.sensor_noise.shape(i + 3, i + 3)));
  }
  if (!s.assist.disturbance.shape().isZero(0.0) || !s.assist.disturbance.center().isZero(0.0)) {
    const mpc::Tube tube = mpc::make_tube(s.assist.tube_gain, s.assist.disturbance, m.Ts, std::max(1, m.N));
    m.tube_v = tube.tightening.velocity_margin;
    m.tube_u = tube.tightening.input_margin;
    for (std::size_t k = 0; k < tube.tightening.position_center.size(); ++k) {
      const Vec3& q = tube.tightening.position_center[k];
      const Mat3& Q = tube.tightening.position_shape[k];
      for (int i = 0; i < 3; ++i)
        m.tube_p = std::max(m.tube_p, std::abs(q(i)) + std::sqrt(std::max(0.0, Q(i, i))));
    }
  }
  return m;
}

double box_polytope_distance(const Vec3& lo, const Vec3& hi, const geometry::Polytope& P,
                             const Vec3& offset) {
  const geometry::VertexMatrix& V = P.vertices();
  geometry::VertexMatrix D(3, V.cols() * 8);
  for (Eigen::Index j = 0; j < V.cols(); ++j) {
    for (int c = 0; c < 8; ++c) {
      const Vec3 corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
      D.col(j * 8 + c) = V.col(j) + offset - corner;
    }
  }
  return geometry::nearest_point_in_hull(D, Vec3::Zero()).distance;
}

}  // namespace detail

StartCheck check_start(const io::Scenario& s) {
  StartCheck out;
  const detail::Margins m = detail::margins_of(s);
  const assist::Options& o = s.assist;
  out.position_margin = m.tube_p + m.noise_p.maxCoeff();
  const Vec3 v0 = s.vehicle.initial.v_W;
  const Vec3 p0 = s.vehicle.initial.p_W;
  for (int i = 0; i < 3; ++i) {
    out.braking_budget(i) =
        std::min(-o.acceleration.lower(i), o.acceleration.upper(i)) - m.w(i) - m.tube_u(i);
    if (!(out.braking_budget(i) > 0.0)) {
      out.reason = "no braking budget on axis " + std::to_string(i);
      return out;
    }
    const double vmax = std::max(-o.velocity.lower(i), o.velocity.upper(i));
    if (vmax / out.braking_budget(i) > m.T - 2.0 * m.Ts) {
      out.reason = "cannot stop within the horizon on axis " + std::to_string(i);
      return out;
    }
    const double slack = m.tube_v(i) + m.noise_v(i);
    if (v0(i) < o.velocity.lower(i) + slack || v0(i) > o.velocity.upper(i) - slack) {
      out.reason = "initial velocity outside the (tightened) velocity box on axis " + std::to_string(i);
      return out;
    }
  }
  Vec3 stop = p0;
  double t_brake = m.Ts;
  for (int i = 0; i < 3; ++i) {
    const double s_i = v0(i) * v0(i) / (2.0 * out.braking_budget(i)) + std::abs(v0(i)) * m.Ts;
    stop(i) += v0(i) >= 0.0 ? s_i : -s_i;
    t_brake = std::max(t_brake, std::abs(v0(i)) / out.braking_budget(i) + m.Ts);
  }
  const Vec3 lo = p0.cwiseMin(stop);
  const Vec3 hi = p0.cwiseMax(stop);
  const double required = s.vehicle.radius + o.safety_distance + out.position_margin + 0.05;
  double worst = std::numeric_limits<double>::infinity();
  for (const io::ObstacleSpec& spec : s.obstacles) {
    const geometry::Polytope P = io::make_polytope(spec);
    Vec3 dlo = Vec3::Zero(), dhi = Vec3::Zero();
    if (spec.motion) {
      const Vec3 sweep = spec.motion->velocity * t_brake;
      const Vec3 spread = 0.5 * spec.motion->acceleration_bound * t_brake * t_brake;
      dlo = sweep.cwiseMin(Vec3::Zero()) - spread;
      dhi = sweep.cwiseMax(Vec3::Zero()) + spread;
    }
    // distance(B, P + D) = distance(B - D, P): the braking box widened by the obstacle's displacement box
    const double dist = detail::box_polytope_distance(lo - dhi, hi - dlo, P, Vec3::Zero());
    worst = std::min(worst, dist - required);
  }
  out.braking_margin = worst;
  if (worst < 0.0) {
    out.reason = "braking path within " + std::to_string(required) + " m of an obstacle (margin " +
                 std::to_string(worst) + " m)";
    return out;
  }
  out.feasible = true;
  return out;
}

namespace {

using detail::Rng;

io::ObstacleSpec box_spec(const std::string& name, const Vec3& lo, const Vec3& hi) {
  io::ObstacleSpec o;
  o.name = name;
  o.kind = io::GeometryKind::box;
  o.box_min = lo;
  o.box_max = hi;
  return o;
}

/// A box given as one of the four geometry kinds (exercises every loader path); `yaw` rotates it
/// about the vertical axis through its centre (box kind only when yaw = 0).
io::ObstacleSpec shaped_box(Rng& rng, const std::string& name, const Vec3& lo, const Vec3& hi, double yaw) {
  int kind = rng.integer(0, 3);
  if (yaw != 0.0 && kind == 0) kind = 1;
  if (kind == 0) return box_spec(name, lo, hi);
  const Vec3 c = 0.5 * (lo + hi);
  const Vec3 h = 0.5 * (hi - lo);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  auto rot = [&](const Vec3& v) { return Vec3(cy * v.x() - sy * v.y(), sy * v.x() + cy * v.y(), v.z()); };
  io::ObstacleSpec o;
  o.name = name;
  if (kind == 1 || kind == 3) {
    o.kind = kind == 1 ? io::GeometryKind::vertices : io::GeometryKind::points;
    for (int k = 0; k < 8; ++k) {
      const Vec3 s((k & 1) ? 1.0 : -1.0, (k & 2) ? 1.0 : -1.0, (k & 4) ? 1.0 : -1.0);
      o.points.push_back(c + rot(s.cwiseProduct(h)));
    }
    if (kind == 3) {  // a point cloud: corners plus interior points (the hull is the box)
      const int extra = rng.integer(2, 10);
      for (int k = 0; k < extra; ++k) {
        const Vec3 s(rng.uniform(-0.9, 0.9), rng.uniform(-0.9, 0.9), rng.uniform(-0.9, 0.9));
        o.points.push_back(c + rot(s.cwiseProduct(h)));
      }
    }
    return o;
  }
  o.kind = io::GeometryKind::halfspaces;
  o.A.resize(6, 3);
  o.b.resize(6);
  const std::array<Vec3, 3> axes = {rot(Vec3::UnitX()), rot(Vec3::UnitY()), Vec3::UnitZ()};
  for (int i = 0; i < 3; ++i) {
    const double scale = rng.uniform(0.5, 2.0);  // rows need not be unit norm in the file
    o.A.row(2 * i) = scale * axes[static_cast<std::size_t>(i)].transpose();
    o.b(2 * i) = scale * (axes[static_cast<std::size_t>(i)].dot(c) + h(i));
    o.A.row(2 * i + 1) = -scale * axes[static_cast<std::size_t>(i)].transpose();
    o.b(2 * i + 1) = scale * (-axes[static_cast<std::size_t>(i)].dot(c) + h(i));
  }
  return o;
}

/// Vertical prism with a regular polygon section (pillar), as vertices or a point cloud.
io::ObstacleSpec pillar(Rng& rng, const std::string& name, const Vec3& centre, double radius, double z_lo,
                        double z_hi) {
  const int sides = rng.integer(0, 2) == 0 ? 4 : rng.integer(5, 8);
  if (sides == 4 && rng.uniform() < 0.5) {
    return shaped_box(rng, name, Vec3(centre.x() - radius, centre.y() - radius, z_lo),
                      Vec3(centre.x() + radius, centre.y() + radius, z_hi), 0.0);
  }
  io::ObstacleSpec o;
  o.name = name;
  o.kind = rng.uniform() < 0.7 ? io::GeometryKind::vertices : io::GeometryKind::points;
  const double phase = rng.uniform(0.0, 2.0 * std::numbers::pi);
  for (int k = 0; k < sides; ++k) {
    const double a = phase + 2.0 * std::numbers::pi * k / sides;
    for (const double z : {z_lo, z_hi})
      o.points.emplace_back(centre.x() + radius * std::cos(a), centre.y() + radius * std::sin(a), z);
  }
  return o;
}

struct Config {
  double R = 0.3, ds = 0.1, z0 = 1.0;
  Vec3 a_max = Vec3(2, 0.5, 2);
  Vec3 v_max = Vec3(1.5, 0.5, 1.5);
};

/// The command at the input-box boundary in direction `dir` (full acceleration towards it).
Vec3 full_towards(const Vec3& dir, const Vec3& a_max) {
  double s = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(dir(i)) > 1e-12) s = std::min(s, a_max(i) / std::abs(dir(i)));
  }
  if (!std::isfinite(s)) return Vec3(a_max.x(), 0, 0);
  Vec3 a = s * dir;
  return a.cwiseMax(-a_max).cwiseMin(a_max);
}

std::vector<io::ScriptEntry> random_stick(Rng& rng, const Config& c, double duration, double forward_bias,
                                          double scale = 1.0) {
  std::vector<io::ScriptEntry> script;
  double t = 0.0;
  while (t < duration) {
    Vec3 a = Vec3::Zero();
    const double kind = rng.uniform();
    if (kind < 0.4) {  // a corner of the box (bang)
      for (int i = 0; i < 3; ++i) a(i) = (rng.uniform() < 0.5 ? -1.0 : 1.0) * c.a_max(i);
      if (rng.uniform() < forward_bias) a.x() = c.a_max.x();
      if (rng.uniform() < 0.6) a.z() = 0.0;
    } else if (kind < 0.85) {
      for (int i = 0; i < 3; ++i) a(i) = rng.uniform(-c.a_max(i), c.a_max(i));
      if (rng.uniform() < forward_bias) a.x() = std::abs(a.x());
      if (rng.uniform() < 0.5) a.z() *= 0.2;
    }
    script.push_back({t, scale * a});
    t += rng.uniform(0.2, 1.0);
  }
  return script;
}

void set_pursuit(io::OperatorSpec& op, Rng& rng, const Config& c, std::vector<Vec3> path) {
  op.model = io::OperatorModel::pursuit;
  op.path = std::move(path);
  op.speed = c.v_max.x() * rng.uniform(0.5, 1.3);
}

struct Scene {
  std::vector<io::ObstacleSpec> obstacles;
  State start{};
  io::OperatorSpec pilot;
  std::optional<io::GoalSpec> goal;
  bool moving = false;
};

void finish_pilot(Scene& sc, Rng& rng, const Config& c, CampaignPilot pilot, const Vec3& towards,
                  std::vector<Vec3> path, double duration) {
  sc.pilot.seed = static_cast<std::uint64_t>(rng.integer(0, 1000));
  switch (pilot) {
    case CampaignPilot::full_acceleration:
      sc.pilot.model = io::OperatorModel::constant;
      sc.pilot.constant = full_towards(towards, c.a_max);
      break;
    case CampaignPilot::random_stick:
      sc.pilot.model = io::OperatorModel::script;
      sc.pilot.script = random_stick(rng, c, duration, 0.7);
      break;
    case CampaignPilot::pursuit:
      sc.goal = io::GoalSpec{path.back(), 0.3};
      set_pursuit(sc.pilot, rng, c, std::move(path));
      break;
  }
}

CampaignPilot draw_pilot(Rng& rng) {
  const double u = rng.uniform();
  return u < 1.0 / 3.0 ? CampaignPilot::full_acceleration
                       : (u < 2.0 / 3.0 ? CampaignPilot::random_stick : CampaignPilot::pursuit);
}

double forward_speed(Rng& rng, const Config& c) { return c.v_max.x() * rng.uniform(0.0, 1.0); }

Scene corridor(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  const double hw = c.R + c.ds + rng.uniform(0.15, 0.9);
  const double L = rng.uniform(6.0, 12.0);
  const double zt = c.z0 + rng.uniform(1.0, 2.0);
  sc.obstacles.push_back(shaped_box(rng, "wall_left", Vec3(-1, hw, 0), Vec3(L, hw + 0.2, zt), 0.0));
  sc.obstacles.push_back(shaped_box(rng, "wall_right", Vec3(-1, -hw - 0.2, 0), Vec3(L, -hw, zt), 0.0));
  const bool end_wall = rng.uniform() < 0.5;
  if (end_wall)
    sc.obstacles.push_back(shaped_box(rng, "end_wall", Vec3(L - 0.2, -hw, 0), Vec3(L, hw, zt), 0.0));
  const double free_y = hw - c.R - c.ds - 0.1;
  sc.start.p_W = Vec3(0, rng.uniform(-free_y, free_y), c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
  const Vec3 towards(1.0, rng.uniform() < 0.5 ? side * rng.uniform(0.05, 1.0) : 0.0, 0.0);
  finish_pilot(sc, rng, c, pilot, towards, {sc.start.p_W, Vec3(L + 4.0, 0, c.z0)}, duration);
  return sc;
}

Scene l_turn(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  const double hw = c.R + c.ds + rng.uniform(0.2, 0.9);
  const double L1 = rng.uniform(4.0, 8.0), L2 = rng.uniform(4.0, 8.0), t = 0.2;
  const double zt = c.z0 + rng.uniform(1.0, 2.0);
  sc.obstacles.push_back(
      shaped_box(rng, "outer_right", Vec3(-1, -hw - t, 0), Vec3(L1 + hw + t, -hw, zt), 0.0));
  sc.obstacles.push_back(shaped_box(rng, "outer_far", Vec3(L1 + hw, -hw, 0), Vec3(L1 + hw + t, L2, zt), 0.0));
  sc.obstacles.push_back(shaped_box(rng, "inner_left", Vec3(-1, hw, 0), Vec3(L1 - hw, hw + t, zt), 0.0));
  sc.obstacles.push_back(
      shaped_box(rng, "inner_corner", Vec3(L1 - hw - t, hw, 0), Vec3(L1 - hw, L2, zt), 0.0));
  const double free_y = hw - c.R - c.ds - 0.1;
  sc.start.p_W = Vec3(0, rng.uniform(-free_y, free_y), c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  finish_pilot(sc, rng, c, pilot, Vec3(1, 0, 0), {sc.start.p_W, Vec3(L1, 0, c.z0), Vec3(L1, L2 + 3.0, c.z0)},
               duration);
  return sc;
}

Scene pillar_forest(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  const int count = rng.integer(4, 14);
  sc.start.p_W = Vec3(0, 0, c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  Vec3 nearest = Vec3(10, 0, 0);
  double nearest_d = 1e9;
  for (int k = 0; k < count; ++k) {
    const double r = rng.uniform(0.15, 0.45);
    const Vec3 centre(rng.uniform(1.5, 12.0), rng.uniform(-3.0, 3.0), 0.0);
    if (std::hypot(centre.x(), centre.y()) < 1.2 + r + c.R + c.ds) continue;
    sc.obstacles.push_back(
        pillar(rng, "pillar" + std::to_string(k), centre, r, 0.0, c.z0 + rng.uniform(1.0, 3.0)));
    const double d = std::hypot(centre.x(), centre.y());
    if (d < nearest_d) {
      nearest_d = d;
      nearest = Vec3(centre.x(), centre.y(), 0.0);
    }
  }
  finish_pilot(sc, rng, c, pilot, nearest.normalized(),
               {sc.start.p_W, Vec3(14.0, rng.uniform(-2.0, 2.0), c.z0)}, duration);
  return sc;
}

Scene gap(Rng& rng, const Config& c, CampaignPilot pilot, double duration, bool wide) {
  Scene sc;
  const double xw = rng.uniform(3.0, 7.0);
  const double g = wide ? 2.0 * (c.R + c.ds) + rng.uniform(0.15, 0.8) : 2.0 * c.R * rng.uniform(0.3, 0.95);
  const double yg = rng.uniform(-1.0, 1.0);
  const double zt = c.z0 + rng.uniform(1.5, 3.0);
  sc.obstacles.push_back(shaped_box(rng, "wall_a", Vec3(xw, -4.0, 0), Vec3(xw + 0.3, yg - 0.5 * g, zt), 0.0));
  sc.obstacles.push_back(shaped_box(rng, "wall_b", Vec3(xw, yg + 0.5 * g, 0), Vec3(xw + 0.3, 4.0, zt), 0.0));
  sc.start.p_W = Vec3(0, rng.uniform(-1.0, 1.0), c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  const Vec3 through(xw + 0.15, yg, c.z0);
  finish_pilot(sc, rng, c, pilot, (through - sc.start.p_W).normalized(),
               {sc.start.p_W, Vec3(xw - 1.5, yg, c.z0), Vec3(xw + 4.0, yg, c.z0)}, duration);
  return sc;
}

Scene wall_head_on(Rng& rng, const Config& c, const Vec3& budget, double Ts, double pos_margin,
                   CampaignPilot pilot, double duration) {
  Scene sc;
  const double v = c.v_max.x() * rng.uniform(0.8, 1.0);
  const double brake = v * v / (2.0 * budget.x()) + v * Ts;
  const double yaw = rng.uniform() < 0.5 ? 0.0 : rng.uniform(-0.7, 0.7);
  // the perpendicular gap to a tilted face is the gap along x times cos(yaw)
  const double D = brake + (c.R + c.ds + pos_margin + 0.1) / std::cos(yaw) + rng.uniform(0.1, 1.5);
  const double half_width = 4.0;
  // near face at x = D on the flight line, moved out by the tilt over the vehicle's 0.5 m lateral slack
  const double cx = D + 0.1 / std::cos(yaw) + std::abs(std::tan(yaw)) * 0.5;
  sc.obstacles.push_back(
      shaped_box(rng, "wall", Vec3(cx - 0.1, -half_width, 0), Vec3(cx + 0.1, half_width, c.z0 + 2.0), yaw));
  sc.start.p_W = Vec3(0, rng.uniform(-0.5, 0.5), c.z0);
  sc.start.v_W = Vec3(v, 0, 0);
  if (pilot == CampaignPilot::random_stick) {
    sc.pilot.seed = static_cast<std::uint64_t>(rng.integer(0, 1000));
    sc.pilot.model = io::OperatorModel::script;
    sc.pilot.script = random_stick(rng, c, duration, 0.9);
    return sc;
  }
  const Vec3 towards(1.0, rng.uniform(-0.3, 0.3), rng.uniform() < 0.3 ? rng.uniform(-0.3, 0.3) : 0.0);
  finish_pilot(sc, rng, c, pilot, towards, {sc.start.p_W, Vec3(D + 6.0, 0, c.z0)}, duration);
  return sc;
}

Scene overhead_beam(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  const double xb = rng.uniform(2.5, 6.0);
  const double zb = c.z0 + c.R * rng.uniform(-1.5, 2.5);
  sc.obstacles.push_back(shaped_box(rng, "beam", Vec3(xb, -4.0, zb), Vec3(xb + 0.3, 4.0, zb + 0.4), 0.0));
  if (rng.uniform() < 0.5) {  // a second, higher beam further on
    const double x2 = xb + rng.uniform(1.5, 3.0);
    const double z2 = zb + rng.uniform(0.6, 1.5);
    sc.obstacles.push_back(shaped_box(rng, "beam2", Vec3(x2, -4.0, z2), Vec3(x2 + 0.3, 4.0, z2 + 0.4), 0.0));
  }
  sc.start.p_W = Vec3(0, 0, c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  const Vec3 towards(1.0, 0.0, rng.uniform(0.2, 1.0));  // forward and climbing, into the beam
  finish_pilot(sc, rng, c, pilot, towards, {sc.start.p_W, Vec3(xb, 0, zb + 0.2), Vec3(xb + 5.0, 0, zb + 0.3)},
               duration);
  return sc;
}

io::MotionSpec motion(const Vec3& velocity, const Vec3& bound) {
  io::MotionSpec m;
  m.velocity = velocity;
  m.acceleration_bound = bound;
  // the per-axis box |a_i| <= bound_i lies in E(0, 3 diag(bound²)): what the assistant is told
  m.Q_accel = (3.0 * bound.cwiseProduct(bound)).asDiagonal().toDenseMatrix();
  return m;
}

Scene moving_crossing(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  sc.moving = true;
  const int count = rng.integer(1, 3);
  sc.start.p_W = Vec3(0, 0, c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  for (int k = 0; k < count; ++k) {
    const double size = rng.uniform(0.3, 0.8);
    const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
    const Vec3 centre(rng.uniform(2.0, 8.0), side * rng.uniform(3.0, 5.0), c.z0);
    io::ObstacleSpec o = shaped_box(rng, "crosser" + std::to_string(k), centre - Vec3::Constant(0.5 * size),
                                    centre + Vec3::Constant(0.5 * size), 0.0);
    const double b = rng.uniform(0.0, 0.2);
    o.motion = motion(Vec3(0, -side * rng.uniform(0.2, 0.7), 0), Vec3(b, b, 0));
    sc.obstacles.push_back(std::move(o));
  }
  finish_pilot(sc, rng, c, pilot, Vec3(1, 0, 0), {sc.start.p_W, Vec3(12.0, 0, c.z0)}, duration);
  return sc;
}

Scene moving_approaching(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  sc.moving = true;
  sc.start.p_W = Vec3(0, 0, c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  const double size = rng.uniform(0.3, 0.8);
  const Vec3 centre(rng.uniform(5.0, 9.0), rng.uniform(-0.3, 0.3), c.z0);
  io::ObstacleSpec o = shaped_box(rng, "approacher", centre - Vec3::Constant(0.5 * size),
                                  centre + Vec3::Constant(0.5 * size), 0.0);
  const double b = rng.uniform(0.0, 0.1);
  o.motion = motion(Vec3(-c.v_max.x() * rng.uniform(0.1, 0.5), 0, 0), Vec3(b, b, 0));
  sc.obstacles.push_back(std::move(o));
  finish_pilot(sc, rng, c, pilot, Vec3(1, 0, 0), {sc.start.p_W, Vec3(12.0, 0, c.z0)}, duration);
  return sc;
}

Scene other_vehicles(Rng& rng, const Config& c, CampaignPilot pilot, double duration) {
  Scene sc;
  sc.moving = true;
  const int count = rng.integer(2, 5);
  sc.start.p_W = Vec3(0, 0, c.z0);
  sc.start.v_W = Vec3(forward_speed(rng, c), 0, 0);
  for (int k = 0; k < count; ++k) {
    const double size = rng.uniform(0.3, 0.5);
    const Vec3 centre(rng.uniform(3.0, 12.0), rng.uniform(-4.0, 4.0), c.z0 + rng.uniform(-0.5, 0.5));
    io::ObstacleSpec o = shaped_box(rng, "uav" + std::to_string(k), centre - Vec3::Constant(0.5 * size),
                                    centre + Vec3::Constant(0.5 * size), 0.0);
    const double heading = rng.uniform(0.0, 2.0 * std::numbers::pi);
    const double speed = rng.uniform(0.2, 0.8);
    const double b = rng.uniform(0.0, 0.15);
    o.motion = motion(Vec3(speed * std::cos(heading), speed * std::sin(heading), rng.uniform(-0.1, 0.1)),
                      Vec3(b, b, 0.5 * b));
    sc.obstacles.push_back(std::move(o));
  }
  finish_pilot(sc, rng, c, pilot, Vec3(1, 0, 0), {sc.start.p_W, Vec3(13.0, rng.uniform(-2, 2), c.z0)},
               duration);
  return sc;
}

Scene open_field(Rng& rng, const Config& c, double duration) {
  Scene sc;
  const int count = rng.integer(1, 4);
  sc.start.p_W = Vec3(0, 0, c.z0);
  sc.start.v_W = Vec3(c.v_max.x() * rng.uniform(0.0, 0.5), 0, 0);
  for (int k = 0; k < count; ++k) {
    const double a = rng.uniform(0.0, 2.0 * std::numbers::pi);
    const double d = rng.uniform(12.0, 30.0);
    const Vec3 centre(d * std::cos(a), d * std::sin(a), c.z0);
    sc.obstacles.push_back(shaped_box(rng, "far" + std::to_string(k), centre - Vec3(0.5, 0.5, c.z0),
                                      centre + Vec3(0.5, 0.5, 1.0), 0.0));
  }
  sc.pilot.seed = static_cast<std::uint64_t>(rng.integer(0, 1000));
  if (rng.uniform() < 0.5) {  // a gentle random stick (inside the box)
    sc.pilot.model = io::OperatorModel::script;
    sc.pilot.script = random_stick(rng, c, duration, 0.5, rng.uniform(0.05, 0.3));
  } else {
    const double heading = rng.uniform(-0.5, 0.5);
    set_pursuit(sc.pilot, rng, c,
                {sc.start.p_W, Vec3(8.0 * std::cos(heading), 8.0 * std::sin(heading), c.z0)});
    sc.pilot.speed = c.v_max.x() * rng.uniform(0.2, 0.6);
  }
  return sc;
}

/// One candidate (attempt `attempt`) of run `index`.
GeneratedScenario candidate(std::uint64_t campaign_seed, std::int64_t index, CampaignFamily family,
                            const CampaignOptions& options, int attempt) {
  Rng rng(mix_seed(campaign_run_seed(campaign_seed, index), static_cast<std::uint64_t>(attempt)));
  GeneratedScenario g;
  g.family = family;
  io::Scenario& s = g.scenario;
  s.duration = options.duration;
  s.seed = campaign_run_seed(campaign_seed, index);
  s.name = "c" + std::to_string(campaign_seed) + "-i" + std::to_string(index) + "-" + to_string(family);

  Config c;
  c.R = rng.uniform(0.2, 0.4);
  c.ds = rng.uniform(0.05, 0.15);
  c.z0 = rng.uniform(0.8, 1.5);
  c.a_max = Vec3(rng.uniform(1.5, 3.0), rng.uniform(0.5, 2.0), rng.uniform(1.5, 3.0));
  c.v_max = Vec3(rng.uniform(1.0, 2.0), rng.uniform(0.4, 1.2), rng.uniform(0.5, 1.5));
  const std::array<double, 4> rates = {20.0, 25.0, 30.0, 40.0};
  const double rate = rates[static_cast<std::size_t>(rng.integer(0, 3))];
  const int N = rng.integer(20, std::min(60, static_cast<int>(2.0 * rate)));
  s.vehicle.radius = c.R;
  s.assist.method = assist::Method::guarded;
  s.assist.rate = rate;
  s.assist.horizon = N / rate;
  s.assist.safety_distance = c.ds;
  s.assist.vehicle_radius = c.R;
  s.assist.acceleration = {-c.a_max, c.a_max};

  // the disturbance and noise families fly one of the static scenes with W / noise added
  CampaignFamily scene = family;
  if (family == CampaignFamily::disturbance || family == CampaignFamily::sensor_noise) {
    const std::array<CampaignFamily, 5> bases = {CampaignFamily::wall_head_on, CampaignFamily::corridor,
                                                 CampaignFamily::gap_narrow, CampaignFamily::pillar_forest,
                                                 CampaignFamily::overhead_beam};
    scene = bases[static_cast<std::size_t>(rng.integer(0, 4))];
  }
  if (family == CampaignFamily::disturbance) {
    const Vec3 sigma(rng.uniform(0.05, 0.3), rng.uniform(0.02, 0.15), rng.uniform(0.05, 0.3));
    const Mat3 Q = sigma.cwiseProduct(sigma).asDiagonal().toDenseMatrix();
    s.assist.disturbance = geometry::Ellipsoid3(Vec3::Zero(), Q);
    s.disturbance.shape = Q;
    s.disturbance.seed = static_cast<std::uint64_t>(rng.integer(0, 1000));
    if (rng.uniform() < 0.6) {
      s.disturbance.model = io::DisturbanceModel::worst_case;
    } else {
      s.disturbance.model = io::DisturbanceModel::random;
      const std::array<double, 3> periods = {0.0, 0.1, 0.5};
      s.disturbance.period = periods[static_cast<std::size_t>(rng.integer(0, 2))];
    }
    g.disturbed = true;
  }
  if (family == CampaignFamily::sensor_noise) {
    Vec6 sigma;
    for (int i = 0; i < 3; ++i) sigma(i) = rng.uniform(0.005, 0.03);
    for (int i = 3; i < 6; ++i) sigma(i) = rng.uniform(0.005, 0.03);
    const Mat6 Q = sigma.cwiseProduct(sigma).asDiagonal().toDenseMatrix();
    s.sensor_noise.shape = Q;
    s.sensor_noise.seed = static_cast<std::uint64_t>(rng.integer(0, 1000));
    s.assist.state_uncertainty = geometry::Ellipsoid6(Vec6::Zero(), Q);
    g.disturbed = true;
  }

  // configuration rule (1): stop within the horizon on every axis, with the braking budget
  const detail::Margins m = detail::margins_of(s);
  Vec3 budget;
  for (int i = 0; i < 3; ++i) {
    budget(i) = c.a_max(i) - m.w(i) - m.tube_u(i);
    const double v_cap = 0.8 * std::max(0.0, budget(i)) * (m.T - 2.0 * m.Ts);
    c.v_max(i) = std::min(c.v_max(i), v_cap);
    c.v_max(i) = std::max(c.v_max(i), 0.05);
  }
  s.assist.velocity = {-c.v_max, c.v_max};

  g.pilot = draw_pilot(rng);
  if (family == CampaignFamily::open_field)
    g.pilot = rng.uniform() < 0.5 ? CampaignPilot::random_stick : CampaignPilot::pursuit;
  Scene sc;
  switch (scene) {
    case CampaignFamily::corridor:
      sc = corridor(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::l_turn:
      sc = l_turn(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::pillar_forest:
      sc = pillar_forest(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::gap_wide:
      sc = gap(rng, c, g.pilot, s.duration, true);
      break;
    case CampaignFamily::gap_narrow:
      sc = gap(rng, c, g.pilot, s.duration, false);
      break;
    case CampaignFamily::wall_head_on:
      sc = wall_head_on(rng, c, budget, m.Ts, m.tube_p + m.noise_p.maxCoeff(), g.pilot, s.duration);
      break;
    case CampaignFamily::overhead_beam:
      sc = overhead_beam(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::moving_crossing:
      sc = moving_crossing(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::moving_approaching:
      sc = moving_approaching(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::other_vehicles:
      sc = other_vehicles(rng, c, g.pilot, s.duration);
      break;
    case CampaignFamily::open_field:
    case CampaignFamily::disturbance:
    case CampaignFamily::sensor_noise:
      sc = open_field(rng, c, s.duration);
      break;
  }
  // the initial velocity stays inside the tightened velocity box (rule (2))
  for (int i = 0; i < 3; ++i) {
    const double cap = c.v_max(i) - m.tube_v(i) - m.noise_v(i) - 1e-6;
    sc.start.v_W(i) = std::clamp(sc.start.v_W(i), -std::max(0.0, cap), std::max(0.0, cap));
  }
  s.obstacles = std::move(sc.obstacles);
  if (options.ground) {
    io::ObstacleSpec ground;
    ground.name = "ground";
    ground.box_min = Vec3(-30.0, -30.0, -1.0);
    ground.box_max = Vec3(60.0, 30.0, 0.0);
    s.obstacles.push_back(std::move(ground));
  }
  s.vehicle.initial = sc.start;
  s.pilot = std::move(sc.pilot);
  s.goal = sc.goal;
  s.description = "campaign " + std::to_string(campaign_seed) + " run " + std::to_string(index) + ": " +
                  to_string(family) + (scene != family ? std::string(" on ") + to_string(scene) : "") +
                  ", pilot " + to_string(g.pilot);
  g.static_obstacles = !sc.moving;
  g.attempts = attempt + 1;
  return g;
}

}  // namespace

CampaignFamily campaign_family(std::int64_t index, const CampaignOptions& options) {
  const std::vector<CampaignFamily> families = options.families.empty() ? all_families() : options.families;
  return families[static_cast<std::size_t>(index % static_cast<std::int64_t>(families.size()))];
}

GeneratedScenario generate_scenario(std::uint64_t campaign_seed, std::int64_t index,
                                    const CampaignOptions& options) {
  require(index >= 0, "index", "must be >= 0", index);
  const CampaignFamily family = campaign_family(index, options);
  std::string last;
  for (int attempt = 0; attempt < 200; ++attempt) {
    GeneratedScenario g = candidate(campaign_seed, index, family, options, attempt);
    g.start = check_start(g.scenario);
    if (g.start.feasible) {
      // the loader's own checks (start outside every inflated obstacle, shapes, capacities)
      g.scenario = io::parse_scenario(io::write_scenario(g.scenario), g.scenario.name);
      return g;
    }
    last = g.start.reason;
  }
  throw InvalidArgument("campaign: no feasible start for run " + std::to_string(index) + " (" +
                        to_string(family) + "): " + last);
}

}  // namespace safeteleop::campaign
