// The stages of one assistant cycle, each alone (src/assist/: obstacle registry, reach stage, region
// stage, constraint assembly, plan checks, plan memory), against independent computations.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "closed_loop.hpp"
#include "constraints.hpp"
#include "obstacle_registry.hpp"
#include "plan_memory.hpp"
#include "reach_stage.hpp"
#include "region_stage.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/geometry/inflation.hpp"
#include "safeteleop/mpc/formulation.hpp"
#include "safeteleop/region/svm_region.hpp"

namespace safeteleop::assist::detail {
namespace {

region::ObstacleFieldOptions field_options(int N, int capacity) {
  region::ObstacleFieldOptions fo;
  fo.vehicle_radius = 0.3;
  fo.safety_distance = 0.1;
  fo.Ts = 1.0 / 30.0;
  fo.horizon = N;
  fo.capacity = capacity;
  fo.lowner_john = false;
  return fo;
}

Obstacle obstacle(const geometry::Polytope& shape, int id, const Vec3& offset = Vec3::Zero()) {
  Obstacle o;
  o.shape = &shape;
  o.id = id;
  o.offset_W = offset;
  return o;
}

TEST(ObstacleRegistry, RegistersOnceLooksUpWithoutAllocatingAndParksAbsentObstacles) {
  const auto a = geometry::Polytope::box(Vec3(2, -0.5, -0.5), Vec3(3, 0.5, 0.5));
  const auto b = geometry::Polytope::box(Vec3(-3, -0.5, -0.5), Vec3(-2, 0.5, 0.5));
  ObstacleRegistry registry(field_options(10, 4), 4, 3);
  std::vector<Obstacle> list{obstacle(a, 7), obstacle(b, 9, Vec3(0, 1, 0))};
  std::uint32_t notes = 0;
  const auto first = registry.sync(list, notes);
  EXPECT_TRUE(first.registered);
  EXPECT_NE(notes & kNoteRegistered, 0u);
  EXPECT_EQ(first.used, 2);
  EXPECT_FALSE(first.any_moving);
  ASSERT_EQ(registry.size(), 2u);
  EXPECT_EQ(registry.user_id(0), 7);
  EXPECT_EQ(registry.user_id(1), 9);
  EXPECT_TRUE(registry.present(0) && registry.present(1));
  EXPECT_EQ(registry.field().translation(1, 0), Vec3(0, 1, 0));
  {
    testing::AllocationScope scope;
    notes = 0;
    list[1].offset_W = Vec3(0, 2, 0);
    const auto again = registry.sync(list, notes);
    EXPECT_FALSE(again.registered);
    EXPECT_EQ(notes, 0u);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(registry.field().translation(1, 0), Vec3(0, 2, 0));
  // b leaves the list: parked far away, still registered; a comes back at another list position
  std::vector<Obstacle> only_a{obstacle(a, 7)};
  notes = 0;
  (void)registry.sync(only_a, notes);
  EXPECT_EQ(notes, 0u);
  EXPECT_FALSE(registry.present(1));
  EXPECT_EQ(registry.field().translation(1, 0), Vec3::Constant(kParkDistance));
  EXPECT_EQ(registry.index_of_input(0), 0);
}

TEST(ObstacleRegistry, ReportsInvalidDroppedAndMovingObstacles) {
  const auto a = geometry::Polytope::box(Vec3(2, -0.5, -0.5), Vec3(3, 0.5, 0.5));
  ObstacleRegistry registry(field_options(10, 2), 2, 2);
  std::vector<Obstacle> list{obstacle(a, 1), obstacle(a, 2), obstacle(a, 3)};  // 3 > max_obstacles = 2
  list[1].offset_W.x() = std::nan("");
  std::uint32_t notes = 0;
  auto seen = registry.sync(list, notes);
  EXPECT_EQ(seen.used, 2);
  EXPECT_NE(notes & kNoteObstaclesDropped, 0u);
  EXPECT_NE(notes & kNoteObstacleInvalid, 0u);
  EXPECT_EQ(registry.index_of_input(1), -1);
  // a moving obstacle is a different entry than the same shape static; the registry (capacity 2) fills up
  std::vector<Obstacle> moving{obstacle(a, 1), obstacle(a, 1)};
  moving[1].velocity_W = Vec3(-1, 0, 0);
  notes = 0;
  seen = registry.sync(moving, notes);
  EXPECT_TRUE(seen.any_moving);
  EXPECT_EQ(registry.size(), 2u);
  EXPECT_TRUE(registry.moving(1));
  // setup never retires: with both slots taken prepare's registration has no slot
  EXPECT_EQ(registry.register_obstacle(obstacle(a, 5)), -1);
  // a registry built with fewer slots than obstacles per cycle (the Assistant forbids it): a new shape while
  // every slot holds a shape listed in this cycle finds no slot, is reported and ignored, nothing crashes
  ObstacleRegistry small(field_options(10, 2), 2, 3);
  std::vector<Obstacle> three{obstacle(a, 1), obstacle(a, 2), obstacle(a, 3)};
  notes = 0;
  seen = small.sync(three, notes);
  EXPECT_NE(notes & kNoteRegistryFull, 0u);
  EXPECT_NE(notes & kNoteObstaclesDropped, 0u);
  EXPECT_EQ(seen.registered, 2);
  EXPECT_EQ(small.index_of_input(0), 0);
  EXPECT_EQ(small.index_of_input(1), 1);
  EXPECT_EQ(small.index_of_input(2), -1);
  EXPECT_EQ(small.size(), 2u);
}

TEST(ObstacleRegistry, RetiresTheLeastRecentlySeenAbsentShapeIntoItsSlot) {
  // four slots, each cycle's list read in full: the fifth shape takes the slot of the shape seen least
  // recently among the absent ones, computed for that shape alone (the others' data stay bit for bit)
  std::vector<geometry::Polytope> shapes;
  for (int i = 0; i < 6; ++i)
    shapes.push_back(geometry::Polytope::box(Vec3(2.0 * i, 0, 0), Vec3(2.0 * i + 0.5 + 0.1 * i, 1, 1)));
  ObstacleRegistry registry(field_options(10, 4), 4, 4);
  std::uint32_t notes = 0;
  std::vector<Obstacle> all{obstacle(shapes[0], 0), obstacle(shapes[1], 1), obstacle(shapes[2], 2),
                            obstacle(shapes[3], 3)};
  auto seen = registry.sync(all, notes);
  EXPECT_EQ(seen.registered, 4);
  EXPECT_EQ(seen.retired, 0);
  std::vector<Obstacle> ab{all[0], all[3]};  // cycle 2: 1 and 2 absent
  (void)registry.sync(ab, notes);
  std::vector<Obstacle> b_only{all[1]};  // cycle 3: 1 seen again; last seen: 0 and 3 at 2, 1 at 3, 2 at 1
  (void)registry.sync(b_only, notes);
  const geometry::VertexMatrix V0 = registry.field().vertices_relative(0, 0);
  const geometry::VertexMatrix V2 = registry.field().vertices_relative(2, 0);
  std::vector<Obstacle> fifth{obstacle(shapes[4], 4, Vec3(0, 3, 0))};
  notes = 0;
  seen = registry.sync(fifth, notes);
  EXPECT_EQ(seen.registered, 1);
  EXPECT_EQ(seen.retired, 1);
  EXPECT_NE(notes & kNoteRegistered, 0u);
  EXPECT_EQ(registry.index_of_input(0), 2) << "shape 2 was seen least recently";
  EXPECT_EQ(registry.size(), 4u);
  EXPECT_EQ(registry.user_id(2), 4);
  EXPECT_EQ(registry.shape(2), &shapes[4]);
  // the slot holds exactly the undesirable set of the new shape (independent: geometry::inflate)
  const geometry::Polytope U = geometry::inflate(shapes[4], 0.4);
  EXPECT_EQ(registry.field().vertices_relative(2, 0), U.vertices());
  EXPECT_EQ(registry.field().offsets_relative(2, 0), U.b());
  EXPECT_EQ(registry.field().translation(2, 0), Vec3(0, 3, 0));
  EXPECT_EQ(registry.field().vertices_relative(0, 0), V0) << "the others are untouched";
  EXPECT_NE(registry.field().vertices_relative(2, 0), V2);
  // the retired shape comes back: a new registration, into the oldest absent slot (0 and 3 tie: lowest)
  std::vector<Obstacle> back{all[2]};
  notes = 0;
  seen = registry.sync(back, notes);
  EXPECT_EQ(seen.registered, 1);
  EXPECT_EQ(registry.index_of_input(0), 0);
  EXPECT_EQ(registry.user_id(0), 2);
  // clear(): every slot free, reused from the lowest index, nothing allocates
  {
    testing::AllocationScope scope;
    registry.clear();
    EXPECT_TRUE(registry.empty());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(registry.register_obstacle(obstacle(shapes[5], 5)), 0);
  EXPECT_EQ(registry.register_obstacle(obstacle(shapes[0], 0)), 1);
  EXPECT_EQ(registry.size(), 4u);
}

TEST(PlanMemory, ShiftsThePlanAndTheRegionByOneStep) {
  const int N = 5, M = 2;
  PlanMemory memory(N, M);
  PlanInputs u(3, N);
  for (int k = 0; k < N; ++k) u.col(k) = Vec3(k + 1.0, -k, 0.5 * k);
  memory.save_plan(u);
  PlanInputs shifted(3, N);
  memory.shifted_plan(shifted);
  for (int k = 0; k + 1 < N; ++k) EXPECT_EQ(Vec3(shifted.col(k)), Vec3(u.col(k + 1)));
  EXPECT_EQ(Vec3(shifted.col(N - 1)), Vec3::Zero());

  mpc::CondensedQpData d;
  d.halfspace_A.setZero(N * M, 3);
  d.halfspace_b.setZero(N * M);
  d.halfspace_count.setZero(N);
  for (int k = 0; k < N; ++k) {  // step k+1 has k % 2 + 1 rows, b = 10 (k+1) + j
    d.halfspace_count(k) = k % 2 + 1;
    for (int j = 0; j < d.halfspace_count(k); ++j) {
      d.halfspace_A.row(k * M + j) = Vec3::UnitX().transpose();
      d.halfspace_b(k * M + j) = 10.0 * (k + 1) + j;
    }
  }
  memory.save_region(d);
  EXPECT_TRUE(memory.region_valid());
  EXPECT_EQ(memory.region_age(), 0);
  memory.begin_cycle();
  EXPECT_EQ(memory.region_age(), 1);
  mpc::CondensedQpData e = d;
  e.halfspace_b.setConstant(-1.0);
  memory.shift_region_into(e);
  for (int k = 1; k <= N; ++k) {
    const int from = std::min(k + 1, N);
    ASSERT_EQ(e.halfspace_count(k - 1), d.halfspace_count(from - 1)) << "step " << k;
    for (int j = 0; j < e.halfspace_count(k - 1); ++j)
      EXPECT_EQ(e.halfspace_b((k - 1) * M + j), 10.0 * from + j);
  }
  memory.forget();
  EXPECT_FALSE(memory.plan_valid());
  EXPECT_FALSE(memory.region_valid());
}

TEST(PlanMemory, KeptPositionsWithoutAPlanBrakeAsHardAsTheBoxAllowsAndNeverReverse) {
  const int N = 45;
  const double Ts = 1.0 / 30.0;
  const Box3 box{Vec3(-2, -0.5, -2), Vec3(2, 0.5, 2)};
  PlanMemory memory(N, 1);
  std::vector<Vec3> keep(N + 1);
  const Vec6 x0 = (Vec6() << 1, 2, 3, 1.5, -0.5, 0.2).finished();
  memory.kept_positions(x0, Ts, box, keep);
  // independent: per axis, brake at the box limit until stopped within one period, then hold
  Vec3 p = x0.head<3>(), v = x0.tail<3>();
  for (int k = 0; k < N; ++k) {
    Vec3 a;
    for (int i = 0; i < 3; ++i) a(i) = std::clamp(-v(i) / Ts, box.lower(i), box.upper(i));
    const Vec3 v_next = v + Ts * a;
    for (int i = 0; i < 3; ++i) EXPECT_GE(v_next(i) * v(i), -1e-15) << "reversed on axis " << i;
    p += Ts * v + 0.5 * Ts * Ts * a;
    v = v_next;
    EXPECT_NEAR((keep[static_cast<std::size_t>(k) + 1] - p).norm(), 0.0, 1e-12);
  }
  EXPECT_LT(v.norm(), 1e-12);
}

TEST(PlanCheck, PlanViolationMeasuresEachKindOfConstraint) {
  const int N = 3, M = 1;
  const double Ts = 0.1;
  mpc::CondensedQpData d;
  d.input_lower = Vec3::Constant(-1);
  d.input_upper = Vec3::Constant(1);
  d.velocity_lower = Vec3::Constant(-1);
  d.velocity_upper = Vec3::Constant(1);
  d.halfspace_A.setZero(N * M, 3);
  d.halfspace_b.setZero(N * M);
  d.halfspace_count.setZero(N);
  Eigen::Matrix<double, 3, Eigen::Dynamic> margin = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, N);
  std::vector<Vec3> sp(N + 1), sv(N + 1);
  PlanInputs u = PlanInputs::Zero(3, N);
  const Vec6 x0 = Vec6::Zero();
  EXPECT_EQ(plan_violation(x0, u, constraints_of(d), margin, Ts, M, sp, sv), 0.0);
  u(0, 1) = 1.25;  // input box by 0.25
  EXPECT_NEAR(plan_violation(x0, u, constraints_of(d), margin, Ts, M, sp, sv), 0.25, 1e-15);
  u(0, 1) = 0.0;
  const Vec6 fast = (Vec6() << 0, 0, 0, 0.9, 0, 0).finished();
  margin(0, 2) = 0.2;  // v[3] = 0.9 in the box shrunk to 0.8: 0.1
  EXPECT_NEAR(plan_violation(fast, u, constraints_of(d), margin, Ts, M, sp, sv), 0.1, 1e-12);
  EXPECT_NEAR(sp[3].x(), 0.27, 1e-12);  // simulated through (3.28)
  margin.setZero();
  d.terminal_zero_velocity = true;  // v[N] = 0.9 ≠ 0
  EXPECT_NEAR(plan_violation(fast, u, constraints_of(d), margin, Ts, M, sp, sv), 0.9, 1e-12);
  d.terminal_zero_velocity = false;
  d.halfspace_count(1) = 1;  // x <= 0.1 at step 2, where x = 0.18
  d.halfspace_A.row(1) = Vec3::UnitX().transpose();
  d.halfspace_b(1) = 0.1;
  EXPECT_NEAR(plan_violation(fast, u, constraints_of(d), margin, Ts, M, sp, sv), 0.08, 1e-12);
  d.first_input_box = true;  // u[0] pinned to 0.5 while it is 0
  d.first_input_lower = d.first_input_upper = Vec3(0.5, 0, 0);
  d.halfspace_count(1) = 0;
  EXPECT_NEAR(plan_violation(fast, u, constraints_of(d), margin, Ts, M, sp, sv), 0.5, 1e-15);
  u(0, 0) = std::nan("");
  EXPECT_EQ(plan_violation(fast, u, constraints_of(d), margin, Ts, M, sp, sv), 1e300);
}

TEST(ConstraintAssembly, TightensRowsOfPresentObstaclesAndCapsThemPerStep) {
  const int N = 4, M = 2;
  const auto a = geometry::Polytope::box(Vec3(2, -0.5, -0.5), Vec3(3, 0.5, 0.5));
  ObstacleRegistry registry(field_options(N, 4), 4, 4);
  std::vector<Obstacle> list{obstacle(a, 11), obstacle(a, 12), obstacle(a, 13)};
  list[2].velocity_W = Vec3(-0.5, 0, 0);
  std::uint32_t notes = 0;
  (void)registry.sync(list, notes);
  region::StepRegions regions(N, 4);
  for (int k = 1; k <= N; ++k) {
    for (int i = 0; i < 3; ++i) {
      region::Halfspace h;
      h.a = Vec3::UnitX();
      h.b = 1.0 + 0.1 * i;
      h.obstacle_id = (k == 1 && i == 2) ? 1 : i;  // step 1: no row of the moving obstacle 2
      regions.step(k).push(h);
    }
  }
  mpc::Tightening t = mpc::no_tightening(N);
  mpc::CondensedQpData d;
  d.halfspace_A.setZero(N * M, 3);
  d.halfspace_b.setZero(N * M);
  d.halfspace_count.setZero(N);
  Diagnostics diag;
  diag.max_halfspaces_per_step = M;
  diag.halfspaces.assign(N * M, DiagnosticHalfspace{});
  diag.halfspace_count.assign(N, 0);
  diag.active_obstacle_ids.assign(4, -1);
  std::vector<char> has_row(4, 0);
  testing::AllocationScope scope;
  const AssembledRows rows = assemble_rows(regions, registry, t, M, d, diag, has_row);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(rows.total, N * M);   // 3 rows per step, capped at M = 2
  EXPECT_FALSE(rows.moving_row);  // the moving obstacle's rows were the third of each step: dropped
  for (int k = 1; k <= N; ++k) {
    EXPECT_EQ(d.halfspace_count(k - 1), M);
    EXPECT_EQ(d.halfspace_b((k - 1) * M), 1.0);
    EXPECT_EQ(diag.halfspaces[(k - 1) * M].obstacle_id, 11);
  }
  EXPECT_TRUE(has_row[0] && has_row[1] && has_row[2]);  // marked even where the cap dropped the row
  record_active_obstacles(registry, 3, list, has_row, diag);
  EXPECT_EQ(diag.active_count, 3);
  // a tightening margin is subtracted from b; rows of an absent obstacle are skipped
  t.active = true;
  t.exact = false;
  for (int k = 0; k <= N; ++k) t.position_shape[static_cast<std::size_t>(k)] = 0.04 * Mat3::Identity();
  std::vector<Obstacle> first_only{obstacle(a, 11)};
  (void)registry.sync(first_only, notes);
  const AssembledRows tight = assemble_rows(regions, registry, t, M, d, diag, has_row);
  EXPECT_EQ(tight.total, N);
  EXPECT_NEAR(d.halfspace_b(0), 1.0 - 0.2, 1e-12);  // √(aᵀ Q a) = 0.2 (6.44)
  EXPECT_NEAR(diag.halfspaces[0].margin, 0.2, 1e-12);
}

TEST(ConstraintAssembly, LimitedCommandIsTheSmallestChangeThatKeepsTheNextVelocityInItsBox) {
  const int N = 3;
  const double Ts = 0.1;
  const Box3 acc{Vec3::Constant(-2), Vec3::Constant(2)};
  mpc::CondensedQpData d;
  d.velocity_lower = Vec3::Constant(-1);
  d.velocity_upper = Vec3::Constant(1);
  d.velocity_margin = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, N);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ua(-2, 2), uv(-1, 1);
  for (int trial = 0; trial < 1000; ++trial) {
    const Vec3 a_h(ua(rng), ua(rng), ua(rng)), v(uv(rng), uv(rng), uv(rng));
    const Vec3 a = limited_command(a_h, v, d, Ts, acc);
    for (int i = 0; i < 3; ++i) {
      const double v_next = v(i) + Ts * a(i);
      EXPECT_LE(std::abs(v_next), 1.0 + 1e-12);
      // unchanged when the command keeps the limit; else it ends exactly on the limit it would cross
      if (std::abs(v(i) + Ts * a_h(i)) <= 1.0)
        EXPECT_EQ(a(i), a_h(i));
      else
        EXPECT_NEAR(std::abs(v_next), 1.0, 1e-12);
    }
  }
}

TEST(RegionStage, SvmStageWritesWhatTheRegionModuleComputesAndBrodFallsBackBeforeItsRebuild) {
  const int N = 10;
  const auto a = geometry::Polytope::box(Vec3(1.5, -0.5, -0.5), Vec3(2.5, 0.5, 0.5));
  Options opt;
  ObstacleRegistry registry(field_options(N, 4), 4, 4);
  std::vector<Obstacle> list{obstacle(a, 0)};
  std::uint32_t notes = 0;
  (void)registry.sync(list, notes);
  const geometry::Ellipsoid3 ball = geometry::Ellipsoid3::ball(Vec3::Zero(), 1.0);
  RegionInput in;
  in.x0 = (Vec6() << 0, 0.1, 0, 1, 0, 0).finished();
  region::StepRegions expected(N, 4), got(N, 4);
  (void)region::svm_step_regions(registry.field(), in.x0.head<3>(), expected);
  for (const mpc::Formulation& form : {mpc::Formulation::svm(), mpc::Formulation::brod()}) {
    const auto stage = make_region_stage(registry.field(), form, opt, N, 4, ball, ball);
    ASSERT_NE(stage, nullptr);
    (void)stage->update(registry.field(), in, got);  // brod before rebuild(): the conservative SVM region
    for (int k = 1; k <= N; ++k) {
      ASSERT_EQ(got.step(k).size(), expected.step(k).size());
      for (int j = 0; j < got.step(k).size(); ++j) {
        EXPECT_EQ(got.step(k)[j].a, expected.step(k)[j].a);
        EXPECT_EQ(got.step(k)[j].b, expected.step(k)[j].b);
      }
    }
  }
  EXPECT_EQ(make_region_stage(registry.field(), mpc::Formulation::none(), opt, N, 4, ball, ball), nullptr);
}

TEST(ReachStage, SampledTrajectoriesStayInsideTheReachableBoxesAndTheTargetsKeepTheVelocityBox) {
  Options opt;
  opt.method = Method::reach;
  const int N = 45;
  const geometry::Ellipsoid3 input_set(Vec3::Zero(), (3.0 * Vec3(4, 0.25, 4)).asDiagonal().toDenseMatrix());
  mpc::Formulation form = mpc::Formulation::reach();
  form.reach_box_filter = true;
  const mpc::Tightening none = mpc::no_tightening(N);
  ReachStage stage(opt, form, N, input_set, none);
  Diagnostics diag;
  diag.reach_center.assign(N + 1, Vec3::Zero());
  diag.reach_shape.assign(N + 1, Mat3::Zero());
  const Vec6 x0 = (Vec6() << 0, 0, 1, 1.2, -0.3, 0).finished();
  std::vector<Vec3> u_h(N, Vec3(2, 0.5, 0));
  {
    testing::AllocationScope scope;
    stage.targets(x0, u_h);
    stage.update(x0, diag);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_TRUE(diag.reach_valid);
  const double Ts = 1.0 / 30.0;
  // targets: the velocity implied by consecutive targets never leaves the box
  for (int k = 0; k < N; ++k) {
    const Vec3 dp = stage.predicted()[k + 1] - stage.predicted()[k];
    EXPECT_LE(dp.x() / Ts, opt.velocity.upper.x() + 1e-9);
  }
  // random admissible input sequences (inputs in the box, velocity kept in its box) stay in the boxes
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u01(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    Vec3 p = x0.head<3>(), v = x0.tail<3>();
    for (int k = 1; k <= N; ++k) {
      Vec3 a;
      for (int i = 0; i < 3; ++i) {
        a(i) = opt.acceleration.lower(i) + u01(rng) * (opt.acceleration.upper(i) - opt.acceleration.lower(i));
        const double lo = (std::min(opt.velocity.lower(i), v(i)) - v(i)) / Ts;
        const double hi = (std::max(opt.velocity.upper(i), v(i)) - v(i)) / Ts;
        a(i) = std::clamp(a(i), lo, hi);
      }
      p += Ts * v + 0.5 * Ts * Ts * a;
      v += Ts * a;
      for (int i = 0; i < 3; ++i) {
        EXPECT_GE(p(i), stage.box_lower()[k](i) - 1e-9) << "k " << k;
        EXPECT_LE(p(i), stage.box_upper()[k](i) + 1e-9) << "k " << k;
      }
    }
  }
}

}  // namespace
}  // namespace safeteleop::assist::detail
