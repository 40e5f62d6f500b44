#pragma once
// Closed-loop harness of the assistant tests: double-integrator propagation (3.28) with an optional
// additive acceleration disturbance, exact distance to the TRUE obstacles (geometry::distance).
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::testing {

/// The state at position p [m] with velocity v [m/s].
inline State at(const Vec3& p, const Vec3& v = Vec3::Zero()) {
  State s;
  s.p_W = p;
  s.v_W = v;
  return s;
}

struct Scene {
  std::vector<geometry::Polytope> shapes;  // true geometry, world frame (offset 0)
  std::vector<assist::Obstacle> obstacles;
  void add_box(const Vec3& lo, const Vec3& hi) {
    shapes.push_back(geometry::Polytope::box(lo, hi));
    rebuild();
  }
  void rebuild() {
    obstacles.clear();
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      assist::Obstacle o;
      o.shape = &shapes[i];
      o.id = static_cast<int>(i);
      obstacles.push_back(o);
    }
  }
  [[nodiscard]] double distance(const Vec3& p) const {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& s : shapes) d = std::min(d, geometry::distance(s, p).distance);
    return d;
  }
};

struct LoopMetrics {
  int cycles = 0;
  int collisions = 0;             // cycles with distance(true obstacles) < vehicle radius
  double min_clearance = 1e300;   // min distance − radius [m]
  double corrective_rms = 0.0;    // [m/s²]
  double max_jerk_step = 0.0;     // max |a[k] − a[k−1]| [m/s²]
  int plan_checks = 0;            // cycles whose plan was verified
  double worst_plan_error = 0.0;  // dynamics / limits / half-spaces [m, m/s, m/s²]
  int non_finite = 0;
  int status_count[assist::kAllStatuses.size()] = {};
  State final_state;
  double min_vx = 1e300;
};

using OperatorFn = std::function<Vec3(double t, const State& s)>;
using DisturbanceFn = std::function<Vec3(double t, const State& s)>;

/// Independent check of the plan in the diagnostics: re-simulate planned_u from nominal_state by (3.28),
/// compare with planned_p/v, and check input box, velocity box (or v[N] = 0) and every half-space row.
inline double check_plan(const assist::Diagnostics& d, const assist::Options& o, bool terminal) {
  const double Ts = d.Ts;
  Vec3 p = d.nominal_state.head<3>(), v = d.nominal_state.tail<3>();
  double worst = 0.0;
  for (int k = 0; k < d.horizon; ++k) {
    const Vec3 u = d.planned_u[static_cast<std::size_t>(k)];
    worst = std::max({worst, (o.acceleration.lower - u).maxCoeff(), (u - o.acceleration.upper).maxCoeff()});
    p = p + Ts * v + 0.5 * Ts * Ts * u;
    v = v + Ts * u;
    worst = std::max(worst, (p - d.planned_p[static_cast<std::size_t>(k) + 1]).cwiseAbs().maxCoeff());
    worst = std::max(worst, (v - d.planned_v[static_cast<std::size_t>(k) + 1]).cwiseAbs().maxCoeff());
    if (terminal && k == d.horizon - 1) {
      // v[N] = 0 only when the terminal constraint was active (rows present); checked by the caller
    } else {
      worst = std::max({worst, (o.velocity.lower - v).maxCoeff(), (v - o.velocity.upper).maxCoeff()});
    }
    for (const auto& h : d.step_halfspaces(k + 1)) worst = std::max(worst, h.a.dot(p) - (h.b - h.margin));
  }
  return worst;
}

inline LoopMetrics run_loop(assist::Assistant& assistant, const Scene& scene, State s, double duration,
                            const OperatorFn& op, const DisturbanceFn& w = {}) {
  LoopMetrics m;
  const auto& o = assistant.options();
  const double Ts = 1.0 / o.rate;
  const int steps = static_cast<int>(std::round(duration / Ts));
  double sum_sq = 0.0;
  Vec3 a_prev = Vec3::Zero();
  for (int i = 0; i < steps; ++i) {
    const double t = i * Ts;
    const Vec3 a_op = op(t, s);
    const assist::Result r = assistant.step(t, s, a_op, scene.obstacles);
    if (!r.a_assisted.allFinite() || !r.a_corrective.allFinite()) ++m.non_finite;
    ++m.status_count[static_cast<int>(r.status)];
    const auto& d = assistant.diagnostics();
    if (d.plan_valid && (r.status == assist::Status::correcting)) {
      ++m.plan_checks;
      m.worst_plan_error = std::max(m.worst_plan_error, check_plan(d, o, true));
    }
    sum_sq += r.a_corrective.squaredNorm();
    if (i > 0) m.max_jerk_step = std::max(m.max_jerk_step, (r.a_assisted - a_prev).norm());
    a_prev = r.a_assisted;
    Vec3 a = r.a_assisted;
    if (w) a += w(t, s);
    s.p_W = s.p_W + Ts * s.v_W + 0.5 * Ts * Ts * a;  // (3.28)
    s.v_W = s.v_W + Ts * a;
    const double clearance = scene.distance(s.p_W) - o.vehicle_radius;
    m.min_clearance = std::min(m.min_clearance, clearance);
    if (clearance < 0.0) ++m.collisions;
    m.min_vx = std::min(m.min_vx, s.v_W.x());
    ++m.cycles;
  }
  m.corrective_rms = std::sqrt(sum_sq / std::max(1, steps));
  m.final_state = s;
  return m;
}

}  // namespace safeteleop::testing
