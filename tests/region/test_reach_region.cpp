// Forward-reachability region (Ch. 5): Algorithm 3 conservativeness, Algorithm 4 planes, target rule,
// cap-volume comparison with SVM (Fig. 5.1), degenerate inputs, allocation-free update.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "region_test_support.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/region/region.hpp"

namespace safeteleop::region {
namespace {

using test::ellipsoid_sample;
using test::random_box;
using test::random_hull;
using test::random_shape;

// Algorithm 3 never misses an intersection: whenever a sampled point of E_k lies in U the detection
// says "intersects"; when it says "no intersection" no sample lies in U. 200 configurations x 1000
// samples = 2e5 samples.
TEST(ConservativeIntersection, NeverMissesASampledIntersection) {
  std::mt19937_64 rng(31337);
  std::uniform_real_distribution<double> pos(-2.0, 2.0);
  ObstacleFieldOptions o;
  o.lowner_john = false;
  ObstacleField f(o);
  for (int i = 0; i < 8; ++i) f.add_static(i, i % 2 == 0 ? random_box(rng) : random_hull(rng));
  int flagged = 0;
  int not_flagged = 0;
  int hits = 0;
  long samples = 0;
  for (int c = 0; c < 200; ++c) {
    const int i = c % f.size();
    ASSERT_TRUE(f.set_translation(i, Vec3(pos(rng), pos(rng), pos(rng))));
    const geometry::Ellipsoid3 E(Vec3(pos(rng), pos(rng), pos(rng)), random_shape(rng, 0.05, 1.2));
    const bool may = conservative_intersection(f.normals(i, 0), f.offsets_relative(i, 0), f.translation(i, 0),
                                               E.center(), E.cholesky_factor());
    (may ? flagged : not_flagged) += 1;
    for (int s = 0; s < 1000; ++s, ++samples) {
      const Vec3 x = ellipsoid_sample(E, rng);
      if (f.contains(i, 0, x, 0.0)) {
        ++hits;
        ASSERT_TRUE(may) << "Algorithm 3 missed an intersection (config " << c << ")";
      }
    }
  }
  EXPECT_GE(samples, 100000);
  EXPECT_GT(hits, 1000);  // the test exercised real intersections
  EXPECT_GT(flagged, 20);
  EXPECT_GT(not_flagged, 20);
}

struct Scenario {
  ObstacleField field;
  std::vector<geometry::Ellipsoid3> E;
  std::vector<Vec3> predicted;
};

// Every reach-region row excludes every vertex of its undesirable set and contains the target point.
TEST(ReachRegion, RowsExcludeTheirObstacleAndContainTheTarget) {
  std::mt19937_64 rng(2718);
  std::uniform_real_distribution<double> pos(-2.5, 2.5);
  ObstacleFieldOptions o;
  o.lowner_john = false;
  o.horizon = 20;
  ObstacleField f(o);
  for (int i = 0; i < 12; ++i) {
    f.add_static(50 + i, i % 3 == 0 ? random_hull(rng) : random_box(rng));
    ASSERT_TRUE(f.set_translation(i, Vec3(pos(rng), pos(rng), pos(rng))));
  }
  MovingObstacleModel m;
  const int mv = f.add_moving(90, random_box(rng), m);
  Vec6 xc;
  xc << 0.0, 0.0, 0.0, 0.3, -0.2, 0.0;
  ASSERT_TRUE(f.set_state(mv, xc));
  ReachRegion region(f, 20);
  StepRegions out(20, 16);
  std::vector<geometry::Ellipsoid3> E(21);
  std::vector<Vec3> pred(21);
  int optimal = 0, face = 0, inside = 0, rows = 0, predicted_inside = 0;
  for (int trial = 0; trial < 40; ++trial) {
    for (int k = 0; k <= 20; ++k) {
      E[static_cast<std::size_t>(k)] =
          geometry::Ellipsoid3(Vec3(pos(rng), pos(rng), pos(rng)), random_shape(rng, 0.2, 1.5));
      pred[static_cast<std::size_t>(k)] = ellipsoid_sample(E[static_cast<std::size_t>(k)], rng);
    }
    const RegionInfo info = region.update(f, E, pred, out);
    ASSERT_NE(info.status, RegionStatus::kInvalidInput);
    for (int k = 1; k <= 20; ++k) {
      const ReachStepInfo& si = region.step_info(k);
      const Vec3 t = si.target_W;
      ASSERT_TRUE(t.allFinite());
      optimal += si.optimal_planes;
      face += si.face_planes;
      inside += si.target_inside;
      // The step's count is the truth: the obstacles whose undesirable set contains the target (counted
      // independently, over the whole field), and a target moved out lies outside every one of them.
      int containing = 0, containing_predicted = 0;
      for (int i = 0; i < f.size(); ++i) {
        containing += f.max_violation(i, k, t) <= 0.0 ? 1 : 0;
        containing_predicted += f.max_violation(i, k, pred[static_cast<std::size_t>(k)]) <= 0.0 ? 1 : 0;
      }
      EXPECT_EQ(si.target_inside, containing) << "trial " << trial << " step " << k;
      predicted_inside += containing_predicted > 0 ? 1 : 0;
      for (const Halfspace& h : out.step(k).rows()) {
        ++rows;
        ASSERT_TRUE(h.a.allFinite() && std::isfinite(h.b));
        EXPECT_EQ(h.step, k);
        const int i = f.index_of(h.obstacle_id);
        ASSERT_GE(i, 0);
        EXPECT_LE(h.violation(t), 1e-9) << "target outside its row";
        if (h.source == HalfspaceSource::kInsideObstacle) continue;
        const geometry::Polytope U = f.undesirable_polytope(i, k);
        for (int j = 0; j < U.num_vertices(); ++j) {
          EXPECT_GE(h.violation(U.vertices().col(j)), -1e-9) << to_string(h.source) << " vertex on safe side";
        }
      }
    }
  }
  EXPECT_GT(rows, 200);
  EXPECT_GT(optimal, 20);
  EXPECT_GT(face, 5);
  // The target rule (at most target_passes pushes over the obstacles) moves a target out of almost every
  // set it starts in; it can be left inside where pushes out of two overlapping sets alternate (one step
  // target of 800 in the left-to-right draw order of this sample: trial 28, step 15; more passes do not
  // change it), which kTargetInside reports (above) and a kInsideObstacle row handles.
  EXPECT_GT(predicted_inside, 20);
  EXPECT_LE(inside * 20, predicted_inside) << inside << " of " << predicted_inside << " left inside";
}

// Closed-form fraction of E on the safe side of h: the cap of the unit ball beyond the mapped distance.
double cap_fraction_exact(const geometry::Ellipsoid3& E, const Halfspace& h) {
  const Vec3 a_y = E.cholesky_factor().transpose() * h.a;
  const double d = (h.b - h.a.dot(E.center())) / a_y.norm();
  if (d >= 1.0) return 1.0;
  if (d <= -1.0) return 0.0;
  return d >= 0.0 ? 1.0 - (1.0 - d) * (1.0 - d) * (2.0 + d) / 4.0 : (1.0 + d) * (1.0 + d) * (2.0 - d) / 4.0;
}

// Fraction of uniform samples of E on the safe side of h.
double cap_fraction(const geometry::Ellipsoid3& E, const Halfspace& h, std::mt19937_64& rng, int n) {
  int in = 0;
  for (int s = 0; s < n; ++s) in += h.violation(ellipsoid_sample(E, rng)) <= 0.0 ? 1 : 0;
  return static_cast<double>(in) / n;
}

// Fig. 5.1 (a): target and centre separable from U -> (5.8), cap > half of E_k and larger than the SVM
// plane through the target's nearest point. Fig. 5.1 (b): centre of E_k inside U -> (5.9) face plane,
// again at least as much of E_k as the SVM plane.
TEST(ReachRegion, KeepsMoreOfTheReachSetThanSvmInFig51Configurations) {
  ObstacleFieldOptions o;
  o.vehicle_radius = 0.0;
  o.safety_distance = 0.1;
  o.lowner_john = false;
  o.horizon = 1;
  ObstacleField f(o);
  f.add_static(1, geometry::Polytope::box(Vec3(-0.4, -0.4, -0.4), Vec3(0.4, 0.4, 0.4)));
  ReachRegion region(f, 1);
  const geometry::Ellipsoid3 E(Vec3::Zero(), Vec3(2.0, 1.0, 0.5).cwiseAbs2().asDiagonal());
  struct Case {
    Vec3 obstacle;
    Vec3 target;
    SeparationOutcome expected;
    bool strictly_better;  // the SVM plane through the target is not (5.8)'s optimum here
  };
  const std::vector<Case> cases = {
      {Vec3(1.6, 0.7, 0.0), Vec3(0.8, -0.2, 0.0), SeparationOutcome::kOptimalPlane, true},  // (a)
      {Vec3(1.2, 0.0, 0.0), Vec3(0.3, 0.0, 0.0), SeparationOutcome::kOptimalPlane, false},  // (a), same plane
      {Vec3(0.3, 0.0, 0.0), Vec3(-1.0, 0.2, 0.0), SeparationOutcome::kFacePlane, false},    // (b) centre in U
      {Vec3(0.9, 0.0, 0.0), Vec3(1.7, 0.0, 0.0), SeparationOutcome::kFacePlane, false},     // (b) U between
  };
  for (const Case& c : cases) {
    ASSERT_TRUE(f.set_translation(0, c.obstacle));
    Halfspace reach_row, svm_row;
    const SeparationOutcome out =
        region.separate(f, 0, 1, E.center(), E.cholesky_factor(), c.target, reach_row);
    ASSERT_EQ(out, c.expected) << to_string(out);
    ASSERT_EQ(svm_halfspace(f, 0, 1, c.target, svm_row), PlaneStatus::kOk);
    std::mt19937_64 rng_r(51), rng_s(51);  // common random numbers: a fair comparison
    const double fr = cap_fraction(E, reach_row, rng_r, 200000);
    const double fs = cap_fraction(E, svm_row, rng_s, 200000);
    EXPECT_GE(fr, fs) << "reach " << fr << " svm " << fs;
    EXPECT_NEAR(fr, cap_fraction_exact(E, reach_row), 0.005);  // the sampler against the closed form
    EXPECT_NEAR(fs, cap_fraction_exact(E, svm_row), 0.005);
    if (c.strictly_better) {
      EXPECT_GT(fr, fs + 0.004);
    }
    if (c.expected == SeparationOutcome::kOptimalPlane) {
      EXPECT_GT(fr, 0.5);
    } else {
      EXPECT_LE(fr, 0.5 + 0.005);
    }
    EXPECT_LE(reach_row.violation(c.target), 1e-12);
  }
}

TEST(ReachRegion, NoRowWhenTheReachSetMissesTheObstacle) {
  ObstacleFieldOptions o;
  o.lowner_john = false;
  o.horizon = 1;
  ObstacleField f(o);
  f.add_static(1, geometry::Polytope::box(Vec3(-0.1, -0.1, -0.1), Vec3(0.1, 0.1, 0.1)));
  ReachRegion region(f, 1);
  const geometry::Ellipsoid3 E(Vec3::Zero(), Mat3::Identity());
  Halfspace h;
  // Far away: Algorithm 3 already says no.
  ASSERT_TRUE(f.set_translation(0, Vec3(5.0, 0, 0)));
  EXPECT_EQ(region.separate(f, 0, 1, E.center(), E.cholesky_factor(), Vec3::Zero(), h),
            SeparationOutcome::kNoIntersection);
  // Near a corner of the inflated box: Algorithm 3 flags it, (5.8) finds |eta| > |alpha|.
  // Inflated half-size 0.5: faces at 0.7 < 1 (flagged), nearest corner at |(0.7, 0.7, 0.7)| = 1.21 > 1.
  ASSERT_TRUE(f.set_translation(0, Vec3(1.2, 1.2, 1.2)));
  EXPECT_EQ(region.separate(f, 0, 1, E.center(), E.cholesky_factor(), Vec3::Zero(), h),
            SeparationOutcome::kReachMisses);
}

// Target rule (5.3.3): a predicted position inside U is moved to the nearest point outside U inside E_k.
TEST(ReachRegion, TargetInsideObstacleIsMovedOutside) {
  ObstacleFieldOptions o;
  o.lowner_john = false;
  o.horizon = 2;
  o.vehicle_radius = 0.2;
  o.safety_distance = 0.1;
  ObstacleField f(o);
  f.add_static(4, geometry::Polytope::box(Vec3(1.0, -0.5, -0.5), Vec3(2.0, 0.5, 0.5)));
  ReachRegion region(f, 2);
  const geometry::Ellipsoid3 E(Vec3(0.5, 0, 0), Vec3(1.5, 0.8, 0.8).cwiseAbs2().asDiagonal());
  const Vec3 predicted(1.2, 0.1, 0.0);  // inside U (x in [0.7, 2.3])
  bool moved = false;
  int inside = -1;
  const Vec3 t = region.target_point(f, 1, E, predicted, &moved, &inside);
  EXPECT_TRUE(moved);
  EXPECT_EQ(inside, 0);
  EXPECT_GT(f.max_violation(0, 1, t), 0.0);
  EXPECT_TRUE(E.contains(t));
  EXPECT_NEAR((t - predicted).norm(), 0.5 + region.options().target_margin, 1e-12);  // to the x = 0.7 face
  std::vector<geometry::Ellipsoid3> Es(3, E);
  std::vector<Vec3> pred(3, predicted);
  StepRegions out(2, 4);
  const RegionInfo info = region.update(f, Es, pred, out);
  EXPECT_EQ(info.status, RegionStatus::kOk);
  ASSERT_EQ(out.step(1).size(), 1);
  EXPECT_LE(out.step(1)[0].violation(t), 1e-12);
}

// Kept plan (ReachRegion::update with keep_W): the operator's predicted path runs through a thin wall, so
// the per-step target rule (5.3.3) puts early targets before it and late ones behind it (back-face rows:
// no plan can satisfy both). With a kept plan stopped before the wall, every row leaves the kept positions
// feasible, and every row still excludes the wall's undesirable set.
TEST(ReachRegion, KeptPlanStaysFeasibleWhenThePredictedPathCrossesAThinWall) {
  ObstacleFieldOptions o;
  o.lowner_john = false;
  o.horizon = 10;
  o.vehicle_radius = 0.2;
  o.safety_distance = 0.05;
  ObstacleField f(o);
  f.add_static(3,
               geometry::Polytope::box(Vec3(2.0, -4.0, -4.0), Vec3(2.2, 4.0, 4.0)));  // U: x in [1.75, 2.45]
  ReachRegion region(f, 10);
  std::vector<geometry::Ellipsoid3> E;
  std::vector<Vec3> predicted, keep, lo, hi;
  for (int k = 0; k <= 10; ++k) {
    const double r = 0.2 + 0.3 * k;
    E.emplace_back(Vec3(0.3 * k, 0, 0), Vec3(r, r, r).cwiseAbs2().asDiagonal().toDenseMatrix());
    predicted.emplace_back(0.3 * k, 0.0, 0.0);            // through the wall between k = 6 and k = 9
    keep.emplace_back(std::min(0.3 * k, 1.5), 0.0, 0.0);  // a plan at rest 0.25 m before U
    lo.push_back(Vec3::Constant(-100.0));
    hi.push_back(Vec3::Constant(100.0));
  }
  const std::vector<double> margin(11, 0.0);
  auto worst_keep_slack = [&](const StepRegions& out) {
    double worst = 1e300;
    for (int k = 1; k <= 10; ++k)
      for (const auto& h : out.step(k).rows()) worst = std::min(worst, h.b - h.a.dot(keep[k]));
    return worst;
  };
  StepRegions out(10, 4);
  (void)region.update(f, E, predicted, lo, hi, out);
  ASSERT_LT(worst_keep_slack(out), -0.5) << "precondition: a back-face row cuts the kept plan";
  const RegionInfo info = region.update(f, E, predicted, lo, hi, out, keep, margin);
  EXPECT_NE(info.status, RegionStatus::kInvalidInput);
  EXPECT_GE(worst_keep_slack(out), 0.0);
  int kept = 0, rows = 0;
  for (int k = 1; k <= 10; ++k) {
    kept += region.step_info(k).kept_rows;
    const auto& V = f.vertices_relative(0, k);
    for (const auto& h : out.step(k).rows()) {
      ++rows;
      for (Eigen::Index j = 0; j < V.cols(); ++j)  // U on the unsafe side of every row
        EXPECT_GE(h.a.dot(V.col(j) + f.translation(0, k)) - h.b, -1e-9) << "k=" << k;
    }
  }
  EXPECT_GT(kept, 0);
  EXPECT_GT(rows, 0);
}

TEST(ReachRegion, DegenerateInputsGiveStatusNotNaN) {
  ObstacleFieldOptions o;
  o.lowner_john = false;
  o.horizon = 3;
  ObstacleField f(o);
  f.add_static(4, geometry::Polytope::box(Vec3(1.0, -0.5, -0.5), Vec3(2.0, 0.5, 0.5)));
  ReachRegion region(f, 3);
  StepRegions out(3, 4);
  // Flat reach sets (a point, a disc): cholesky_factor is regularised, rows stay finite.
  std::vector<geometry::Ellipsoid3> E = {
      geometry::Ellipsoid3::point(Vec3::Zero()), geometry::Ellipsoid3::point(Vec3(0.2, 0, 0)),
      geometry::Ellipsoid3(Vec3(0.4, 0, 0), Vec3(1.0, 1.0, 0.0).asDiagonal()),
      geometry::Ellipsoid3(Vec3(1.5, 0, 0), Mat3::Zero())};
  std::vector<Vec3> pred = {Vec3::Zero(), Vec3(0.2, 0, 0), Vec3(0.4, 0, 0), Vec3(1.5, 0, 0)};
  RegionInfo info = region.update(f, E, pred, out);
  EXPECT_NE(info.status, RegionStatus::kInvalidInput);
  for (int k = 1; k <= 3; ++k) {
    for (const Halfspace& h : out.step(k).rows()) EXPECT_TRUE(h.a.allFinite() && std::isfinite(h.b));
  }
  EXPECT_EQ(out.step(1).size(), 0);  // a point 1 m from the obstacle: no intersection
  // Step 3: the point reach set lies inside U; the target is moved out and still separated.
  EXPECT_TRUE(region.step_info(3).target_moved);
  ASSERT_EQ(out.step(3).size(), 1);
  // Non-finite input: invalid for that step, others still computed.
  pred[2] = Vec3(std::nan(""), 0, 0);
  info = region.update(f, E, pred, out);
  EXPECT_EQ(info.status, RegionStatus::kInvalidInput);
  EXPECT_EQ(out.step(2).size(), 0);
  // Wrong sizes.
  StepRegions wrong(2, 4);
  EXPECT_EQ(region.update(f, E, pred, wrong).status, RegionStatus::kInvalidInput);
  EXPECT_THROW(ReachRegion(f, 0), InvalidArgument);
  ReachRegionOptions bad;
  bad.target_margin = -1.0;
  EXPECT_THROW(ReachRegion(f, 3, bad), InvalidArgument);
}

TEST(ReachRegion, UpdateFromForwardReachAllocatesNothing) {
  std::mt19937_64 rng(12);
  ObstacleFieldOptions o;
  o.lowner_john = false;
  o.horizon = 45;
  o.Ts = 1.5 / 45;
  ObstacleField f(o);
  for (int i = 0; i < 10; ++i) {
    f.add_static(i, random_box(rng));
    ASSERT_TRUE(f.set_translation(i, Vec3(0.8 + 0.5 * i, (i % 2 == 0 ? 1.0 : -1.0) * 0.9, 0.0)));
  }
  f.add_moving(77, random_box(rng));
  reach::ForwardReachOptions ro;
  ro.Ts = o.Ts;
  ro.N = 45;
  const reach::ForwardReach fr(ro, Vec3(2.0, 0.5, 2.0).cwiseAbs2().asDiagonal() * 3.0);
  reach::ForwardReachSets sets = fr.make_sets();
  ReachRegion region(f, 45);
  StepRegions out(45, 16);
  Vec6 x0;
  x0 << 0.0, 0.0, 0.0, 1.0, 0.0, 0.0;
  Vec6 xc;
  xc << 3.0, 0.0, 0.0, -0.5, 0.0, 0.0;
  RegionInfo info;
  {
    safeteleop::testing::AllocationScope scope;
    (void)f.set_state(10, xc, Vec3::Zero());
    (void)fr.update(x0, Vec3(0.5, 0.0, 0.0), sets);
    info = region.update(f, fr, sets, out);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_NE(info.status, RegionStatus::kInvalidInput);
  EXPECT_GT(info.rows, 10);
  for (int k = 1; k <= 45; ++k) {
    EXPECT_TRUE(out.step(k).contains(region.step_info(k).target_W, 1e-9)) << "k=" << k;
  }
}

}  // namespace
}  // namespace safeteleop::region
