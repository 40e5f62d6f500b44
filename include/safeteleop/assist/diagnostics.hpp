#pragma once
// Diagnostics of the last Assistant::step(): everything a viewer or a log can show. Fixed-capacity
// storage sized by the Assistant's constructor (horizon N, max_obstacles M); step() fills it in place
// without allocation. Index conventions: step k = 1..N for half-spaces, k = 0..N for states and
// ellipsoids, k = 0..N-1 for inputs.

#include <cstdint>
#include <span>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::assist {

/// One row aᵀ p[k] ≤ b − margin of the QP (|a| = 1, p in W [m]); `b` is the nominal offset of the
/// region, `margin` the robust/tube tightening (6.44)/(7.27) subtracted from it.
struct DiagnosticHalfspace {
  Vec3 a = Vec3::UnitX();
  double b = 0.0;
  double margin = 0.0;
  int obstacle_id = -1;  ///< the user's Obstacle::id
};

/// Bits of Diagnostics::notes / Result::notes: why the status is what it is.
enum Note : std::uint32_t {
  kNoteNone = 0,
  kNoteCommandClipped = 1u << 0,    ///< a_operator outside the input box (clipped)
  kNoteCommandInvalid = 1u << 1,    ///< a_operator NaN/Inf
  kNoteStateInvalid = 1u << 2,      ///< state NaN/Inf or beyond ±1e5 m, ±1e3 m/s
  kNoteObstacleInvalid = 1u << 3,   ///< an obstacle had no shape or non-finite data (ignored)
  kNoteObstaclesDropped = 1u << 4,  ///< more obstacles than max_obstacles / registry full (ignored)
  kNoteInsideObstacle = 1u << 5,    ///< the vehicle (or its target) is inside an undesirable set
  kNoteQpInfeasible = 1u << 6,      ///< the QP of this cycle was infeasible
  kNoteDeadline = 1u << 7,          ///< the QP hit its time limit (Options::deadline_us)
  kNoteQpFailed = 1u << 8,          ///< max_iterations / invalid_input / plan failed verification
  kNoteRegistered = 1u << 9,        ///< a new obstacle shape was registered in this cycle (assistant.hpp)
  kNoteOutsideTube = 1u << 10,      ///< tube: x − x̄ ∉ S, nominal reset to the measured state
  kNoteVelocityLimited = 1u << 11,  ///< no row: the command was cut so the next velocity stays in its box
  kNoteTighteningEmpty = 1u << 12,  ///< a tightened velocity/input box is empty at some step (6.44)
  kNoteComfortReleased = 1u << 13,  ///< safety filter: no backup inside the comfort box; full authority
  /// a new shape found no registry slot (every slot held a shape listed this cycle): the obstacle was
  /// ignored (with kNoteObstaclesDropped). Cannot happen in Assistant::step (capacity >= max_obstacles).
  kNoteRegistryFull = 1u << 14,
};

struct DiagnosticCounters {
  std::uint64_t cycles = 0;
  std::uint64_t deadline_misses = 0;  ///< QP time limit hit
  std::uint64_t infeasible = 0;
  std::uint64_t fallback_previous_plan = 0;
  std::uint64_t fallback_previous_region = 0;
  std::uint64_t braking = 0;
  std::uint64_t invalid_input = 0;
};

struct Diagnostics {
  int horizon = 0;                  ///< N
  double Ts = 0.0;                  ///< [s]
  int max_halfspaces_per_step = 0;  ///< M (storage stride)
  Status status = Status::inactive;
  std::uint32_t notes = kNoteNone;
  StageTimes times;
  DiagnosticCounters counters;

  // ---- obstacles ----
  std::vector<int> active_obstacle_ids;  ///< capacity max_obstacles; first active_count valid
  int active_count = 0;

  // ---- half-spaces per step (QP rows as used) ----
  std::vector<DiagnosticHalfspace> halfspaces;  ///< N·M; step k rows at (k−1)·M …
  std::vector<int> halfspace_count;             ///< N; entry k−1 = rows of step k
  [[nodiscard]] std::span<const DiagnosticHalfspace> step_halfspaces(int k) const noexcept {
    const auto first = static_cast<std::size_t>(k - 1) * static_cast<std::size_t>(max_halfspaces_per_step);
    return {halfspaces.data() + first,
            static_cast<std::size_t>(halfspace_count[static_cast<std::size_t>(k - 1)])};
  }

  // ---- plan (nominal for tube/guarded) ----
  bool plan_valid = false;            ///< planned_* hold the plan applied this cycle
  std::vector<Vec3> planned_p;        ///< N+1 [m]
  std::vector<Vec3> planned_v;        ///< N+1 [m/s]
  std::vector<Vec3> planned_u;        ///< N [m/s²]
  Vec6 nominal_state = Vec6::Zero();  ///< x̄[0] the plan starts from (= measured state unless tube)
  double plan_max_violation =
      0.0;  ///< max violation of dynamics-propagated plan vs its constraints [m, m/s, m/s²]

  // ---- sets ----
  bool reach_valid = false;
  std::vector<Vec3> reach_center;  ///< N+1, position reach ellipsoid E(q_k, Q_k) of the vehicle (Ch. 5)
  std::vector<Mat3> reach_shape;
  bool rpi_valid = false;
  std::vector<Vec3> rpi_center;  ///< N+1, position part of the deviation (robust) / mRPI (tube) set
  std::vector<Mat3> rpi_shape;

  // ---- QP ----
  qp::Status qp_status = qp::Status::not_solved;
  int qp_iterations = 0;
  int qp_rows = 0;
  double qp_objective = 0.0;
};

}  // namespace safeteleop::assist
