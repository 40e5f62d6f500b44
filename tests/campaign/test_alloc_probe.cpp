// The real-time path allocates nothing over campaign scenes: the assistant of each method is built and
// prepared for five generated scenes (pillar forest, moving crossing, disturbance, wall head-on, narrow
// gap), then stepped 150 cycles per scene with a full-acceleration pilot (correcting and braking cycles,
// moving obstacles); the stepping phase must make zero heap allocations: operator new counted by
// tests/support/alloc_counter.hpp, and under AddressSanitizer also every malloc (the sanitizer's allocator
// hooks; this sees what operator new does not, e.g. Eigen's heap storage, which uses std::malloc).
// This was `safeteleop campaign alloc-probe`.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <memory>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/campaign/generator.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/scenario.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SAFETELEOP_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SAFETELEOP_TEST_ASAN 1
#endif
#endif

#ifdef SAFETELEOP_TEST_ASAN
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif

namespace safeteleop::campaign {
namespace {

#ifdef SAFETELEOP_TEST_ASAN
std::atomic<bool> g_counting{false};
std::atomic<long> g_mallocs{0};
void on_malloc(const volatile void*, std::size_t) {
  if (g_counting.load(std::memory_order_relaxed)) g_mallocs.fetch_add(1, std::memory_order_relaxed);
}
void on_free(const volatile void*) {}
#endif

struct Scene {
  std::vector<geometry::Polytope> shapes;
  std::vector<assist::Obstacle> obstacles;
  std::unique_ptr<assist::Assistant> assistant;
  State state;
};

std::vector<Scene> probe_scenes(assist::Method method, std::uint64_t seed) {
  CampaignOptions o;
  o.families = {CampaignFamily::pillar_forest, CampaignFamily::moving_crossing, CampaignFamily::disturbance,
                CampaignFamily::wall_head_on, CampaignFamily::gap_narrow};
  std::vector<Scene> scenes(5);
  for (int i = 0; i < 5; ++i) {
    const io::Scenario sc = generate_scenario(seed, i, o).scenario;
    Scene& u = scenes[static_cast<std::size_t>(i)];
    for (const io::ObstacleSpec& spec : sc.obstacles) u.shapes.push_back(io::make_polytope(spec));
    for (std::size_t k = 0; k < u.shapes.size(); ++k) {
      assist::Obstacle ob;
      ob.shape = &u.shapes[k];
      ob.id = static_cast<int>(k);
      if (sc.obstacles[k].motion) {
        ob.velocity_W = sc.obstacles[k].motion->velocity;
        ob.Q_accel = sc.obstacles[k].motion->Q_accel;
      }
      u.obstacles.push_back(ob);
    }
    assist::Options opt = sc.assist;
    opt.method = method;
    opt.deadline_us = 1e9;
    u.assistant = std::make_unique<assist::Assistant>(opt);
    u.assistant->prepare(u.obstacles);
    u.state = sc.vehicle.initial;
  }
  return scenes;
}

class AllocationProbe : public ::testing::TestWithParam<assist::Method> {};

TEST_P(AllocationProbe, SteppingOverCampaignScenesAllocatesNothing) {
  const assist::Method method = GetParam();
  std::vector<Scene> scenes = probe_scenes(method, 1);
  constexpr int kCycles = 150;
  std::size_t statuses[assist::kAllStatuses.size()] = {};
  std::size_t allocations = 0;
#ifdef SAFETELEOP_TEST_ASAN
  static const bool hooked = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free) != 0;
  ASSERT_TRUE(hooked);
  g_mallocs = 0;
  g_counting = true;
#endif
  {
    // ---- stepping phase: nothing below may allocate ----
    const safeteleop::testing::AllocationScope scope;
    for (int k = 0; k < kCycles; ++k) {
      for (Scene& u : scenes) {
        const double Ts = 1.0 / u.assistant->options().rate;
        const double t = k * Ts;
        for (assist::Obstacle& ob : u.obstacles) ob.offset_W = t * ob.velocity_W;
        const Vec3 a_h(u.assistant->options().acceleration.upper.x(), (k / 20) % 2 == 0 ? 0.3 : -0.3, 0.0);
        const assist::Result r = u.assistant->step(t, u.state, a_h, u.obstacles);
        ++statuses[static_cast<int>(r.status)];
        const Vec6 x = DoubleIntegrator::step(u.state.stacked(), r.a_assisted, Ts);
        u.state.p_W = x.head<3>();
        u.state.v_W = x.tail<3>();
      }
    }
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0u) << assist::to_string(method);
#ifdef SAFETELEOP_TEST_ASAN
  g_counting = false;
  EXPECT_EQ(g_mallocs.load(), 0) << assist::to_string(method) << ": mallocs during stepping (ASan hooks)";
#endif
  // The probe is not vacuous: the pilot pushes into obstacles, so the assistant acts.
  std::size_t acting = 0;
  for (std::size_t i = 0; i < assist::kAllStatuses.size(); ++i) {
    if (assist::is_obstacle_status(assist::kAllStatuses[i])) acting += statuses[i];
  }
  EXPECT_GT(acting, 0u) << assist::to_string(method);
}

// Issue 19: a world that changes every cycle. 10 static shapes the assistant has never seen appear in
// every cycle (boxes of varying size and random convex hulls; 20 registry slots, so each cycle retires the
// shapes of the cycle before last), a prepared moving obstacle crosses, prepared walls vanish and come
// back. Every method; nothing in the stepping phase may allocate (operator new, and under ASan malloc).
class ChangingWorldProbe : public ::testing::TestWithParam<assist::Method> {};

TEST_P(ChangingWorldProbe, NewShapesEveryCycleAllocateNothing) {
  const assist::Method method = GetParam();
  assist::Options o;
  o.method = method;
  o.max_obstacles = 16;
  o.max_registered_obstacles = 20;
  o.deadline_us = 1e9;
  if (method == assist::Method::robust || method == assist::Method::tube)
    o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), 0.02 * 0.02 * Mat3::Identity());
  assist::Assistant assistant(o);
  constexpr int kCycles = 120, kNew = 10;
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<geometry::Polytope> fresh;  // the sensor's shapes, built before the stepping phase
  fresh.reserve(kCycles * kNew);
  for (int c = 0; c < kCycles; ++c) {
    for (int i = 0; i < kNew; ++i) {
      const Vec3 centre(1.0 + 0.05 * c + 0.7 * i, (i % 2 == 0 ? 1.0 : -1.0) * (0.9 + 0.1 * u(rng)),
                        0.1 * u(rng));
      if (i % 3 == 2) {  // a random hull (at most 12 points: well within 32 faces)
        std::vector<Vec3> pts;
        for (int k = 0; k < 12; ++k) pts.push_back(centre + 0.3 * Vec3(u(rng), u(rng), u(rng)));
        fresh.push_back(geometry::Polytope::from_vertices(pts));
      } else {
        const Vec3 h(0.2 + 0.1 * std::abs(u(rng)), 0.2 + 0.1 * std::abs(u(rng)), 0.3);
        fresh.push_back(geometry::Polytope::box(centre - h, centre + h));
      }
    }
  }
  std::vector<geometry::Polytope> known{geometry::Polytope::box(Vec3(-0.3, -0.3, -0.3), Vec3(0.3, 0.3, 0.3)),
                                        geometry::Polytope::box(Vec3(3.0, 2.0, -1.0), Vec3(9.0, 2.3, 1.0)),
                                        geometry::Polytope::box(Vec3(3.0, -2.3, -1.0), Vec3(9.0, -2.0, 1.0))};
  std::vector<assist::Obstacle> prepared(3);
  for (int i = 0; i < 3; ++i) {
    prepared[static_cast<std::size_t>(i)].shape = &known[static_cast<std::size_t>(i)];
    prepared[static_cast<std::size_t>(i)].id = 10000 + i;
  }
  prepared[0].velocity_W = Vec3(0.0, 0.5, 0.0);  // crossing
  assistant.prepare(prepared);
  std::vector<assist::Obstacle> list;
  list.reserve(32);
  State s;
  s.v_W = Vec3(0.8, 0.0, 0.0);
  std::size_t allocations = 0, registering = 0, acting = 0;
#ifdef SAFETELEOP_TEST_ASAN
  static const bool hooked = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free) != 0;
  ASSERT_TRUE(hooked);
  g_mallocs = 0;
  g_counting = true;
#endif
  {
    const safeteleop::testing::AllocationScope scope;
    const double Ts = 1.0 / assistant.options().rate;
    for (int c = 0; c < kCycles; ++c) {
      const double t = c * Ts;
      list.clear();
      prepared[0].offset_W = Vec3(4.0, -2.0, 0.0) + t * prepared[0].velocity_W;
      list.push_back(prepared[0]);
      if ((c / 10) % 2 == 0) {  // the walls vanish and come back
        list.push_back(prepared[1]);
        list.push_back(prepared[2]);
      }
      for (int i = 0; i < kNew; ++i) {
        assist::Obstacle ob;
        ob.shape = &fresh[static_cast<std::size_t>(c * kNew + i)];
        ob.id = c * kNew + i;
        list.push_back(ob);
      }
      const assist::Result r = assistant.step(t, s, Vec3(1.0, 0.3, 0.0), list);
      registering += (r.notes & assist::kNoteRegistered) != 0 ? 1 : 0;
      acting += r.status == assist::Status::inactive ? 0 : 1;
      EXPECT_EQ(r.notes & assist::kNoteObstacleInvalid, 0u) << c;
      s = State::from_stacked(DoubleIntegrator::step(s.stacked(), r.a_assisted, Ts));
    }
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0u) << assist::to_string(method);
#ifdef SAFETELEOP_TEST_ASAN
  g_counting = false;
  EXPECT_EQ(g_mallocs.load(), 0) << assist::to_string(method) << ": mallocs during stepping (ASan hooks)";
#endif
  EXPECT_EQ(registering, static_cast<std::size_t>(kCycles)) << "every cycle registered its new shapes";
  EXPECT_GT(acting, 0u) << "the obstacles shaped the command";
}

INSTANTIATE_TEST_SUITE_P(Methods, ChangingWorldProbe,
                         ::testing::Values(assist::Method::svm, assist::Method::brod, assist::Method::reach,
                                           assist::Method::robust, assist::Method::terminal,
                                           assist::Method::tube, assist::Method::guarded),
                         [](const ::testing::TestParamInfo<assist::Method>& info) {
                           return std::string(assist::to_string(info.param));
                         });

INSTANTIATE_TEST_SUITE_P(Methods, AllocationProbe,
                         ::testing::Values(assist::Method::guarded, assist::Method::tube,
                                           assist::Method::terminal, assist::Method::reach),
                         [](const ::testing::TestParamInfo<assist::Method>& info) {
                           return std::string(assist::to_string(info.param));
                         });

}  // namespace
}  // namespace safeteleop::campaign
