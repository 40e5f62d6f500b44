#pragma once
// The per-method choice of the MPC formulation: which safe region, which robustness (constraint
// tightening), whether the terminal constraint v[N] = 0 (7.3c) is imposed, and the weights R[k].
//
//   method    region                          robustness                 terminal  weights R[k]
//   svm       SVM planes (4.24), all obstacles  none                       no        I       (4.25)
//   brod      BROD selection + SVM (Ch. 4)      none                       no        I
//   reach     forward reach, Alg. 3-4 (5.16)    none                       no        I
//   robust    forward reach (6.43)              deviation sets (6.44)      no        I       (6.47)
//   terminal  SVM planes                        none                       v[N] = 0  1000 I → I (7.4)
//   tube      SVM planes at the nominal state   mRPI tube (7.27), u = ū − K e  v[N] = 0  1000 I → I (7.31)
//   guarded   forward reach at the nominal      mRPI tube (when W ≠ {0})   v[N] = 0  1000 I → I
//             + the safety filter on the first input (filter_first_input, while W = {0})
//             + exact predicted sets of moving obstacles (exact_obstacle_support)
//
// reach, robust, terminal, tube and guarded also drop rows of obstacles that no admissible plan can
// reach at that step (`reach_box_filter`, exact; beyond the thesis).
//
// `reuse_previous_region`: when the QP of this cycle is infeasible, re-solve with the previous cycle's
// constraints (end of 7.2.3). Every formulation keeps the fallback ladder of the Assistant.
// Plain data, no allocation; see docs/methods.md for the measurements behind `guarded`.

#include <cstdint>

namespace safeteleop::mpc {

enum class RegionKind : std::uint8_t {
  none,   ///< no position constraints (pass-through)
  svm,    ///< (4.24) one plane per obstacle from the current (or nominal) position, every step
  brod,   ///< Ch. 4: SVM planes for the obstacles BROD finds dangerous
  reach,  ///< Ch. 5: one half-space set per step from the forward reach sets (Algorithms 3-4)
};

enum class Robustness : std::uint8_t {
  none,       ///< nominal constraints
  deviation,  ///< (6.44) rows tightened by the open-loop deviation ellipsoid of each step (Ch. 6)
  tube,  ///< (7.27) rows tightened by the mRPI ellipsoid S, inputs by K S, u = ū − K (x − x̄) (Ch. 7)
};

struct Formulation {
  RegionKind region = RegionKind::none;
  Robustness robustness = Robustness::none;
  bool terminal_zero_velocity = false;  ///< (7.3c)
  double weight_first = 1.0;            ///< R[0] = weight_first I
  double weight_last = 1.0;             ///< R[N-1] = weight_last I, linear in between (7.4)
  bool reuse_previous_region = true;    ///< second rung of the fallback ladder (end of 7.2.3)
  /// Beyond the thesis: no row at step k for an obstacle the vehicle cannot be in at step k under its
  /// input and velocity boxes (exact, region::reachable_box; plus the robustness margin), and reach
  /// targets kept inside those positions. Off for svm and brod (the Ch. 4 baselines as written).
  bool reach_box_filter = false;
  /// Beyond the thesis (reach region only): every row keeps the previous plan shifted by one step
  /// (or, without one, the braking plan) feasible where its position is outside the obstacle, which
  /// restores the recursive feasibility of Ch. 7 Prop. 1 (region::ReachRegion::update, keep_W).
  bool keep_plan_in_region = false;
  /// Beyond the thesis (the predictive safety filter): when obstacle rows exist, the operator's command
  /// passes through exactly if it is the first input of some admissible plan whose later inputs stay
  /// inside the comfort box (assist::Options::comfort_margin); otherwise the smallest correction of the
  /// first input with that backup, then the formulation's own QP. Used only while the tightening is
  /// inactive (W = {0}): with a disturbance set the tube's nominal plan, not the applied input, is what
  /// the constraints hold for, so the formulation's own QP decides (docs/methods.md).
  bool filter_first_input = false;
  /// Beyond the thesis: a moving obstacle's predicted set U_i[k] uses the exact support of its reachable
  /// positions instead of the recursive ellipsoid (6.32)-(6.34) (region::ObstacleFieldOptions::
  /// exact_obstacle_support). On for guarded only: with the Ch. 7 methods the tighter sets removed their 13
  /// needless cycles but let one approaching obstacle through (campaign seed 1, run 268; docs/safety.md),
  /// so they keep the thesis's sets.
  bool exact_obstacle_support = false;

  [[nodiscard]] static Formulation none() noexcept { return {}; }
  [[nodiscard]] static Formulation svm() noexcept {
    return {RegionKind::svm, Robustness::none, false, 1.0, 1.0, true};
  }
  [[nodiscard]] static Formulation brod() noexcept {
    return {RegionKind::brod, Robustness::none, false, 1.0, 1.0, true};
  }
  [[nodiscard]] static Formulation reach() noexcept {
    return {RegionKind::reach, Robustness::none, false, 1.0, 1.0, true, true};
  }
  [[nodiscard]] static Formulation robust() noexcept {
    return {RegionKind::reach, Robustness::deviation, false, 1.0, 1.0, true, true};
  }
  [[nodiscard]] static Formulation terminal() noexcept {
    return {RegionKind::svm, Robustness::none, true, 1000.0, 1.0, true, true};  // (7.3), (7.4)
  }
  [[nodiscard]] static Formulation tube() noexcept {
    return {RegionKind::svm, Robustness::tube, true, 1000.0, 1.0, true, true};  // (7.31)
  }
  [[nodiscard]] static Formulation guarded() noexcept {
    return {RegionKind::reach, Robustness::tube, true, 1000.0, 1.0, true, true, true, true, true};
  }
};

[[nodiscard]] const char* to_string(RegionKind kind) noexcept;
[[nodiscard]] const char* to_string(Robustness robustness) noexcept;

}  // namespace safeteleop::mpc
