#pragma once
// Constraint assembly (end of step 5 of the cycle, assistant.hpp) and the checks every plan passes:
//   assemble_rows        the region's rows of present obstacles, tightened by (6.44) / (7.27), into the
//                        condensed QP's half-space block, M rows per step at most;
//   assemble_boxes       the input box tightened by K S (7.27), the velocity box (per-step margins are
//                        fixed at construction in CondensedQpData::velocity_margin);
//   limited_command      the command with only the velocity limit of the next sample kept (step 6);
//   plan_violation       a plan simulated through (3.28) against a set of constraints: the independent
//                        check of every QP answer and of the fallback plans (steps 7, 8);
//   braking_command      maximum braking inside the input box (steps 1, 6, 8c).
// All noexcept and allocation-free. Internal to the assist module.

#include <cstdint>
#include <span>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/mpc/condensed.hpp"
#include "safeteleop/mpc/tightening.hpp"
#include "safeteleop/region/halfspace_set.hpp"

namespace safeteleop::assist::detail {

class ObstacleRegistry;

/// Inputs of a plan, one column per step k = 0..N-1 [m/s²].
using PlanInputs = Eigen::Matrix<double, 3, Eigen::Dynamic>;

/// Clip to the box.
[[nodiscard]] inline Vec3 clip(const Vec3& a, const Box3& box) noexcept {
  return a.cwiseMax(box.lower).cwiseMin(box.upper);
}
/// Maximum braking inside the input box: the acceleration that stops each axis as fast as allowed
/// without reversing within one period (zero, clipped, for a non-finite velocity).
[[nodiscard]] inline Vec3 braking_command(const Vec3& v, double Ts, const Box3& acceleration) noexcept {
  if (!v.allFinite()) return clip(Vec3::Zero(), acceleration);
  return clip(-v / Ts, acceleration);
}

/// Which constraints a plan is checked against: the current QP data or a saved copy (PlanMemory).
struct ConstraintsView {
  const Eigen::Matrix<double, Eigen::Dynamic, 3>* A = nullptr;  ///< (N·M)×3, step k+1 rows at k·M
  const VecX* b = nullptr;
  const Eigen::VectorXi* count = nullptr;  ///< rows per step
  Vec3 u_lower = Vec3::Zero(), u_upper = Vec3::Zero();
  Vec3 v_lower = Vec3::Zero(), v_upper = Vec3::Zero();
  bool terminal = false;  ///< (7.3c) v[N] = 0 instead of the velocity box at the last step
  bool first_input_box = false;
  Vec3 u0_lower = Vec3::Zero(), u0_upper = Vec3::Zero();  ///< u[0]'s own box when first_input_box
};
/// The constraints of `d` as they are now.
[[nodiscard]] ConstraintsView constraints_of(const mpc::CondensedQpData& d) noexcept;

/// Simulates `u` from x0 through (3.28) into sim_p / sim_v (size N + 1) and returns the largest
/// violation of the plan against `c` [m, m/s, m/s²]: inputs in their box (u[0] in its own box if
/// set), velocities in the box shrunk by the per-step `velocity_margin` (3×N; or v[N] = 0), positions
/// in the half-spaces of each step (M rows per step of storage). 1e300 if the result is not finite.
[[nodiscard]] double plan_violation(const Vec6& x0, const PlanInputs& u, const ConstraintsView& c,
                                    const Eigen::Matrix<double, 3, Eigen::Dynamic>& velocity_margin,
                                    double Ts, int M, std::span<Vec3> sim_p, std::span<Vec3> sim_v) noexcept;

struct AssembledRows {
  int total = 0;            ///< rows over all steps
  bool moving_row = false;  ///< a moving obstacle has a row this cycle
};
/// Rows of present obstacles of `regions` (step k = 1..N) into d's half-space block: offset b minus
/// tightening.row_margin(a, k), at most M per step (extra rows dropped); also into diag.halfspaces.
/// has_row (per registry index, cleared first): obstacles with a row in `regions`.
AssembledRows assemble_rows(const region::StepRegions& regions, const ObstacleRegistry& registry,
                            const mpc::Tightening& tightening, int M, mpc::CondensedQpData& d,
                            Diagnostics& diag, std::span<char> has_row) noexcept;
/// The user ids of the first `used` input obstacles that have a row (diag.active_obstacle_ids, active_count).
void record_active_obstacles(const ObstacleRegistry& registry, int used, std::span<const Obstacle> obstacles,
                             std::span<const char> has_row, Diagnostics& diag) noexcept;
/// Input box tightened by the tube's input margin (7.27), velocity box, no first-input box.
void assemble_boxes(const Options& options, const mpc::Tightening& tightening,
                    mpc::CondensedQpData& d) noexcept;
/// Step 6: per axis the smallest change of a_h that keeps v in the velocity box of d (shrunk by the
/// margin of step 1) at the next sample, clipped to the input box. The tightened box is invariant under
/// zero input, so this is the minimal change that keeps the limit.
[[nodiscard]] Vec3 limited_command(const Vec3& a_h, const Vec3& v, const mpc::CondensedQpData& d, double Ts,
                                   const Box3& acceleration) noexcept;

}  // namespace safeteleop::assist::detail
