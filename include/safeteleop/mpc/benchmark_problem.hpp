#pragma once
// The closed-loop benchmark sequence of issue 3: K cycles (default 1000) of the condensed MPC QP
// (condensed.hpp) of a vehicle teleoperated along a weaving path through a seeded field of box
// obstacles. Deterministic for a given seed (own uniform generator on std::mt19937_64 raw output).
//
// Defaults: N = 50, Ts = 1/30 s (1.67 s horizon), input box ±[2, 0.5, 2] m/s², velocity box
// ±[1.5, 0.5, 1.5] m/s (Ch. 5/6 limits), R = I. Cases: easy() = 4 half-spaces per step;
// hard() = 10 per step, terminal v[N] = 0 (7.3c), weights falling 1000 → 1 (7.4), and an operator who
// pushes: it asks for 3 m/s forward (twice the velocity box), tracks the path with a stiff PD (gain
// 10) plus a seeded height offset of up to ±0.6 m, and the planes are placed along the previous
// cycle's plan. Over the 1000 closed-loop cycles of seed 1 its solutions have 54 active constraints
// (median; min 14, max 69): the forward velocity row at its bound for ~20 stages, the input bounds
// of the braking tail in x and z (~33), the 3 terminal rows; half-spaces are rarely active.
//
// World: boxes (already inflated by the vehicle radius) standing on the floor (z from 0 to 0.6…2 m)
// on both sides of the path y = 0.25 sin(2πx/6), z = 1 + 0.15 sin(2πx/9), with 0.35…0.9 m lateral
// clearance. Operator: holds the cruise speed along +x (1.2 m/s) and tracks the path plus a slowly
// varying seeded lateral offset (PD); its command is held constant over the horizon (as the thesis).
//
// Half-spaces of step k: for the M obstacles nearest to p_ref[k], the SVM-type plane through the
// obstacle point nearest to p_ref[k] with normal towards p_ref[k] (a supporting plane of the
// obstacle). p_ref are the positions of the reference plan, reference_plan():
//  - the braking plan from the cycle's state (u = clip(−v/Ts) per axis), which satisfies the input
//    box, the velocity box and v[N] = 0. A plane whose slack at p_ref[k] would be below `min_margin`
//    (p_ref close to or inside an obstacle) is moved to slack = min_margin;
//  - or, with planes_at_previous_plan after advance_with_plan(plan), that plan shifted by one step
//    (its inputs 1 … N−1 from the new state, then one braking step u = clip(−v/Ts)). It satisfies
//    the boxes and v[N] = 0 because the previous plan did (v[N−1] = 0 already, the braking step
//    keeps it). The plane is the supporting plane itself (slack at p_ref = distance ≥ 0, not moved
//    by the margin, so a plan pressing an obstacle cannot creep into it); a reference on a face (the
//    previous plan pressed it) gets that face's plane.
// So every cycle is feasible by construction: the reference plan satisfies every constraint (for
// the terminal constraint this needs N·Ts ≥ max_i v_max,i/u_max,i + Ts, checked by validate()).
//
// Closed loop: advance(u) applies the first input of the solver's plan; advance() (no solver) applies
// the operator command clipped to the input box and so that v stays in the velocity box. Either way
// the applied input is clipped like that, so the state always satisfies the velocity box. The
// generator does not depend on any solver.

#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/mpc/condensed.hpp"

namespace safeteleop::mpc {

struct BenchmarkProblemOptions {
  int horizon = 50;                     ///< N
  double Ts = 1.0 / 30.0;               ///< s
  int halfspaces_per_step = 4;          ///< M (nearest obstacles per step)
  bool terminal_zero_velocity = false;  ///< (7.3c)
  bool falling_weights = false;         ///< (7.4) 1000 → 1, else R = I
  int cycles = 1000;                    ///< K
  std::uint64_t seed = 1;
  Vec3 input_max = Vec3(2.0, 0.5, 2.0);     ///< m/s², box ±input_max
  Vec3 velocity_max = Vec3(1.5, 0.5, 1.5);  ///< m/s, box ±velocity_max
  double cruise_speed = 1.2;            ///< operator's wanted forward speed, m/s (may exceed velocity_max.x)
  double min_margin = 0.05;             ///< m, minimum slack of the braking plan on every plane
  double operator_gain = 3.0;           ///< 1/s², P gain of the operator on the path error in y and z
  double operator_height_offset = 0.0;  ///< m, seeded height offset target in ±this (new every 30 cycles)
  /// Planes along the previous cycle's plan shifted by one step (after advance_with_plan()), not
  /// along the braking plan.
  bool planes_at_previous_plan = false;

  [[nodiscard]] static BenchmarkProblemOptions easy();
  [[nodiscard]] static BenchmarkProblemOptions hard();
  void validate() const;  ///< throws InvalidArgument naming the field
};

/// Axis-aligned box obstacle [lower, upper] (world frame, m).
struct BoxObstacle {
  Vec3 lower;
  Vec3 upper;
};

class BenchmarkSequence {
 public:
  /// Generates the world (allocates) and builds the QP of cycle 0.
  explicit BenchmarkSequence(const BenchmarkProblemOptions& options);

  [[nodiscard]] const BenchmarkProblemOptions& options() const noexcept { return options_; }
  [[nodiscard]] int cycle() const noexcept { return cycle_; }
  [[nodiscard]] bool done() const noexcept { return cycle_ >= options_.cycles; }
  [[nodiscard]] const State& state() const noexcept { return state_; }
  [[nodiscard]] const Vec3& operator_command() const noexcept { return operator_command_; }
  [[nodiscard]] const std::vector<BoxObstacle>& obstacles() const noexcept { return obstacles_; }

  /// The condensed QP of the current cycle (already built).
  [[nodiscard]] const CondensedDoubleIntegratorQp& qp() const noexcept { return qp_; }
  [[nodiscard]] const qp::LtiChainProblem& chain() const noexcept { return qp_.chain(); }
  /// The reference plan of the current cycle (3×N): the braking plan, or the shifted previous plan
  /// (see above) — a feasible point of the QP by construction.
  [[nodiscard]] const Eigen::Matrix<double, 3, Eigen::Dynamic>& reference_plan() const noexcept {
    return reference_plan_;
  }

  /// Next cycle, applying `first_input` (the solver's u[0]), clipped as described above.
  void advance(const Vec3& first_input);
  /// Next cycle, applying the first input of the solver's whole plan (3N inputs, a solved, hence
  /// feasible, plan). With planes_at_previous_plan the next cycle's planes are placed along it.
  void advance_with_plan(const Eigen::Ref<const VecX>& plan);
  /// Next cycle without a solver: applies the clipped operator command.
  void advance();

 private:
  void build_cycle();
  void apply(const Vec3& u);
  [[nodiscard]] double uniform() noexcept;

  BenchmarkProblemOptions options_;
  std::mt19937_64 rng_;
  std::vector<BoxObstacle> obstacles_;  // sorted by lower.x
  CondensedDoubleIntegratorQp qp_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> reference_plan_;
  State state_;
  Vec3 operator_command_ = Vec3::Zero();
  double lateral_offset_ = 0.0;  // slowly varying operator offset (m)
  double lateral_offset_target_ = 0.0;
  double height_offset_ = 0.0;  // slowly varying operator height offset (m)
  double height_offset_target_ = 0.0;
  Eigen::Matrix<double, 3, Eigen::Dynamic> previous_plan_;
  bool has_plan_ = false;
  int cycle_ = 0;
  std::vector<std::pair<double, int>> candidates_;
};

}  // namespace safeteleop::mpc
