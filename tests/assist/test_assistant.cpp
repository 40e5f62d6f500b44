// Closed-loop and contract tests of assist::Assistant (issue 4).
#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "alloc_counter.hpp"
#include "closed_loop.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::assist {
namespace {

using testing::LoopMetrics;
using testing::Scene;

constexpr Method kAllMethods[] = {Method::none,   Method::svm,      Method::brod, Method::reach,
                                  Method::robust, Method::terminal, Method::tube, Method::guarded};

Options base_options(Method m) {
  Options o;
  o.method = m;
  o.rate = 30.0;
  o.horizon = 1.5;
  o.max_obstacles = 8;
  // The closed-loop properties tested here must not depend on the machine's speed: an instrumented build
  // (sanitizers, coverage counters) runs a cycle several times slower and would overrun the default
  // deadline (half the period) and fall back. The deadline path has its own test below.
  o.deadline_us = 1e6;
  return o;
}

using testing::at;

TEST(AssistOptions, RejectsBadFieldsNamingThem) {
  Options o = base_options(Method::reach);
  o.rate = -1.0;
  try {
    Assistant a(o);
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("assist.rate"), std::string::npos) << e.what();
  }
  o = base_options(Method::reach);
  o.acceleration.upper.x() = -3.0;
  EXPECT_THROW(Assistant{o}, InvalidArgument);
  o = base_options(Method::reach);
  o.max_obstacles = 0;
  EXPECT_THROW(Assistant{o}, InvalidArgument);
  EXPECT_EQ(parse_method("default"), kDefaultMethod);
  EXPECT_EQ(Options{}.method, kDefaultMethod);
  for (Method m : kAllMethods) EXPECT_EQ(parse_method(to_string(m)), m);
  EXPECT_EQ(parse_method("tube"), Method::tube);
  EXPECT_THROW((void)parse_method("bogus"), InvalidArgument);
}

TEST(AssistNone, PassesThroughClipped) {
  Assistant a(base_options(Method::none));
  const Result r = a.step(0.0, at(Vec3::Zero()), Vec3(0.5, 0.1, -0.2), {});
  EXPECT_EQ(r.status, Status::inactive);
  EXPECT_EQ(r.a_assisted, Vec3(0.5, 0.1, -0.2));
  EXPECT_EQ(r.a_corrective, Vec3::Zero());
  const Result big = a.step(0.0, at(Vec3::Zero()), Vec3(50.0, 0.0, 0.0), {});
  EXPECT_DOUBLE_EQ(big.a_assisted.x(), 2.0);
  EXPECT_TRUE(big.notes & kNoteCommandClipped);
}

// Feel 1: nothing reachable → no interference at all (status inactive, a_corrective exactly 0).
TEST(AssistFeel, NoInterferenceWhenNothingIsReachable) {
  Scene scene;
  scene.add_box(Vec3(20, -1, -1), Vec3(21, 1, 1));  // 20 m ahead: beyond any 1.5 s reach set
  for (Method m : {Method::brod, Method::reach, Method::guarded}) {
    Assistant a(base_options(m));
    a.prepare(scene.obstacles);
    const Result r = a.step(0.0, at(Vec3::Zero(), Vec3(0.5, 0, 0)), Vec3(0.3, 0.1, 0.0), scene.obstacles);
    EXPECT_EQ(r.status, Status::inactive) << to_string(m);
    EXPECT_EQ(r.a_corrective, Vec3::Zero()) << to_string(m);
    EXPECT_EQ(r.a_assisted, Vec3(0.3, 0.1, 0.0)) << to_string(m);
  }
}

// Fig. 4.4: two obstacles beside the path. SVM planes block the way (needless corrections);
// BROD and the forward-reach region do not intervene.
Scene side_obstacles() {
  Scene scene;
  // 0.9 m beside the path (0.5 m after inflation by R + d_s = 0.4 m).
  scene.add_box(Vec3(1.5, 0.9, -0.5), Vec3(2.5, 1.4, 0.5));
  scene.add_box(Vec3(1.5, -1.4, -0.5), Vec3(2.5, -0.9, 0.5));
  return scene;
}

Options chapter4_options(Method m) {
  Options o = base_options(m);
  o.acceleration = Box3{Vec3(-2.0, -0.3, -2.0), Vec3(2.0, 0.3, 2.0)};  // b_u of Ch. 4
  o.velocity = Box3{Vec3(-1.5, -0.3, -1.5), Vec3(1.5, 0.3, 1.5)};      // b_v of Ch. 4
  return o;
}

LoopMetrics side_run(Method m) {
  const Scene scene = side_obstacles();
  Assistant a(chapter4_options(m));
  a.prepare(scene.obstacles);
  auto cruise = [](double, const State&) { return Vec3::Zero(); };
  return testing::run_loop(a, scene, at(Vec3(-1.0, 0, 0), Vec3(1.0, 0, 0)), 5.0, cruise);
}

TEST(AssistClosedLoop, SideObstaclesSvmIntervenesReachDoesNot) {
  const LoopMetrics svm = side_run(Method::svm);
  const LoopMetrics reach = side_run(Method::reach);
  for (const LoopMetrics* lm : {&svm, &reach}) {
    EXPECT_EQ(lm->collisions, 0);
    EXPECT_EQ(lm->non_finite, 0);
    EXPECT_LE(lm->worst_plan_error, 1e-6);
  }
  EXPECT_GT(svm.corrective_rms, 1e-3) << "svm should intervene";
  EXPECT_LT(reach.corrective_rms, 1e-3) << "reach";
}

// BROD with the exact box refinement (default) does not intervene either; the thesis's ellipsoidal BROD
// alone (brod_box_refinement = false) flags both side obstacles and corrects like svm.
// The Ch. 6-7 methods with the exact reachable-box filter (Formulation::reach_box_filter): the side
// obstacles cannot be reached under the lateral limits (0.3 m/s², 0.3 m/s: 0.3 m in 1.5 s < 0.5 m), so
// no row is written and nothing is corrected — without the filter terminal/tube corrected with RMS
// 0.119 m/s² here (v[N] = 0 imposed because SVM rows were present).
TEST(AssistClosedLoop, SideObstaclesChapter7MethodsDoNotIntervene) {
  for (Method m : {Method::guarded, Method::terminal, Method::tube, Method::robust}) {
    const LoopMetrics lm = side_run(m);
    EXPECT_EQ(lm.collisions, 0) << to_string(m);
    EXPECT_EQ(lm.non_finite, 0) << to_string(m);
    EXPECT_LT(lm.corrective_rms, 1e-3) << to_string(m);
  }
}

TEST(AssistClosedLoop, SideObstaclesBrodDoesNotIntervene) {
  const LoopMetrics brod = side_run(Method::brod);
  EXPECT_EQ(brod.collisions, 0);
  EXPECT_LT(brod.corrective_rms, 1e-3);
  const Scene scene = side_obstacles();
  Options o = chapter4_options(Method::brod);
  o.brod_box_refinement = false;
  Assistant a(o);
  a.prepare(scene.obstacles);
  auto cruise = [](double, const State&) { return Vec3::Zero(); };
  const LoopMetrics thesis = testing::run_loop(a, scene, at(Vec3(-1.0, 0, 0), Vec3(1.0, 0, 0)), 5.0, cruise);
  EXPECT_EQ(thesis.collisions, 0);
  EXPECT_GT(thesis.corrective_rms, 1e-3) << "the ellipsoidal BROD alone intervenes here";
}

// Fig. 7.4: a blocking obstacle and the operator holding full forward acceleration.
Scene blocking_obstacle() {
  Scene scene;
  scene.add_box(Vec3(3.0, -1.0, -1.0), Vec3(3.5, 1.0, 1.0));
  return scene;
}

TEST(AssistClosedLoop, BlockingObstacleTerminalAndGuardedStopBeforeIt) {
  const Scene scene = blocking_obstacle();
  auto full_forward = [](double, const State&) { return Vec3(2.0, 0, 0); };
  for (Method m : {Method::terminal, Method::guarded}) {
    Assistant a(base_options(m));
    a.prepare(scene.obstacles);
    const LoopMetrics lm = testing::run_loop(a, scene, at(Vec3::Zero()), 8.0, full_forward);
    EXPECT_EQ(lm.collisions, 0) << to_string(m);
    EXPECT_EQ(lm.non_finite, 0);
    EXPECT_LT(lm.final_state.p_W.x(), 3.0 - 0.3) << to_string(m);     // stopped before the face
    EXPECT_LT(lm.final_state.v_W.norm(), 0.05) << to_string(m);       // and at rest
    EXPECT_GT(lm.min_vx, -0.05) << to_string(m) << ": no snap-back";  // never pushed back
    EXPECT_LE(lm.worst_plan_error, 1e-6) << to_string(m);
    EXPECT_GT(lm.plan_checks, 10);
    // early, smooth braking: the assisted command never jumps by more than the whole input range
    // in one cycle and braking starts while still > 1 m away.
    EXPECT_LT(lm.max_jerk_step, 4.0) << to_string(m);
  }
}

// A thin wall head-on (campaign family wall_head_on, seed 1 run 18), the operator holding full forward
// acceleration from maximum speed. The per-step reach targets put late steps behind the wall (back-face
// rows) while early ones stay before it: without the kept plan (Formulation::keep_plan_in_region) guarded
// fell back in 161 of these 180 cycles (in the campaign run it braked in place 1.4 m before the wall for
// the rest of the run, 174 of 180 cycles). Tube (SVM planes) never falls back here; guarded must not either.
TEST(AssistClosedLoop, ThinWallHeadOnGuardedNeverFallsBack) {
  Scene scene;
  scene.add_box(Vec3(2.56, -4.0, -4.0), Vec3(2.76, 4.0, 4.0));
  auto full_forward = [](double, const State&) { return Vec3(2.0, 0, 0); };
  for (Method m : {Method::tube, Method::guarded}) {
    Assistant a(base_options(m));
    a.prepare(scene.obstacles);
    const LoopMetrics lm = testing::run_loop(a, scene, at(Vec3::Zero(), Vec3(1.5, 0, 0)), 6.0, full_forward);
    const auto& c = a.diagnostics().counters;
    EXPECT_EQ(lm.collisions, 0) << to_string(m);
    EXPECT_EQ(c.fallback_previous_plan + c.fallback_previous_region + c.braking, 0) << to_string(m);
    EXPECT_EQ(c.infeasible, 0) << to_string(m);
    EXPECT_GT(lm.final_state.p_W.x(), 2.56 - 0.3 - 0.4) << to_string(m) << ": stopped far before the wall";
    EXPECT_LT(lm.final_state.v_W.norm(), 0.05) << to_string(m);
  }
}

// Fig. 5.6: two pairs of obstacles, the second pair moved to block the straight way. The operator
// aims at a goal behind them; the reach region guides the vehicle through the openings.
// (Needs the velocity-limited operator prediction and the reachable-box preference of the target rule:
// with the thesis's rule alone the targets are pushed past the first pair, where the vehicle cannot be
// in time, and the face planes (5.9) make the QP infeasible from rest: braking, no progress.)
TEST(AssistClosedLoop, TwoPairsBlockedReachGuidesThroughOpening) {
  Scene scene;
  scene.add_box(Vec3(1.0, 0.6, -0.5), Vec3(1.5, 1.5, 0.5));
  scene.add_box(Vec3(1.0, -1.5, -0.5), Vec3(1.5, -0.6, 0.5));
  scene.add_box(Vec3(3.0, -0.3, -0.5), Vec3(3.5, 1.5, 0.5));
  scene.add_box(Vec3(3.0, -3.0, -0.5), Vec3(3.5, -1.6, 0.5));
  const Vec3 goal(5.5, -1.0, 0.0);
  auto towards_goal = [&](double, const State& s) { return Vec3(1.0 * (goal - s.p_W) - 1.2 * s.v_W); };
  Assistant a(base_options(Method::reach));
  a.prepare(scene.obstacles);
  const LoopMetrics lm = testing::run_loop(a, scene, at(Vec3::Zero()), 15.0, towards_goal);
  EXPECT_EQ(lm.collisions, 0);
  EXPECT_GT(lm.final_state.p_W.x(), 4.5) << "stuck before the openings";
  EXPECT_LE(lm.worst_plan_error, 1e-6);
}

// Fig. 6.2 / 7.6: worst-case disturbance inside the modelled set, pushing toward the obstacle.
TEST(AssistClosedLoop, WorstCaseDisturbanceRobustAndTubeKeepZeroCollisions) {
  const Scene scene = blocking_obstacle();
  const Vec3 w_semi(0.3, 0.3, 0.3);
  auto full_forward = [](double, const State&) { return Vec3(2.0, 0, 0); };
  std::mt19937_64 rng(42);
  for (const auto& [m, kind] : {std::pair{Method::robust, mpc::TighteningKind::ellipsoidal},
                                std::pair{Method::tube, mpc::TighteningKind::ellipsoidal},
                                std::pair{Method::robust, mpc::TighteningKind::exact},
                                std::pair{Method::tube, mpc::TighteningKind::exact},
                                std::pair{Method::guarded, mpc::TighteningKind::exact}}) {
    Options o = base_options(m);
    o.tightening = kind;
    o.acceleration = Box3{Vec3::Constant(-3.0), Vec3::Constant(3.0)};  // Ch. 7: |u| <= 3
    o.disturbance =
        geometry::Ellipsoid3(Vec3::Zero(), w_semi.cwiseProduct(w_semi).asDiagonal().toDenseMatrix());
    Assistant a(o);
    a.prepare(scene.obstacles);
    // boundary of W, worst direction +x (toward the obstacle) with a seeded lateral wobble
    std::uniform_real_distribution<double> ang(0.0, 6.283185307179586);
    auto worst = [&](double, const State&) {
      const double phi = 0.3 * std::sin(ang(rng));
      return Vec3(w_semi.x() * std::cos(phi), w_semi.y() * std::sin(phi), 0.0);
    };
    const LoopMetrics lm = testing::run_loop(a, scene, at(Vec3::Zero()), 8.0, full_forward, worst);
    EXPECT_EQ(lm.collisions, 0) << to_string(m) << " " << mpc::to_string(kind) << " clearance "
                                << lm.min_clearance;
    EXPECT_EQ(lm.non_finite, 0);
  }
}

TEST(AssistPlans, EveryPlanSatisfiesDynamicsLimitsAndHalfspaces) {
  const Scene scene = blocking_obstacle();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Method m : kAllMethods) {
    Assistant a(base_options(m));
    a.prepare(scene.obstacles);
    int checked = 0;
    for (int i = 0; i < 150; ++i) {
      // one draw per declarator, in order (function arguments have no evaluation order: g++ and clang
      // would draw different samples)
      const double px = u(rng), py = u(rng), pz = u(rng), vx = u(rng), vy = u(rng);
      const double ax = u(rng), ay = u(rng), az = u(rng);
      const State s = at(Vec3(1.5 + px, 0.8 * py, 0.3 * pz), Vec3(1.2 * std::abs(vx), 0.3 * vy, 0));
      const Vec3 a_op(2.0 * ax, 0.5 * ay, 2.0 * az);
      const Result r = a.step(0.0, s, a_op, scene.obstacles);
      ASSERT_TRUE(r.a_assisted.allFinite());
      const auto& d = a.diagnostics();
      // the plan behind every obstacle decision: the QP's (correcting) or the safety filter's backup plan
      // that starts with the pilot's command (guarded, monitoring)
      if ((r.status == Status::correcting || r.status == Status::monitoring) && d.plan_valid) {
        ++checked;
        EXPECT_LE(testing::check_plan(d, a.options(), true), 1e-6) << to_string(m);
        EXPECT_LE(d.plan_max_violation, 1e-6);
      }
    }
    if (m != Method::none) {
      EXPECT_GT(checked, 0) << to_string(m);
    }
  }
}

// Fuzzed inputs: random states, NaN, huge commands, obstacles on the vehicle (seeded, 10 000 calls).
TEST(AssistFuzz, NeverNanNeverThrowsStatusExplains) {
  Scene scene = blocking_obstacle();
  scene.add_box(Vec3(-0.5, 2.0, -0.5), Vec3(0.5, 2.5, 0.5));
  std::vector<std::unique_ptr<Assistant>> as;
  for (Method m : kAllMethods) {
    Options o = base_options(m);
    as.push_back(std::make_unique<Assistant>(o));
    as.back()->prepare(scene.obstacles);
  }
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> kind(0, 5);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  int explained_nan = 0, explained_huge = 0, explained_inside = 0;
  for (int i = 0; i < 10000; ++i) {
    Assistant& a = *as[static_cast<std::size_t>(i) % as.size()];
    const double px = u(rng), py = u(rng), pz = u(rng), vx = u(rng), vy = u(rng), vz = u(rng);
    const double ax = u(rng), ay = u(rng), az = u(rng);  // in order (see above)
    State s = at(Vec3(3.0 * px + 1.5, 2.0 * py, pz), Vec3(2.0 * vx, vy, vz));
    Vec3 a_op(3.0 * ax, ay, 3.0 * az);
    Scene local = scene;
    const int k = kind(rng);
    if (k == 0) s.p_W.x() = nan;
    if (k == 1) a_op.y() = nan;
    if (k == 2) a_op *= 1e12;
    if (k == 3) s.p_W = Vec3(3.25, 0.0, 0.0);  // on the blocking obstacle
    if (k == 4) local.obstacles[0].offset_W = Vec3(nan, 0, 0);
    const Result r = a.step(0.0, s, a_op, local.obstacles);
    ASSERT_TRUE(r.a_assisted.allFinite()) << i;
    ASSERT_TRUE(r.a_corrective.allFinite()) << i;
    const auto& lim = a.options().acceleration;
    ASSERT_TRUE(((r.a_assisted - lim.lower).minCoeff() >= -1e-12) &&
                ((lim.upper - r.a_assisted).minCoeff() >= -1e-12));
    if (k == 0 || k == 1) {
      EXPECT_EQ(r.status, Status::invalid_input);
      EXPECT_TRUE(r.notes & (kNoteStateInvalid | kNoteCommandInvalid));
      ++explained_nan;
    }
    if (k == 2) {
      EXPECT_TRUE(r.notes & kNoteCommandClipped);
      ++explained_huge;
    }
    if (k == 3 && a.options().method != Method::none && r.status != Status::inactive) {
      if ((r.notes & kNoteInsideObstacle) || r.status == Status::braking) ++explained_inside;
    }
    if (k == 4 && a.options().method != Method::none) {
      EXPECT_TRUE(r.notes & kNoteObstacleInvalid);
    }
  }
  EXPECT_GT(explained_nan, 2000);
  EXPECT_GT(explained_huge, 1000);
  EXPECT_GT(explained_inside, 500);
}

// Real-time contract: zero heap allocations in step() after construction + prepare(), all methods.
TEST(AssistRealTime, StepAllocatesNothingOverManyCyclesAllMethods) {
  const Scene scene = side_obstacles();
  Scene blocking = blocking_obstacle();
  for (Method m : kAllMethods) {
    Options o = base_options(m);
    o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), 0.01 * Mat3::Identity());
    Assistant a(o);
    a.prepare(scene.obstacles);
    a.prepare(blocking.obstacles);
    State s = at(Vec3::Zero());
    safeteleop::testing::AllocationScope scope;
    for (int i = 0; i < 200; ++i) {
      const auto& obs = (i / 50) % 2 == 0 ? blocking.obstacles : scene.obstacles;
      const Result r = a.step(i / 30.0, s, Vec3(2.0, 0.1, 0), obs);
      s.p_W += s.v_W / 30.0 + 0.5 * r.a_assisted / 900.0;
      s.v_W += r.a_assisted / 30.0;
    }
    EXPECT_EQ(scope.allocations(), 0u) << to_string(m);
  }
}

TEST(AssistFallback, InfeasibleRegionUsesLadderAndCountsIt) {
  // Vehicle flying fast at a wall too close to stop: the QP is infeasible; the ladder answers.
  Scene scene;
  scene.add_box(Vec3(0.6, -2, -2), Vec3(1.0, 2, 2));
  Assistant a(base_options(Method::terminal));
  a.prepare(scene.obstacles);
  const Result r = a.step(0.0, at(Vec3::Zero(), Vec3(1.5, 0, 0)), Vec3(2.0, 0, 0), scene.obstacles);
  EXPECT_NE(r.status, Status::correcting);
  EXPECT_TRUE(r.notes & kNoteQpInfeasible);
  EXPECT_EQ(r.status, Status::braking);      // no previous plan or region yet
  EXPECT_DOUBLE_EQ(r.a_assisted.x(), -2.0);  // maximum braking inside the limits
  EXPECT_EQ(a.diagnostics().counters.braking, 1u);
}

TEST(AssistDeadline, TinyDeadlineFallsBackAndIsCounted) {
  const Scene scene = blocking_obstacle();
  Options o = base_options(Method::terminal);
  o.deadline_us = 0.001;  // 1 ns: every QP that needs an iteration overruns
  Assistant a(o);
  a.prepare(scene.obstacles);
  State s = at(Vec3(1.5, 0, 0), Vec3(1.4, 0, 0));
  int deadline_notes = 0;
  for (int i = 0; i < 20; ++i) {
    a.reset();  // cold start: the solve needs iterations (v[N] = 0 active)
    const Result r = a.step(0.0, s, Vec3(2.0, 0, 0), scene.obstacles);
    ASSERT_TRUE(r.a_assisted.allFinite());
    if (r.notes & kNoteDeadline) {
      ++deadline_notes;
      EXPECT_NE(r.status, Status::correcting);
    }
  }
  EXPECT_GT(deadline_notes, 0);
  EXPECT_EQ(a.diagnostics().counters.deadline_misses, static_cast<std::uint64_t>(deadline_notes));
}

}  // namespace
}  // namespace safeteleop::assist
