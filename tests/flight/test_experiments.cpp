// The thesis's qualitative claims on the shipped experiment files (docs/experiments.md), as closed-loop
// properties measured by the runner (exact clearance to the true obstacles, intervention RMS of
// a_assisted - a_operator, goal reached by the simulated operator). Timing off: deterministic.
#include <gtest/gtest.h>

#include <string>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

io::Summary fly(const std::string& file, assist::Method method) {
  const io::Scenario s = io::load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/" + file);
  RunOptions o;
  o.record_timing = false;
  o.method = method;
  return run_scenario(s, o).summary;
}

// Fig. 4.4 / 4.5: SVM planes correct beside obstacles the vehicle cannot reach; BROD (Ch. 4) does not.
TEST(Experiments, Fig4_4BrodInterferesFarLessThanSvmBesideObstacles) {
  const io::Summary svm = fly("ch4-fig4.4-side-obstacles.yaml", assist::Method::svm);
  const io::Summary brod = fly("ch4-fig4.4-side-obstacles.yaml", assist::Method::brod);
  EXPECT_FALSE(svm.collided);
  EXPECT_FALSE(brod.collided);
  EXPECT_LT(brod.intervention_rms, svm.intervention_rms / 3.0);
  EXPECT_TRUE(brod.reached_goal);
}

// Fig. 5.4: the reach-based region interferes less than SVM planes between two pairs of obstacles.
TEST(Experiments, Fig5_4ReachRegionInterferesLessThanSvmAndReachesTheGoal) {
  const io::Summary svm = fly("ch5-fig5.4-two-pairs.yaml", assist::Method::svm);
  const io::Summary reach = fly("ch5-fig5.4-two-pairs.yaml", assist::Method::reach);
  EXPECT_FALSE(svm.collided);
  EXPECT_FALSE(reach.collided);
  EXPECT_LT(reach.intervention_rms, svm.intervention_rms / 3.0);
  EXPECT_TRUE(reach.reached_goal);
  EXPECT_FALSE(svm.reached_goal);
}

// Fig. 5.6: the second pair blocks the straight way; unassisted the operator clips an obstacle, the
// reach region guides the vehicle through the opening to the goal behind it.
TEST(Experiments, Fig5_6ReachGuidesThroughTheOpeningToTheGoal) {
  const io::Summary none = fly("ch5-fig5.6-two-pairs-blocked.yaml", assist::Method::none);
  const io::Summary reach = fly("ch5-fig5.6-two-pairs-blocked.yaml", assist::Method::reach);
  EXPECT_TRUE(none.collided);
  EXPECT_FALSE(reach.collided);
  EXPECT_GT(reach.min_clearance_m, 0.1);  // the safety distance d_s = 0.1 m is kept
  EXPECT_TRUE(reach.reached_goal);
}

// Fig. 7.2 / 7.4: the terminal constraint v[N] = 0 (7.3) stops the vehicle before a blocking obstacle
// under full forward command without a single fallback, and beside obstacles it interferes little.
TEST(Experiments, Fig7_4TerminalStopsBeforeTheBlockingObstacleWithoutFallback) {
  const io::Summary none = fly("ch7-fig7.4-blocking-obstacle.yaml", assist::Method::none);
  const io::Summary terminal = fly("ch7-fig7.4-blocking-obstacle.yaml", assist::Method::terminal);
  EXPECT_TRUE(none.collided);
  EXPECT_FALSE(terminal.collided);
  EXPECT_EQ(terminal.fallback_steps, 0);
  EXPECT_EQ(terminal.infeasible_steps, 0);
  const io::Summary side = fly("ch7-fig7.2-side-obstacles.yaml", assist::Method::terminal);
  EXPECT_FALSE(side.collided);
  EXPECT_TRUE(side.reached_goal);
  EXPECT_LT(side.intervention_rms, 0.1);
}

// Fig. 6.2: with a random disturbance inside the modelled set, the robust and tube formulations never
// collide where pass-through does.
TEST(Experiments, Fig6_2RobustFormulationsStayClearUnderTheModelledDisturbance) {
  EXPECT_TRUE(fly("ch6-fig6.2-disturbance.yaml", assist::Method::none).collided);
  EXPECT_FALSE(fly("ch6-fig6.2-disturbance.yaml", assist::Method::robust).collided);
  EXPECT_FALSE(fly("ch6-fig6.2-disturbance.yaml", assist::Method::tube).collided);
}

// Fig. 7.6 / 7.8 (Ch. 7's claim): the tube's closed-loop margins (mRPI, (7.27)) let the vehicle through
// gaps where the open-loop robust margins of Ch. 6 (6.44) leave no feasible plan: under the worst-case
// (7.6) and a random (7.8) disturbance inside the modelled set, `tube` reaches the goal behind the
// obstacles without an infeasible cycle, `robust` does not reach it.
TEST(Experiments, Fig7_6And7_8TubePassesTheGapsWhereOpenLoopRobustCannot) {
  for (const char* file : {"ch7-fig7.6-tube-two-pairs.yaml", "ch7-fig7.8-tube-three-blocking.yaml"}) {
    const io::Summary tube = fly(file, assist::Method::tube);
    const io::Summary robust = fly(file, assist::Method::robust);
    EXPECT_FALSE(tube.collided) << file;
    EXPECT_EQ(tube.infeasible_steps, 0) << file;
    EXPECT_TRUE(tube.reached_goal) << file;
    EXPECT_FALSE(robust.collided) << file;
    EXPECT_FALSE(robust.reached_goal) << file;
  }
}

}  // namespace
}  // namespace safeteleop::flight
