#pragma once
// Step 4 of the cycle (assistant.hpp): what the vehicle can reach over the horizon, from the state the
// plan starts at (x̄ for tube / guarded, else the measurement).
//   targets  predicted positions under the operator's predicted command (5.3.3), velocity held in its box;
//   E_k      forward reach ellipsoids (Algorithm 2, continuous-time form; Ch. 5), reach methods only —
//            guarded under W: padded by the tube's position set (outer Minkowski sum (6.23)-(6.26));
//   boxes    the exact positions reachable at step k under the input AND velocity boxes
//            (region::reachable_box), padded by the deviation / tube set (Formulation::reach_box_filter).
// Setup (constructor) allocates; update() and targets() are noexcept and allocation-free.
// Internal to the assist module.

#include <optional>
#include <span>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/mpc/formulation.hpp"
#include "safeteleop/mpc/tightening.hpp"
#include "safeteleop/reach/forward.hpp"
#include "safeteleop/region/svm_region.hpp"

namespace safeteleop::assist::detail {

class ObstacleRegistry;

/// The input and velocity boxes of `options` over N steps, for the exact per-axis box reachability
/// (region::reachable_box, region::BrodSvmRegion::set_box_refinement).
[[nodiscard]] region::BoxReachLimits box_reach_limits(const Options& options, int N) noexcept;

class ReachStage {
 public:
  /// `input_set`: Löwner-John ellipsoid of the input box (4.21); `tightening`: the formulation's margins.
  ReachStage(const Options& options, const mpc::Formulation& form, int N,
             const geometry::Ellipsoid3& input_set, const mpc::Tightening& tightening);

  /// Targets of 5.3.3: positions under u_h (k = 0..N-1) from x0, the velocity held in its box (the
  /// input is cut where it would leave it: the plan cannot go faster either). Without this a held
  /// command predicts speeds beyond the box, and targets the vehicle cannot reach give face planes
  /// (5.9) that make the QP infeasible (e.g. a target past an obstacle pair at step k).
  void targets(const Vec6& x0, std::span<const Vec3> u_h) noexcept;
  /// Reach ellipsoids (reach methods; copied into `diag`) and reachable boxes (box filter) from x0.
  void update(const Vec6& x0, Diagnostics& diag) noexcept;

  /// Under a disturbance set the rows come from the nominal x̄ padded by the tube set, which can reach
  /// farther than the vehicle itself: true if no obstacle with a row this cycle (`has_row`, per
  /// registry index) can be reached from the TRUE state x within the horizon under any input in the
  /// box widened by `disturbance_bound` and no velocity cap (exact per-axis boxes).
  [[nodiscard]] bool rows_unreachable_from(const Vec6& x, const ObstacleRegistry& registry,
                                           std::span<const char> has_row,
                                           const Vec3& disturbance_bound) const noexcept;

  [[nodiscard]] bool has_ellipsoids() const noexcept { return forward_.has_value(); }
  [[nodiscard]] bool has_boxes() const noexcept { return box_filter_; }
  [[nodiscard]] std::span<const geometry::Ellipsoid3> ellipsoids() const noexcept { return E_; }
  [[nodiscard]] std::span<const Vec3> predicted() const noexcept { return predicted_; }
  [[nodiscard]] std::span<const Vec3> box_lower() const noexcept { return box_lo_; }
  [[nodiscard]] std::span<const Vec3> box_upper() const noexcept { return box_hi_; }
  /// The input and velocity boxes of the exact box reachability (region::BoxReachLimits).
  [[nodiscard]] const region::BoxReachLimits& limits() const noexcept { return limits_; }

 private:
  int N_ = 0;
  double Ts_ = 0.0;
  Box3 velocity_;
  bool box_filter_ = false;
  const mpc::Tightening* tightening_ = nullptr;  // owned by the Assistant, outlives this stage
  Vec3 input_center_ = Vec3::Zero();
  std::optional<reach::ForwardReach> forward_;
  reach::ForwardReachSets sets_;
  std::vector<geometry::Ellipsoid3> E_;
  std::vector<Vec3> predicted_;
  std::vector<Vec3> box_lo_, box_hi_;
  region::BoxReachLimits limits_;
  std::vector<Vec3> pad_center_;  // guarded under W: tube position set per step (empty: no pad)
  std::vector<Mat3> pad_shape_;
};

}  // namespace safeteleop::assist::detail
