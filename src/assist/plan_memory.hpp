#pragma once
// The assistant's memory between cycles, which the fallback ladder (step 8 of the cycle, assistant.hpp)
// and the kept plan of the reach region (step 5) read:
//   the last applied plan       8a: shifted by one step with zero appended, it is feasible again from the
//                               state it predicted (recursive feasibility, Ch. 7 Prop. 1);
//   the last solved constraints 8b: the previous cycle's region, shifted by one step in time (end of
//                               7.2.3), only while it IS the previous cycle's (age 1).
// Setup (constructor) allocates; everything else is noexcept and allocation-free.
// Internal to the assist module.

#include <span>

#include "constraints.hpp"

namespace safeteleop::assist::detail {

class PlanMemory {
 public:
  /// Horizon N, at most M half-spaces per step.
  PlanMemory(int N, int M);

  /// A new cycle: the saved region gets one cycle older.
  void begin_cycle() noexcept {
    if (region_age_ < 1000000) ++region_age_;
  }
  void save_plan(const PlanInputs& u) noexcept {
    plan_ = u;  // same size: no allocation
    plan_valid_ = true;
  }
  /// Saves the constraints of `d` (the ones the saved plan satisfies); age 0.
  void save_region(const mpc::CondensedQpData& d) noexcept;
  /// Forgets plan and region (a cycle that applied neither).
  void forget() noexcept {
    plan_valid_ = false;
    region_valid_ = false;
  }

  [[nodiscard]] bool plan_valid() const noexcept { return plan_valid_; }
  [[nodiscard]] const PlanInputs& plan() const noexcept { return plan_; }
  /// 8a: the saved plan shifted by one step, zero appended (Ch. 7 Prop. 1). Precondition: plan_valid().
  void shifted_plan(PlanInputs& out) const noexcept;
  /// Positions keep_p[0..N] of the plan the region must keep feasible (Formulation::keep_plan_in_region):
  /// the saved plan shifted by one step with zero appended, otherwise maximum braking inside the input
  /// box, from x0 through (3.28).
  void kept_positions(const Vec6& x0, double Ts, const Box3& acceleration,
                      std::span<Vec3> keep_p) const noexcept;

  /// A saved region with at least one row.
  [[nodiscard]] bool region_valid() const noexcept { return region_valid_; }
  /// Cycles since save_region() (1 = saved in the previous cycle).
  [[nodiscard]] int region_age() const noexcept { return region_age_; }
  /// The saved constraints (valid while this object lives and until the next save_region()).
  [[nodiscard]] ConstraintsView region() const noexcept;
  /// 8b: the saved rows into d, shifted by one step: saved step k+1 -> step k, the last step keeps the
  /// saved step N (positions reachable at this step k lie in those reachable at the saved step k+1).
  void shift_region_into(mpc::CondensedQpData& d) const noexcept;

 private:
  int N_ = 0;
  int M_ = 0;
  PlanInputs plan_;
  bool plan_valid_ = false;
  Eigen::Matrix<double, Eigen::Dynamic, 3> A_;
  VecX b_;
  Eigen::VectorXi count_;
  bool region_valid_ = false;
  int region_age_ = 0;
  Vec3 u_lower_ = Vec3::Zero(), u_upper_ = Vec3::Zero(), v_lower_ = Vec3::Zero(), v_upper_ = Vec3::Zero();
  bool terminal_ = false;
};

}  // namespace safeteleop::assist::detail
