// SVM region (4.24), BROD selection, obstacle preparation, moving obstacles (Ch. 6), point clouds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "region_test_support.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/inflation.hpp"
#include "safeteleop/region/region.hpp"

namespace safeteleop::region {
namespace {

using test::ellipsoid_sample;
using test::random_box;
using test::random_hull;

TEST(HalfspaceSet, RefusesRowsBeyondCapacityAndInvalidRows) {
  HalfspaceSet set(2);
  Halfspace h;
  h.a = Vec3::UnitX();
  h.b = 1.0;
  EXPECT_TRUE(set.push(h));
  EXPECT_TRUE(set.push(h));
  EXPECT_FALSE(set.push(h));
  EXPECT_EQ(set.size(), 2);
  EXPECT_EQ(set.overflow(), 1);
  set.clear();
  h.a = Vec3(2.0, 0.0, 0.0);  // not unit
  EXPECT_FALSE(set.push(h));
  h.a = Vec3::UnitY();
  h.b = std::nan("");
  EXPECT_FALSE(set.push(h));
  EXPECT_EQ(set.size(), 0);
  EXPECT_EQ(set.overflow(), 0);
  EXPECT_THROW(HalfspaceSet(-1), InvalidArgument);
  EXPECT_THROW(StepRegions(0, 4), InvalidArgument);
  StepRegions steps(3, 1);
  EXPECT_EQ(steps.horizon(), 3);
  EXPECT_EQ(steps.step(3).capacity(), 1);
}

TEST(ObstacleField, ValidatesOptionsAndIds) {
  ObstacleFieldOptions o;
  o.vehicle_radius = -0.1;
  try {
    ObstacleField f(o);
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle_radius"), std::string::npos);
  }
  ObstacleFieldOptions ok;
  ok.capacity = 1;
  ok.lowner_john = false;
  ObstacleField f(ok);
  f.add_static(7, geometry::Polytope::box(Vec3::Zero(), Vec3::Ones()));
  EXPECT_THROW(f.add_static(8, geometry::Polytope::box(Vec3::Zero(), Vec3::Ones())), InvalidArgument);
  EXPECT_EQ(f.index_of(7), 0);
  EXPECT_FALSE(f.set_translation(0, Vec3(std::nan(""), 0, 0)));
  EXPECT_FALSE(f.set_translation(3, Vec3::Zero()));
}

TEST(ObstacleField, UndesirableSetIsSphereInflatedAndTranslated) {
  ObstacleFieldOptions o;
  o.vehicle_radius = 0.25;
  o.safety_distance = 0.1;
  ObstacleField f(o);
  const auto box = geometry::Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  f.add_static(1, box);
  const Vec3 d(2.0, -1.0, 0.5);
  ASSERT_TRUE(f.set_translation(0, d));
  const auto U = f.undesirable_polytope(0);
  // Box: the inflated H-form is the box grown by r = 0.35 on every side (4.5).
  EXPECT_NEAR(U.max_violation(d + Vec3(0.85, 0.0, 0.5)), 0.0, 1e-12);
  EXPECT_NEAR(U.max_violation(d + Vec3(0.0, 0.0, -0.35)), 0.0, 1e-12);
  EXPECT_EQ(U.num_vertices(), 8);
  // Loewner-John ellipsoid of U contains every vertex of U (prepared at setup, translated online).
  const auto E = f.lowner_john(0);
  for (int j = 0; j < U.num_vertices(); ++j) EXPECT_TRUE(E.contains(U.vertices().col(j), 1e-6));
}

// Every SVM half-space excludes every vertex of its undesirable set, contains the vehicle and touches U
// at the exact nearest point (oracle: geometry::distance, Wolfe's algorithm).
TEST(SvmRegion, PlaneTouchesInflatedObstacleAtNearestPoint) {
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> pos(-4.0, 4.0);
  ObstacleFieldOptions o;
  ObstacleField f(o);
  for (int i = 0; i < 20; ++i) {
    f.add_static(100 + i, i % 2 == 0 ? random_box(rng) : random_hull(rng));
    ASSERT_TRUE(f.set_translation(i, Vec3(pos(rng), pos(rng), pos(rng))));
  }
  std::vector<geometry::Polytope> U;
  for (int i = 0; i < f.size(); ++i) U.push_back(f.undesirable_polytope(i));
  HalfspaceSet set(f.size());
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 p(pos(rng), pos(rng), pos(rng));
    const RegionInfo info = svm_region(f, p, set);
    ASSERT_NE(info.status, RegionStatus::kInvalidInput);
    ASSERT_EQ(set.size(), f.size());
    for (const Halfspace& h : set.rows()) {
      const int i = f.index_of(h.obstacle_id);
      ASSERT_GE(i, 0);
      ASSERT_TRUE(h.a.allFinite() && std::isfinite(h.b));
      EXPECT_NEAR(h.a.norm(), 1.0, 1e-12);
      const geometry::PointDistance pd = geometry::distance(U[static_cast<std::size_t>(i)], p);
      if (h.source == HalfspaceSource::kInsideObstacle) {
        EXPECT_TRUE(pd.inside || pd.distance < 1e-8);
        EXPECT_LE(h.violation(p), 1e-12);
        continue;
      }
      ++checked;
      EXPECT_LT(h.violation(p), 0.0);  // vehicle strictly safe
      EXPECT_NEAR(-h.violation(p), pd.distance, 1e-8);
      const auto& V = U[static_cast<std::size_t>(i)].vertices();
      for (int j = 0; j < V.cols(); ++j) EXPECT_GE(h.violation(V.col(j)), -1e-9) << "vertex on the safe side";
      const Vec3 n_oracle = (pd.nearest_W - p) / pd.distance;
      EXPECT_LT((h.a - n_oracle).norm(), 1e-6);
      EXPECT_NEAR(h.violation(pd.nearest_W), 0.0, 1e-9);  // touches at x*
    }
  }
  EXPECT_GT(checked, 3000);
}

TEST(SvmRegion, VehicleInsideObstacleGivesNearestFacetPlaneNotNaN) {
  ObstacleField f;
  f.add_static(3, geometry::Polytope::box(Vec3(-1, -1, -1), Vec3(1, 1, 1)));
  HalfspaceSet set(4);
  const Vec3 p(1.2, 0.1, 0.0);  // inside the inflated box (r = 0.4), nearest facet +x
  const RegionInfo info = svm_region(f, p, set);
  EXPECT_EQ(info.status, RegionStatus::kInsideObstacle);
  EXPECT_EQ(info.inside_obstacle, 1);
  ASSERT_EQ(set.size(), 1);
  EXPECT_EQ(set[0].source, HalfspaceSource::kInsideObstacle);
  EXPECT_LT((set[0].a - Vec3(-1, 0, 0)).norm(), 1e-12);  // pushing out along +x
  EXPECT_NEAR(set[0].violation(p), 0.0, 1e-12);
  EXPECT_LT(set[0].violation(p + Vec3(0.1, 0, 0)), 0.0);
  // Non-finite position: invalid, nothing written, no NaN.
  const RegionInfo bad = svm_region(f, Vec3(std::nan(""), 0, 0), set);
  EXPECT_EQ(bad.status, RegionStatus::kInvalidInput);
  EXPECT_EQ(set.size(), 0);
}

TEST(SvmRegion, CapacityExceededIsReported) {
  ObstacleField f;
  f.add_static(0, geometry::Polytope::box(Vec3(2, 0, 0), Vec3(3, 1, 1)));
  f.add_static(1, geometry::Polytope::box(Vec3(-3, 0, 0), Vec3(-2, 1, 1)));
  HalfspaceSet set(1);
  const RegionInfo info = svm_region(f, Vec3::Zero(), set);
  EXPECT_EQ(info.status, RegionStatus::kCapacityExceeded);
  EXPECT_EQ(info.dropped, 1);
  EXPECT_EQ(set.size(), 1);
}

TEST(SvmRegion, StepRegionsRepeatCurrentPlaneOrUsePredictedAnchor) {
  ObstacleField f;
  f.add_static(5, geometry::Polytope::box(Vec3(2, -0.5, 0), Vec3(3, 0.5, 1)));
  StepRegions out(4, 2);
  const RegionInfo info = svm_step_regions(f, Vec3::Zero(), out);
  EXPECT_EQ(info.status, RegionStatus::kOk);
  for (int k = 1; k <= 4; ++k) {
    ASSERT_EQ(out.step(k).size(), 1);
    EXPECT_EQ(out.step(k)[0].step, k);
    EXPECT_EQ(out.step(k)[0].b, out.step(1)[0].b);
  }
  std::vector<Vec3> pred = {Vec3::Zero(), Vec3(0.2, 0, 0.5), Vec3(0.4, 0, 0.5), Vec3(0.6, 0, 0.5),
                            Vec3(0.8, 0, 0.5)};
  ASSERT_EQ(svm_step_regions(f, Vec3::Zero(), out, SvmAnchor::kPredicted, pred).status, RegionStatus::kOk);
  for (int k = 1; k <= 4; ++k) {
    EXPECT_NEAR(-out.step(k)[0].violation(pred[static_cast<std::size_t>(k)]), 2.0 - 0.4 - 0.2 * k, 1e-9);
  }
  EXPECT_EQ(svm_step_regions(f, Vec3::Zero(), out, SvmAnchor::kPredicted, {}).status,
            RegionStatus::kInvalidInput);
}

// Fig. 4.7-like: three obstacles, the vehicle flies along +x at 1 m/s; only the one in front is dangerous.
TEST(BrodSvmRegion, SelectsOnlyTheObstacleInFront) {
  ObstacleFieldOptions o;
  o.vehicle_radius = 0.2;
  o.safety_distance = 0.1;
  ObstacleField f(o);
  f.add_static(10, geometry::Polytope::box(Vec3(1.5, -0.3, 0.0), Vec3(2.1, 0.3, 1.0)));   // in front
  f.add_static(11, geometry::Polytope::box(Vec3(1.0, 2.5, 0.0), Vec3(1.6, 3.1, 1.0)));    // far left
  f.add_static(12, geometry::Polytope::box(Vec3(1.0, -3.1, 0.0), Vec3(1.6, -2.5, 1.0)));  // far right
  const geometry::Ellipsoid3 velocity(Vec3::Zero(), Vec3(1.5, 0.3, 1.5).cwiseAbs2().asDiagonal() * 3.0);
  const geometry::Ellipsoid3 input(Vec3::Zero(), Vec3(2.0, 0.3, 2.0).cwiseAbs2().asDiagonal() * 3.0);
  reach::BrodOptions bo;
  bo.reach.direction_count = 200;
  BrodSvmRegion brod(f, velocity, input, bo);
  HalfspaceSet set(3);
  Vec6 x;
  x << 0.0, 0.0, 0.5, 1.0, 0.0, 0.0;
  const RegionInfo info = brod.update(f, x, set);
  EXPECT_EQ(info.status, RegionStatus::kOk);
  ASSERT_EQ(brod.first_steps().size(), 3u);
  EXPECT_GE(brod.first_steps()[0], 0);
  EXPECT_EQ(brod.first_steps()[1], -1);
  EXPECT_EQ(brod.first_steps()[2], -1);
  ASSERT_EQ(set.size(), 1);
  EXPECT_EQ(set[0].obstacle_id, 10);
  // Moving the front obstacle far away (and syncing) removes it.
  ASSERT_TRUE(f.set_translation(0, Vec3(0.0, 8.0, 0.0)));
  brod.sync(f);
  EXPECT_EQ(brod.update(f, x, set).status, RegionStatus::kOk);
  EXPECT_EQ(set.size(), 0);
  // Non-finite state: invalid status, conservative first steps.
  x(0) = std::nan("");
  EXPECT_EQ(brod.update(f, x, set).status, RegionStatus::kInvalidInput);
  EXPECT_EQ(set.size(), 0);
}

// box_reachable is sound: every sampled admissible trajectory (piecewise-constant inputs in the box,
// velocity box respected at the samples, checked on a fine grid inside each sample interval by exact
// point-to-polytope distance) that enters an undesirable set within the horizon has that obstacle
// reported reachable. And it is useful: most obstacles it clears are ones the samples never reach.
TEST(BoxReachable, EveryObstacleASampledTrajectoryEntersIsReported) {
  std::mt19937_64 rng(9101);
  std::uniform_real_distribution<double> u01(0.0, 1.0), pos(-2.0, 2.0);
  BoxReachLimits lim;
  lim.a_lower = Vec3(-2.0, -0.3, -1.0);
  lim.a_upper = Vec3(2.0, 0.3, 1.5);
  lim.v_lower = Vec3(-1.5, -0.3, -1.0);
  lim.v_upper = Vec3(1.5, 0.3, 1.0);
  lim.Ts = 1.0 / 30.0;
  lim.steps = 30;
  int entered = 0, cleared = 0;
  for (int scene = 0; scene < 40; ++scene) {
    ObstacleFieldOptions o;
    o.vehicle_radius = 0.2;
    o.safety_distance = 0.05;
    ObstacleField f(o);
    std::vector<geometry::Polytope> U;
    for (int i = 0; i < 6; ++i) {
      const geometry::Polytope shape = (i % 2 == 0) ? random_box(rng) : random_hull(rng);
      f.add_static(i, shape);
      // near the edge of what one bang-bang input reaches in 1 s, so that both outcomes occur
      Vec3 edge;
      for (int ax = 0; ax < 3; ++ax) edge(ax) = (u01(rng) < 0.5 ? lim.v_lower(ax) : lim.v_upper(ax)) * 0.8;
      ASSERT_TRUE(f.set_translation(i, edge + 0.5 * Vec3(pos(rng), pos(rng), pos(rng))));
      U.push_back(f.undesirable_polytope(i));
    }
    Vec6 x;
    x << 0, 0, 0, lim.v_lower(0) + u01(rng) * (lim.v_upper(0) - lim.v_lower(0)),
        lim.v_lower(1) + u01(rng) * (lim.v_upper(1) - lim.v_lower(1)),
        lim.v_lower(2) + u01(rng) * (lim.v_upper(2) - lim.v_lower(2));
    std::vector<char> reported(6);
    for (int i = 0; i < 6; ++i) reported[static_cast<std::size_t>(i)] = box_reachable(f, i, x, lim) ? 1 : 0;
    std::vector<char> hit(6, 0);
    for (int traj = 0; traj < 150; ++traj) {
      Vec3 p = x.head<3>(), v = x.tail<3>();
      for (int k = 0; k < lim.steps; ++k) {
        Vec3 a;
        for (int ax = 0; ax < 3; ++ax) {
          // bang-bang or uniform, then limited so that v[k+1] stays in the velocity box
          const double r = u01(rng);
          a(ax) = r < 0.35  ? lim.a_upper(ax)
                  : r < 0.7 ? lim.a_lower(ax)
                            : lim.a_lower(ax) + u01(rng) * (lim.a_upper(ax) - lim.a_lower(ax));
          a(ax) = std::clamp(a(ax), (lim.v_lower(ax) - v(ax)) / lim.Ts, (lim.v_upper(ax) - v(ax)) / lim.Ts);
        }
        for (int sub = 1; sub <= 4; ++sub) {
          const double tau = 0.25 * sub * lim.Ts;
          const Vec3 q = p + tau * v + 0.5 * tau * tau * a;
          for (int i = 0; i < 6; ++i) {
            if (geometry::distance(U[static_cast<std::size_t>(i)], q).distance <= 0.0)
              hit[static_cast<std::size_t>(i)] = 1;
          }
        }
        p += lim.Ts * v + 0.5 * lim.Ts * lim.Ts * a;
        v += lim.Ts * a;
      }
    }
    for (int i = 0; i < 6; ++i) {
      const auto s = static_cast<std::size_t>(i);
      if (hit[s]) {
        ++entered;
        EXPECT_TRUE(reported[s]) << "scene " << scene << " obstacle " << i;
      }
      cleared += reported[s] ? 0 : 1;
    }
  }
  std::printf("[box_reachable] 240 obstacles: %d entered by samples, %d cleared\n", entered, cleared);
  EXPECT_GT(entered, 20);  // the samples do reach obstacles ...
  EXPECT_GT(cleared, 20);  // ... and many obstacles are provably out of reach
}

// Fig. 4.4: side obstacles beside the path. BROD's ellipsoids flag them (the Loewner-John ellipsoid of
// the inflated box reaches almost to the path); the refinement clears them, the front one stays.
TEST(BrodSvmRegion, BoxRefinementClearsSideObstaclesKeepsTheOneInFront) {
  ObstacleFieldOptions o;
  o.vehicle_radius = 0.3;
  o.safety_distance = 0.1;
  ObstacleField f(o);
  f.add_static(0, geometry::Polytope::box(Vec3(1.5, 0.9, -0.5), Vec3(2.5, 1.4, 0.5)));
  f.add_static(1, geometry::Polytope::box(Vec3(1.5, -1.4, -0.5), Vec3(2.5, -0.9, 0.5)));
  f.add_static(2, geometry::Polytope::box(Vec3(2.5, -0.5, -0.5), Vec3(3.0, 0.5, 0.5)));
  const Vec3 a_half(2.0, 0.3, 2.0), v_half(1.5, 0.3, 1.5);
  const geometry::Ellipsoid3 velocity(Vec3::Zero(), v_half.cwiseAbs2().asDiagonal() * 3.0);
  const geometry::Ellipsoid3 input(Vec3::Zero(), a_half.cwiseAbs2().asDiagonal() * 3.0);
  reach::BrodOptions bo;
  bo.reach.direction_count = 200;
  bo.reach.horizon = 1.5;
  bo.reach.steps = 45;
  Vec6 x;
  x << 0.0, 0.0, 0.0, 1.0, 0.0, 0.0;  // the front face (inflated: x = 2.1) is 2.19 m of travel away
  BrodSvmRegion thesis(f, velocity, input, bo);
  HalfspaceSet set(3);
  (void)thesis.update(f, x, set);
  EXPECT_GE(thesis.first_steps()[0], 0) << "the ellipsoidal BROD flags the side obstacles";
  EXPECT_GE(thesis.first_steps()[1], 0);
  BrodSvmRegion refined(f, velocity, input, bo);
  BoxReachLimits lim;
  lim.a_lower = -a_half;
  lim.a_upper = a_half;
  lim.v_lower = -v_half;
  lim.v_upper = v_half;
  lim.Ts = 1.5 / 45.0;
  lim.steps = 45;
  refined.set_box_refinement(lim);
  const RegionInfo info = refined.update(f, x, set);
  EXPECT_EQ(info.status, RegionStatus::kOk);
  EXPECT_EQ(refined.first_steps()[0], -1);
  EXPECT_EQ(refined.first_steps()[1], -1);
  EXPECT_GE(refined.first_steps()[2], 0);
  EXPECT_EQ(refined.refined_out(), 2);
  ASSERT_EQ(set.size(), 1);
  EXPECT_EQ(set[0].obstacle_id, 2);
}

// Ch. 6: sampled obstacle trajectories (initial state in E(x_c0, Q_c0), accelerations in E(q_uc, Q_uc))
// stay inside the per-step undesirable set: every vertex of the (sphere-inflated) body lies in U[k].
TEST(MovingObstacle, SampledTrajectoriesStayInsidePerStepInflatedPolytope) {
  ObstacleFieldOptions o;
  o.horizon = 45;
  o.Ts = 1.5 / 45;
  o.vehicle_radius = 0.2;
  o.safety_distance = 0.1;
  o.lowner_john = false;
  ObstacleField f(o);
  const auto body = geometry::Polytope::box(Vec3(-0.2, -0.2, 0.0), Vec3(0.2, 0.2, 1.0));
  MovingObstacleModel m;  // (6.50)-(6.52)
  m.Q_c0 = (Vec6() << 0.05 * 0.05, 0.02 * 0.02, 1e-6, 0.1 * 0.1, 0.05 * 0.05, 1e-6).finished().asDiagonal();
  m.Q_uc = Vec3(0.1 * 0.1, 0.3 * 0.3, 1e-6).asDiagonal();
  const int i = f.add_moving(1, body, m);
  Vec6 x0;
  x0 << 1.0, 2.0, 0.0, -0.5, 0.2, 0.0;
  const Vec3 q_uc(0.0, -0.1, 0.0);
  ASSERT_TRUE(f.set_state(i, x0, q_uc));
  const auto body_r = geometry::inflate(body, o.inflation_radius());
  const geometry::Ellipsoid<6> X0(x0, m.Q_c0);
  const Mat6 L0 = X0.cholesky_factor();
  const geometry::Ellipsoid3 U_in(q_uc, m.Q_uc);
  const Mat6 A_d = DoubleIntegrator::A_d(o.Ts);
  const Mat63 B_d = DoubleIntegrator::B_d(o.Ts);
  std::mt19937_64 rng(606);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double worst = -1e9;
  int samples = 0;
  for (int traj = 0; traj < 400; ++traj) {
    Vec6 s;
    for (int j = 0; j < 6; ++j) s(j) = g(rng);
    s = s.normalized() * std::pow(u01(rng), 1.0 / 6.0);
    if (traj % 4 == 0) s.normalize();  // boundary of the initial set
    Vec6 x = x0 + L0 * s;
    for (int k = 0; k <= o.horizon; ++k) {
      EXPECT_TRUE(f.position_reach(i, k).contains(x.head<3>(), 1e-6)) << "k=" << k;
      for (int j = 0; j < body_r.num_vertices(); ++j) {
        worst = std::max(worst, f.max_violation(i, k, x.head<3>() + body_r.vertices().col(j)));
        ++samples;
      }
      Vec3 a = ellipsoid_sample(U_in, rng);
      if (traj % 2 == 0)
        a = U_in.center() + U_in.cholesky_factor() * test::unit_ball_sample(rng).normalized();
      x = A_d * x + B_d * a;
    }
  }
  EXPECT_LE(worst, 1e-9);
  EXPECT_GT(samples, 100000);
  // The uncertainty grows: the step-N set is strictly larger than the step-0 set.
  EXPECT_GT(f.offsets_relative(i, o.horizon).sum(), f.offsets_relative(i, 0).sum());
}

// ObstacleFieldOptions::exact_obstacle_support: every facet offset is the exact support of the obstacle's
// reachable positions (attained by one admissible trajectory, built here from the support's maximiser),
// never more than the thesis's ellipsoidal offset, and strictly less for the input part at the horizon.
TEST(MovingObstacle, ExactSupportIsAttainedAndNeverLargerThanTheEllipsoid) {
  ObstacleFieldOptions o;
  o.horizon = 60;
  o.Ts = 1.0 / 30.0;
  o.vehicle_radius = 0.0;
  o.safety_distance = 0.0;
  o.lowner_john = false;
  ObstacleFieldOptions o_exact = o;
  o_exact.exact_obstacle_support = true;
  ObstacleField thesis(o), exact(o_exact);
  const auto body = geometry::Polytope::box(Vec3(-0.3, -0.2, 0.0), Vec3(0.3, 0.2, 0.5));
  MovingObstacleModel m;
  m.Q_c0 = (Vec6() << 0.04 * 0.04, 0.02 * 0.02, 1e-6, 0.1 * 0.1, 0.05 * 0.05, 1e-6).finished().asDiagonal();
  m.Q_uc = Vec3(0.18 * 0.18, 0.18 * 0.18, 1e-6).asDiagonal();
  m.Q_uc(0, 1) = m.Q_uc(1, 0) = 0.01;  // not axis-aligned
  const int it = thesis.add_moving(1, body, m), ie = exact.add_moving(1, body, m);
  const Mat6 A_d = DoubleIntegrator::A_d(o.Ts);
  const Mat63 B_d = DoubleIntegrator::B_d(o.Ts);
  const Mat6 Q0 = m.Q_c0;
  const Mat3 Qu = m.Q_uc;
  double smaller = 0.0;
  for (int k = 0; k <= o.horizon; ++k) {
    const auto& A = exact.normals(ie, k);
    const VecX& b = exact.offsets_relative(ie, k);
    const VecX& b_thesis = thesis.offsets_relative(it, k);
    ASSERT_EQ(A.rows(), body.A().rows());
    for (Eigen::Index r = 0; r < A.rows(); ++r) {
      EXPECT_LE(b(r), b_thesis(r) + 1e-12) << "k=" << k;
      // the maximiser of a^T p_k: x0 = Q0 P^T a / |.|_Q0, u_j = Qu G_j^T a / |.|_Qu, simulated
      const Vec3 a = A.row(r).transpose();
      Mat6 Ak = Mat6::Identity();
      for (int j = 0; j < k; ++j) Ak = A_d * Ak;
      const Vec6 c0 = Ak.topRows<3>().transpose() * a;
      Vec6 x = Q0 * c0 / std::sqrt(c0.dot(Q0 * c0));
      for (int j = 0; j < k; ++j) {
        Mat6 Aj = Mat6::Identity();
        for (int l = 0; l < k - 1 - j; ++l) Aj = A_d * Aj;  // u_j enters through A_d^(k-1-j) B_d
        const Vec3 cu = (Aj * B_d).topRows<3>().transpose() * a;
        const Vec3 u = cu.norm() > 0.0 ? Vec3(Qu * cu / std::sqrt(cu.dot(Qu * cu))) : Vec3::Zero();
        x = A_d * x + B_d * u;
      }
      double reach = -1e300;  // max over the body's vertices of a^T (p_k + v) - b
      for (int j = 0; j < body.num_vertices(); ++j)
        reach = std::max(reach, a.dot(x.head<3>() + body.vertices().col(j)) - b(r));
      EXPECT_NEAR(reach, 0.0, 1e-9) << "k=" << k << " facet " << r << ": the offset is attained";
    }
    if (k == o.horizon) smaller = (b_thesis - b).maxCoeff();
  }
  std::printf("horizon: exact offsets up to %.3f m inside the ellipsoid's\n", smaller);
  EXPECT_GT(smaller, 0.01)
      << "the exact offsets are strictly inside the ellipsoid's at the horizon (x, y facets)";
}

TEST(PointCloud, ClustersAreDeterministicAndHullsContainTheirPoints) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  std::vector<Vec3> pts;
  for (int j = 0; j < 40; ++j) pts.push_back(Vec3(u(rng), u(rng), u(rng)));              // cluster A
  for (int j = 0; j < 40; ++j) pts.push_back(Vec3(3.0 + u(rng), u(rng), 1.0 + u(rng)));  // cluster B
  pts.push_back(Vec3(-5.0, -5.0, 0.0));                                                  // lone point
  PointCloudOptions opt;
  opt.cluster_radius = 0.5;
  int count = 0;
  const auto labels = cluster_points(pts, opt, &count);
  EXPECT_EQ(count, 3);
  EXPECT_EQ(labels[0], 0);
  EXPECT_EQ(labels[40], 1);
  EXPECT_EQ(labels[80], 2);
  const auto obstacles = obstacles_from_point_cloud(pts, opt);
  ASSERT_EQ(obstacles.size(), 3u);
  for (std::size_t j = 0; j < pts.size(); ++j) {
    EXPECT_TRUE(obstacles[static_cast<std::size_t>(labels[j])].contains(pts[j], 1e-9));
  }
  EXPECT_TRUE(obstacles[2].contains(Vec3(-5.0, -5.0, 0.0) + Vec3::Constant(opt.degenerate_padding), 1e-12));
  opt.min_cluster_points = 2;
  EXPECT_EQ(obstacles_from_point_cloud(pts, opt).size(), 2u);
  opt.mode = PointCloudMode::kSingleHull;
  const auto one = obstacles_from_point_cloud(pts, opt);
  ASSERT_EQ(one.size(), 1u);
  for (const Vec3& p : pts) EXPECT_TRUE(one[0].contains(p, 1e-9));
  pts.push_back(Vec3(std::nan(""), 0, 0));
  EXPECT_THROW((void)obstacles_from_point_cloud(pts, opt), InvalidArgument);
  opt.cluster_radius = 0.0;
  EXPECT_THROW((void)cluster_points(pts, opt), InvalidArgument);
}

TEST(SvmRegion, PerCycleCallsAllocateNothing) {
  std::mt19937_64 rng(9);
  ObstacleFieldOptions o;
  o.horizon = 10;
  ObstacleField f(o);
  for (int i = 0; i < 10; ++i) {
    f.add_static(i, random_box(rng));
    ASSERT_TRUE(f.set_translation(i, Vec3(1.5 * i - 7.0, 2.0, 0.0)));
  }
  f.add_moving(99, random_box(rng));
  HalfspaceSet set(16);
  StepRegions steps(10, 16);
  Vec6 x0;
  x0 << 0.0, 3.0, 0.0, 0.5, 0.0, 0.0;
  safeteleop::testing::AllocationScope scope;
  (void)f.set_translation(0, Vec3(-7.0, 2.5, 0.0));
  (void)f.set_state(10, x0, Vec3::Zero());
  const RegionInfo a = svm_region(f, Vec3::Zero(), set);
  const RegionInfo b = svm_step_regions(f, Vec3::Zero(), steps);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(a.rows, 11);
  EXPECT_EQ(b.rows, 110);
}

}  // namespace
}  // namespace safeteleop::region

namespace safeteleop::region {
namespace {

TEST(ObstacleFieldSlots, TryAddAndReplaceStaticGiveTheSetupNumbersWithoutAllocating) {
  // issue 19: a static obstacle registered in the cycle goes into preallocated slot storage; its
  // undesirable set and Loewner-John ellipsoid must be bit for bit those add_static computes
  ObstacleFieldOptions o;
  o.capacity = 40;
  o.slot_rows = 32;
  o.lowner_john = true;
  ObstacleField setup(o), cycle(o);
  std::mt19937_64 rng(77);
  std::vector<geometry::Polytope> shapes;
  for (int i = 0; i < 40; ++i) shapes.push_back(i % 2 == 0 ? random_box(rng) : random_hull(rng));
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(setup.add_static(i, shapes[static_cast<std::size_t>(i)]), i);
    bool ok = false;
    {
      testing::AllocationScope scope;
      ok = cycle.try_add_static(i, shapes[static_cast<std::size_t>(i)]);
      EXPECT_EQ(scope.allocations(), 0u) << i;
    }
    ASSERT_TRUE(ok) << i;
  }
  // replace every slot by another shape: try_replace_static in one field, replace_static in the other
  for (int i = 0; i < 20; ++i) {
    setup.replace_static(i, shapes[static_cast<std::size_t>(20 + i)]);
    bool ok = false;
    {
      testing::AllocationScope scope;
      ok = cycle.try_replace_static(i, shapes[static_cast<std::size_t>(20 + i)]);
      EXPECT_EQ(scope.allocations(), 0u) << i;
    }
    ASSERT_TRUE(ok) << i;
  }
  ASSERT_EQ(setup.size(), cycle.size());
  for (int i = 0; i < setup.size(); ++i) {
    EXPECT_TRUE(setup.normals(i, 0) == cycle.normals(i, 0)) << i;
    EXPECT_TRUE(setup.offsets_relative(i, 0) == cycle.offsets_relative(i, 0)) << i;
    EXPECT_TRUE(setup.vertices_relative(i, 0) == cycle.vertices_relative(i, 0)) << i;
    EXPECT_TRUE(setup.lowner_john(i).shape() == cycle.lowner_john(i).shape()) << i;
    EXPECT_TRUE(setup.lowner_john(i).center() == cycle.lowner_john(i).center()) << i;
    EXPECT_EQ(setup.box_lower_relative(i, 0), cycle.box_lower_relative(i, 0)) << i;
    // and they are the inflated shape (independent: geometry::inflate)
    const geometry::Polytope U =
        geometry::inflate(shapes[static_cast<std::size_t>(20 + i)], o.inflation_radius());
    EXPECT_TRUE(cycle.vertices_relative(i, 0) == U.vertices()) << i;
  }
  // moving obstacles: every step's set is exactly inflate(inflate(shape, E(0, Q_pp[k])), r) (the field skips
  // from_halfspaces's boundedness checks; independent: the Polytope path)
  for (int i = 0; i < 6; ++i) {
    const geometry::Polytope& P = shapes[static_cast<std::size_t>(i)];
    ObstacleField moving(o);
    MovingObstacleModel model;
    ASSERT_EQ(moving.add_moving(0, P, model), 0);
    for (int k = 0; k <= moving.horizon(); k += 11) {
      const geometry::Ellipsoid3 E(Vec3::Zero(), moving.position_reach(0, k).shape());
      const geometry::Polytope U = geometry::inflate(geometry::inflate(P, E), o.inflation_radius());
      EXPECT_TRUE(moving.normals(0, k) == U.A()) << i << " k " << k;
      EXPECT_TRUE(moving.offsets_relative(0, k) == U.b()) << i << " k " << k;
      EXPECT_TRUE(moving.vertices_relative(0, k) == U.vertices()) << i << " k " << k;
    }
  }
  // beyond the slot: false, nothing changed
  ObstacleFieldOptions tiny = o;
  tiny.slot_rows = 4;
  ObstacleField small(tiny);
  EXPECT_FALSE(small.try_add_static(0, shapes[0])) << "a box has 6 faces";
  EXPECT_EQ(small.size(), 0);
  EXPECT_FALSE(cycle.try_add_static(0, shapes[0])) << "duplicate id";
  EXPECT_FALSE(cycle.try_replace_static(99, shapes[0]));
}

}  // namespace
}  // namespace safeteleop::region
