#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "alloc_counter.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/sim/disturbance.hpp"
#include "safeteleop/sim/vehicle.hpp"

namespace st = safeteleop;
namespace sim = safeteleop::sim;

namespace {

struct StepMetrics {
  double overshoot = 0.0;      // fraction of the step size
  double settling_time = 0.0;  // s, last exit from the 2 % band
};

/// Step metrics of y(t_k) going from y0 to y1 (independent of the vehicle code).
StepMetrics step_metrics(const std::vector<double>& t, const std::vector<double>& y, double y0, double y1) {
  StepMetrics m;
  const double size = std::abs(y1 - y0);
  const double sign = y1 > y0 ? 1.0 : -1.0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    m.overshoot = std::max(m.overshoot, sign * (y[k] - y1) / size);
    if (std::abs(y[k] - y1) > 0.02 * size) m.settling_time = t[k];
  }
  return m;
}

double attitude_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

/// Records the achieved acceleration of `v` for a step command over `duration` at 1 kHz.
void record_step(sim::Vehicle& v, const st::Vec3& a_cmd, double duration, std::vector<double>& t,
                 std::array<std::vector<double>, 3>& a) {
  const double dt = 1e-3;
  for (int k = 0; k < static_cast<int>(duration / dt); ++k) {
    const sim::StepStatus s = v.step(dt, a_cmd);
    ASSERT_TRUE(s == sim::StepStatus::kOk || s == sim::StepStatus::kRotorSaturated);
    t.push_back(v.time());
    for (int i = 0; i < 3; ++i) a[i].push_back(v.acceleration_W()(i));
  }
}

}  // namespace

TEST(DoubleIntegratorVehicle, MatchesAnalyticSolutionForPiecewiseConstantInput) {
  const st::State x0{st::Vec3(0.1, -0.2, 1.0), st::Vec3(0.5, 0.0, -0.3)};
  sim::DoubleIntegratorVehicle v(x0);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(-2.0, 2.0), Udt(0.001, 0.2);
  st::Vec3 p = x0.p_W, vel = x0.v_W;
  for (int k = 0; k < 200; ++k) {
    const st::Vec3 a(U(rng), U(rng), U(rng)), w(0.1 * U(rng), 0.1 * U(rng), 0.1 * U(rng));
    const double dt = Udt(rng);
    ASSERT_EQ(v.step(dt, a, w), sim::StepStatus::kOk);
    // Oracle: p(t) = p0 + v0 t + (a + w) t^2 / 2 over each held segment.
    p += vel * dt + 0.5 * (a + w) * dt * dt;
    vel += (a + w) * dt;
    ASSERT_LT((v.state().p_W - p).norm(), 1e-9 * (1.0 + p.norm()));
    ASSERT_LT((v.state().v_W - vel).norm(), 1e-9 * (1.0 + vel.norm()));
    ASSERT_TRUE(v.acceleration_W().isApprox(a + w, 1e-14));
  }
}

TEST(DoubleIntegratorVehicle, ConstantInputOverLongHorizon) {
  sim::DoubleIntegratorVehicle v(st::State{st::Vec3::Zero(), st::Vec3(1.0, 0.0, 0.0)});
  const st::Vec3 a(0.3, -0.2, 0.1);
  for (int k = 0; k < 3000; ++k) ASSERT_EQ(v.step(1.0 / 300.0, a), sim::StepStatus::kOk);
  const double T = 10.0;
  EXPECT_NEAR((v.state().p_W - (st::Vec3(1.0, 0.0, 0.0) * T + 0.5 * a * T * T)).norm(), 0.0, 1e-9);
}

TEST(Omnicopter, ForceMapHasFullRankAndCubeGeometry) {
  const sim::Omnicopter v;
  const auto& P = v.rotor_positions_B();
  const auto& D = v.rotor_directions_B();
  for (int i = 0; i < sim::Omnicopter::kRotors; ++i) {
    EXPECT_NEAR(D.col(i).norm(), 1.0, 1e-12);                    // unit thrust direction
    EXPECT_NEAR(D.col(i).dot(P.col(i)), 0.0, 1e-12);             // perpendicular to the arm
    EXPECT_NEAR(P.col(i).norm(), v.params().arm_length, 1e-12);  // on the circumscribed sphere
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(std::abs(P(j, i)), v.params().arm_length / std::sqrt(3.0), 1e-12);
  }
  const Eigen::JacobiSVD<sim::Omnicopter::ForceMap> svd(v.force_map());
  EXPECT_GT(svd.singularValues()(5), 0.1);
  // Hover thrusts within limits and producing exactly m g up.
  st::Vec6 w = v.force_map() * v.hover_thrusts();
  EXPECT_NEAR(w(2), v.params().mass * v.params().gravity, 1e-9);
  EXPECT_NEAR(w.head<2>().norm() + w.tail<3>().norm(), 0.0, 1e-9);
  EXPECT_LT(v.c1(), 0.0);
  EXPECT_GT(v.c2(), 0.0);
}

TEST(Omnicopter, AllocationReproducesCommandedWrenchWithMinimumNorm) {
  const sim::Omnicopter v;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const Eigen::FullPivLU<sim::Omnicopter::ForceMap> lu(v.force_map());
  const Eigen::MatrixXd N = lu.kernel();
  ASSERT_EQ(N.cols(), 2);
  for (int k = 0; k < 1000; ++k) {
    st::Vec6 w = v.force_map() * v.hover_thrusts();  // around hover: +-2 N, +-0.2 N m
    for (int i = 0; i < 3; ++i) w(i) += 2.0 * U(rng);
    for (int i = 3; i < 6; ++i) w(i) += 0.2 * U(rng);
    const sim::Omnicopter::RotorVector f = v.allocate(w);
    ASSERT_LT(f.cwiseAbs().maxCoeff(), v.params().max_rotor_thrust);  // feasible for these wrenches
    ASSERT_LT((v.force_map() * f - w).norm(), 1e-9 * (1.0 + w.norm()));
    // Minimum norm: orthogonal to the null space of M_f (any other solution f + N z is longer).
    ASSERT_LT((N.transpose() * f).norm(), 1e-9 * (1.0 + f.norm()));
  }
}

TEST(Omnicopter, HoverHoldsWithGravity) {
  const st::State x0{st::Vec3(0.0, 0.0, 1.0), st::Vec3::Zero()};
  sim::Omnicopter v({}, x0);
  for (int k = 0; k < 10000; ++k) ASSERT_EQ(v.step(1e-3, st::Vec3::Zero()), sim::StepStatus::kOk);
  EXPECT_LT((v.state().p_W - x0.p_W).norm(), 1e-6);
  EXPECT_LT(v.state().v_W.norm(), 1e-6);
  EXPECT_LT(attitude_angle(v.body().q_WB, Eigen::Quaterniond::Identity()), 1e-6);
}

// Documented step response (docs/vehicles.md): settling (2 %) <= 0.15 s, overshoot <= 3 %.
TEST(Omnicopter, TracksStepAccelerationWithinSettlingTimeAndOvershoot) {
  sim::Omnicopter v({}, st::State{st::Vec3(0, 0, 1), st::Vec3::Zero()});
  const st::Vec3 a_cmd(1.0, -0.5, 0.8);
  std::vector<double> t;
  std::array<std::vector<double>, 3> a;
  record_step(v, a_cmd, 2.0, t, a);
  for (int i = 0; i < 3; ++i) {
    const StepMetrics m = step_metrics(t, a[i], 0.0, a_cmd(i));
    EXPECT_LE(m.settling_time, 0.15) << "axis " << i;
    EXPECT_LE(m.overshoot, 0.03) << "axis " << i;
    EXPECT_NEAR(a[i].back(), a_cmd(i), 1e-3 * std::abs(a_cmd(i)));
  }
}

// Fully actuated: translation with the attitude held at its set-point (here a tilted one). Oracle: the
// double integrator driven by the command through the first-order lag 1 / (1 + tau s) that the
// acceleration loop should realise, tau = 1 / (kp + |c1|) (docs/vehicles.md).
TEST(Omnicopter, TracksTranslationWithAttitudeHeld) {
  sim::OmnicopterParams params;
  params.attitude_setpoint = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, st::Vec3(1, 2, 3).normalized()));
  const st::State x0{st::Vec3(0, 0, 1), st::Vec3::Zero()};
  sim::Omnicopter v(params, x0);
  const double tau = 1.0 / (params.acc_kp.x() + std::abs(v.c1()));
  const double h = 1e-3, decay = std::exp(-h / tau);
  sim::DoubleIntegratorVehicle oracle(x0);
  st::Vec3 a_lagged = st::Vec3::Zero();
  double max_angle = 0.0, max_position_error = 0.0, max_lag_error = 0.0;
  for (int k = 0; k < 8000; ++k) {
    const double t = h * k;
    const st::Vec3 a(1.5 * std::sin(1.3 * t), 1.0 * std::sin(0.7 * t), 0.8 * std::sin(2.1 * t));
    ASSERT_EQ(v.step(h, a), sim::StepStatus::kOk);
    const st::Vec3 a_prev = a_lagged;
    a_lagged = decay * a_lagged + (1.0 - decay) * a;
    ASSERT_EQ(oracle.step(h, 0.5 * (a_prev + a_lagged)), sim::StepStatus::kOk);
    max_angle = std::max(max_angle, attitude_angle(v.body().q_WB, params.attitude_setpoint));
    max_position_error = std::max(max_position_error, (v.state().p_W - oracle.state().p_W).norm());
    max_lag_error = std::max(max_lag_error, (v.acceleration_W() - a_lagged).norm());
  }
  EXPECT_LT(max_angle, 1e-6);                       // attitude independent of the translation
  EXPECT_LT(max_lag_error, 2e-3);                   // acceleration loop = first-order lag tau
  EXPECT_LT(max_position_error, 2e-3);              // so the position follows the lagged double integrator
  EXPECT_GT((v.state().p_W - x0.p_W).norm(), 1.0);  // it did move
}

TEST(Quadrotor, HoverHoldsWithGravityAndYaw) {
  sim::QuadrotorParams params;
  params.yaw_setpoint = 0.7;
  const st::State x0{st::Vec3(1.0, 2.0, 1.0), st::Vec3::Zero()};
  sim::Quadrotor v(params, x0);
  for (int k = 0; k < 10000; ++k) ASSERT_EQ(v.step(1e-3, st::Vec3::Zero()), sim::StepStatus::kOk);
  EXPECT_LT((v.state().p_W - x0.p_W).norm(), 1e-6);
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(0.7, st::Vec3::UnitZ()));
  EXPECT_LT(attitude_angle(v.body().q_WB, yaw), 1e-6);
}

// Documented step response (docs/vehicles.md): horizontal settling (2 %) <= 0.8 s, vertical <= 0.25 s,
// overshoot <= 10 %; the thrust axis ends along a_cmd + g and the yaw is held.
TEST(Quadrotor, TracksStepAccelerationByTiltingWithinSettlingTimeAndOvershoot) {
  sim::Quadrotor v({}, st::State{st::Vec3(0, 0, 1), st::Vec3::Zero()});
  const st::Vec3 a_cmd(1.0, -0.5, 0.8);
  std::vector<double> t;
  std::array<std::vector<double>, 3> a;
  record_step(v, a_cmd, 3.0, t, a);
  for (int i = 0; i < 3; ++i) {
    const StepMetrics m = step_metrics(t, a[i], 0.0, a_cmd(i));
    EXPECT_LE(m.settling_time, i < 2 ? 0.8 : 0.25) << "axis " << i;
    EXPECT_LE(m.overshoot, 0.10) << "axis " << i;
    EXPECT_NEAR(a[i].back(), a_cmd(i), 1e-3);
  }
  const st::Vec3 b3 = v.body().q_WB * st::Vec3::UnitZ();
  const st::Vec3 expected = (a_cmd + st::Vec3(0, 0, v.params().gravity)).normalized();
  EXPECT_LT((b3 - expected).norm(), 1e-4);
  // Heading held: the body y axis stays perpendicular to the heading x_c = (cos psi, sin psi, 0), psi = 0.
  const st::Vec3 b2 = v.body().q_WB * st::Vec3::UnitY();
  EXPECT_NEAR(b2.x(), 0.0, 1e-4);
}

TEST(Vehicles, AttitudeStaysNormalisedUnderRandomCommands) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (auto model : {sim::VehicleModel::kDoubleIntegrator, sim::VehicleModel::kOmnicopter,
                     sim::VehicleModel::kQuadrotor}) {
    auto v = sim::make_vehicle(model, st::State{st::Vec3(0, 0, 1), st::Vec3::Zero()});
    for (int k = 0; k < 600; ++k) {  // 20 s at 30 Hz, random commands
      const st::Vec3 a(U(rng), U(rng), U(rng));
      const sim::StepStatus s = v->step(1.0 / 30.0, a, 0.2 * st::Vec3(U(rng), U(rng), U(rng)));
      ASSERT_TRUE(s == sim::StepStatus::kOk || s == sim::StepStatus::kRotorSaturated) << v->name();
      ASSERT_NEAR(v->body().q_WB.norm(), 1.0, 1e-12) << v->name();
      ASSERT_TRUE(v->state().p_W.allFinite());
    }
  }
}

TEST(Vehicles, ZeroOrderHoldSubstepsAreIndependentOfTheCallRate) {
  // step(0.1) with the command held must equal ten step(0.01): both integrate 100 steps of 1 ms.
  for (auto model : {sim::VehicleModel::kOmnicopter, sim::VehicleModel::kQuadrotor}) {
    auto a = sim::make_vehicle(model);
    auto b = sim::make_vehicle(model);
    const st::Vec3 cmd(0.7, -0.3, 0.4);
    ASSERT_NE(a->step(0.1, cmd), sim::StepStatus::kInvalidInput);
    for (int k = 0; k < 10; ++k) ASSERT_NE(b->step(0.01, cmd), sim::StepStatus::kInvalidInput);
    EXPECT_LT((a->state().p_W - b->state().p_W).norm(), 1e-12) << a->name();
    EXPECT_LT((a->body().w_B - b->body().w_B).norm(), 1e-10) << a->name();
    EXPECT_NEAR(a->time(), b->time(), 1e-12);
  }
}

TEST(Vehicles, StepIsAllocationFree) {
  for (auto model : {sim::VehicleModel::kDoubleIntegrator, sim::VehicleModel::kOmnicopter,
                     sim::VehicleModel::kQuadrotor}) {
    auto v = sim::make_vehicle(model);
    st::testing::AllocationScope scope;
    for (int k = 0; k < 100; ++k) (void)v->step(1.0 / 30.0, st::Vec3(0.5, 0.1, -0.2), st::Vec3(0.01, 0, 0));
    EXPECT_EQ(scope.allocations(), 0u) << v->name();
  }
}

TEST(Vehicles, InvalidInputLeavesStateUnchanged) {
  for (auto model : {sim::VehicleModel::kDoubleIntegrator, sim::VehicleModel::kOmnicopter,
                     sim::VehicleModel::kQuadrotor}) {
    auto v = sim::make_vehicle(model, st::State{st::Vec3(1, 2, 3), st::Vec3(0.1, 0, 0)});
    const st::Vec3 nan_vec(std::nan(""), 0.0, 0.0);
    EXPECT_EQ(v->step(0.0, st::Vec3::Zero()), sim::StepStatus::kInvalidInput);
    EXPECT_EQ(v->step(-1.0, st::Vec3::Zero()), sim::StepStatus::kInvalidInput);
    EXPECT_EQ(v->step(std::nan(""), st::Vec3::Zero()), sim::StepStatus::kInvalidInput);
    EXPECT_EQ(v->step(100.0, st::Vec3::Zero()), sim::StepStatus::kInvalidInput);
    EXPECT_EQ(v->step(0.01, nan_vec), sim::StepStatus::kInvalidInput);
    EXPECT_EQ(v->step(0.01, st::Vec3::Zero(), nan_vec), sim::StepStatus::kInvalidInput);
    EXPECT_EQ(v->state().p_W, st::Vec3(1, 2, 3));
    EXPECT_EQ(v->time(), 0.0);
  }
}

namespace {
template <typename F>
void expect_invalid(F&& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no exception for " << field;
  } catch (const st::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Vehicles, BadParametersThrowNamingTheField) {
  expect_invalid([] { sim::DoubleIntegratorVehicle v({}, 0.01); }, "physics_step");
  expect_invalid(
      [] {
        sim::DoubleIntegratorVehicle v(st::State{st::Vec3(std::nan(""), 0, 0), {}});
      },
      "initial.position");
  expect_invalid(
      [] {
        sim::OmnicopterParams p;
        p.mass = -1.0;
        sim::Omnicopter v(p);
      },
      "omnicopter.mass");
  expect_invalid(
      [] {
        sim::OmnicopterParams p;
        p.inertia.x() = 0.0;
        sim::Omnicopter v(p);
      },
      "omnicopter.inertia");
  expect_invalid(
      [] {
        sim::OmnicopterParams p;
        p.max_rotor_thrust = 0.5;
        sim::Omnicopter v(p);
      },
      "omnicopter.max_rotor_thrust");
  expect_invalid(
      [] {
        sim::OmnicopterParams p;
        p.alpha[0] = std::nan("");
        sim::Omnicopter v(p);
      },
      "omnicopter.alpha[0]");
  expect_invalid(
      [] {
        sim::OmnicopterParams p;
        p.attitude_setpoint.coeffs() *= 2.0;
        sim::Omnicopter v(p);
      },
      "omnicopter.attitude_setpoint");
  expect_invalid(
      [] {
        sim::QuadrotorParams p;
        p.motor_time_constant = 0.0;
        sim::Quadrotor v(p);
      },
      "quadrotor.motor_time_constant");
  expect_invalid(
      [] {
        sim::QuadrotorParams p;
        p.max_rotor_thrust = 3.0;
        sim::Quadrotor v(p);
      },
      "quadrotor.max_rotor_thrust");
  expect_invalid(
      [] {
        sim::QuadrotorParams p;
        p.max_tilt = 2.0;
        sim::Quadrotor v(p);
      },
      "quadrotor.max_tilt");
  expect_invalid([] { (void)sim::parse_vehicle_model("hexacopter"); }, "vehicle.model");
  EXPECT_EQ(sim::parse_vehicle_model("quadrotor"), sim::VehicleModel::kQuadrotor);
}

TEST(Vehicles, DeterministicForASeedWithRandomDisturbance) {
  auto run = [](std::uint64_t seed) {
    sim::DisturbanceOptions o;
    o.model = sim::DisturbanceModel::kRandom;
    o.set = st::geometry::Ellipsoid3(st::Vec3::Zero(), st::Vec3(0.75, 0.19, 1.47).asDiagonal());
    o.seed = seed;
    sim::Disturbance w(o);
    sim::Quadrotor v;
    for (int k = 0; k < 300; ++k) {
      (void)v.step(1.0 / 30.0, st::Vec3(0.3, 0.0, 0.0), w.sample(v.time(), v.state()));
    }
    return v.state().stacked();
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_GT((run(7) - run(8)).norm(), 1e-6);
}
