// Obstacle registration in the cycle (issue 19): shapes first met inside Assistant::step() are registered
// there into the fixed-capacity registry, one shape's work each, with retired slots reused. Independent
// checks: an assistant that registers on the fly gives bit for bit the commands of one whose shapes were
// prepared (every method), an assistant whose slots were all retired and reused answers exactly as a new
// one, brod's pending obstacles (no BackwardReach table yet) keep every row the exact selection keeps.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "closed_loop.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::assist {
namespace {

constexpr std::uint32_t kIgnoredNotes = kNoteRegistered;

bool same_bits(const Vec3& a, const Vec3& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0;
}

Options options_for(Method m) {
  Options o;
  o.method = m;
  o.max_obstacles = 32;
  o.max_registered_obstacles = 80;
  o.deadline_us = 1e9;  // deterministic
  if (m == Method::robust || m == Method::tube)
    o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), 0.02 * 0.02 * Mat3::Identity());
  return o;
}

/// A corridor a sensor sweeps: boxes of three sizes (each defined at the origin, placed by offset_W) on both
/// sides of the x axis, and one box crossing it (moving). listed(p) is what the sensor sees from p: the
/// moving box and the corridor boxes within [p_x − 1, p_x + 6] m, in the order of first appearance.
struct Corridor {
  std::vector<geometry::Polytope> templates;  // one per size (brod: their tables)
  std::vector<geometry::Polytope> shapes;     // one object per corridor box (new to the assistant)
  std::vector<Obstacle> boxes;
  Obstacle mover;
  geometry::Polytope mover_shape = geometry::Polytope::box(Vec3(-0.3, -0.3, -0.3), Vec3(0.3, 0.3, 0.3));
  std::vector<Obstacle> list;

  Corridor() {
    const double half[3] = {0.25, 0.3, 0.35};
    for (double h : half) templates.push_back(geometry::Polytope::box(Vec3::Constant(-h), Vec3::Constant(h)));
    shapes.reserve(64);
    for (int i = 0; i < 60; ++i) {
      const double h = half[i % 3];
      shapes.push_back(geometry::Polytope::box(Vec3::Constant(-h), Vec3::Constant(h)));
      Obstacle o;
      o.shape = &shapes.back();
      o.id = 100 + i;
      o.offset_W = Vec3(1.5 + 0.5 * (i / 2), (i % 2 == 0 ? 1.0 : -1.0) * (0.95 + h), 0.0);
      boxes.push_back(o);
    }
    mover.shape = &mover_shape;
    mover.id = 7;
    mover.velocity_W = Vec3(0.0, 0.6, 0.0);
  }
  std::span<const Obstacle> listed(const Vec3& p, double t) {
    list.clear();
    mover.offset_W = Vec3(5.0, -3.0, 0.0) + t * mover.velocity_W;
    list.push_back(mover);
    for (const Obstacle& b : boxes) {
      if (b.offset_W.x() >= p.x() - 1.0 && b.offset_W.x() <= p.x() + 6.0) list.push_back(b);
    }
    return list;
  }
  /// Every obstacle in the order listed() first shows them.
  [[nodiscard]] std::vector<Obstacle> all() const {
    std::vector<Obstacle> out{mover};
    out.insert(out.end(), boxes.begin(), boxes.end());
    return out;
  }
  [[nodiscard]] std::vector<Obstacle> template_obstacles() const {
    std::vector<Obstacle> out;
    for (std::size_t i = 0; i < templates.size(); ++i) {
      Obstacle o;
      o.shape = &templates[i];
      o.id = 1000 + static_cast<int>(i);
      o.offset_W = Vec3(-50.0, 0.0, 0.0);
      out.push_back(o);
    }
    return out;
  }
};

class OnTheFly : public ::testing::TestWithParam<Method> {};

TEST_P(OnTheFly, RegisteringInTheCycleGivesExactlyThePreparedCommands) {
  const Method m = GetParam();
  Corridor scene;
  Assistant prepared(options_for(m)), on_the_fly(options_for(m));
  // both know the three sizes first (brod: their BackwardReach tables, shared by every box of that size)
  prepared.prepare(scene.template_obstacles());
  on_the_fly.prepare(scene.template_obstacles());
  prepared.prepare(scene.all());
  State s = testing::at(Vec3::Zero(), Vec3(0.5, 0.0, 0.0));
  const double Ts = 1.0 / prepared.options().rate;
  int registering_cycles = 0, acting = 0;
  for (int k = 0; k < 180; ++k) {
    const double t = k * Ts;
    const Vec3 a_op(1.0, k % 60 < 30 ? 0.4 : -0.4, 0.0);  // pushes into the walls
    const auto list = scene.listed(s.p_W, t);
    const Result a = prepared.step(t, s, a_op, list);
    const Result b = on_the_fly.step(t, s, a_op, list);
    ASSERT_TRUE(same_bits(a.a_assisted, b.a_assisted))
        << to_string(m) << " cycle " << k << ": " << a.a_assisted.transpose() << " vs "
        << b.a_assisted.transpose();
    ASSERT_EQ(a.status, b.status) << to_string(m) << " cycle " << k;
    ASSERT_EQ(a.notes & ~kIgnoredNotes, b.notes & ~kIgnoredNotes) << to_string(m) << " cycle " << k;
    ASSERT_EQ(a.active_obstacles, b.active_obstacles) << to_string(m) << " cycle " << k;
    EXPECT_EQ(a.notes & kNoteRegistered, 0u) << "the prepared assistant never registers";
    registering_cycles += (b.notes & kNoteRegistered) != 0 ? 1 : 0;
    acting += is_obstacle_status(a.status) || a.status == Status::monitoring ? 1 : 0;
    s = State::from_stacked(DoubleIntegrator::step(s.stacked(), a.a_assisted, Ts));
  }
  EXPECT_GE(registering_cycles, 5) << "new boxes kept appearing";
  EXPECT_GT(acting, 0) << "the obstacles shaped the command: the comparison is not vacuous";
}

TEST_P(OnTheFly, AnAssistantWhoseSlotsAreAllRetiredAnswersAsANewOne) {
  // capacity = max_obstacles = 10 and 10 new shapes every cycle: every slot is retired and reused each
  // cycle; after reset() its answer must be exactly the first answer of an assistant built for that cycle
  const Method m = GetParam();
  Options o = options_for(m);
  o.max_obstacles = 10;
  o.max_registered_obstacles = 10;
  Assistant reused(o);
  std::vector<geometry::Polytope> shapes;
  shapes.reserve(10 * 40);
  for (int c = 0; c < 40; ++c) {
    for (int i = 0; i < 10; ++i) {
      const double side = 0.2 + 0.01 * ((7 * c + 3 * i) % 17);
      const Vec3 centre(1.0 + 0.6 * i, (i % 2 == 0 ? 1.0 : -1.0) * (0.7 + 0.02 * (c % 5)), 0.05 * (c % 3));
      shapes.push_back(geometry::Polytope::box(centre - Vec3::Constant(side), centre + Vec3::Constant(side)));
    }
  }
  const State s = testing::at(Vec3::Zero(), Vec3(1.0, 0.2, 0.0));
  int acting = 0;
  for (int c = 0; c < 40; ++c) {
    std::vector<Obstacle> list;
    for (int i = 0; i < 10; ++i) {
      Obstacle ob;
      ob.shape = &shapes[static_cast<std::size_t>(10 * c + i)];
      ob.id = 10 * c + i;
      if (i == 3) ob.velocity_W = Vec3(0.0, -0.3, 0.0);  // one moving newcomer per cycle
      list.push_back(ob);
    }
    reused.reset();
    const Result r = reused.step(0.0, s, Vec3(1.5, 0.3, 0.0), list);
    Assistant fresh(o);
    const Result f = fresh.step(0.0, s, Vec3(1.5, 0.3, 0.0), list);
    ASSERT_TRUE(same_bits(r.a_assisted, f.a_assisted)) << to_string(m) << " cycle " << c;
    ASSERT_EQ(r.status, f.status) << to_string(m) << " cycle " << c;
    ASSERT_EQ(r.notes, f.notes) << to_string(m) << " cycle " << c;
    EXPECT_NE(r.notes & kNoteRegistered, 0u);
    EXPECT_EQ(r.notes & (kNoteRegistryFull | kNoteObstaclesDropped), 0u) << "a slot is always found";
    acting += r.status == Status::inactive ? 0 : 1;
  }
  EXPECT_GT(acting, 0);
}

INSTANTIATE_TEST_SUITE_P(Methods, OnTheFly,
                         ::testing::Values(Method::svm, Method::brod, Method::reach, Method::robust,
                                           Method::terminal, Method::tube, Method::guarded),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(OnTheFly, BrodPendingObstaclesKeepEveryRowOfTheExactSelection) {
  // without the templates' tables every new size is pending (no BackwardReach table in the cycle): BROD
  // may not clear it, so every obstacle the exact selection keeps also shapes the pending region
  Corridor scene;
  Assistant exact(options_for(Method::brod)), pending(options_for(Method::brod));
  exact.prepare(scene.all());
  State s = testing::at(Vec3::Zero(), Vec3(0.5, 0.0, 0.0));
  const double Ts = 1.0 / exact.options().rate;
  int extra = 0;
  for (int k = 0; k < 150; ++k) {
    const double t = k * Ts;
    const auto list = scene.listed(s.p_W, t);
    const Result a = exact.step(t, s, Vec3(1.0, 0.3, 0.0), list);
    const std::vector<int> kept(
        exact.diagnostics().active_obstacle_ids.begin(),
        exact.diagnostics().active_obstacle_ids.begin() + exact.diagnostics().active_count);
    const Result b = pending.step(t, s, Vec3(1.0, 0.3, 0.0), list);
    ASSERT_TRUE(b.a_assisted.allFinite());
    const auto& d = pending.diagnostics();
    for (const int id : kept) {
      EXPECT_NE(std::find(d.active_obstacle_ids.begin(), d.active_obstacle_ids.begin() + d.active_count, id),
                d.active_obstacle_ids.begin() + d.active_count)
          << "cycle " << k << ": obstacle " << id << " lost its row";
    }
    extra += b.active_obstacles - a.active_obstacles;
    s = State::from_stacked(DoubleIntegrator::step(s.stacked(), a.a_assisted, Ts));
  }
  EXPECT_GE(extra, 0);
  // prepare() builds the missing tables: from then on the two select alike
  pending.prepare(scene.all());
  for (int k = 150; k < 170; ++k) {
    const double t = k * Ts;
    const auto list = scene.listed(s.p_W, t);
    const Result a = exact.step(t, s, Vec3(1.0, 0.3, 0.0), list);
    const Result b = pending.step(t, s, Vec3(1.0, 0.3, 0.0), list);
    EXPECT_EQ(a.active_obstacles, b.active_obstacles) << "cycle " << k;
    s = State::from_stacked(DoubleIntegrator::step(s.stacked(), a.a_assisted, Ts));
  }
}

TEST(OnTheFly, CapacityIsValidatedAndPrepareReportsAFullRegistry) {
  Options o;
  o.max_obstacles = 4;
  o.max_registered_obstacles = 3;
  try {
    Assistant a(o);
    FAIL() << "capacity below max_obstacles accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("assist.max_registered_obstacles"), std::string::npos) << e.what();
  }
  o.max_registered_obstacles = 4;
  Assistant a(o);
  std::vector<geometry::Polytope> shapes;
  for (int i = 0; i < 5; ++i)
    shapes.push_back(geometry::Polytope::box(Vec3(2.0 * i + 3, 1, 0), Vec3(2.0 * i + 3.5, 1.5, 0.5)));
  std::vector<Obstacle> list;
  for (int i = 0; i < 5; ++i) {
    Obstacle ob;
    ob.shape = &shapes[static_cast<std::size_t>(i)];
    ob.id = i;
    list.push_back(ob);
  }
  try {
    a.prepare(list);
    FAIL() << "prepared 5 shapes into 4 slots";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("obstacles[4]"), std::string::npos) << e.what();
  }
  // the cycle retires instead: all five, four at a time, never full
  for (int c = 0; c < 5; ++c) {
    std::vector<Obstacle> four;
    for (int i = 0; i < 4; ++i) four.push_back(list[static_cast<std::size_t>((c + i) % 5)]);
    const Result r = a.step(0.0, testing::at(Vec3::Zero()), Vec3(1, 0, 0), four);
    EXPECT_EQ(r.notes & (kNoteRegistryFull | kNoteObstaclesDropped), 0u) << c;
    EXPECT_EQ((r.notes & kNoteRegistered) != 0, c > 0) << c;  // one newcomer per cycle after the first
  }
}

}  // namespace
}  // namespace safeteleop::assist
