// One control cycle of the assistant. Read Assistant::step() → Impl::cycle() top to bottom: the eight
// steps of assistant.hpp, each a named stage below it or in this folder (obstacle_registry, reach_stage,
// region_stage, constraints, plan_memory).
#include "safeteleop/assist/assistant.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "constraints.hpp"
#include "obstacle_registry.hpp"
#include "plan_memory.hpp"
#include "reach_stage.hpp"
#include "region_stage.hpp"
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

constexpr double kPlanTolerance = 1e-6;  // [m, m/s, m/s²] a checked plan may violate its constraints by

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
  require(max_registered_obstacles == 0 || max_registered_obstacles >= max_obstacles,
          "assist.max_registered_obstacles", "must be 0 (= 2 * max_obstacles) or >= assist.max_obstacles",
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

namespace detail {
/// The robustness of the formulation (Ch. 6-7), fixed at construction: the margins of every constraint
/// and, for tube / guarded, the mRPI tube and its ancillary gain.
struct RobustSets {
  std::optional<mpc::Tube> tube;
  mpc::Tightening tightening;
};
}  // namespace detail

namespace {

using detail::RobustSets;

RobustSets make_robust_sets(const Options& opt, const mpc::Formulation& form, double Ts, int N) {
  RobustSets out{std::nullopt, mpc::no_tightening(N)};
  if (form.robustness == mpc::Robustness::deviation) {
    reach::ForwardReachOptions fo;
    fo.Ts = Ts;
    fo.N = N;
    const reach::DeviationSets dev(fo, opt.disturbance, opt.state_uncertainty);  // (6.8)-(6.13)
    out.tightening = mpc::deviation_tightening(dev);
    if (opt.tightening == mpc::TighteningKind::exact)
      mpc::make_exact_deviation(out.tightening, Ts, opt.disturbance, opt.state_uncertainty);
  } else if (form.robustness == mpc::Robustness::tube) {
    out.tube.emplace(mpc::make_tube(opt.tube_gain, opt.disturbance, Ts, N));  // (7.12)-(7.28)
    if (opt.tightening == mpc::TighteningKind::exact && out.tube->tightening.active &&
        mpc::is_per_axis_gain(opt.tube_gain))
      mpc::make_exact_tube(out.tube->tightening, opt.tube_gain, Ts, opt.disturbance);
    out.tightening = out.tube->tightening;
  }
  return out;
}

/// Upper bound of tightening.row_margin(a, k) over unit a: |a' q| ≤ |q|, √(a' Q a) ≤ √tr Q (6.44).
double margin_bound(const mpc::Tightening& t, int k) {
  const auto i = static_cast<std::size_t>(k);
  if (!t.exact) return t.position_center[i].norm() + std::sqrt(std::max(0.0, t.position_shape[i].trace()));
  double m = t.w_abs[i] * std::sqrt(std::max(0.0, t.Q_w.trace())) + std::abs(t.w_signed[i]) * t.q_w.norm();
  if (t.has_x0) {
    const double g = std::sqrt(1.0 + t.x0_velocity_gain[i] * t.x0_velocity_gain[i]);  // |[a; c a]|
    m += g * (t.q_x0.norm() + std::sqrt(std::max(0.0, t.Q_x0.trace())));
  }
  return m;
}

constexpr int kSlotRows = 32;  // faces of the largest static shape registered in the cycle without allocating

region::ObstacleFieldOptions field_options(const Options& o, const mpc::Formulation& f, int N, int capacity) {
  region::ObstacleFieldOptions fo;
  fo.vehicle_radius = o.vehicle_radius;
  fo.safety_distance = o.safety_distance;
  fo.Ts = 1.0 / o.rate;
  fo.horizon = N;
  fo.capacity = capacity;
  fo.lowner_john = f.region == mpc::RegionKind::brod;
  fo.exact_obstacle_support = f.exact_obstacle_support;
  // every slot preallocated for a static shape of up to 32 faces: registering one in the cycle does not
  // allocate (obstacle_registry.hpp); the workspace grows as C(F, 3)
  fo.slot_rows = std::min(o.max_halfspaces_per_obstacle, kSlotRows);
  return fo;
}

double microseconds_since(std::int64_t from_ns, std::int64_t to_ns) {
  return 1e-3 * static_cast<double>(to_ns - from_ns);
}

}  // namespace

// The assistant's state: the options and what they fix at construction, then one member per stage of
// the cycle in the order the cycle uses them, then the memory of the previous cycle.
struct Assistant::Impl {
  Options opt;
  mpc::Formulation form;
  double Ts = 0.0;
  int N = 0;
  int M = 0;         // QP half-spaces per step (present obstacles)
  int capacity = 0;  // distinct shapes the registry remembers
  double deadline_us = 0.0;
  Mat6 A_d;
  Mat63 B_d;
  geometry::Ellipsoid3 velocity_lj, input_lj;  // Löwner-John ellipsoids of the boxes (4.18)-(4.21)
  detail::RobustSets robust;

  detail::ObstacleRegistry obstacles;                 // step 3
  detail::ReachStage reach;                           // step 4
  std::unique_ptr<detail::RegionStage> region_stage;  // step 5 (nullptr: method none)
  region::StepRegions regions;
  std::vector<char> has_row;            // per registry index: shaped the region this cycle
  mpc::CondensedDoubleIntegratorQp qp;  // step 7
  qp::LtiChainSolver solver;
  detail::PlanMemory memory;  // step 8 (and the kept plan of step 5)

  // fixed at construction
  bool filter_enabled = false;            // safety filter (Formulation::filter_first_input)
  Vec3 comfort_lower, comfort_upper;      // input box of the backup plan u[1 … N−1]
  bool tightening_empty = false;          // a tightened box is empty at some step (Status::tightening_empty)
  Vec3 disturbance_bound = Vec3::Zero();  // per axis |q_w| + √(Q_w)_ii [m/s²]

  // per-cycle scratch (sized at construction)
  std::vector<Vec3> u_h;            // predicted operator command, k = 0..N-1
  std::vector<Vec3> sim_p, sim_v;   // the last checked plan, k = 0..N
  std::vector<Vec3> keep_p;         // per step: position of the plan the region must keep feasible
  std::vector<double> keep_margin;  // per step: bound of the tightening margin over unit directions
  detail::PlanInputs plan;          // the plan being solved for or checked

  // tube nominal x̄ (7.9)
  Vec6 x_nominal = Vec6::Zero();
  bool nominal_valid = false;
  bool cold_start = true;  // next solve without warm start (first cycle, after reset())

  Diagnostics diag;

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
        velocity_lj(box_ellipsoid(o.velocity)),
        input_lj(box_ellipsoid(o.acceleration)),
        robust(make_robust_sets(opt, form, Ts, N)),
        obstacles(field_options(o, form, N, capacity), capacity, o.max_obstacles),
        reach(opt, form, N, input_lj, robust.tightening),
        region_stage(
            detail::make_region_stage(obstacles.field(), form, opt, N, capacity, velocity_lj, input_lj)),
        regions(N, capacity),
        has_row(static_cast<std::size_t>(capacity), 0),
        qp(mpc::CondensedQpCapacity{N, M}),
        solver(N, 3, 6, N * (3 + M),
               [&] {
                 qp::Settings s;
                 s.max_iterations = 20 * N + 200;
                 s.time_limit_us = o.deadline_us > 0.0 ? o.deadline_us : 0.5e6 / o.rate;
                 return s;
               }()),
        memory(N, M) {
    const mpc::Tightening& tightening = robust.tightening;
    u_h.assign(static_cast<std::size_t>(N), Vec3::Zero());
    sim_p.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    sim_v.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    keep_p.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
    keep_margin.assign(static_cast<std::size_t>(N) + 1, 0.0);
    for (int k = 0; k <= N && tightening.active; ++k)
      keep_margin[static_cast<std::size_t>(k)] = margin_bound(tightening, k);
    plan.setZero(3, N);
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
    // a registration's per-obstacle setup work in the region stage (BROD data of that one obstacle)
    obstacles.set_added_hook([this](const region::ObstacleField& field, int i, bool in_cycle) {
      if (region_stage) region_stage->added(field, i, in_cycle);
    });
  }

  // ---------------------------------------------------------------- the cycle
  Result cycle(const State& state, const Vec3& a_operator, std::span<const Obstacle> list) {
    const std::int64_t t0 = monotonic_ns();
    begin_cycle();
    Result r;

    // 1. validate
    if (!inputs_valid(state, a_operator, r)) return finish(r, a_operator, t0);
    const Vec3 a_h = detail::clip(a_operator, opt.acceleration);
    if (a_h != a_operator) r.notes |= kNoteCommandClipped;
    const Vec6 x = (Vec6() << state.p_W, state.v_W).finished();

    // 2. predict the operator command over the horizon
    predict_command(a_h);
    const std::int64_t t1 = monotonic_ns();
    diag.times.predict_us = microseconds_since(t0, t1);
    if (!region_stage) {  // method none
      r.a_assisted = a_h;
      r.status = Status::inactive;
      return finish(r, a_operator, t0);
    }

    // 3. obstacles: registry lookup, current translations; the state the plan starts from
    const detail::ObstacleRegistry::SyncResult seen = obstacles.sync(list, r.notes);
    if (seen.failed) {  // a listed obstacle could not be modelled (kNoteObstacleInvalid): do not ignore it
      r.status = Status::braking;
      r.a_assisted = braking(state.v_W);
      forget();
      return finish(r, a_operator, t0);
    }
    const Vec6 x_plan = plan_start(x, r.notes);
    reach.targets(x_plan, u_h);
    const std::int64_t t2 = monotonic_ns();

    // 4. reach sets (Ch. 5) and reachable boxes
    reach.update(x_plan, diag);
    const std::int64_t t3 = monotonic_ns();
    diag.times.reach_us = microseconds_since(t2, t3);

    // 5. region, tightened into the QP's constraints
    const region::RegionInfo info = update_region(x_plan);
    if (info.inside_obstacle > 0 || info.status == region::RegionStatus::kInsideObstacle)
      r.notes |= kNoteInsideObstacle;
    auto& d = qp.data();
    const detail::AssembledRows rows =
        detail::assemble_rows(regions, obstacles, robust.tightening, M, d, diag, has_row);
    detail::record_active_obstacles(obstacles, seen.used, list, has_row, diag);
    r.active_obstacles = diag.active_count;
    diag.times.region_us = microseconds_since(t3, monotonic_ns());
    detail::assemble_boxes(opt, robust.tightening, d);

    // 6. nothing reachable: the command passes through (docs/methods.md, "Out of the way"); only the
    //    velocity limit is kept, as far as it binds at the next sample, and the state at the first cycle
    //    a row appears still stops within the horizon (Options::validate)
    const Vec3 a_limited = detail::limited_command(a_h, x.tail<3>(), d, Ts, opt.acceleration);
    if (a_limited != a_h) r.notes |= kNoteVelocityLimited;
    if (rows.total == 0 || (robust.tightening.active && form.reach_box_filter &&
                            reach.rows_unreachable_from(x, obstacles, has_row, disturbance_bound))) {
      r.a_assisted = a_limited;
      r.status = a_limited == a_operator ? Status::inactive : Status::limited;
      forget();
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
    set_objective(x_plan, rows);
    if (filter_enabled && safety_filter(x, x_plan, a_limited, a_operator, r, t0))
      return finish(r, a_operator, t0);
    double violation = 0.0;
    if (solve_current(x_plan, r.notes, violation, t0)) {
      accept(Status::correcting, x, x_plan, violation, true, r);
      return finish(r, a_operator, t0);
    }

    // 8. fallback ladder
    fallback_ladder(state, x, x_plan, seen.any_moving, r, t0);
    return finish(r, a_operator, t0);
  }

  // ---------------------------------------------------------------- the stages of the cycle
  void begin_cycle() noexcept {
    memory.begin_cycle();  // 8b: the saved region gets one cycle older
    ++diag.counters.cycles;
    diag.times = StageTimes{};
    diag.qp_status = qp::Status::not_solved;
    diag.qp_iterations = 0;
    diag.qp_rows = 0;
    diag.plan_valid = false;
    diag.reach_valid = false;
    diag.active_count = 0;
    std::fill(diag.halfspace_count.begin(), diag.halfspace_count.end(), 0);
  }

  /// 1. NaN/Inf or out-of-range state or command: Status::invalid_input with a braking command.
  bool inputs_valid(const State& state, const Vec3& a_operator, Result& r) noexcept {
    const bool state_ok = state.p_W.allFinite() && state.v_W.allFinite() &&
                          state.p_W.cwiseAbs().maxCoeff() <= 1e5 && state.v_W.cwiseAbs().maxCoeff() <= 1e3;
    const bool command_ok = a_operator.allFinite();
    if (state_ok && command_ok) return true;
    r.notes |= (state_ok ? 0u : kNoteStateInvalid) | (command_ok ? 0u : kNoteCommandInvalid);
    r.status = Status::invalid_input;
    r.a_assisted = state_ok ? braking(state.v_W) : detail::clip(Vec3::Zero(), opt.acceleration);
    forget();
    return false;
  }

  /// 2. u_h[k] = a_h (Predictor::hold, the thesis) or a_h · exp(−k Ts / τ) (Predictor::decay).
  void predict_command(const Vec3& a_h) noexcept {
    for (int k = 0; k < N; ++k) {
      const double g = opt.predictor == Predictor::decay
                           ? std::exp(-static_cast<double>(k) * Ts / opt.predictor_time_constant)
                           : 1.0;
      u_h[static_cast<std::size_t>(k)] = detail::clip(g * a_h, opt.acceleration);
    }
  }

  /// 3. The state the plan starts from: tube / guarded, the nominal x̄ (7.9) while x − x̄ ∈ S, else
  /// (and for every other method) the measured state.
  Vec6 plan_start(const Vec6& x, std::uint32_t& notes) noexcept {
    Vec6 x_plan = x;
    if (robust.tube.has_value()) {
      if (nominal_valid && robust.tube->contains_error(x - x_nominal)) {
        x_plan = x_nominal;
      } else if (nominal_valid) {
        notes |= kNoteOutsideTube;
      }
    }
    diag.nominal_state = x_plan;
    return x_plan;
  }

  /// 5. The region of every step from the stage chosen at construction.
  region::RegionInfo update_region(const Vec6& x_plan) noexcept {
    if (obstacles.empty()) {
      regions.clear();
      return {};
    }
    detail::RegionInput in;
    in.x0 = x_plan;
    in.E = reach.ellipsoids();
    in.predicted = reach.predicted();
    if (reach.has_boxes()) {
      in.box_lower = reach.box_lower();
      in.box_upper = reach.box_upper();
    }
    if (form.keep_plan_in_region) {
      memory.kept_positions(x_plan, Ts, opt.acceleration, keep_p);
      in.keep_p = keep_p;
      in.keep_margin = keep_margin;
    }
    return region_stage->update(obstacles.field(), in, regions);
  }

  /// 7. The objective and the terminal constraint of the formulation's QP.
  void set_objective(const Vec6& x_plan, const detail::AssembledRows& rows) noexcept {
    auto& d = qp.data();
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
    d.terminal_zero_velocity = form.terminal_zero_velocity && rows.total > 0 && !rows.moving_row;
  }

  /// 7a. The safety filter (Formulation::filter_first_input): the command passes through if it is the
  /// first input of an admissible plan whose backup u[1 … N−1] stays in the comfort box, else the
  /// smallest correction of u[0] with such a backup. False: no such plan (the formulation's QP follows).
  bool safety_filter(const Vec6& x, const Vec6& x_plan, const Vec3& a_limited, const Vec3& a_operator,
                     Result& r, std::int64_t t0) noexcept {
    auto& d = qp.data();
    const Vec3 full_lo = d.input_lower, full_hi = d.input_upper;
    d.input_lower = comfort_lower;
    d.input_upper = comfort_upper;
    d.first_input_box = true;
    d.first_input_lower = a_limited;  // the command, as far as the limits let it through
    d.first_input_upper = a_limited;
    double violation = 0.0;
    bool solved = solve_current(x_plan, r.notes, violation, t0, true);
    const bool passed = solved;
    if (!solved) {
      d.first_input_lower = full_lo;
      d.first_input_upper = full_hi;
      solved = solve_current(x_plan, r.notes, violation, t0, true);
    }
    d.input_lower = full_lo;
    d.input_upper = full_hi;
    d.first_input_box = false;
    if (!solved) {
      r.notes |= kNoteComfortReleased;
      return false;
    }
    if (passed) {  // exactly the command (or its limit clip); the plan starts from x_plan = x here
      record_plan(violation);
      memory.save_plan(plan);
      memory.save_region(d);
      r.status = a_limited == a_operator ? Status::monitoring : Status::limited;
      r.a_assisted = a_limited;
      nominal_valid = false;
    } else {
      accept(Status::correcting, x, x_plan, violation, true, r);
    }
    return true;
  }

  /// Applies `plan` (checked, violation `violation`): diagnostics, memory, the first input.
  void accept(Status status, const Vec6& x, const Vec6& x_plan, double violation, bool save_region,
              Result& r) noexcept {
    record_plan(violation);
    memory.save_plan(plan);
    if (save_region) memory.save_region(qp.data());
    r.status = status;
    r.a_assisted = apply(plan.col(0), x, x_plan);
  }

  /// 8. The fallback ladder: 8a the previous plan shifted, 8b the previous cycle's constraints, 8c braking.
  void fallback_ladder(const State& state, const Vec6& x, const Vec6& x_plan, bool any_moving, Result& r,
                       std::int64_t t0) noexcept {
    auto& d = qp.data();
    // 8a. previous plan shifted by one step, zero appended (Ch. 7 Prop. 1): accepted if, from the
    //     current state, it satisfies this cycle's constraints, or the previous cycle's when no
    //     obstacle moves (a moving obstacle's old constraints are stale: it has moved since).
    if (memory.plan_valid()) {
      memory.shifted_plan(plan);
      double v_now = detail::plan_violation(x_plan, plan, detail::constraints_of(d), d.velocity_margin, Ts, M,
                                            sim_p, sim_v);
      if (!(v_now <= kPlanTolerance) && memory.region_valid() && !any_moving)
        v_now = detail::plan_violation(x_plan, plan, memory.region(), d.velocity_margin, Ts, M, sim_p, sim_v);
      if (v_now <= kPlanTolerance) {
        accept(Status::fallback_previous_plan, x, x_plan, v_now, false, r);
        return;
      }
    }
    // 8b. the previous cycle's constraints (end of 7.2.3), only when they ARE the previous cycle's
    //     (age 1) and shifted by one step in time (PlanMemory::shift_region_into). Reused for longer
    //     they are stale: a vehicle kept cruising on an old region into an obstacle it did not cover
    //     (campaign seed 2026, run 236).
    if (memory.region_valid() && memory.region_age() == 1 && form.reuse_previous_region && !any_moving) {
      memory.shift_region_into(d);
      std::fill(diag.halfspace_count.begin(), diag.halfspace_count.end(), 0);
      double violation = 0.0;
      if (solve_current(x_plan, r.notes, violation, t0)) {
        accept(Status::fallback_previous_region, x, x_plan, violation, false, r);
        return;
      }
    }
    // 8c. maximum braking inside the limits
    r.status = Status::braking;
    r.a_assisted = braking(state.v_W);
    forget();
  }

  // ---------------------------------------------------------------- helpers (real time)
  Vec3 braking(const Vec3& v) const noexcept { return detail::braking_command(v, Ts, opt.acceleration); }

  void record_plan(double violation) noexcept {
    for (int k = 0; k <= N; ++k) {
      diag.planned_p[static_cast<std::size_t>(k)] = sim_p[static_cast<std::size_t>(k)];
      diag.planned_v[static_cast<std::size_t>(k)] = sim_v[static_cast<std::size_t>(k)];
    }
    for (int k = 0; k < N; ++k) diag.planned_u[static_cast<std::size_t>(k)] = plan.col(k);
    diag.plan_valid = true;
    diag.plan_max_violation = violation;
  }

  /// Solves the QP in qp.data() into `plan`; true if solved and the plan verifies against the data
  /// (plan_violation ≤ 1e-6). `probe`: a safety-filter test (7a), whose infeasibility is an answer,
  /// not a failure (not counted, no note).
  bool solve_current(const Vec6& x0, std::uint32_t& notes, double& violation, std::int64_t cycle_start,
                     bool probe = false) noexcept {
    const std::int64_t b0 = monotonic_ns();
    if (qp.build() != mpc::CondensedStatus::ok) {
      notes |= kNoteQpFailed;
      return false;
    }
    const std::int64_t b1 = monotonic_ns();
    diag.times.build_us += microseconds_since(b0, b1);
    // Per-cycle budget: what is left of the deadline (at least 10 % of it).
    const double elapsed_us = microseconds_since(cycle_start, b1);
    qp::Settings s = solver.settings();
    s.time_limit_us = std::max({0.1 * deadline_us, deadline_us - elapsed_us, 1e-3});  // ≥ 1 ns (0 = no limit)
    solver.set_settings(s);  // validate() cannot fail for these values; no allocation
    const qp::Status st =
        solver.solve(qp.chain(), cold_start ? qp::WarmStart::cold : qp::WarmStart::keep_working_set);
    cold_start = false;
    const std::int64_t b2 = monotonic_ns();
    diag.times.qp_us += microseconds_since(b1, b2);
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
    const auto xs = solver.x();
    for (int k = 0; k < N; ++k) plan.col(k) = xs.segment<3>(3 * k);
    const auto& d = qp.data();
    violation =
        detail::plan_violation(x0, plan, detail::constraints_of(d), d.velocity_margin, Ts, M, sim_p, sim_v);
    if (!(violation <= kPlanTolerance)) {
      notes |= kNoteQpFailed;
      return false;
    }
    return true;
  }

  /// Applied command: ū[0] (− K (x − x̄) for the tube), clipped to the true input box; advances x̄.
  Vec3 apply(const Vec3& u_bar, const Vec6& x, const Vec6& x_plan) noexcept {
    Vec3 a = u_bar;
    if (robust.tube.has_value()) {
      a = u_bar - robust.tube->K * (x - x_plan);  // ancillary law u = ū − K (x − x̄) (7.9)
      x_nominal = A_d * x_plan + B_d * u_bar;
      nominal_valid = true;
    }
    return detail::clip(a, opt.acceleration);
  }

  Result finish(Result r, const Vec3& a_operator, std::int64_t t0) noexcept {
    if (!r.a_assisted.allFinite()) {
      r.a_assisted = detail::clip(Vec3::Zero(), opt.acceleration);
      r.status = Status::braking;
    }
    r.a_corrective = a_operator.allFinite() ? Vec3(r.a_assisted - a_operator) : r.a_assisted;
    if (!r.a_corrective.allFinite()) r.a_corrective = r.a_assisted;  // huge finite commands: never NaN/Inf
    diag.times.total_us = microseconds_since(t0, monotonic_ns());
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
    memory.forget();
    nominal_valid = false;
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
    // Nothing in the cycle throws (the registry catches its registrations); answer safely regardless.
    Result r;
    r.status = Status::braking;
    r.notes = kNoteObstacleInvalid;
    r.a_assisted = impl_->braking(state.v_W);
    impl_->forget();
    return impl_->finish(r, a_operator, monotonic_ns());
  }
}

void Assistant::prepare(std::span<const Obstacle> obstacles) {
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const Obstacle& o = obstacles[i];
    require(detail::ObstacleRegistry::is_valid(o), "obstacles[" + std::to_string(i) + "]",
            "needs a shape with vertices and finite offset, velocity and uncertainty", o.id);
    require(impl_->obstacles.register_obstacle(o) >= 0, "obstacles[" + std::to_string(i) + "]",
            "registry full (assist.max_registered_obstacles)", o.id);
  }
}

void Assistant::clear_obstacles() noexcept {
  impl_->obstacles.clear();
  if (impl_->region_stage) impl_->region_stage->cleared();
}

const Diagnostics& Assistant::diagnostics() const noexcept { return impl_->diag; }
const Options& Assistant::options() const noexcept { return impl_->opt; }
void Assistant::reset() noexcept {
  impl_->forget();
  impl_->cold_start = true;  // counters are kept: they count over the assistant's life
}

}  // namespace safeteleop::assist
