#pragma once
// Translational double integrator of the inner-loop-controlled multirotor (3.5)-(3.6) and its
// exact zero-order-hold discretisation (3.28):
//   x[k+1] = A_d x[k] + B_d u[k] + D_d w[k],  A_d = [I, Ts I; 0, I],  B_d = D_d = [Ts^2/2 I; Ts I].

#include "safeteleop/core/types.hpp"

namespace safeteleop {

struct DoubleIntegrator {
  /// Continuous-time matrices: x' = A x + B u.
  [[nodiscard]] static Mat6 A() noexcept {
    Mat6 a = Mat6::Zero();
    a.topRightCorner<3, 3>().setIdentity();
    return a;
  }
  [[nodiscard]] static Mat63 B() noexcept {
    Mat63 b = Mat63::Zero();
    b.bottomRows<3>().setIdentity();
    return b;
  }
  /// (3.28) A_d for sample time Ts [s].
  [[nodiscard]] static Mat6 A_d(double Ts) noexcept {
    Mat6 a = Mat6::Identity();
    a.topRightCorner<3, 3>() = Ts * Mat3::Identity();
    return a;
  }
  /// (3.28) B_d for sample time Ts [s]; also D_d, the disturbance enters like the input.
  [[nodiscard]] static Mat63 B_d(double Ts) noexcept {
    Mat63 b;
    b.topRows<3>() = 0.5 * Ts * Ts * Mat3::Identity();
    b.bottomRows<3>() = Ts * Mat3::Identity();
    return b;
  }
  /// Exact propagation of x over Ts with constant input u.
  [[nodiscard]] static Vec6 step(const Vec6& x, const Vec3& u, double Ts) noexcept {
    return A_d(Ts) * x + B_d(Ts) * u;
  }
};

}  // namespace safeteleop
