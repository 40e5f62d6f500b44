// "Out of the way" (issue 13, docs/methods.md): no correction while the pilot's command is safe, and
// no collision with an obstacle the vehicle can escape. Each test checks a property against an
// independent computation (exact per-axis arithmetic, exact distances, re-simulated plans).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "closed_loop.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/reach/forward.hpp"

namespace safeteleop::assist {
namespace {

using testing::Scene;

constexpr Method kAssisted[] = {Method::svm,      Method::brod, Method::reach,  Method::robust,
                                Method::terminal, Method::tube, Method::guarded};

using testing::at;

// Item 1: with nothing in reach the command passes through exactly; the velocity limit is enforced
// only as far as it binds at the next sample, by the minimal per-axis change.
// (svm is the Ch. 4 baseline as written: it constrains every obstacle, reachable or not.)
TEST(OutOfTheWay, FreeSpaceCommandPassesThroughExceptTheNextSampleVelocityLimit) {
  Scene scene;
  scene.add_box(Vec3(40.0, -1.0, -1.0), Vec3(41.0, 1.0, 1.0));  // far out of reach
  for (const Method m : kAssisted) {
    if (m == Method::svm) continue;
    Options o;
    o.method = m;
    Assistant assistant(o);
    assistant.prepare(scene.obstacles);
    const double Ts = 1.0 / o.rate;
    State s = at(Vec3::Zero());
    const Vec3 a_operator(1.1, 0.3, -0.2);  // held: x reaches 1.5 m/s at 1.36 s, y 0.5 at 1.67 s
    int limited = 0, passed = 0;
    for (int cycle = 0; cycle < 90; ++cycle) {
      const Result r = assistant.step(cycle * Ts, s, a_operator, scene.obstacles);
      const Vec3 v_next = s.v_W + Ts * a_operator;
      const bool admissible = (v_next.array() <= o.velocity.upper.array()).all() &&
                              (v_next.array() >= o.velocity.lower.array()).all();
      if (admissible) {
        ++passed;
        EXPECT_EQ(r.status, Status::inactive) << to_string(m) << " cycle " << cycle;
        EXPECT_EQ(r.a_assisted, a_operator) << to_string(m) << " cycle " << cycle;
      } else {
        ++limited;
        EXPECT_EQ(r.status, Status::limited) << to_string(m) << " cycle " << cycle;
        EXPECT_TRUE(r.notes & kNoteVelocityLimited);
        for (int i = 0; i < 3; ++i) {  // minimal per-axis change: the command, or what meets the box edge
          const double expected = std::clamp(a_operator(i), (o.velocity.lower(i) - s.v_W(i)) / Ts,
                                             (o.velocity.upper(i) - s.v_W(i)) / Ts);
          EXPECT_NEAR(r.a_assisted(i), expected, 1e-12)
              << to_string(m) << " axis " << i << " cycle " << cycle;
        }
      }
      s.p_W += Ts * s.v_W + 0.5 * Ts * Ts * r.a_assisted;  // (3.28)
      s.v_W += Ts * r.a_assisted;
      EXPECT_TRUE((s.v_W.array() <= o.velocity.upper.array() + 1e-12).all()) << to_string(m);
      EXPECT_TRUE((s.v_W.array() >= o.velocity.lower.array() - 1e-12).all()) << to_string(m);
    }
    EXPECT_GT(passed, 30) << to_string(m);
    EXPECT_GT(limited, 30) << to_string(m);
  }
}

// Item 1's precondition: each axis must stop within N − 1 steps.
TEST(OutOfTheWay, OptionsRejectAHorizonTooShortToStop) {
  Options o;
  o.velocity.upper.x() = 3.0;
  o.acceleration.lower.x() = -1.0;  // 3 s to stop, horizon 1.5 s
  try {
    Assistant a(o);
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("limits.velocity"), std::string::npos) << what;
    EXPECT_NE(what.find("axis x"), std::string::npos) << what;
  }
  o.horizon = 3.5;  // now it can stop
  EXPECT_NO_THROW(Assistant{o});
  o.method = Method::none;  // no guarantee to keep: accepted with any limits
  o.horizon = 0.5;
  EXPECT_NO_THROW(Assistant{o});
  o.method = Method::guarded;
  o.comfort_margin = 0.95;
  EXPECT_THROW(Assistant{o}, InvalidArgument);
}

// Item 2: an undesirable set the reachable box only touches is not reachable. Exact binary numbers:
// R + d_s = 0.375 m, Ts = 1/32 s, N = 48; the lateral reach at 1.5 s is exactly 0.5 m (0.5 m/s² for
// 1 s, then 0.5 m/s for 0.5 s).
TEST(OutOfTheWay, TouchingIsNotReaching) {
  for (const double gap : {0.0, -0.01}) {  // wall face exactly at the reach + R + d_s, then 1 cm closer
    Scene scene;
    scene.add_box(Vec3(-5.0, 0.875 + gap, -5.0), Vec3(5.0, 1.0, 5.0));
    for (const Method m : {Method::reach, Method::terminal, Method::tube, Method::guarded}) {
      Options o;
      o.method = m;
      o.rate = 32.0;
      o.horizon = 1.5;
      o.vehicle_radius = 0.25;
      o.safety_distance = 0.125;
      Assistant assistant(o);
      const Result r = assistant.step(0.0, at(Vec3::Zero()), Vec3::Zero(), scene.obstacles);
      if (gap == 0.0) {
        EXPECT_EQ(r.status, Status::inactive) << to_string(m);
        EXPECT_EQ(r.active_obstacles, 0) << to_string(m);
        EXPECT_EQ(r.a_assisted, Vec3::Zero()) << to_string(m);
      } else {
        EXPECT_EQ(r.active_obstacles, 1) << to_string(m) << ": 1 cm deeper the wall is reachable";
      }
    }
  }
}

// Item 3: near obstacles the default method passes a safe command through exactly (monitoring).
TEST(OutOfTheWay, SafetyFilterPassesASafeCommandBesideAWall) {
  Scene scene;
  scene.add_box(Vec3(-2.0, 0.75, -3.0), Vec3(12.0, 1.0, 3.0));  // wall 0.75 m to the left, in reach
  Options o;
  o.method = Method::guarded;
  Assistant assistant(o);
  assistant.prepare(scene.obstacles);
  const double Ts = 1.0 / o.rate;
  State s = at(Vec3::Zero(), Vec3(1.0, 0.0, 0.0));
  int monitoring = 0;
  for (int cycle = 0; cycle < 150; ++cycle) {
    const Vec3 a_operator(0.2 * std::sin(0.1 * cycle), 0.0, 0.0);  // along the wall
    const Result r = assistant.step(cycle * Ts, s, a_operator, scene.obstacles);
    EXPECT_EQ(r.a_assisted, a_operator) << "cycle " << cycle << " " << to_string(r.status);
    if (r.status == Status::monitoring) {
      ++monitoring;
      EXPECT_GT(r.active_obstacles, 0);
      const auto& d = assistant.diagnostics();
      ASSERT_TRUE(d.plan_valid);
      EXPECT_LE((d.planned_u[0] - a_operator).cwiseAbs().maxCoeff(), 1e-9);  // first input of the backup
      EXPECT_LE(testing::check_plan(d, o, true), 1e-6);
    }
    s.p_W += Ts * s.v_W + 0.5 * Ts * Ts * r.a_assisted;
    s.v_W += Ts * r.a_assisted;
  }
  EXPECT_GT(monitoring, 100) << "the wall must be in reach for most of the run";
  EXPECT_GT(scene.distance(s.p_W), o.vehicle_radius);
}

struct HeadOn {
  testing::LoopMetrics m;
  int first_correction = -1;  // cycle of the first changed command
  double x_first_correction = 0.0;
};

HeadOn fly_head_on(Method method, double comfort) {
  Scene scene;
  scene.add_box(Vec3(5.0, -2.0, -2.0), Vec3(5.5, 2.0, 2.0));  // wall at x = 5 m
  Options o;
  o.method = method;
  o.comfort_margin = comfort;
  o.deadline_us = 1e6;  // no time limit: the comparison must not depend on the machine's load
  Assistant assistant(o);
  assistant.prepare(scene.obstacles);
  HeadOn out;
  const double Ts = 1.0 / o.rate;
  int cycle = 0;
  out.m = testing::run_loop(assistant, scene, at(Vec3::Zero()), 8.0, [&](double, const State& s) {
    (void)s;
    return Vec3(2.0, 0.0, 0.0);
  });
  // the first cycle in which the command changed: replay deterministically
  Assistant again(o);
  again.prepare(scene.obstacles);
  State s = at(Vec3::Zero());
  for (cycle = 0; cycle < 240; ++cycle) {
    const Result r = again.step(cycle * Ts, s, Vec3(2.0, 0.0, 0.0), scene.obstacles);
    if (is_obstacle_status(r.status) && !(r.a_assisted == Vec3(2.0, 0.0, 0.0))) {
      out.first_correction = cycle;
      out.x_first_correction = s.p_W.x();
      break;
    }
    s.p_W += Ts * s.v_W + 0.5 * Ts * Ts * r.a_assisted;
    s.v_W += Ts * r.a_assisted;
  }
  return out;
}

// Item 3, the comfort margin: the filter at full authority defers the correction to the last moment;
// with the comfort margin the correction starts earlier and the command changes by less per cycle.
// Both stop before the wall, at rest, without a collision or a fallback.
TEST(OutOfTheWay, ComfortMarginStartsCorrectionsEarlierAndSofter) {
  const HeadOn pure = fly_head_on(Method::guarded, 0.0);
  const HeadOn comfort = fly_head_on(Method::guarded, Options{}.comfort_margin);
  for (const HeadOn* h : {&pure, &comfort}) {
    EXPECT_EQ(h->m.collisions, 0);
    EXPECT_GE(h->m.min_clearance, 0.0);
    EXPECT_EQ(h->m.non_finite, 0);
    EXPECT_LT(std::abs(h->m.final_state.v_W.x()), 0.05);
    EXPECT_EQ(h->m.status_count[static_cast<int>(Status::braking)], 0);
    ASSERT_GE(h->first_correction, 0);
  }
  EXPECT_LT(comfort.x_first_correction, pure.x_first_correction - 0.1);
  EXPECT_LT(comfort.m.max_jerk_step, pure.m.max_jerk_step);
  // the stated bound on the command step per cycle (docs/methods.md): the pure filter slams from the
  // limit clip (0) to full braking (2 m/s²); with the comfort margin 0.3 the step stays below 1.8 m/s²
  EXPECT_GE(pure.m.max_jerk_step, 1.99);
  EXPECT_LE(comfort.m.max_jerk_step, 1.8);
}

// Item 5: with the thesis's disturbance set (6.50) the per-step velocity margins of `robust` empty the
// velocity box before the end of the horizon: reported as its own status, braking, never frozen.
TEST(OutOfTheWay, EmptiedTightenedBoxIsReportedNotFrozen) {
  Scene scene;
  scene.add_box(Vec3(2.0, -1.0, -1.0), Vec3(2.5, 1.0, 1.0));
  Options o;
  o.method = Method::robust;
  o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), Vec3(0.75, 0.19, 1.47).asDiagonal().toDenseMatrix());
  Assistant assistant(o);
  const Result r =
      assistant.step(0.0, at(Vec3::Zero(), Vec3(0.5, 0.0, 0.0)), Vec3(1.0, 0.0, 0.0), scene.obstacles);
  EXPECT_EQ(r.status, Status::tightening_empty);
  EXPECT_TRUE(r.notes & kNoteTighteningEmpty);
  EXPECT_TRUE(r.a_assisted.allFinite());
  EXPECT_LT(r.a_assisted.x(), 0.0);  // braking, not a frozen axis
  // free space still passes through
  const Result free = assistant.step(0.0, at(Vec3(-20.0, 0.0, 0.0)), Vec3(0.3, 0.0, 0.0), scene.obstacles);
  EXPECT_EQ(free.status, Status::inactive);
  // a small W leaves every step's box non-empty
  o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), Vec3(0.01, 0.01, 0.01).asDiagonal().toDenseMatrix());
  Assistant small(o);
  const Result r2 =
      small.step(0.0, at(Vec3::Zero(), Vec3(0.5, 0.0, 0.0)), Vec3(1.0, 0.0, 0.0), scene.obstacles);
  EXPECT_NE(r2.status, Status::tightening_empty);
  EXPECT_FALSE(r2.notes & kNoteTighteningEmpty);
}

// Item 6: the continuous-time reach ellipsoid orienting Algorithms 3-4 contains sampled ZOH
// trajectories and is tighter than the discrete recursion.
TEST(OutOfTheWay, ReachSetsFit) {
  const double Ts = 1.0 / 30.0;
  const int N = 45;
  const Vec3 half(2.0, 0.5, 2.0);
  const Mat3 Q_u = (3.0 * half.cwiseProduct(half)).asDiagonal();  // Löwner-John ellipsoid of the input box
  reach::ForwardReachOptions fo;
  fo.Ts = Ts;
  fo.N = N;
  fo.form = reach::ForwardForm::kDiscrete;
  const reach::ForwardReach discrete(fo, Q_u, Mat6::Zero());
  fo.form = reach::ForwardForm::kContinuous;
  const reach::ForwardReach continuous(fo, Q_u, Mat6::Zero());
  const double ratio = std::sqrt(discrete.position_shape(N)(0, 0) / continuous.position_shape(N)(0, 0));
  EXPECT_GT(ratio, 1.3) << "continuous-time ellipsoid per-axis tighter at 1.5 s";
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int outside = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Vec3 p = Vec3::Zero(), v = Vec3::Zero();
    const bool bang = trial % 2 == 0;  // half the samples at the box's vertices
    for (int k = 0; k < N; ++k) {
      Vec3 u(unit(rng), unit(rng), unit(rng));
      if (bang) u = u.cwiseSign();
      u = u.cwiseProduct(half);
      p += Ts * v + 0.5 * Ts * Ts * u;
      v += Ts * u;
      const Mat3& Q = continuous.position_shape(k + 1);
      if (p.dot(Q.ldlt().solve(p)) > 1.0 + 1e-9) ++outside;
    }
  }
  EXPECT_EQ(outside, 0);
}

// Item 4: an obstacle coming at a hovering vehicle at half the speed limit is escaped by every
// Ch. 7 method (the old plane through the vehicle's position only forbade going deeper).
TEST(OutOfTheWay, ApproachingObstacleIsEscaped) {
  for (const Method m : {Method::terminal, Method::tube, Method::guarded}) {
    Options o;
    o.method = m;
    Assistant assistant(o);
    const double Ts = 1.0 / o.rate;
    geometry::Polytope shape = geometry::Polytope::box(Vec3(-0.25, -0.25, -0.25), Vec3(0.25, 0.25, 0.25));
    Obstacle ob;
    ob.shape = &shape;
    ob.id = 7;
    ob.velocity_W = Vec3(-0.75, 0.0, 0.0);
    Vec3 centre(3.0, 0.0, 0.0);
    State s = at(Vec3::Zero());
    double min_clearance = 1e300;
    for (int cycle = 0; cycle < 240; ++cycle) {
      ob.offset_W = centre;
      const Result r = assistant.step(cycle * Ts, s, Vec3::Zero(), std::span<const Obstacle>(&ob, 1));
      ASSERT_TRUE(r.a_assisted.allFinite());
      s.p_W += Ts * s.v_W + 0.5 * Ts * Ts * r.a_assisted;
      s.v_W += Ts * r.a_assisted;
      centre += Ts * ob.velocity_W;
      const geometry::Polytope now =
          geometry::Polytope::box(centre - Vec3::Constant(0.25), centre + Vec3::Constant(0.25));
      min_clearance = std::min(min_clearance, geometry::distance(now, s.p_W).distance - o.vehicle_radius);
    }
    EXPECT_GT(min_clearance, 0.0) << to_string(m);
  }
}

}  // namespace
}  // namespace safeteleop::assist
