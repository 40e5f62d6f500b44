// Pass-through after an obstacle leaves the reachable set: in the first cycle in which no position
// reachable at any horizon step (region::reachable_box, input and velocity boxes) meets the undesirable
// set U = obstacle box pushed out by R + d_s on every facet (4.5), the Ch. 7 methods must be `inactive`
// with a_assisted == a_operator exactly — no braking left over from v[N] = 0 (7.3c) or from the
// fallback ladder reusing the previous plan (Ch. 7 Prop. 1) or region (end of 7.2.3).
#include <gtest/gtest.h>

#include "closed_loop.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/region/svm_region.hpp"

namespace safeteleop::assist {
namespace {

// U of an axis-aligned box is the box grown by R + d_s; a box meets a box iff they overlap on every axis.
bool reachable_box_meets_U(const Options& o, const State& x, const Vec3& lo, const Vec3& hi) {
  region::BoxReachLimits limits;
  limits.a_lower = o.acceleration.lower;
  limits.a_upper = o.acceleration.upper;
  limits.v_lower = o.velocity.lower;
  limits.v_upper = o.velocity.upper;
  limits.Ts = 1.0 / o.rate;
  limits.steps = static_cast<int>(std::round(o.horizon * o.rate));
  const double r = o.vehicle_radius + o.safety_distance;
  const Vec6 x6 = x.stacked();
  for (int k = 1; k <= limits.steps; ++k) {
    Vec3 b_lo, b_hi;
    region::reachable_box(x6, limits, k * limits.Ts, b_lo, b_hi);
    if ((b_hi.array() >= lo.array() - r).all() && (b_lo.array() <= hi.array() + r).all()) return true;
  }
  return false;
}

TEST(AssistPassThrough, ObstacleLeavingTheReachableSetReleasesInTheNextCycle) {
  // Flying away from a box past its corner region: first reachable (the Ch. 7 methods brake for
  // v[N] = 0), then out of reach for good.
  const Vec3 lo(1.0, 0.6, 1.5), hi(2.0, 1.6, 2.5);
  testing::Scene scene;
  scene.add_box(lo, hi);
  for (const Method m : {Method::terminal, Method::tube, Method::guarded}) {
    Options o;
    o.method = m;
    Assistant assistant(o);
    assistant.prepare(scene.obstacles);
    State x;
    x.p_W = Vec3(0.4, 0.0, 1.6);
    x.v_W = Vec3(-1.0, -0.2, 0.0);
    const Vec3 a_operator(0.0, -0.05, 0.0);  // its prediction stays inside the velocity box
    const double Ts = 1.0 / o.rate;
    const Mat6 A = DoubleIntegrator::A_d(Ts);
    const Mat63 B = DoubleIntegrator::B_d(Ts);
    int acted = 0, released = 0;
    bool was_reachable = false;
    for (int cycle = 0; cycle < 90; ++cycle) {
      const bool reachable = reachable_box_meets_U(o, x, lo, hi);
      const Vec3 v_end = x.v_W + o.horizon * a_operator;
      ASSERT_TRUE((v_end.array() >= o.velocity.lower.array()).all() &&
                  (v_end.array() <= o.velocity.upper.array()).all());
      const Result r = assistant.step(cycle * Ts, x, a_operator, scene.obstacles);
      if (reachable) {
        if (r.status != Status::inactive) ++acted;
      } else {
        if (was_reachable) ++released;
        EXPECT_EQ(r.status, Status::inactive) << to_string(m) << " cycle " << cycle;
        EXPECT_EQ(r.a_assisted, a_operator) << to_string(m) << " cycle " << cycle;
      }
      was_reachable = reachable;
      const Vec6 next = A * x.stacked() + B * r.a_assisted;  // (3.28)
      x.p_W = next.head<3>();
      x.v_W = next.tail<3>().cwiseMax(o.velocity.lower).cwiseMin(o.velocity.upper);
    }
    EXPECT_GT(acted, 0) << to_string(m) << ": the scene must start with the obstacle in reach";
    EXPECT_EQ(released, 1) << to_string(m) << ": one transition out of reach";
  }
}

}  // namespace
}  // namespace safeteleop::assist
