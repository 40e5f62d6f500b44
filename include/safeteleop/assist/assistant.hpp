#pragma once
// The assistant: one call per control cycle that takes the vehicle state, the operator's
// acceleration command and the obstacles, and returns the assisted command (Ch. 3, Fig. 3.1):
//
//   a_assisted = a_operator + a_corrective,
//   a_assisted = u*[0],  u* = argmin Σ_k ‖u[k] − u_h[k]‖²_R[k]   (4.25), (5.16), (6.47), (7.3), (7.31)
//                        s.t. double-integrator dynamics (3.28), input and velocity boxes,
//                             position half-spaces of the safe region of each horizon step.
//
// One cycle (Assistant::step → Impl::cycle in src/assist/assistant.cpp) runs, in order, eight steps; the
// numbers are the same in the code and in docs/architecture.md, and each step is a named stage of
// src/assist/ (obstacle_registry, reach_stage, region_stage, constraints, plan_memory):
//   1. validate inputs (NaN / out-of-range → status invalid_input, safe braking command);
//   2. predict the operator command over the horizon (Options::predictor);
//   3. obstacles: registry lookup, current translations (moving: [p; v]);
//   4. reach:  forward reach sets of the vehicle (Ch. 5), the exact reachable boxes, deviation / RPI
//              sets (Ch. 6, 7), reach sets of moving obstacles (6.30)-(6.34);
//   5. region: which obstacles matter (BROD Ch. 4, forward reach CID Algorithm 3, reachable-box filter)
//              and one set of separating half-spaces per horizon step (SVM (4.24) or Algorithm 4
//              (5.8)-(5.9)), tightened by the deviation / RPI set (6.44), (7.27);
//   6. no row survives → the command passes through (only the velocity limit of the next sample is
//              enforced: Status::inactive / limited); a tightened box emptied by its margin →
//              Status::tightening_empty, braking;
//   7. mpc:    the safety filter (guarded: pass the command through if it starts an admissible plan,
//              else its smallest correction; Status::monitoring / correcting), then the condensed QP of
//              the formulation, solved by the dual active-set solver of qp/ (warm-started);
//   8. fallback ladder when the QP is infeasible or over its deadline: previous plan shifted
//              (recursive feasibility, Ch. 7 Prop. 1), previous cycle's constraints (end of 7.2.3; not
//              when an obstacle moves), then maximum braking inside the limits. Never NaN, never throws.
//
// Real-time contract: construction allocates and validates (throws InvalidArgument naming the
// field); step() is noexcept, deterministic and bounded in time:
//   - obstacles known to the registry (registered by prepare() or by an earlier step()): a lookup per
//     listed obstacle (O(1) for a list in a stable order, at most O(C), C = registry capacity), their
//     translations, then the stages, whose cost grows with the obstacles near the reach sets; no heap
//     allocation (tests/assist, tests/campaign prove it with a counting allocator);
//   - a shape met for the first time is registered in the cycle (kNoteRegistered) into a slot of the
//     fixed-capacity registry (Options::max_registered_obstacles): a never-used slot, else the slot of
//     the shape seen least recently among those not listed in this cycle (retired, its data overwritten).
//     The work is that one shape's alone, never a rebuild of the others: static, its undesirable set
//     (sphere inflation (4.5), vertex enumeration of its F faces: O(F^4)) and for brod its Löwner-John
//     ellipsoid (4.14)-(4.17), written into the slot's preallocated storage — no heap allocation for
//     F <= min(max_halfspaces_per_obstacle, 32) (tests/campaign/test_alloc_probe.cpp: 10 new shapes
//     every cycle, every method); moving, N + 1 undesirable sets (6.35)-(6.42) and the obstacle's reach
//     shapes, which allocate (about 0.3 ms for a box at N = 45, Release), as does a static shape beyond
//     32 faces.
//     brod's BackwardReach table (N x 1120 tight ellipsoids, tens of ms) is never built in the cycle:
//     unless a registered shape has exactly the same ellipsoid (then its table is shared), the obstacle
//     is pending — dangerous unless the exact box refinement clears it (its SVM plane (4.24) is kept),
//     i.e. conservative — until prepare() is called with it.
// The registry never runs out in step(): capacity >= max_obstacles (validated) and only shapes absent
// from the current list are retired. A shape that cannot be modelled (degenerate, indefinite
// uncertainty) brakes the cycle with kNoteObstacleInvalid. Call prepare() at setup for the shapes you
// know: their BROD tables are exact and their first cycle does no registration.
// Units: SI; frame: world W, z up.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/mpc/tightening_exact.hpp"

namespace safeteleop::assist {

/// The formulations of the thesis, each a named method, plus the product's default.
enum class Method : std::uint8_t {
  none,      ///< pass-through (a_assisted = a_operator, clipped to the limits)
  svm,       ///< SVM planes (4.24) for every obstacle + MPC (4.25)
  brod,      ///< BROD selection (Ch. 4) + SVM planes + MPC
  reach,     ///< forward-reachability regions per step (Ch. 5, Algorithms 1-4) + MPC (5.16)
  robust,    ///< ellipsoidal robust MPC (6.47): disturbance, state uncertainty, uncertain moving obstacles
  terminal,  ///< v[N] = 0, SVM region, previous constraints as fallback, weights 1000 → 1 (Ch. 7.2)
  tube,      ///< ellipsoidal tube MPC (7.31): mRPI ellipsoid, tightened sets, u = ū − K (x − x̄)
  guarded,   ///< the default: reach regions + terminal constraint + tube robustness (docs/methods.md)
};
/// Every method, in declaration order (the one list the CLI, the scenario parser, the campaign and the
/// web protocol iterate over).
inline constexpr std::array<Method, 8> kAllMethods{Method::none,  Method::svm,    Method::brod,
                                                   Method::reach, Method::robust, Method::terminal,
                                                   Method::tube,  Method::guarded};
/// What "default" means (scenario files, --method default, Options{}): the one place to change it.
inline constexpr Method kDefaultMethod = Method::guarded;
[[nodiscard]] const char* to_string(Method method) noexcept;
/// Parses "none", "svm", ..., "guarded" (and "default" = kDefaultMethod); throws InvalidArgument naming
/// `field` and listing the names.
[[nodiscard]] Method parse_method(std::string_view text, std::string_view field = "assist.method");

/// How the operator command is predicted over the horizon.
enum class Predictor : std::uint8_t {
  hold,   ///< u_h[k] = a_operator for all k (the thesis)
  decay,  ///< u_h[k] = a_operator · exp(−k Ts / predictor_time_constant): the stick returns to centre
};

/// Axis-aligned box lower ≤ x ≤ upper (the thesis's A_u = A_v = [−I; I] polytopes (4.26)-(4.28)).
struct Box3 {
  Vec3 lower = Vec3::Constant(-1.0);
  Vec3 upper = Vec3::Constant(1.0);
};

/// Plain options, validated once by the constructor (validate() throws InvalidArgument naming the
/// field, e.g. "assist.rate"). The scenario file's `assist:` and `limits:` keys fill these fields.
struct Options {
  Method method = kDefaultMethod;
  double rate = 30.0;    ///< assistant rate [Hz]; Ts = 1 / rate
  double horizon = 1.5;  ///< prediction horizon [s]; N = round(horizon · rate)
  Box3 acceleration{Vec3(-2.0, -0.5, -2.0), Vec3(2.0, 0.5, 2.0)};  ///< input box [m/s²] (4.26)-(4.27)
  Box3 velocity{Vec3(-1.5, -0.5, -1.5), Vec3(1.5, 0.5, 1.5)};      ///< velocity box [m/s] (4.28)
  double vehicle_radius = 0.3;                                     ///< R of (4.5) [m]
  double safety_distance = 0.1;  ///< d_s of 5.3.5 [m], added to the inflation
  /// Additive acceleration disturbance set W = E(q_w, Q_w) [m/s²] (6.1); zero shape = none.
  geometry::Ellipsoid3 disturbance{};
  /// Uncertainty of the measured state, E(0, Q_x0) in R⁶ [m, m/s] (6.3); zero shape = exact.
  geometry::Ellipsoid6 state_uncertainty{};
  Predictor predictor = Predictor::hold;
  double predictor_time_constant = 0.5;  ///< [s], for Predictor::decay
  /// robust / tube / guarded: margins from outer ellipsoids ((6.44), (7.27), the thesis) or the exact
  /// support functions of the deviation / mRPI sets (mpc/tightening_exact.hpp); both sound, exact is
  /// 1.4-1.6x less conservative (bench/mpc_tightening.cpp) and makes tube/guarded feasible in the
  /// thesis's Ch. 6-7 scenes where the ellipsoidal margins leave no room (docs/experiments.md).
  /// Exact needs the tube gain K = [k_p I, k_v I]; for any other K the tube uses the ellipsoidal ones.
  mpc::TighteningKind tightening = mpc::TighteningKind::exact;
  /// brod: clear obstacles BROD's ellipsoids flag but no admissible input can reach within the horizon
  /// (exact per-axis box reachability, region::box_reachable; beyond the thesis). false = Ch. 4 as written.
  bool brod_box_refinement = true;
  /// Safety filter (guarded, Formulation::filter_first_input): share of the acceleration box that the
  /// backup plan u[1 … N−1] may not use. The pilot's command passes through while a backup inside the
  /// remaining box exists, so corrections begin while braking is still gentle instead of at the last
  /// moment (0 = the pure filter). Per axis the backup box keeps at least what stops that axis within
  /// N − 1 steps. In [0, 0.9].
  double comfort_margin = 0.3;
  /// Deadline of one step() [µs]; when the QP overruns it the fallback ladder is used. 0 = half the period.
  double deadline_us = 0.0;
  // ---- capacities (allocation happens once, at construction) ----
  int max_obstacles = 64;
  int max_vertices_per_obstacle = 32;
  int max_halfspaces_per_obstacle = 32;
  /// Registry slots: distinct obstacle shapes remembered at once (0 = 2 · max_obstacles; else >=
  /// max_obstacles). A shape is registered the first time it is seen (prepare(), or in step(): see the
  /// real-time contract above); when every slot is taken, a new shape in step() retires the shape seen
  /// least recently among those not listed in that cycle.
  int max_registered_obstacles = 0;
  /// Tube / guarded: ancillary gain K of u = ū − K (x − x̄) (thesis Ch. 7.3: [2.02 I, 2.81 I]).
  Eigen::Matrix<double, 3, 6> tube_gain = (Eigen::Matrix<double, 3, 6>() << 2.02, 0, 0, 2.81, 0, 0, 0, 2.02,
                                           0, 0, 2.81, 0, 0, 0, 2.02, 0, 0, 2.81)
                                              .finished();
  void validate() const;
  /// Findings that do not stop a flight but weaken what it guarantees, one sentence each (the scenario
  /// loader reports them): the inter-sample condition d_s >= v_max Ts / 2 (the constraints hold at the
  /// samples; between two samples the vehicle moves at most v_max Ts / 2 from the nearer one).
  [[nodiscard]] std::vector<std::string> warnings() const;
};

/// One obstacle as seen in this cycle. The geometry is a view (not owned): `shape` must outlive
/// the step() call. Static obstacles leave velocity and uncertainty zero.
struct Obstacle {
  const geometry::Polytope* shape = nullptr;  ///< true geometry, at offset 0
  Vec3 offset_W = Vec3::Zero();               ///< translation of `shape` at time t [m]
  Vec3 velocity_W = Vec3::Zero();             ///< velocity estimate [m/s] (6.30)
  Mat6 Q_state = Mat6::Zero();  ///< shape of the [offset; velocity] uncertainty (6.50); zero = exact
  Mat3 Q_accel = Mat3::Zero();  ///< shape of its unknown acceleration set [m/s²] (6.51); zero = none
  int id = -1;                  ///< stable identity across cycles (diagnostics, caching)
};

/// What the assistant did this cycle (the HUD shows it). Every status but `correcting`, the fallbacks
/// and `braking` leaves the operator's command untouched or changes it only to respect the limits.
enum class Status : std::uint8_t {
  inactive,    ///< no obstacle row survives the reach filter: a_assisted = a_operator exactly
  correcting,  ///< obstacle rows exist and the QP's first input is applied (guarded: the command was not
               ///< admissible, this is its smallest correction; the thesis's methods: may equal it)
  fallback_previous_plan,    ///< QP infeasible/overran: previous plan shifted by one step (Ch. 7 Prop. 1)
  fallback_previous_region,  ///< QP re-solved with the previous cycle's constraints (end of 7.2.3)
  braking,                   ///< every fallback failed: maximum braking inside the limits
  invalid_input,             ///< NaN/Inf or out-of-range state/command/obstacle: braking command, never NaN
  /// Only the limits changed the command: clipped to the input box, or so that the velocity stays in its
  /// box at the next sample (minimal per-axis change). No obstacle needed a change (none in reach, or the
  /// safety filter passed the clipped command): a limit clip, not an obstacle correction.
  limited,
  /// Obstacle rows exist and the command is the first input of an admissible plan (the safety filter,
  /// Formulation::filter_first_input): a_assisted = a_operator exactly (clipped to the limits).
  monitoring,
  /// The robust margins empty the velocity box at some horizon step ((6.43)-(6.44) with a large W):
  /// no plan can satisfy the tightened constraints in any state; maximum braking (kNoteTighteningEmpty).
  tightening_empty,
};
/// Every status, in declaration order (the one list logs, the campaign and the HUD iterate over).
inline constexpr std::array<Status, 9> kAllStatuses{Status::inactive,
                                                    Status::correcting,
                                                    Status::fallback_previous_plan,
                                                    Status::fallback_previous_region,
                                                    Status::braking,
                                                    Status::invalid_input,
                                                    Status::limited,
                                                    Status::monitoring,
                                                    Status::tightening_empty};
/// True for the statuses in which an obstacle (not a limit) decided the command.
[[nodiscard]] constexpr bool is_obstacle_status(Status s) noexcept {
  return s == Status::correcting || s == Status::fallback_previous_plan ||
         s == Status::fallback_previous_region || s == Status::braking || s == Status::tightening_empty;
}
[[nodiscard]] const char* to_string(Status status) noexcept;
/// Inverse of to_string(Status); throws InvalidArgument naming `field` and listing the names.
[[nodiscard]] Status parse_status(std::string_view text, std::string_view field = "status");

/// Time spent per stage of the last step() [µs].
struct StageTimes {
  double predict_us = 0.0;
  double reach_us = 0.0;
  double region_us = 0.0;
  double build_us = 0.0;
  double qp_us = 0.0;
  double total_us = 0.0;
};

struct Result {
  Vec3 a_assisted = Vec3::Zero();    ///< command to the inner loop [m/s²]
  Vec3 a_corrective = Vec3::Zero();  ///< a_assisted − a_operator [m/s²]
  Status status = Status::inactive;
  int active_obstacles = 0;  ///< obstacles that shaped the region this cycle
  int qp_iterations = 0;
  StageTimes times;
  std::uint32_t notes = 0;  ///< bits of assist::Note (diagnostics.hpp): why the status is what it is
};

/// Everything a viewer or log can show about the last step (active obstacles, half-spaces per
/// horizon step, planned trajectory, reach and RPI ellipsoids, QP information): assist/diagnostics.hpp.
struct Diagnostics;

class Assistant {
 public:
  /// Validates `options` (throws InvalidArgument naming the field) and allocates every buffer.
  explicit Assistant(const Options& options);
  ~Assistant();
  Assistant(Assistant&&) noexcept;
  Assistant& operator=(Assistant&&) noexcept;
  Assistant(const Assistant&) = delete;
  Assistant& operator=(const Assistant&) = delete;

  /// One control cycle at time t [s]: `state` is the measured vehicle state, `a_operator` the
  /// operator's acceleration command [m/s²], `obstacles` those known now (at most
  /// Options::max_obstacles; extra ones are ignored and reported in the notes).
  /// noexcept, never returns NaN; bounded as the real-time contract at the top of this header says.
  [[nodiscard]] Result step(double t, const State& state, const Vec3& a_operator,
                            std::span<const Obstacle> obstacles) noexcept;

  /// Setup (allocating, may throw InvalidArgument naming "obstacles[i]"): registers the shapes of
  /// `obstacles` (into never-used or cleared slots; "registry full" when there is none: prepare() retires
  /// nothing) so that later step() calls with them register nothing; brod: builds the BackwardReach
  /// table of each distinct shape, also for a shape a step() registered as pending.
  void prepare(std::span<const Obstacle> obstacles);

  /// Retires every registered shape (their slots become free; nothing is freed, no table is lost).
  /// With reset(), the assistant then answers every later step() exactly as a newly built one with the
  /// same options and the same prepare() calls would. noexcept, allocation-free.
  void clear_obstacles() noexcept;

  /// Diagnostics of the last step() (valid until the next call).
  [[nodiscard]] const Diagnostics& diagnostics() const noexcept;
  [[nodiscard]] const Options& options() const noexcept;
  /// Forgets the previous plan, constraints and warm start.
  void reset() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace safeteleop::assist
