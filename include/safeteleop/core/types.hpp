#pragma once
// Fixed-size linear-algebra vocabulary of the project (SI units, z-up world frame W).

#include <Eigen/Core>

namespace safeteleop {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat63 = Eigen::Matrix<double, 6, 3>;
using Mat36 = Eigen::Matrix<double, 3, 6>;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;
template <int R, int C = R>
using Mat = Eigen::Matrix<double, R, C>;

/// State of a translational double integrator, x = [p_W; v_W] (3.28).
struct State {
  Vec3 p_W = Vec3::Zero();  ///< position in the world frame, m
  Vec3 v_W = Vec3::Zero();  ///< velocity in the world frame, m/s

  [[nodiscard]] Vec6 stacked() const noexcept {
    Vec6 x;
    x << p_W, v_W;
    return x;
  }
  [[nodiscard]] static State from_stacked(const Vec6& x) noexcept { return {x.head<3>(), x.tail<3>()}; }
};

}  // namespace safeteleop
