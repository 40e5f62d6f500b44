#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/operator/hmi.hpp"
#include "safeteleop/operator/human_model.hpp"
#include "safeteleop/operator/operator.hpp"

namespace st = safeteleop;
namespace op = safeteleop::operators;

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

/// Brute-force distance from p to the polyline (dense sampling of every segment).
double brute_distance(const std::vector<st::Vec3>& pts, const st::Vec3& p) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    for (int k = 0; k <= 20000; ++k) {
      const double u = k / 20000.0;
      best = std::min(best, ((1 - u) * pts[i] + u * pts[i + 1] - p).norm());
    }
  }
  return best;
}

struct FlightResult {
  double max_cross_track = 0.0;  // distance to the path while the projection is before its end
  double max_overshoot = 0.0;    // distance to the goal once past the end of the path
  double time_to_goal = -1.0;
  st::State final_state;
  double max_speed = 0.0;
};

/// Unassisted closed loop: the operator flies the exact double integrator (3.28) at 1 kHz.
FlightResult fly(op::Operator& pilot, const op::Path& path, const st::State& x0, double duration) {
  FlightResult r;
  const double dt = 1e-3;
  st::Vec6 x = x0.stacked();
  for (int k = 0; k < static_cast<int>(duration / dt); ++k) {
    const double t = k * dt;
    const st::State s = st::State::from_stacked(x);
    const st::Vec3 a = pilot.command(t, s);
    x = st::DoubleIntegrator::step(x, a, dt);
    if (path.project(x.head<3>()) < path.length() - 1e-9) {
      r.max_cross_track = std::max(r.max_cross_track, path.distance(x.head<3>()));
    } else {
      r.max_overshoot = std::max(r.max_overshoot, path.distance(x.head<3>()));
    }
    r.max_speed = std::max(r.max_speed, x.tail<3>().norm());
    if (pilot.reached_goal() && r.time_to_goal < 0.0) r.time_to_goal = t;
  }
  r.final_state = st::State::from_stacked(x);
  return r;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
TEST(Hmi, VelocityMappingIsADifferentiatorRampInConstantOut) {
  op::HmiOptions o;
  o.gain = 8.0;
  o.sample_time = 0.01;
  op::HmiMapping hmi(o);
  const st::Vec3 slope(0.05, -0.02, 0.01);                        // handle velocity, m/s
  EXPECT_EQ(hmi.map(st::Vec3(0.1, 0.2, 0.3)), st::Vec3::Zero());  // first sample: no history
  for (int k = 1; k < 100; ++k) {
    const st::Vec3 a = hmi.map(st::Vec3(0.1, 0.2, 0.3) + slope * (k * o.sample_time));
    ASSERT_LT((a - o.gain * slope).norm(), 1e-12);  // (3.14): a = k_m dh/dt
  }
  // With the low-pass k_m s / (1 + T_d s) the output converges to the same constant.
  o.filter_time_constant = 0.05;
  op::HmiMapping filtered(o);
  st::Vec3 a = st::Vec3::Zero();
  for (int k = 0; k < 300; ++k) a = filtered.map(slope * (k * o.sample_time));
  EXPECT_LT((a - o.gain * slope).norm(), 1e-9);
  // A constant handle (step held) gives zero acceleration once settled.
  for (int k = 0; k < 300; ++k) a = filtered.map(st::Vec3(1.0, 1.0, 1.0));
  EXPECT_LT(a.norm(), 1e-9);
}

TEST(Hmi, PositionMappingIsProportionalAndBadParametersThrow) {
  op::HmiOptions o;
  o.type = op::HmiMappingType::kPosition;
  o.gain = 2.0;
  op::HmiMapping hmi(o);
  EXPECT_EQ(hmi.map(st::Vec3(0.5, -0.25, 0.0)), st::Vec3(1.0, -0.5, 0.0));
  EXPECT_EQ(hmi.map(st::Vec3(std::nan(""), 0, 0)), st::Vec3::Zero());
  expect_invalid(
      [] {
        op::HmiOptions b;
        b.gain = 0.0;
        op::HmiMapping m(b);
      },
      "hmi.gain");
  expect_invalid(
      [] {
        op::HmiOptions b;
        b.sample_time = -1.0;
        op::HmiMapping m(b);
      },
      "hmi.sample_time");
  expect_invalid(
      [] {
        op::HmiOptions b;
        b.filter_time_constant = std::nan("");
        op::HmiMapping m(b);
      },
      "hmi.filter_time_constant");
}

// ---------------------------------------------------------------------------------------------
TEST(ConstantOperator, AppliesBetweenStartAndStopAndSaturates) {
  op::ConstantOptions c;
  c.acceleration_W = st::Vec3(0.5, -3.0, 0.0);
  c.start_time = 1.0;
  c.stop_time = 2.0;
  op::ConstantOperator pilot(c, op::AccelerationLimits::symmetric(st::Vec3(2.0, 0.5, 2.0)));
  EXPECT_EQ(pilot.command(0.5, {}), st::Vec3::Zero());
  EXPECT_EQ(pilot.command(1.5, {}), st::Vec3(0.5, -0.5, 0.0));  // y saturated to the limit
  EXPECT_EQ(pilot.command(2.5, {}), st::Vec3::Zero());
  EXPECT_EQ(pilot.command(std::nan(""), {}), st::Vec3::Zero());
  EXPECT_FALSE(pilot.reached_goal());
  expect_invalid(
      [&] {
        op::ConstantOptions b = c;
        b.stop_time = 0.5;
        op::ConstantOperator p(b);
      },
      "constant.stop_time");
  expect_invalid(
      [&] {
        op::ConstantOptions b = c;
        b.acceleration_W.x() = INFINITY;
        op::ConstantOperator p(b);
      },
      "constant.acceleration");
  expect_invalid(
      [&] {
        op::ConstantOperator p(c, {st::Vec3(1, 0, 0), st::Vec3(0, 1, 1)});
      },
      "operator.limits.lower");
}

TEST(ConstantOperator, GoalIsLatched) {
  op::Goal g;
  g.enabled = true;
  g.position_W = st::Vec3(1, 0, 0);
  g.tolerance = 0.2;
  op::ConstantOperator pilot(op::ConstantOptions{}, {}, g);
  (void)pilot.command(0.0, st::State{st::Vec3(0, 0, 0), st::Vec3::Zero()});
  EXPECT_FALSE(pilot.reached_goal());
  (void)pilot.command(0.1, st::State{st::Vec3(0.85, 0, 0), st::Vec3::Zero()});
  EXPECT_TRUE(pilot.reached_goal());
  (void)pilot.command(0.2, st::State{st::Vec3(5, 0, 0), st::Vec3::Zero()});
  EXPECT_TRUE(pilot.reached_goal());
  pilot.reset();
  EXPECT_FALSE(pilot.reached_goal());
  expect_invalid(
      [&] {
        op::Goal b = g;
        b.tolerance = 0.0;
        op::ConstantOperator p({}, {}, b);
      },
      "goal.tolerance");
}

TEST(ScriptOperator, InterpolatesPiecewiseLinearly) {
  const std::vector<op::ScriptSample> samples = {{0.0, st::Vec3(0.5, 0, 0)},
                                                 {2.0, st::Vec3(0, 0, 0)},
                                                 {3.0, st::Vec3(0, 1.0, -1.0)},
                                                 {5.0, st::Vec3(0, 0, 0)}};
  op::ScriptOperator pilot(samples);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> U(-1.0, 6.0);
  auto oracle = [&](double t) -> st::Vec3 {
    if (t <= samples.front().t) return samples.front().acceleration_W;
    for (std::size_t i = 0; i + 1 < samples.size(); ++i) {
      if (t < samples[i + 1].t) {
        const double s = (t - samples[i].t) / (samples[i + 1].t - samples[i].t);
        return samples[i].acceleration_W + s * (samples[i + 1].acceleration_W - samples[i].acceleration_W);
      }
    }
    return samples.back().acceleration_W;
  };
  for (int k = 0; k < 2000; ++k) {  // random (non-monotone) times exercise the cursor reset
    const double t = U(rng);
    ASSERT_LT((pilot.command(t, {}) - oracle(t)).norm(), 1e-12) << t;
  }
  for (int k = 0; k <= 600; ++k) {  // increasing times
    const double t = 0.01 * k;
    ASSERT_LT((pilot.command(t, {}) - oracle(t)).norm(), 1e-12) << t;
  }
  expect_invalid([] { op::ScriptOperator p({}); }, "script");
  expect_invalid(
      [] {
        op::ScriptOperator p({{1.0, st::Vec3::Zero()}, {1.0, st::Vec3::Zero()}});
      },
      "script[1].t");
  expect_invalid(
      [] {
        op::ScriptOperator p({{0.0, st::Vec3(std::nan(""), 0, 0)}});
      },
      "script[0].acceleration");
}

// ---------------------------------------------------------------------------------------------
TEST(Path, ProjectionAndDistanceMatchBruteForce) {
  const std::vector<st::Vec3> pts = {st::Vec3(0, 0, 1), st::Vec3(2, 0, 1), st::Vec3(3, 1, 1.5),
                                     st::Vec3(4, 1, 1.5)};
  const op::Path path(pts);
  EXPECT_NEAR(path.length(), 2.0 + std::sqrt(2.25) + 1.0, 1e-12);
  EXPECT_LT((path.point(1.0) - st::Vec3(1, 0, 1)).norm(), 1e-12);
  EXPECT_LT((path.point(100.0) - pts.back()).norm(), 1e-12);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> U(-1.0, 5.0);
  for (int k = 0; k < 100; ++k) {
    const st::Vec3 p(U(rng), U(rng) * 0.5, 1.0 + 0.3 * U(rng));
    EXPECT_NEAR(path.distance(p), brute_distance(pts, p), 1e-3);
  }
  expect_invalid([] { op::Path p({}); }, "path");
  expect_invalid([] { op::Path p({st::Vec3(0, 0, std::nan(""))}); }, "path[0]");
}

// Documented (docs/operator.md): with the default gains, flying the double integrator unassisted,
// the straight 4 m path at 0.8 m/s is followed within 0.01 m cross-track and the goal reached in
// < 7 s with < 0.15 m overshoot past it; the polyline with two 45-degree bends (and remnant noise)
// within 0.15 m cross-track (the preview cuts the corners).
TEST(PursuitOperator, FollowsAStraightPathAndReachesTheGoal) {
  op::PursuitOptions o;
  o.path = {st::Vec3(0, 0, 1), st::Vec3(4, 0, 1)};
  op::PursuitOperator pilot(o, op::AccelerationLimits::symmetric(st::Vec3(2.0, 0.5, 2.0)));
  const FlightResult r = fly(pilot, pilot.path(), st::State{st::Vec3(0, 0, 1), st::Vec3::Zero()}, 12.0);
  EXPECT_TRUE(pilot.reached_goal());
  EXPECT_GT(r.time_to_goal, 3.0);  // it flew at about the desired speed, not faster
  EXPECT_LT(r.time_to_goal, 7.0);
  EXPECT_LT(r.max_cross_track, 0.01);
  EXPECT_LT(r.max_overshoot, 0.15);
  EXPECT_LT((r.final_state.p_W - o.path.back()).norm(), 0.05);  // settles at the goal
  EXPECT_LT(r.final_state.v_W.norm(), 0.05);
  EXPECT_LT(r.max_speed, 1.5 * o.speed);
}

TEST(PursuitOperator, FollowsAPolylineWithRemnantNoiseFromAnOffsetStart) {
  op::PursuitOptions o;
  o.path = {st::Vec3(0, 0, 1), st::Vec3(2, 0, 1), st::Vec3(3, 1, 1.5), st::Vec3(4, 1, 1.5)};
  o.noise_std = 0.005;  // 5 mm of handle: 5 cm/s velocity remnant through k_m
  o.seed = 17;
  op::PursuitOperator pilot(o, op::AccelerationLimits::symmetric(st::Vec3(2.0, 2.0, 2.0)));
  const FlightResult r = fly(pilot, pilot.path(), st::State{st::Vec3(0, 0.05, 1), st::Vec3::Zero()}, 15.0);
  EXPECT_TRUE(pilot.reached_goal());
  EXPECT_LT(r.time_to_goal, 8.5);
  EXPECT_LT(r.max_cross_track, 0.15);  // corner cutting by the far-viewpoint preview (0.13 m measured)
  EXPECT_LT(r.max_overshoot, 0.15);
  EXPECT_LT((r.final_state.p_W - o.path.back()).norm(), 0.1);
}

/// The assistant's stand-in: from t_hold_start to t_hold_end it overrides the operator and brakes the
/// vehicle to rest (as at an obstacle), afterwards it passes the operator's command through.
FlightResult fly_held_back(op::Operator& pilot, const op::Path& path, double t_hold_start, double t_hold_end,
                           double duration) {
  FlightResult r;
  const double dt = 1e-3;
  st::Vec6 x = st::State{path.point(0.0), st::Vec3::Zero()}.stacked();
  for (int k = 0; k < static_cast<int>(duration / dt); ++k) {
    const double t = k * dt;
    const st::Vec3 a_operator = pilot.command(t, st::State::from_stacked(x));
    const bool held = t >= t_hold_start && t < t_hold_end;
    const st::Vec3 a = held ? st::Vec3((-2.0 * x.tail<3>()).cwiseMax(-2.0).cwiseMin(2.0)) : a_operator;
    x = st::DoubleIntegrator::step(x, a, dt);
    if (path.project(x.head<3>()) >= path.length() - 1e-9)
      r.max_overshoot = std::max(r.max_overshoot, path.distance(x.head<3>()));
    if (pilot.reached_goal() && r.time_to_goal < 0.0) r.time_to_goal = t;
  }
  r.final_state = st::State::from_stacked(x);
  return r;
}

// The thesis's operator loop through G_m = k_m s is type 1: velocity the assistant took away stays
// lost (the handle is where it was), so after being held back the model stalls short of its goal.
// The adaptation k_i (human re-centring, docs/operator.md) removes the stall and leaves free flight
// as documented above.
TEST(PursuitOperator, AdaptationResumesTheFlightAfterTheAssistantHeldTheVehicleBack) {
  op::PursuitOptions o;
  o.path = {st::Vec3(0, 0, 1), st::Vec3(4, 0, 1)};
  const auto limits = op::AccelerationLimits::symmetric(st::Vec3(2.0, 0.5, 2.0));
  {
    op::PursuitOperator thesis_model(o, limits);
    const FlightResult r = fly_held_back(thesis_model, thesis_model.path(), 1.5, 3.5, 15.0);
    EXPECT_FALSE(thesis_model.reached_goal());
    EXPECT_GT((r.final_state.p_W - o.path.back()).norm(), 1.0);  // stalled
    EXPECT_LT(r.final_state.v_W.norm(), 0.05);
  }
  o.integral_gain = 0.1;
  o.integral_limit = 2.0;
  {
    op::PursuitOperator adapting(o, limits);
    const FlightResult r = fly_held_back(adapting, adapting.path(), 1.5, 3.5, 15.0);
    EXPECT_TRUE(adapting.reached_goal());
    EXPECT_LT((r.final_state.p_W - o.path.back()).norm(), 0.1);
    EXPECT_LT(r.max_overshoot, 0.3);
  }
  {
    op::PursuitOperator adapting(o, limits);
    const FlightResult r =
        fly(adapting, adapting.path(), st::State{st::Vec3(0, 0, 1), st::Vec3::Zero()}, 12.0);
    EXPECT_TRUE(adapting.reached_goal());
    EXPECT_LT(r.time_to_goal, 7.0);
    EXPECT_LT(r.max_cross_track, 0.01);
    EXPECT_LT(r.max_overshoot, 0.15);
    EXPECT_LT(r.max_speed, 1.5 * o.speed);
  }
}

TEST(PursuitOperator, DeterministicForASeedAndAllocationFree) {
  op::PursuitOptions o;
  o.path = {st::Vec3(0, 0, 1), st::Vec3(4, 0, 1)};
  o.noise_std = 0.01;
  o.seed = 5;
  op::PursuitOperator a(o), b(o);
  o.seed = 6;
  op::PursuitOperator c(o);
  const st::State s{st::Vec3(0.1, 0.0, 1.0), st::Vec3(0.2, 0.0, 0.0)};
  (void)a.command(0.0, s);
  (void)b.command(0.0, s);
  (void)c.command(0.0, s);
  bool differs = false;
  st::testing::AllocationScope scope;
  for (int k = 1; k < 1000; ++k) {
    const st::Vec3 ua = a.command(k * 1e-3, s);
    const st::Vec3 ub = b.command(k * 1e-3, s);
    const st::Vec3 uc = c.command(k * 1e-3, s);
    if (ua != ub) ADD_FAILURE() << "not deterministic at " << k;
    differs = differs || (ua != uc);
    if (!ua.allFinite()) ADD_FAILURE() << "non-finite command";
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(differs);
  a.reset();
  b.reset();
  EXPECT_EQ(a.command(0.0, s), b.command(0.0, s));
}

TEST(PursuitOperator, BadParametersThrowNamingTheField) {
  op::PursuitOptions good;
  good.path = {st::Vec3(0, 0, 1), st::Vec3(4, 0, 1)};
  expect_invalid(
      [&] {
        auto o = good;
        o.path.clear();
        op::PursuitOperator p(o);
      },
      "pursuit.path");
  expect_invalid(
      [&] {
        auto o = good;
        o.speed = 0.0;
        op::PursuitOperator p(o);
      },
      "pursuit.speed");
  expect_invalid(
      [&] {
        auto o = good;
        o.integral_gain = -0.1;
        op::PursuitOperator p(o);
      },
      "pursuit.integral_gain");
  expect_invalid(
      [&] {
        auto o = good;
        o.integral_limit = 0.0;
        op::PursuitOperator p(o);
      },
      "pursuit.integral_limit");
  expect_invalid(
      [&] {
        auto o = good;
        o.nms_damping = -0.1;
        op::PursuitOperator p(o);
      },
      "pursuit.nms_damping");
  expect_invalid(
      [&] {
        auto o = good;
        o.far_lag = std::nan("");
        op::PursuitOperator p(o);
      },
      "pursuit.far_lag");
  expect_invalid(
      [&] {
        auto o = good;
        o.lead_time = 0.2;
        op::PursuitOperator p(o);
      },
      "pursuit.lead_time");
  expect_invalid(
      [&] {
        auto o = good;
        o.sample_time = 0.5;
        op::PursuitOperator p(o);
      },
      "pursuit.sample_time");
  expect_invalid(
      [&] {
        auto o = good;
        o.path[1].y() = INFINITY;
        op::PursuitOperator p(o);
      },
      "path[1]");
}
