// One control cycle of the assistant. Read Assistant::step() → Impl::cycle() top to bottom: it is
// the whole pipeline (validate → predict → obstacles → region → tightening → QP → fallback ladder).
#include "safeteleop/assist/assistant.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/mpc/condensed.hpp"
#include "safeteleop/mpc/formulation.hpp"
#include "safeteleop/mpc/tightening.hpp"
#include "safeteleop/mpc/tube.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"
#include "safeteleop/reach/deviation.hpp"
#include "safeteleop/reach/forward.hpp"
#include "safeteleop/region/region.hpp"

namespace safeteleop::assist {

const char* to_string(Method method) noexcept {
  switch (method) {
    case Method::none:
      return "none";
    case Method::svm:
      return "svm";
    case Method::brod:
      return "brod";
    case Method::reach:
      return "reach";
    case Method::robust:
      return "robust";
    case Method::terminal:
      return "terminal";
    case Method::tube:
      return "tube";
    case Method::guarded:
      return "guarded";
  }
  return "unknown";
}

Method parse_method(std::string_view text, std::string_view field) {
  std::string names;
  for (Method m : kAllMethods) {
    if (text == to_string(m)) return m;
    names += std::string(to_string(m)) + ", ";
  }
  if (text == "default") return kDefaultMethod;
  throw InvalidArgument(std::string(field) + ": unknown method '" + std::string(text) +
                        "' (expected one of " + names + "default)");
}

const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::inactive:
      return "inactive";
    case Status::correcting:
      return "correcting";
    case Status::fallback_previous_plan:
      return "fallback_previous_plan";
    case Status::fallback_previous_region:
      return "fallback_previous_region";
    case Status::braking:
      return "braking";
    case Status::invalid_input:
      return "invalid_input";
    case Status::limited:
      return "limited";
    case Status::monitoring:
      return "monitoring";
    case Status::tightening_empty:
      return "tightening_empty";
  }
  return "unknown";
}

Status parse_status(std::string_view text, std::string_view field) {
  std::string names;
  for (Status s : kAllStatuses) {
    if (text == to_string(s)) return s;
    names += std::string(names.empty() ? "" : ", ") + to_string(s);
  }
  throw InvalidArgument(std::string(field) + ": unknown status '" + std::string(text) +
                        "' (expected one of " + names + ")");
}

namespace {

void validate_box(const Box3& box, const std::string& field, bool must_contain_zero) {
  require_finite(field + ".lower", box.lower);
  require_finite(field + ".upper", box.upper);
  require((box.upper - box.lower).minCoeff() > 0.0, field, "upper must exceed lower on every axis",
          (box.upper - box.lower).eval());
  if (must_contain_zero) {
    require(box.lower.maxCoeff() <= 0.0 && box.upper.minCoeff() >= 0.0, field, "must contain 0", box.lower);
  }
}

mpc::Formulation formulation_of(Method m) noexcept {
  switch (m) {
    case Method::none:
      return mpc::Formulation::none();
    case Method::svm:
      return mpc::Formulation::svm();
    case Method::brod:
      return mpc::Formulation::brod();
    case Method::reach:
      return mpc::Formulation::reach();
    case Method::robust:
      return mpc::Formulation::robust();
    case Method::terminal:
      return mpc::Formulation::terminal();
    case Method::tube:
      return mpc::Formulation::tube();
    case Method::guarded:
      return mpc::Formulation::guarded();
  }
  return mpc::Formulation::none();
}

/// Löwner-John (minimum-volume outer) ellipsoid of an axis-aligned box: semi-axes √3 · half-widths.
geometry::Ellipsoid3 box_ellipsoid(const Box3& box) {
  const Vec3 h = 0.5 * (box.upper - box.lower);
  return geometry::Ellipsoid3(0.5 * (box.upper + box.lower),
                              (3.0 * h.cwiseProduct(h)).asDiagonal().toDenseMatrix(), "box");
}

bool finite(const Vec3& v) noexcept { return v.allFinite(); }

constexpr double kParkDistance = 1e7;  // [m] where registered but absent obstacles are parked
constexpr double kPlanTolerance = 1e-6;

}  // namespace

void Options::validate() const {
  require(std::isfinite(rate) && rate > 0.0 && rate <= 10000.0, "assist.rate", "must be in (0, 10000] Hz",
          rate);
  require(std::isfinite(horizon) && horizon > 0.0, "assist.horizon", "must be > 0 s", horizon);
  const double n = std::round(horizon * rate);
  require(n >= 1.0 && n <= 1000.0, "assist.horizon", "horizon * rate must round to 1 ... 1000 steps", n);
  validate_box(acceleration, "limits.acceleration", true);
  validate_box(velocity, "limits.velocity", true);
  require(std::isfinite(vehicle_radius) && vehicle_radius >= 0.0, "assist.vehicle_radius", "must be >= 0 m",
          vehicle_radius);
  require(std::isfinite(safety_distance) && safety_distance >= 0.0, "assist.safety_distance",
          "must be >= 0 m", safety_distance);
  require(std::isfinite(predictor_time_constant) && predictor_time_constant > 0.0,
          "assist.predictor_time_constant", "must be > 0 s", predictor_time_constant);
  require(std::isfinite(deadline_us) && deadline_us >= 0.0, "assist.deadline_us", "must be >= 0 us",
          deadline_us);
  require(max_obstacles >= 1 && max_obstacles <= 10000, "assist.max_obstacles", "must be in 1 ... 10000",
          max_obstacles);
  require(max_vertices_per_obstacle >= 1, "assist.max_vertices_per_obstacle", "must be >= 1",
          max_vertices_per_obstacle);
  require(max_halfspaces_per_obstacle >= 1, "assist.max_halfspaces_per_obstacle", "must be >= 1",
          max_halfspaces_per_obstacle);
  require(max_registered_obstacles >= 0, "assist.max_registered_obstacles", "must be >= 0",
          max_registered_obstacles);
  require_finite("assist.tube_gain", tube_gain);
  require(std::isfinite(comfort_margin) && comfort_margin >= 0.0 && comfort_margin <= 0.9,
          "assist.comfort_margin", "must be in [0, 0.9]", comfort_margin);
  if (method != Method::none) {
    // Precondition of the pass-through in free space (docs/methods.md, "Out of the way"): from any
    // velocity in the box each axis stops within N − 1 steps, so the state at the first cycle an
    // obstacle becomes reachable still has a braking plan that avoids it.
    const int steps = static_cast<int>(n);
    const double Ts = 1.0 / rate;
    static constexpr const char* kAxis[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      for (int side = 0; side < 2; ++side) {
        const double v = side == 0 ? velocity.upper(i) : -velocity.lower(i);
        const double a = side == 0 ? -acceleration.lower(i) : acceleration.upper(i);
        if (v <= 0.0) continue;
        const double need = a > 0.0 ? std::ceil(v / (a * Ts) - 1e-9) : 1e300;
        if (need > steps - 1) {
          char buf[320];
          std::snprintf(buf, sizeof buf,
                        "axis %s: stopping from %s%g m/s at %g m/s^2 takes %.0f steps, more than the horizon "
                        "less one step (%d of %d at %g Hz); raise assist.horizon or the acceleration limit, "
                        "or lower the velocity limit",
                        kAxis[i], side == 0 ? "+" : "-", v, a, std::min(need, 1e9), steps - 1, steps, rate);
          throw InvalidArgument(std::string("limits.velocity: ") + buf);
        }
      }
    }
  }
  // Ellipsoids validate themselves on construction; check they are finite (moved-from safety).
  require_finite("assist.disturbance.center", disturbance.center());
  require_finite("assist.state_uncertainty.center", state_uncertainty.center());
}

std::vector<std::string> Options::warnings() const {
  std::vector<std::string> out;
  const double v_max = std::max(velocity.upper.cwiseAbs().maxCoeff(), velocity.lower.cwiseAbs().maxCoeff());
  const double need = 0.5 * v_max / rate;
  if (method != Method::none && safety_distance < need) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "assist.safety_distance %g m is below v_max Ts / 2 = %g m: between two samples the vehicle "
                  "may come closer to an obstacle than the constraints say (inter-sample condition)",
                  safety_distance, need);
    out.emplace_back(buf);
  }
  return out;
}

struct Assistant::Impl {
  Options opt;
  mpc::Formulation form;
  double Ts = 0.0;
  int N = 0;
  int M = 0;         // QP half-spaces per step (present obstacles)
  int capacity = 0;  // registry capacity
  double deadline_us = 0.0;
  Mat6 A_d;
  Mat63 B_d;

  region::ObstacleField field;
  std::optional<region::BrodSvmRegion> brod;
  std::optional<region::ReachRegion> reach_region;
  std::optional<reach::ForwardReach> forward;
  reach::ForwardReachSets reach_sets;
  region::StepRegions regions;
  region::HalfspaceSet single;
  geometry::Ellipsoid3 velocity_lj, input_lj;

  mpc::CondensedDoubleIntegratorQp qp;
  qp::LtiChainSolver solver;
  mpc::Tightening tightening;
  std::optional<mpc::Tube> tube;

  struct Registered {
    int user_id = -1;
    const geometry::Polytope* shape = nullptr;
    bool moving = false;
  };
  std::vector<Registered> registry;
  std::vector<char> present;      // per registry index, this cycle
  std::vector<char> was_present;  // previous cycle (to park only once)
  std::vector<char> has_row;      // per registry index: shaped the region this cycle
  std::vector<int> cycle_index;   // per input obstacle: registry index or -1

  // per-cycle scratch
  std::vector<geometry::Ellipsoid3> E;
  std::vector<Vec3> predicted;
  std::vector<Vec3> box_lo, box_hi;  // per step: positions reachable under input + velocity boxes
  region::BoxReachLimits reach_limits;
  std::vector<Vec3> u_h;
  std::vector<Vec3> sim_p, sim_v;
  std::vector<Vec3> reach_pad_center;  // guarded under W: tube position set per step (empty: no pad)
  std::vector<Mat3> reach_pad_shape;
  std::vector<Vec3> keep_p;         // per step: position of the plan the region must keep feasible
  std::vector<double> keep_margin;  // per step: bound of the tightening margin over unit directions

  // previous cycle
  Eigen::Matrix<double, 3, Eigen::Dynamic> prev_u;
  bool prev_plan_valid = false;
  Eigen::Matrix<double, Eigen::Dynamic, 3> prev_A;
  VecX prev_b;
  Eigen::VectorXi prev_count;
  bool prev_region_valid = false;
  int prev_region_age = 0;  // cycles since save_region() (1 = saved in the previous cycle)
  Eigen::Matrix<double, 3, Eigen::Dynamic> shifted_u;
  Vec3 prev_v_lower, prev_v_upper, prev_u_lower, prev_u_upper;
  bool prev_terminal = false;

  // safety filter (Formulation::filter_first_input) and tightening checks, fixed at construction
  bool filter_enabled = false;
  Vec3 comfort_lower, comfort_upper;      // input box of the backup plan u[1 … N−1]
  bool tightening_empty = false;          // a tightened box is empty at some step (Status::tightening_empty)
  bool any_moving = false;                // this cycle: a present obstacle moves
  Vec3 disturbance_bound = Vec3::Zero();  // per axis |q_w| + √(Q_w)_ii [m/s²]

  // tube nominal
  Vec6 x_nominal = Vec6::Zero();
  bool nominal_valid = false;
  bool cold_start = true;  // next solve without warm start (first cycle, after reset())

  Diagnostics diag;

  static region::ObstacleFieldOptions field_options(const Options& o, const mpc::Formulation& f, int N,
                                                    int capacity) {
    region::ObstacleFieldOptions fo;
    fo.vehicle_radius = o.vehicle_radius;
    fo.safety_distance = o.safety_distance;
    fo.Ts = 1.0 / o.rate;
    fo.horizon = N;
    fo.capacity = capacity;
    fo.lowner_john = f.region == mpc::RegionKind::brod;
    return fo;
  }

  explicit Impl(const Options& o)
      : opt((o.validate(), o)),
        form(formulation_of(o.method)),
        Ts(1.0 / o.rate),
        N(static_cast<int>(std::round(o.horizon * o.rate))),
        M(o.max_obstacles),
        capacity(o.max_registered_obstacles > 0 ? o.max_registered_obstacles : 2 * o.max_obstacles),
        deadline_us(o.deadline_us > 0.0 ? o.deadline_us : 0.5e6 / o.rate),
        A_d(DoubleIntegrator::A_d(1.0 / o.rate)),
        B_d(DoubleIntegrator::B_d(1.0 / o.rate)),
        field(field_options(o, formulation_of(o.method), N, capacity)),
        regions(N, capacity),
        single(capacity),
        velocity_lj(box_ellipsoid(o.velocity)),
        input_lj(box_ellipsoid(o.acceleration)),
        qp(mpc::CondensedQpCapacity{N, M}),
        solver(N, 3, 6, N * (3 + M),
               [&] {
                 qp::Settings s;
                 s.max_iterations = 20 * N + 200;
                 s.time_limit_us = o.deadline_us > 0.0 ? o.deadline_us : 0.5e6 / o.rate;
                 return s;
               }()),
        tightening(mpc::no_tightening(N)) {
    if (form.region == mpc::RegionKind::reach) {
      reach::ForwardReachOptions fo;
      fo.Ts = Ts;
      fo.N = N;
      // Algorithm 2, (5.2)-(5.5): the continuous-time outer ellipsoid contains every ZOH sequence's reach
      // set and is 1.36x tighter per axis than the discrete recursion (6.12)-(6.14) at 1.5 s
      // (tests/assist: ReachSetsFit), so Algorithms 3-4 are oriented by a set that fits.
      fo.form = reach::ForwardForm::kContinuous;
      Mat3 Q_u = input_lj.shape();
      if (form.robustness == mpc::Robustness::deviation && !opt.disturbance.shape().isZero(0.0)) {
        // outer bound of U (+) W: (1 + 1/β) Q_u + (1 + β) Q_w, β = √(tr Q_u / tr Q_w)  (6.23)-(6.26)
        const Mat3& Q_w = opt.disturbance.shape();
        const double beta = std::sqrt(Q_u.trace() / std::max(1e-300, Q_w.trace()));
        Q_u = (1.0 + 1.0 / beta) * Q_u + (1.0 + beta) * Q_w;
      }
      const Mat6 Q_0 =
          form.robustness == mpc::Robustness::deviation ? opt.state_uncertainty.shape() : Mat6::Zero();
      forward.emplace(fo, Q_u, Q_0);
      reach_sets = forward->make_sets();
      reach_region.emplace(field, N);
    }
    if (form.robustness == mpc::Robustness::deviation) {
      reach::ForwardReachOptions fo;
      fo.Ts = Ts;
      fo.N = N;
      const reach::DeviationSets dev(fo, opt.disturbance, opt.state_uncertainty);  // (6.8)-(6.13)
      tightening = mpc::deviation_tightening(dev);
      if (opt.tightening == mpc::TighteningKind::exact)
        mpc::make_exact_deviation(tightening, Ts, opt.disturbance, opt.state_uncertainty);
    } else if (form.robustness == mpc::Robustness::tube) {
      tube.emplace(mpc::make_tube(opt.tube_gain, opt.disturbance, Ts, N));  // (7.12)-(7.28)
      if (opt.tightening == mpc::TighteningKind::exact && tube->tightening.active &&
          mpc::is_per_axis_gain(opt.tube_gain))
        mpc::make_exact_tube(tube->tightening, opt.tube_gain, Ts, opt.disturbance);
      tightening = tube->tightening;
    }
    // guarded with a disturbance set: the true position is the nominal one plus the tube error, so the
    // reach ellipsoids of Algorithms 3-4 are padded by the tube's position set (outer Minkowski sum,
    // trace-optimal β (6.23)-(6.26)); constant shapes, so only the centres move per cycle
    if (form.region == mpc::RegionKind::reach && form.robustness == mpc::Robustness::tube &&
        tightening.active) {
      reach_pad_center.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
      reach_pad_shape.assign(static_cast<std::size_t>(N) + 1, Mat3::Zero());
      for (int k = 0; k <= N; ++k) {
        const auto i = static_cast<std::size_t>(k);
        const Mat3 Q1 = forward->position_shape(k), Q2 = tightening.position_shape[i];
        const double t1 = std::sqrt(std::max(0.0, Q1.trace())), t2 = std::sqrt(std::max(0.0, Q2.trace()));
        reach_pad_center[i] = tightening.position_center[i];
        if (t1 <= 0.0 || t2 <= 0.0) {
          reach_pad_shape[i] = Q1 + Q2;  // one of them is a point
        } else {
          const double beta = t1 / t2;
          reach_pad_shape[i] = (1.0 + 1.0 / beta) * Q1 + (1.0 + beta) * Q2;
        }
      }
    }
    registry.reserve(static_cast<std::size_t>(capacity));
    present.assign(static_cast<std::size_t>(capacity), 0);
    was_present.assign(static_cast<std::size_t>(capacity), 0);
    has_row.assign(static_cast<std::size_t>(capacity), 0);
    cycle_index.assign(static_cast<std::size_t>(M), -1);
    E.assign(static_cast<std::size_t>(N) + 1, geometry::Ellipsoid3());
    predicted.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    box_lo.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    box_hi.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    reach_limits.a_lower = opt.acceleration.lower;
    reach_limits.a_upper = opt.acceleration.upper;
    reach_limits.v_lower = opt.velocity.lower;
    reach_limits.v_upper = opt.velocity.upper;
    reach_limits.Ts = Ts;
    reach_limits.steps = N;
    u_h.assign(static_cast<std::size_t>(N), Vec3::Zero());
    sim_p.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    sim_v.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    keep_p.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    keep_margin.assign(static_cast<std::size_t>(N) + 1, 0.0);
    for (int k = 0; k <= N && tightening.active; ++k)
      keep_margin[static_cast<std::size_t>(k)] = margin_bound(tightening, k);
    prev_u.setZero(3, N);
    shifted_u.setZero(3, N);
    prev_A.setZero(static_cast<Eigen::Index>(N) * M, 3);
    prev_b.setZero(static_cast<Eigen::Index>(N) * M);
    prev_count.setZero(N);
    qp.data().Ts = Ts;
    qp.data().u_operator.setZero();
    qp.data().set_constant_weights(1.0);
    // per-step velocity margins (6.44) / the tube's constant one (7.27); an emptied box is reported
    for (int k = 1; k <= N; ++k) {
      const Vec3 m = tightening.velocity_margin_at(k);
      qp.data().velocity_margin.col(k - 1) = m;
      const bool terminal_step = form.terminal_zero_velocity && k == N;
      if (!terminal_step && ((opt.velocity.upper - opt.velocity.lower) - 2.0 * m).minCoeff() < 0.0)
        tightening_empty = true;
    }
    if (((opt.acceleration.upper - opt.acceleration.lower) - 2.0 * tightening.input_margin).minCoeff() < 0.0)
      tightening_empty = true;
    // comfort box of the safety filter: (1 − comfort_margin) of each side, but at least what stops the
    // axis from the velocity limit within N − 1 steps (Options::validate guarantees that the full box does)
    filter_enabled = form.filter_first_input && !tightening.active;
    disturbance_bound =
        opt.disturbance.center().cwiseAbs() + opt.disturbance.shape().diagonal().cwiseMax(0.0).cwiseSqrt();
    for (int i = 0; i < 3; ++i) {
      const double keep = 1.0 - opt.comfort_margin;
      const double need_lo = opt.velocity.upper(i) > 0.0 ? opt.velocity.upper(i) / ((N - 1) * Ts) : 0.0;
      const double need_hi = opt.velocity.lower(i) < 0.0 ? -opt.velocity.lower(i) / ((N - 1) * Ts) : 0.0;
      comfort_lower(i) =
          std::min(keep * opt.acceleration.lower(i), std::max(-need_lo, opt.acceleration.lower(i)));
      comfort_upper(i) =
          std::max(keep * opt.acceleration.upper(i), std::min(need_hi, opt.acceleration.upper(i)));
    }

    diag.horizon = N;
    diag.Ts = Ts;
    diag.max_halfspaces_per_step = M;
    diag.active_obstacle_ids.assign(static_cast<std::size_t>(M), -1);
    diag.halfspaces.assign(static_cast<std::size_t>(N) * static_cast<std::size_t>(M), DiagnosticHalfspace{});
    diag.halfspace_count.assign(static_cast<std::size_t>(N), 0);
    diag.planned_p.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    diag.planned_v.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    diag.planned_u.assign(static_cast<std::size_t>(N), Vec3::Zero());
    diag.reach_center.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    diag.reach_shape.assign(static_cast<std::size_t>(N) + 1, Mat3::Zero());
    diag.rpi_center = tightening.position_center;
    diag.rpi_shape = tightening.position_shape;
    diag.rpi_valid = tightening.active;
  }

  // ---------------------------------------------------------------- obstacles (setup part)
  static bool is_moving(const Obstacle& o) noexcept {
    return !o.velocity_W.isZero(0.0) || !o.Q_state.isZero(0.0) || !o.Q_accel.isZero(0.0);
  }
  static bool obstacle_valid(const Obstacle& o) noexcept {
    return o.shape != nullptr && finite(o.offset_W) && finite(o.velocity_W) && o.Q_state.allFinite() &&
           o.Q_accel.allFinite() && o.shape->num_vertices() >= 1;
  }
  /// Registry slot of `o`, trying `hint` (last cycle's slot of the same list position) first, so
  /// that a list in a stable order costs O(1) per obstacle instead of a scan of the registry.
  int find(const Obstacle& o, bool moving, int hint = -1) const noexcept {
    if (hint >= 0 && static_cast<std::size_t>(hint) < registry.size()) {
      const auto& r = registry[static_cast<std::size_t>(hint)];
      if (r.shape == o.shape && r.user_id == o.id && r.moving == moving) return hint;
    }
    for (std::size_t i = 0; i < registry.size(); ++i) {
      const auto& r = registry[i];
      if (r.shape == o.shape && r.user_id == o.id && r.moving == moving) return static_cast<int>(i);
    }
    return -1;
  }
  /// Allocating: adds a new shape to the field and rebuilds the parts that depend on the field.
  int register_obstacle(const Obstacle& o, bool rebuild_now = true) {
    const bool moving = is_moving(o);
    const int found = find(o, moving);
    if (found >= 0) return found;
    if (static_cast<int>(registry.size()) >= capacity) return -1;
    const int index = static_cast<int>(registry.size());
    if (moving) {
      region::MovingObstacleModel model;
      if (!o.Q_state.isZero(0.0)) model.Q_c0 = o.Q_state + 1e-12 * Mat6::Identity();
      if (!o.Q_accel.isZero(0.0)) model.Q_uc = o.Q_accel + 1e-12 * Mat3::Identity();
      field.add_moving(index, *o.shape, model);
    } else {
      field.add_static(index, *o.shape);
    }
    registry.push_back({o.id, o.shape, moving});
    field.set_translation(index, Vec3::Constant(kParkDistance));
    if (rebuild_now) rebuild();
    return index;
  }
  /// Rebuilds what depends on the field's content (BROD targets, reach-region workspace). Allocating.
  void rebuild() {
    if (registry.empty()) return;
    if (form.region == mpc::RegionKind::brod) {
      brod.reset();
      brod.emplace(field, velocity_lj, input_lj, [&] {
        reach::BrodOptions bo;
        bo.reach.horizon = N * Ts;
        bo.reach.steps = N;
        return bo;
      }());
      if (opt.brod_box_refinement) {
        region::BoxReachLimits limits;
        limits.a_lower = opt.acceleration.lower;
        limits.a_upper = opt.acceleration.upper;
        limits.v_lower = opt.velocity.lower;
        limits.v_upper = opt.velocity.upper;
        limits.Ts = Ts;
        limits.steps = N;
        brod->set_box_refinement(limits);
      }
    }
    if (form.region == mpc::RegionKind::reach) {
      reach_region.reset();
      reach_region.emplace(field, N);
    }
  }

  /// Under a disturbance set the rows come from the nominal x̄ padded by the tube set, which can reach
  /// farther than the vehicle itself: true if no obstacle with a row this cycle can be reached from the
  /// TRUE state x within the horizon under any input in the box widened by the disturbance bound and no
  /// velocity cap (exact per-axis boxes; then the cycle is free and the command passes, step 6).
  bool unreachable_from_true_state(const Vec6& x) const noexcept {
    region::BoxReachLimits lim = reach_limits;
    lim.a_lower = opt.acceleration.lower - disturbance_bound;
    lim.a_upper = opt.acceleration.upper + disturbance_bound;
    lim.v_lower = Vec3::Constant(-1e30);
    lim.v_upper = Vec3::Constant(1e30);
    for (int k = 1; k <= N; ++k) {
      Vec3 lo, hi;
      region::reachable_box(x, lim, k * Ts, lo, hi);
      for (std::size_t i = 0; i < registry.size(); ++i) {
        if (!has_row[i] || !present[i]) continue;
        if (region::undesirable_meets_box(field, static_cast<int>(i), registry[i].moving ? k : 0, lo, hi))
          return false;
      }
    }
    return true;
  }

  /// Upper bound of tightening.row_margin(a, k) over unit a: |a' q| ≤ |q|, √(a' Q a) ≤ √tr Q (6.44).
  static double margin_bound(const mpc::Tightening& t, int k) {
    const auto i = static_cast<std::size_t>(k);
    if (!t.exact) return t.position_center[i].norm() + std::sqrt(std::max(0.0, t.position_shape[i].trace()));
    double m = t.w_abs[i] * std::sqrt(std::max(0.0, t.Q_w.trace())) + std::abs(t.w_signed[i]) * t.q_w.norm();
    if (t.has_x0) {
      const double g = std::sqrt(1.0 + t.x0_velocity_gain[i] * t.x0_velocity_gain[i]);  // |[a; c a]|
      m += g * (t.q_x0.norm() + std::sqrt(std::max(0.0, t.Q_x0.trace())));
    }
    return m;
  }

  /// Positions keep_p[0..N] of the plan the region must keep feasible (Formulation::keep_plan_in_region):
  /// the previous plan shifted by one step with zero appended (Ch. 7 Prop. 1), otherwise maximum
  /// braking inside the input box (3.28).
  void kept_plan_positions(const Vec6& x0) noexcept {
    Vec3 p = x0.head<3>(), v = x0.tail<3>();
    keep_p[0] = p;
    for (int k = 0; k < N; ++k) {
      const Vec3 uk = prev_plan_valid ? (k + 1 < N ? Vec3(prev_u.col(k + 1)) : Vec3::Zero()) : braking(v);
      p = p + Ts * v + 0.5 * Ts * Ts * uk;
      v = v + Ts * uk;
      keep_p[static_cast<std::size_t>(k) + 1] = p;
    }
  }

  // ---------------------------------------------------------------- helpers (real time)
  Vec3 clip_input(const Vec3& a) const noexcept {
    return a.cwiseMax(opt.acceleration.lower).cwiseMin(opt.acceleration.upper);
  }

  /// Maximum braking inside the limits: the acceleration that stops each axis as fast as allowed
  /// without reversing within one period.
  Vec3 braking(const Vec3& v) const noexcept {
    if (!finite(v)) return clip_input(Vec3::Zero());
    return clip_input(-v / Ts);
  }

  /// Simulates u (3×N) from x0 into sim_p/sim_v and returns the largest constraint violation of the
  /// plan against (A, b, count) and the boxes [m, m/s, m/s²]: inputs in [ul, uu] (u[0] in [ul0, uu0]),
  /// velocities in [vl, vu] shrunk by the per-step margin qp.data().velocity_margin.
  double plan_violation(const Vec6& x0, const Eigen::Matrix<double, 3, Eigen::Dynamic>& u,
                        const Eigen::Matrix<double, Eigen::Dynamic, 3>& A, const VecX& b,
                        const Eigen::VectorXi& count, const Vec3& ul, const Vec3& uu, const Vec3& vl,
                        const Vec3& vu, bool terminal, const Vec3* ul0 = nullptr,
                        const Vec3* uu0 = nullptr) noexcept {
    const auto& margin = qp.data().velocity_margin;
    Vec3 p = x0.head<3>(), v = x0.tail<3>();
    sim_p[0] = p;
    sim_v[0] = v;
    double worst = 0.0;
    for (int k = 0; k < N; ++k) {
      const Vec3 uk = u.col(k);
      const Vec3& lo = k == 0 && ul0 != nullptr ? *ul0 : ul;
      const Vec3& hi = k == 0 && uu0 != nullptr ? *uu0 : uu;
      worst = std::max(worst, std::max((lo - uk).maxCoeff(), (uk - hi).maxCoeff()));
      p = p + Ts * v + 0.5 * Ts * Ts * uk;  // (3.28)
      v = v + Ts * uk;
      sim_p[static_cast<std::size_t>(k) + 1] = p;
      sim_v[static_cast<std::size_t>(k) + 1] = v;
      if (terminal && k == N - 1) {
        worst = std::max(worst, v.cwiseAbs().maxCoeff());
      } else {
        const Vec3 m = margin.col(k);
        worst = std::max(worst, std::max((vl + m - v).maxCoeff(), (v - vu + m).maxCoeff()));
      }
      const int base = k * M;
      for (int j = 0; j < count(k); ++j) {
        worst = std::max(worst, A.row(base + j).dot(p) - b(base + j));
      }
    }
    return std::isfinite(worst) ? worst : 1e300;
  }

  void save_plan(const Eigen::Matrix<double, 3, Eigen::Dynamic>& u) noexcept {
    prev_u = u;
    prev_plan_valid = true;
  }
  void save_region() noexcept {
    const auto& d = qp.data();
    prev_A = d.halfspace_A;
    prev_b = d.halfspace_b;
    prev_count = d.halfspace_count;
    prev_region_valid = d.halfspace_count.sum() > 0;
    prev_region_age = 0;
    prev_u_lower = d.input_lower;
    prev_u_upper = d.input_upper;
    prev_v_lower = d.velocity_lower;
    prev_v_upper = d.velocity_upper;
    prev_terminal = d.terminal_zero_velocity;
  }
  void record_plan(const Eigen::Matrix<double, 3, Eigen::Dynamic>& u, double violation) noexcept {
    for (int k = 0; k <= N; ++k) {
      diag.planned_p[static_cast<std::size_t>(k)] = sim_p[static_cast<std::size_t>(k)];
      diag.planned_v[static_cast<std::size_t>(k)] = sim_v[static_cast<std::size_t>(k)];
    }
    for (int k = 0; k < N; ++k) diag.planned_u[static_cast<std::size_t>(k)] = u.col(k);
    diag.plan_valid = true;
    diag.plan_max_violation = violation;
  }

  /// Solves the QP in qp.data(); true if solved and the plan verifies against the data. `probe`: a
  /// safety-filter test (7a), whose infeasibility is an answer, not a failure (not counted, no note).
  bool solve_current(const Vec6& x0, std::uint32_t& notes, Eigen::Matrix<double, 3, Eigen::Dynamic>& u_out,
                     double& violation, std::int64_t cycle_start, bool probe = false) noexcept {
    const std::int64_t b0 = monotonic_ns();
    if (qp.build() != mpc::CondensedStatus::ok) {
      notes |= kNoteQpFailed;
      return false;
    }
    const std::int64_t b1 = monotonic_ns();
    diag.times.build_us += 1e-3 * static_cast<double>(b1 - b0);
    // Per-cycle budget: what is left of the deadline (at least 10 % of it).
    const double elapsed_us = 1e-3 * static_cast<double>(b1 - cycle_start);
    qp::Settings s = solver.settings();
    s.time_limit_us = std::max({0.1 * deadline_us, deadline_us - elapsed_us, 1e-3});  // ≥ 1 ns (0 = no limit)
    solver.set_settings(s);  // validate() cannot fail for these values; no allocation
    const qp::Status st =
        solver.solve(qp.chain(), cold_start ? qp::WarmStart::cold : qp::WarmStart::keep_working_set);
    cold_start = false;
    const std::int64_t b2 = monotonic_ns();
    diag.times.qp_us += 1e-3 * static_cast<double>(b2 - b1);
    diag.qp_status = st;
    diag.qp_iterations += solver.info().iterations;
    diag.qp_rows = qp.chain().rows;
    diag.qp_objective = solver.info().objective;
    if (st == qp::Status::infeasible) {
      if (!probe) {
        notes |= kNoteQpInfeasible;
        ++diag.counters.infeasible;
      }
      return false;
    }
    if (st == qp::Status::time_limit) {
      notes |= kNoteDeadline;
      ++diag.counters.deadline_misses;
      return false;
    }
    if (st != qp::Status::solved) {
      if (!probe) notes |= kNoteQpFailed;
      return false;
    }
    const auto x = solver.x();
    for (int k = 0; k < N; ++k) u_out.col(k) = x.segment<3>(3 * k);
    const auto& d = qp.data();
    violation = plan_violation(x0, u_out, d.halfspace_A, d.halfspace_b, d.halfspace_count, d.input_lower,
                               d.input_upper, d.velocity_lower, d.velocity_upper, d.terminal_zero_velocity,
                               d.first_input_box ? &d.first_input_lower : nullptr,
                               d.first_input_box ? &d.first_input_upper : nullptr);
    if (!(violation <= kPlanTolerance)) {
      notes |= kNoteQpFailed;
      return false;
    }
    return true;
  }

  Result finish(Result r, const Vec3& a_operator, std::int64_t t0) noexcept {
    if (!finite(r.a_assisted)) {
      r.a_assisted = clip_input(Vec3::Zero());
      r.status = Status::braking;
    }
    r.a_corrective = finite(a_operator) ? Vec3(r.a_assisted - a_operator) : r.a_assisted;
    if (!finite(r.a_corrective)) r.a_corrective = r.a_assisted;  // huge finite commands: never NaN/Inf
    diag.times.total_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    r.times = diag.times;
    r.qp_iterations = diag.qp_iterations;
    diag.status = r.status;
    diag.notes = r.notes;
    switch (r.status) {
      case Status::fallback_previous_plan:
        ++diag.counters.fallback_previous_plan;
        break;
      case Status::fallback_previous_region:
        ++diag.counters.fallback_previous_region;
        break;
      case Status::braking:
        ++diag.counters.braking;
        break;
      case Status::invalid_input:
        ++diag.counters.invalid_input;
        break;
      default:
        break;
    }
    return r;
  }

  void forget() noexcept {
    prev_plan_valid = false;
    prev_region_valid = false;
    nominal_valid = false;
  }

  // ---------------------------------------------------------------- the cycle
  Result cycle(const State& state, const Vec3& a_operator, std::span<const Obstacle> obstacles) {
    const std::int64_t t0 = monotonic_ns();
    if (prev_region_age < 1000000) ++prev_region_age;  // 8b: the saved region gets one cycle older
    ++diag.counters.cycles;
    diag.times = StageTimes{};
    diag.qp_status = qp::Status::not_solved;
    diag.qp_iterations = 0;
    diag.qp_rows = 0;
    diag.plan_valid = false;
    diag.reach_valid = false;
    diag.active_count = 0;
    std::fill(diag.halfspace_count.begin(), diag.halfspace_count.end(), 0);
    Result r;

    // 1. validate
    const bool state_ok = state.p_W.allFinite() && state.v_W.allFinite() &&
                          state.p_W.cwiseAbs().maxCoeff() <= 1e5 && state.v_W.cwiseAbs().maxCoeff() <= 1e3;
    const bool command_ok = finite(a_operator);
    if (!state_ok || !command_ok) {
      r.notes |= (state_ok ? 0u : kNoteStateInvalid) | (command_ok ? 0u : kNoteCommandInvalid);
      r.status = Status::invalid_input;
      r.a_assisted = state_ok ? braking(state.v_W) : clip_input(Vec3::Zero());
      forget();
      return finish(r, a_operator, t0);
    }
    const Vec3 a_h = clip_input(a_operator);
    if (a_h != a_operator) r.notes |= kNoteCommandClipped;
    const Vec6 x = (Vec6() << state.p_W, state.v_W).finished();

    // 2. predict the operator command over the horizon
    for (int k = 0; k < N; ++k) {
      const double g = opt.predictor == Predictor::decay
                           ? std::exp(-static_cast<double>(k) * Ts / opt.predictor_time_constant)
                           : 1.0;
      u_h[static_cast<std::size_t>(k)] = clip_input(g * a_h);
    }
    const std::int64_t t1 = monotonic_ns();
    diag.times.predict_us = 1e-3 * static_cast<double>(t1 - t0);

    if (form.region == mpc::RegionKind::none) {
      r.a_assisted = a_h;
      r.status = Status::inactive;
      return finish(r, a_operator, t0);
    }

    // 3. obstacles: registry lookup (registration allocates, once per shape), current translations
    std::fill(present.begin(), present.end(), 0);
    any_moving = false;
    const int used = std::min<int>(static_cast<int>(obstacles.size()), M);
    if (static_cast<int>(obstacles.size()) > M) r.notes |= kNoteObstaclesDropped;
    for (int i = 0; i < used; ++i) {
      const Obstacle& o = obstacles[static_cast<std::size_t>(i)];
      int idx = -1;
      if (!obstacle_valid(o)) {
        r.notes |= kNoteObstacleInvalid;
      } else {
        idx = find(o, is_moving(o), cycle_index[static_cast<std::size_t>(i)]);
        if (idx < 0) {
          idx = register_obstacle(o);
          if (idx < 0)
            r.notes |= kNoteObstaclesDropped;
          else
            r.notes |= kNoteRegistered;
        }
      }
      cycle_index[static_cast<std::size_t>(i)] = idx;
      if (idx < 0) continue;
      present[static_cast<std::size_t>(idx)] = 1;
      if (registry[static_cast<std::size_t>(idx)].moving) {
        any_moving = true;
        field.set_state(idx, (Vec6() << o.offset_W, o.velocity_W).finished());
      } else {
        field.set_translation(idx, o.offset_W);
      }
    }
    for (std::size_t idx = 0; idx < registry.size(); ++idx) {
      if (!present[idx] && was_present[idx])
        field.set_translation(static_cast<int>(idx), Vec3::Constant(kParkDistance));
    }
    was_present = present;  // same size: no allocation

    // tube: nominal state x̄ (7.9); reset to the measurement when it left the tube
    Vec6 x_plan = x;
    if (tube.has_value()) {
      if (nominal_valid && tube->contains_error(x - x_nominal)) {
        x_plan = x_nominal;
      } else if (nominal_valid) {
        r.notes |= kNoteOutsideTube;
      }
    }
    diag.nominal_state = x_plan;

    // predicted positions under the operator command (targets of 5.3.3), with the velocity held in
    // its box (the input is cut where it would leave it: the plan cannot go faster either). Without
    // this a held command predicts speeds beyond the box, and targets the vehicle cannot reach give
    // face planes (5.9) that make the QP infeasible (e.g. a target past an obstacle pair at step k).
    {
      Vec3 p = x_plan.head<3>(), v = x_plan.tail<3>();
      predicted[0] = p;
      for (int k = 0; k < N; ++k) {
        const Vec3 v_lo = opt.velocity.lower.cwiseMin(v), v_hi = opt.velocity.upper.cwiseMax(v);
        const Vec3 v_next = (v + Ts * u_h[static_cast<std::size_t>(k)]).cwiseMax(v_lo).cwiseMin(v_hi);
        p = p + 0.5 * Ts * (v + v_next);  // exact for the constant input (v_next - v) / Ts
        v = v_next;
        predicted[static_cast<std::size_t>(k) + 1] = p;
      }
    }
    const std::int64_t t2 = monotonic_ns();

    // 4. reach sets (Ch. 5) and 5. region
    region::RegionInfo info;
    if (form.region == mpc::RegionKind::reach) {
      (void)forward->update(x_plan, input_lj.center(), reach_sets);
      for (int k = 0; k <= N; ++k) {
        E[static_cast<std::size_t>(k)] = forward->position_ellipsoid(reach_sets, k);
        if (!reach_pad_shape.empty()) {  // guarded under W: E_k (+) the tube's position set
          const auto i = static_cast<std::size_t>(k);
          E[i].set_unchecked(E[i].center() + reach_pad_center[i], reach_pad_shape[i]);
        }
        diag.reach_center[static_cast<std::size_t>(k)] = E[static_cast<std::size_t>(k)].center();
        diag.reach_shape[static_cast<std::size_t>(k)] = E[static_cast<std::size_t>(k)].shape();
      }
      diag.reach_valid = true;
    }
    if (form.reach_box_filter) {
      // positions reachable at step k under both boxes (region::reachable_box), + the tube/deviation
      for (int k = 0; k <= N; ++k) {
        const auto s = static_cast<std::size_t>(k);
        region::reachable_box(x_plan, reach_limits, k * Ts, box_lo[s], box_hi[s]);
        if (tightening.active) {
          const Vec3 pad = tightening.position_center[s].cwiseAbs() +
                           tightening.position_shape[s].diagonal().cwiseMax(0.0).cwiseSqrt();
          box_lo[s] -= pad;
          box_hi[s] += pad;
        }
      }
    }
    const std::int64_t t3 = monotonic_ns();
    diag.times.reach_us = 1e-3 * static_cast<double>(t3 - t2);
    // A field-dependent part missing (its rebuild failed) falls back to the conservative SVM region.
    const bool parts_ok = (form.region != mpc::RegionKind::brod || brod.has_value()) &&
                          (form.region != mpc::RegionKind::reach || reach_region.has_value());
    if (!registry.empty() && !parts_ok) {
      info = region::svm_step_regions(field, x_plan.head<3>(), regions);
    } else if (!registry.empty()) {
      switch (form.region) {
        case mpc::RegionKind::svm:
          info = form.reach_box_filter
                     ? region::svm_step_regions(field, x_plan.head<3>(), regions, region::SvmAnchor::kCurrent,
                                                {}, box_lo, box_hi)
                     : region::svm_step_regions(field, x_plan.head<3>(), regions);  // (4.24) every step
          break;
        case mpc::RegionKind::brod: {
          brod->sync(field);
          info = brod->update(field, x_plan, single);  // Ch. 4
          regions.clear();
          for (int k = 1; k <= N; ++k) {
            for (const auto& h : single.rows()) regions.step(k).push(h);
          }
          break;
        }
        case mpc::RegionKind::reach:
          if (form.keep_plan_in_region) {
            kept_plan_positions(x_plan);
            info = reach_region->update(field, E, predicted, box_lo, box_hi, regions, keep_p, keep_margin);
          } else {
            info = form.reach_box_filter ? reach_region->update(field, E, predicted, box_lo, box_hi, regions)
                                         : reach_region->update(field, E, predicted, regions);  // Alg. 3-4
          }
          break;
        case mpc::RegionKind::none:
          break;
      }
    } else {
      regions.clear();
    }
    if (info.inside_obstacle > 0 || info.status == region::RegionStatus::kInsideObstacle) {
      r.notes |= kNoteInsideObstacle;
    }

    // copy the rows of present obstacles, tightened (6.44)/(7.27), into the QP data
    auto& d = qp.data();
    int total = 0;
    bool moving_row = false;  // a moving obstacle has a row this cycle
    std::fill(has_row.begin(), has_row.end(), 0);
    for (int k = 1; k <= N; ++k) {
      int count = 0;
      const int base = (k - 1) * M;
      for (const auto& h : regions.step(k).rows()) {
        if (h.obstacle_id >= 0 && static_cast<std::size_t>(h.obstacle_id) < has_row.size())
          has_row[static_cast<std::size_t>(h.obstacle_id)] = 1;
        if (registry.empty() || !present[static_cast<std::size_t>(h.obstacle_id)] || count >= M) continue;
        if (registry[static_cast<std::size_t>(h.obstacle_id)].moving) moving_row = true;
        const double margin = tightening.row_margin(h.a, k);
        d.halfspace_A.row(base + count) = h.a.transpose();
        d.halfspace_b(base + count) = h.b - margin;
        auto& dh = diag.halfspaces[static_cast<std::size_t>(base + count)];
        dh.a = h.a;
        dh.b = h.b;
        dh.margin = margin;
        dh.obstacle_id = registry[static_cast<std::size_t>(h.obstacle_id)].user_id;
        ++count;
      }
      d.halfspace_count(k - 1) = count;
      diag.halfspace_count[static_cast<std::size_t>(k - 1)] = count;
      total += count;
    }
    // active obstacle ids (user ids of obstacles with at least one row)
    for (int i = 0; i < used; ++i) {
      const int idx = cycle_index[static_cast<std::size_t>(i)];
      if (idx < 0) continue;
      if (has_row[static_cast<std::size_t>(idx)])
        diag.active_obstacle_ids[static_cast<std::size_t>(diag.active_count++)] =
            obstacles[static_cast<std::size_t>(i)].id;
    }
    r.active_obstacles = diag.active_count;
    const std::int64_t t4 = monotonic_ns();
    diag.times.region_us = 1e-3 * static_cast<double>(t4 - t3);

    // boxes: the input box tightened by K S (7.27); the velocity box with its per-step margin (6.44)
    // in d.velocity_margin (set at construction)
    mpc::tighten_box(opt.acceleration.lower, opt.acceleration.upper, tightening.input_margin, d.input_lower,
                     d.input_upper);
    d.velocity_lower = opt.velocity.lower;
    d.velocity_upper = opt.velocity.upper;
    d.first_input_box = false;

    // 6. nothing reachable: the command passes through (docs/methods.md, "Out of the way"). Only the
    //    velocity limit is enforced, as far as it binds at the next sample: the velocity box (tightened
    //    for robust/tube) is invariant under zero input, so this is the minimal per-axis change, and the
    //    state at the first cycle a row appears still stops within the horizon (Options::validate).
    // the command with the velocity limit of the next sample kept: per axis the smallest change that
    // keeps v in its box (tightened for robust/tube), which is invariant under zero input
    const Vec3 a_limited = [&] {
      const Vec3 v = x.tail<3>();
      const Vec3 v_lo = d.velocity_lower + d.velocity_margin.col(0);
      const Vec3 v_hi = d.velocity_upper - d.velocity_margin.col(0);
      return clip_input(a_h.cwiseMax((v_lo - v) / Ts).cwiseMin((v_hi - v) / Ts));
    }();
    if (a_limited != a_h) r.notes |= kNoteVelocityLimited;
    if (total == 0 || (tightening.active && form.reach_box_filter && unreachable_from_true_state(x))) {
      r.a_assisted = a_limited;
      r.status = a_limited == a_operator ? Status::inactive : Status::limited;
      prev_plan_valid = false;
      prev_region_valid = false;
      nominal_valid = false;
      return finish(r, a_operator, t0);
    }
    if (tightening_empty) {  // (6.43)-(6.44) infeasible by construction: say so, brake
      r.notes |= kNoteTighteningEmpty;
      r.status = Status::tightening_empty;
      r.a_assisted = braking(state.v_W);
      forget();
      return finish(r, a_operator, t0);
    }

    // 7. the QP: (4.25)/(5.16)/(6.47)/(7.3)/(7.31)
    d.Ts = Ts;
    d.x0 = x_plan;
    for (int k = 0; k < N; ++k)
      d.u_operator.col(k) = u_h[static_cast<std::size_t>(k)].cwiseMax(d.input_lower).cwiseMin(d.input_upper);
    if (form.weight_first == form.weight_last)
      d.set_constant_weights(form.weight_first);
    else
      d.set_falling_weights(form.weight_first, form.weight_last);  // (7.4)
    // (7.3c) v[N] = 0, except while a moving obstacle shapes the region: at rest is not safe when
    // something keeps coming (the plan may end moving away inside the velocity box instead)
    d.terminal_zero_velocity = form.terminal_zero_velocity && total > 0 && !moving_row;

    double violation = 0.0;
    // 7a. the safety filter (Formulation::filter_first_input): the command passes through if it is
    //     the first input of an admissible plan whose backup u[1 … N−1] stays in the comfort box,
    //     else the smallest correction of u[0] with such a backup; then the formulation's own QP.
    if (filter_enabled) {
      const Vec3 full_lo = d.input_lower, full_hi = d.input_upper;
      d.input_lower = comfort_lower;
      d.input_upper = comfort_upper;
      d.first_input_box = true;
      d.first_input_lower = a_limited;  // the command, as far as the limits let it through
      d.first_input_upper = a_limited;
      bool solved = solve_current(x_plan, r.notes, shifted_u, violation, t0, true);
      const bool passed = solved;
      if (!solved) {
        d.first_input_lower = full_lo;
        d.first_input_upper = full_hi;
        solved = solve_current(x_plan, r.notes, shifted_u, violation, t0, true);
      }
      d.input_lower = full_lo;
      d.input_upper = full_hi;
      if (solved) {
        record_plan(shifted_u, violation);
        save_plan(shifted_u);
        save_region();
        if (passed) {  // exactly the command (or its limit clip); the plan starts from x_plan = x here
          r.status = a_limited == a_operator ? Status::monitoring : Status::limited;
          r.a_assisted = a_limited;
          nominal_valid = false;
        } else {
          r.status = Status::correcting;
          r.a_assisted = apply(shifted_u.col(0), x, x_plan);
        }
        d.first_input_box = false;
        return finish(r, a_operator, t0);
      }
      d.first_input_box = false;
      r.notes |= kNoteComfortReleased;
    }
    if (solve_current(x_plan, r.notes, shifted_u, violation, t0)) {
      record_plan(shifted_u, violation);
      save_plan(shifted_u);
      save_region();
      r.status = Status::correcting;
      r.a_assisted = apply(shifted_u.col(0), x, x_plan);
      return finish(r, a_operator, t0);
    }

    // 8. fallback ladder
    // 8a. previous plan shifted by one step, zero appended (Ch. 7 Prop. 1): accepted if, from the
    //     current state, it satisfies this cycle's constraints, or the previous cycle's when no
    //     obstacle moves (a moving obstacle's old constraints are stale: it has moved since).
    if (prev_plan_valid) {
      for (int k = 0; k + 1 < N; ++k) shifted_u.col(k) = prev_u.col(k + 1);
      shifted_u.col(N - 1).setZero();
      double v_now =
          plan_violation(x_plan, shifted_u, d.halfspace_A, d.halfspace_b, d.halfspace_count, d.input_lower,
                         d.input_upper, d.velocity_lower, d.velocity_upper, d.terminal_zero_velocity);
      if (!(v_now <= kPlanTolerance) && prev_region_valid && !any_moving) {
        v_now = plan_violation(x_plan, shifted_u, prev_A, prev_b, prev_count, prev_u_lower, prev_u_upper,
                               prev_v_lower, prev_v_upper, prev_terminal);
      }
      if (v_now <= kPlanTolerance) {
        record_plan(shifted_u, v_now);
        save_plan(shifted_u);
        r.status = Status::fallback_previous_plan;
        r.a_assisted = apply(shifted_u.col(0), x, x_plan);
        return finish(r, a_operator, t0);
      }
    }
    // 8b. the previous cycle's constraints (end of 7.2.3), only when they ARE the previous cycle's
    //     (age 1) and shifted by one step in time: previous step k+1 -> this step k (the positions
    //     reachable at this step k lie in those reachable at the previous step k+1; the last step
    //     keeps the previous step N). Reused for longer they are stale: a vehicle kept cruising on
    //     an old region into an obstacle it did not cover (campaign seed 2026, run 236).
    if (prev_region_valid && prev_region_age == 1 && form.reuse_previous_region && !any_moving) {
      for (int k = 1; k <= N; ++k) {
        const int from = std::min(k + 1, N);
        const int base = (k - 1) * M, from_base = (from - 1) * M;
        const int count = prev_count(from - 1);
        for (int j = 0; j < count; ++j) {
          d.halfspace_A.row(base + j) = prev_A.row(from_base + j);
          d.halfspace_b(base + j) = prev_b(from_base + j);
        }
        d.halfspace_count(k - 1) = count;
      }
      for (int k = 0; k < N; ++k) diag.halfspace_count[static_cast<std::size_t>(k)] = 0;
      if (solve_current(x_plan, r.notes, shifted_u, violation, t0)) {
        record_plan(shifted_u, violation);
        save_plan(shifted_u);
        r.status = Status::fallback_previous_region;
        r.a_assisted = apply(shifted_u.col(0), x, x_plan);
        return finish(r, a_operator, t0);
      }
    }
    // 8c. maximum braking inside the limits
    r.status = Status::braking;
    r.a_assisted = braking(state.v_W);
    forget();
    return finish(r, a_operator, t0);
  }

  /// Applied command: ū[0] (− K (x − x̄) for the tube), clipped to the true input box; advances x̄.
  Vec3 apply(const Vec3& u_bar, const Vec6& x, const Vec6& x_plan) noexcept {
    Vec3 a = u_bar;
    if (tube.has_value()) {
      a = u_bar - tube->K * (x - x_plan);  // ancillary law u = ū − K (x − x̄) (7.9)
      x_nominal = A_d * x_plan + B_d * u_bar;
      nominal_valid = true;
    }
    return clip_input(a);
  }
};

Assistant::Assistant(const Options& options) : impl_(std::make_unique<Impl>(options)) {}
Assistant::~Assistant() = default;
Assistant::Assistant(Assistant&&) noexcept = default;
Assistant& Assistant::operator=(Assistant&&) noexcept = default;

Result Assistant::step(double t, const State& state, const Vec3& a_operator,
                       std::span<const Obstacle> obstacles) noexcept {
  (void)t;  // the formulations are time invariant; t is kept for logs and time-varying predictors
  try {
    return impl_->cycle(state, a_operator, obstacles);
  } catch (...) {
    // Only a registration (setup work for a new shape) can throw; answer safely.
    Result r;
    r.status = Status::braking;
    r.notes = kNoteObstacleInvalid;
    r.a_assisted = impl_->braking(state.v_W);
    impl_->forget();
    return impl_->finish(r, a_operator, monotonic_ns());
  }
}

void Assistant::prepare(std::span<const Obstacle> obstacles) {
  struct RebuildOnExit {  // keep the field-dependent parts consistent even if a shape is rejected
    Impl* impl;
    ~RebuildOnExit() {
      try {
        impl->rebuild();
      } catch (...) {
      }
    }
  } guard{impl_.get()};
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const Obstacle& o = obstacles[i];
    require(Impl::obstacle_valid(o), "obstacles[" + std::to_string(i) + "]",
            "needs a shape with vertices and finite offset, velocity and uncertainty", o.id);
    require(impl_->register_obstacle(o, false) >= 0, "obstacles[" + std::to_string(i) + "]",
            "registry full (assist.max_registered_obstacles)", o.id);
  }
}

const Diagnostics& Assistant::diagnostics() const noexcept { return impl_->diag; }
const Options& Assistant::options() const noexcept { return impl_->opt; }
void Assistant::reset() noexcept {
  impl_->forget();
  impl_->cold_start = true;  // counters are kept: they count over the assistant's life
}

}  // namespace safeteleop::assist
