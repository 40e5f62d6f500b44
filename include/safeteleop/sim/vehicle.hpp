#pragma once
// Vehicle models of the closed-loop simulator (Appendix A, Ch. 3 inner loops).
//
// Every vehicle takes the commanded world-frame acceleration a_command_W [m/s^2] (gravity already
// compensated, the `a_d` of Fig. 3.1) and an external disturbance acceleration a_disturbance_W
// [m/s^2] (force / mass, the `w` of (6.1)) and advances its state by `dt` with the command held
// constant (zero-order hold between assistant samples). Internally the physics is integrated with a
// fixed step h = dt / ceil(dt / physics_step) <= physics_step (default 1 ms, i.e. >= 1 kHz):
//   * DoubleIntegratorVehicle: exact discretisation (3.28), p' = v, v' = a_command + a_disturbance.
//   * Omnicopter: rigid body (A.1) with quaternion attitude, 8 bidirectional rotors on the vertices of
//     a cube with the force/torque map (A.6)-(A.7), propeller dynamics (A.17) linearised about hover
//     (A.20)-(A.24) with the alpha_1..4 of (A.19); inner loops of Ch. 3: acceleration PID with gravity
//     compensation (3.15)-(3.17), quaternion attitude P controller (3.21)-(3.23) and angular-rate PID
//     (3.20); allocation by the pseudo-inverse of M_f with rotor thrust limits. Fully actuated: the
//     attitude is held at a set-point independently of the translation.
//   * Quadrotor: X quadrotor, under-actuated: the body z axis tracks a_command + g (tilt), yaw is held;
//     quaternion attitude P + angular-rate P controller, 4x4 mixer with rotor limits, first-order motor
//     lag.
// Rigid bodies are integrated with classical RK4 at the fixed step h, the inner-loop controller runs at
// the same rate (its output is held over each physics step); the quaternion is renormalised after each
// step. The disturbance enters the translational dynamics only (it is not sensed by the inner loop, so
// the closed loop behaves like the double integrator plus w that the robust methods of Ch. 6-7 assume).
//
// Frames: W world (z up), B body; R_WB maps body to world (the R^T of (A.1b)). Units SI.
// Real-time contract: step() is noexcept and allocation-free; it returns a status and never leaves a
// non-finite state. Construction validates the parameters and throws InvalidArgument naming the field.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include <Eigen/Geometry>

#include "safeteleop/core/types.hpp"

namespace safeteleop::sim {

inline constexpr double kStandardGravity = 9.81;  ///< m/s^2

/// Outcome of one Vehicle::step.
enum class StepStatus {
  kOk,              ///< advanced normally
  kRotorSaturated,  ///< advanced, but at least one rotor hit its thrust limit in this step
  kInvalidInput,    ///< dt not finite/positive/<= kMaxStep or a non-finite input: state unchanged
  kDiverged,        ///< the integration produced a non-finite value: state restored to before the step
};

/// Full rigid-body state. For the double integrator q_WB stays identity and w_B zero.
struct RigidBodyState {
  Vec3 p_W = Vec3::Zero();                                   ///< position of the CoG, m
  Vec3 v_W = Vec3::Zero();                                   ///< velocity, m/s
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();  ///< attitude (body to world), unit
  Vec3 w_B = Vec3::Zero();                                   ///< angular rate in body frame, rad/s
};

/// Extension point for vehicle models: public non-virtual step() validates, then calls do_step().
class Vehicle {
 public:
  static constexpr double kMaxStep = 10.0;  ///< s, longest accepted dt of one step() call

  virtual ~Vehicle() = default;
  Vehicle(const Vehicle&) = delete;
  Vehicle& operator=(const Vehicle&) = delete;

  /// Advances by dt [s] holding a_command_W and a_disturbance_W [m/s^2]. Returns kInvalidInput (state
  /// unchanged) for dt not in (0, kMaxStep] or non-finite inputs. noexcept, allocation-free.
  StepStatus step(double dt, const Vec3& a_command_W, const Vec3& a_disturbance_W = Vec3::Zero()) noexcept;

  /// Resets time, state (attitude to the model's set-point, rates and controller memories to zero,
  /// rotors to hover) to the given translational state. Throws InvalidArgument if not finite.
  void reset(const State& initial);

  /// Translational state {p_W, v_W} (what the assistant's double-integrator model describes).
  [[nodiscard]] State state() const noexcept { return {body_.p_W, body_.v_W}; }
  [[nodiscard]] const RigidBodyState& body() const noexcept { return body_; }
  /// Achieved acceleration dv_W/dt at the end of the last step (includes the disturbance), m/s^2.
  [[nodiscard]] const Vec3& acceleration_W() const noexcept { return a_W_; }
  /// Simulated time since the last reset, s.
  [[nodiscard]] double time() const noexcept { return t_; }
  /// Largest internal integration step, s.
  [[nodiscard]] double physics_step() const noexcept { return physics_step_; }
  /// Rotor thrusts [N] (empty for the double integrator).
  [[nodiscard]] virtual std::span<const double> rotor_thrusts() const noexcept { return {}; }
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;

 protected:
  /// Throws InvalidArgument if physics_step is not in (0, 0.002] s (>= 500 Hz).
  explicit Vehicle(double physics_step);
  /// Called by reset() after body_ has been set; re-initialise model-specific state.
  virtual void do_reset() noexcept = 0;

  RigidBodyState body_;
  Vec3 a_W_ = Vec3::Zero();

 private:
  /// Advances by exactly h <= physics_step; sets body_ and a_W_. Returns kOk or kRotorSaturated.
  virtual StepStatus do_step(double h, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept = 0;
  /// Snapshot/restore of the model-specific state, used when a step diverges.
  virtual void save_internal() noexcept = 0;
  virtual void restore_internal() noexcept = 0;

  double physics_step_;
  double t_ = 0.0;
};

// ---------------------------------------------------------------------------------------------
/// Double integrator (3.5)-(3.6), advanced by the exact discretisation (3.28).
class DoubleIntegratorVehicle final : public Vehicle {
 public:
  explicit DoubleIntegratorVehicle(const State& initial = {}, double physics_step = 1e-3);
  [[nodiscard]] std::string_view name() const noexcept override { return "double_integrator"; }

 private:
  void do_reset() noexcept override {}
  StepStatus do_step(double h, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept override;
  void save_internal() noexcept override {}
  void restore_internal() noexcept override {}
};

// ---------------------------------------------------------------------------------------------
/// Parameters of the omnicopter. Mass/inertia are not in the thesis: plausible values for a 0.25 m
/// arm cube-frame vehicle of the class of [35] (see docs/vehicles.md). Gains are *normalised*: the
/// PID gains of (3.16)/(3.20) are K = (m / c2) K_acc and K = (J / c2) K_rate, so that the closed-loop
/// error dynamics read e'' + (|c1| + kp) e' + ki e = 0 (acceleration) and
/// e'' + (|c1| + kd) e' + kp e + ki int e = 0 (rate): kp in 1/s (acc.) or 1/s^2 (rate), etc.
struct OmnicopterParams {
  double mass = 1.5;                      ///< kg
  Vec3 inertia = Vec3(0.03, 0.03, 0.03);  ///< principal moments, kg m^2 (cube: isotropic)
  double arm_length = 0.25;               ///< centre to rotor hub, m
  double drag_ratio = 0.014014;           ///< k_r of (A.7), m
  std::array<double, 4> alpha = {1957.54, 417.57, 1281.51, -144.14};  ///< (A.19)
  double max_rotor_thrust = 8.0;           ///< |f_i| limit, N (bidirectional rotors)
  double gravity = kStandardGravity;       ///< m/s^2
  double physics_step = 1e-3;              ///< s
  Vec3 acc_kp = Vec3::Constant(40.0);      ///< 1/s      (3.16)-(3.17)
  Vec3 acc_ki = Vec3::Zero();              ///< 1/s^2 (0: the compensation is exact)
  Vec3 acc_kd = Vec3::Zero();              ///< 1
  Vec3 attitude_kp = Vec3::Constant(6.0);  ///< 1/s      (3.21)
  Vec3 rate_kp = Vec3::Constant(400.0);    ///< 1/s^2    (3.20)
  Vec3 rate_ki = Vec3::Zero();             ///< 1/s^3
  Vec3 rate_kd = Vec3::Constant(40.0);     ///< 1/s
  Eigen::Quaterniond attitude_setpoint = Eigen::Quaterniond::Identity();  ///< q_d, held

  /// Throws InvalidArgument naming the field ("omnicopter.<field>") and value.
  void validate() const;
};

/// Omnicopter of App. A: 8 rotors at the cube vertices p_i = l s_i / sqrt(3), s_i in {-1,1}^3, thrust
/// directions d_i perpendicular to the arm with components (+-a, +-b, +-c) permuted per rotor,
/// a = 1/2 + 1/sqrt(12), b = 1/2 - 1/sqrt(12), c = 1/sqrt(3) (the surviving constants of (A.8)-(A.9)).
class Omnicopter final : public Vehicle {
 public:
  static constexpr int kRotors = 8;
  using RotorVector = Vec<kRotors>;
  using ForceMap = Mat<6, kRotors>;

  explicit Omnicopter(const OmnicopterParams& params = {}, const State& initial = {});

  [[nodiscard]] std::string_view name() const noexcept override { return "omnicopter"; }
  [[nodiscard]] std::span<const double> rotor_thrusts() const noexcept override {
    return {rotor_.data(), static_cast<std::size_t>(kRotors)};
  }
  [[nodiscard]] const OmnicopterParams& params() const noexcept { return params_; }

  /// M_f of (A.7): [f_B; tau_B] = M_f f_prop. Columns [d_i; p_i x d_i + k_r d_i].
  [[nodiscard]] const ForceMap& force_map() const noexcept { return M_f_; }
  [[nodiscard]] const Mat<3, kRotors>& rotor_positions_B() const noexcept { return P_; }
  [[nodiscard]] const Mat<3, kRotors>& rotor_directions_B() const noexcept { return D_; }
  /// Minimum-norm rotor thrusts for a body wrench, f = M_f^+ w (A.24), each clamped to the limits.
  [[nodiscard]] RotorVector allocate(const Vec6& wrench_B) const noexcept;
  /// Hover thrusts (A.24) and voltages (A.23); linearisation coefficients c1 [1/s], c2 [N/(s V)] of
  /// (A.21)-(A.22), evaluated at the RMS hover thrust (the thesis's symmetric-hover assumption).
  [[nodiscard]] const RotorVector& hover_thrusts() const noexcept { return f_hover_; }
  [[nodiscard]] const RotorVector& hover_voltages() const noexcept { return v_hover_; }
  [[nodiscard]] double c1() const noexcept { return c1_; }
  [[nodiscard]] double c2() const noexcept { return c2_; }

 private:
  using StateVector = Vec<13 + kRotors>;  // p, v, q (w, x, y, z), w_B, f_prop
  void do_reset() noexcept override;
  StepStatus do_step(double h, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept override;
  void save_internal() noexcept override;
  void restore_internal() noexcept override;
  [[nodiscard]] StateVector derivative(const StateVector& x, const RotorVector& u,
                                       const Vec3& a_dist) const noexcept;

  OmnicopterParams params_;
  Mat<3, kRotors> P_, D_;
  ForceMap M_f_;
  Mat<kRotors, 6> M_pinv_;
  Mat3 J_, J_inv_;
  RotorVector f_hover_, v_hover_;
  double c1_ = 0.0, c2_ = 0.0;
  RotorVector rotor_ = RotorVector::Zero();
  Vec3 acc_integral_ = Vec3::Zero(), acc_error_prev_ = Vec3::Zero();
  Vec3 rate_integral_ = Vec3::Zero();
  bool have_prev_ = false;
  // snapshot for divergence recovery
  RotorVector saved_rotor_ = RotorVector::Zero();
  Vec3 saved_acc_integral_ = Vec3::Zero(), saved_rate_integral_ = Vec3::Zero();
};

// ---------------------------------------------------------------------------------------------
/// Parameters of the X quadrotor. Defaults follow the PX4 SITL "iris" model (mass 1.5 kg, inertia
/// diag(0.029125, 0.029125, 0.055225) kg m^2, rotor moment constant 0.016 m), with a symmetric X arm of
/// 0.25 m, a 20 ms first-order motor lag and 0..9 N per rotor (thrust/weight about 2.4).
struct QuadrotorParams {
  double mass = 1.5;                                  ///< kg
  Vec3 inertia = Vec3(0.029125, 0.029125, 0.055225);  ///< kg m^2
  double arm_length = 0.25;                           ///< m, rotors at +-45 deg, +-135 deg
  double drag_ratio = 0.016;                          ///< yaw torque / thrust, m
  double motor_time_constant = 0.02;                  ///< s
  double max_rotor_thrust = 9.0;                      ///< N (min 0)
  double max_tilt = 0.6;                              ///< rad, tilt of the thrust axis
  double gravity = kStandardGravity;                  ///< m/s^2
  double physics_step = 1e-3;                         ///< s
  Vec3 attitude_kp = Vec3(8.0, 8.0, 3.0);             ///< 1/s   (3.21)
  Vec3 rate_kp = Vec3(25.0, 25.0, 10.0);              ///< 1/s   tau = J kp (w_d - w) + w x J w
  double yaw_setpoint = 0.0;                          ///< rad, heading held

  void validate() const;
};

class Quadrotor final : public Vehicle {
 public:
  static constexpr int kRotors = 4;
  using RotorVector = Vec<kRotors>;

  explicit Quadrotor(const QuadrotorParams& params = {}, const State& initial = {});
  [[nodiscard]] std::string_view name() const noexcept override { return "quadrotor"; }
  [[nodiscard]] std::span<const double> rotor_thrusts() const noexcept override {
    return {rotor_.data(), static_cast<std::size_t>(kRotors)};
  }
  [[nodiscard]] const QuadrotorParams& params() const noexcept { return params_; }
  /// [T; tau_B] = mixer * f (collective thrust along body z, body torques).
  [[nodiscard]] const Mat<4, 4>& mixer() const noexcept { return mixer_; }

 private:
  using StateVector = Vec<13 + kRotors>;
  void do_reset() noexcept override;
  StepStatus do_step(double h, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept override;
  void save_internal() noexcept override { saved_rotor_ = rotor_; }
  void restore_internal() noexcept override { rotor_ = saved_rotor_; }
  [[nodiscard]] StateVector derivative(const StateVector& x, const RotorVector& f_cmd,
                                       const Vec3& a_dist) const noexcept;

  QuadrotorParams params_;
  Mat3 J_, J_inv_;
  Mat<4, 4> mixer_, mixer_inv_;
  RotorVector rotor_ = RotorVector::Zero(), saved_rotor_ = RotorVector::Zero();
};

// ---------------------------------------------------------------------------------------------
enum class VehicleModel { kDoubleIntegrator, kOmnicopter, kQuadrotor };

/// Parses "double_integrator" | "omnicopter" | "quadrotor"; throws InvalidArgument naming `field`.
[[nodiscard]] VehicleModel parse_vehicle_model(std::string_view text,
                                               std::string_view field = "vehicle.model");

/// A vehicle of the given model with default parameters, at the given initial state.
[[nodiscard]] std::unique_ptr<Vehicle> make_vehicle(VehicleModel model, const State& initial = {});

}  // namespace safeteleop::sim
