// Closed-loop runner: log/summary consistency (summary recomputed from log.csv here), clearance
// recomputed independently (brute-force point-box distance), determinism, moving obstacles.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

// A box in front of the start; the operator pushes straight at it (method none: it collides).
constexpr const char* kCrashYaml = R"(
name: crash
duration: 4.0
seed: 3
vehicle: { model: double_integrator, radius: 0.3, initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] } }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity: { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist: { method: none, rate: 30, horizon: 1.5, safety_distance: 0.1 }
obstacles:
  - { name: front, box: { min: [2.0, -0.5, 0.0], max: [2.4, 0.5, 1.0] } }
  - { name: side, box: { min: [0.5, 1.0, 0.0], max: [1.5, 1.4, 1.0] } }
disturbance: { model: random, shape: [0.2, 0.2, 0.2], seed: 5 }
operator: { model: constant, constant: [0.6, 0.05, 0] }
goal: { position: [1.0, 0.0, 0.5], tolerance: 0.2 }
)";

io::Scenario crash() { return io::parse_scenario(kCrashYaml, "crash.yaml"); }

/// Exact signed distance point–box by clamping (inside: minus the distance to the nearest face).
double box_signed_distance(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  const Vec3 q = p.cwiseMax(lo).cwiseMin(hi);
  if ((q - p).norm() > 0.0) return (q - p).norm();
  double inside = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) inside = std::min({inside, p(i) - lo(i), hi(i) - p(i)});
  return -inside;
}

RunOptions quiet() {
  RunOptions o;
  o.record_timing = false;
  return o;
}

TEST(Runner, RowsAtAssistantRateAndTimesAreExact) {
  const RunOutput run = run_scenario(crash(), quiet());
  const std::size_t expected = static_cast<std::size_t>(std::ceil(4.0 * 30.0 - 1e-9));
  ASSERT_EQ(run.log.size(), expected);
  for (std::size_t k = 0; k < run.log.size(); ++k) {
    // t_k = first physics instant j h >= k Ts (h = 1 ms): within one physics step of k / 30.
    EXPECT_GE(run.log[k].t, k / 30.0 - 1e-9);
    EXPECT_LT(run.log[k].t, k / 30.0 + 1e-3);
  }
  EXPECT_NEAR(run.summary.duration_s, 4.0, 1e-12);
}

TEST(Runner, SummaryRecomputedFromLogCsvMatches) {
  const RunOutput run = run_scenario(crash(), quiet());
  const std::vector<io::LogRow> rows = io::parse_log_csv(io::log_csv(run.log));
  ASSERT_EQ(rows.size(), run.log.size());
  // Independent recomputation of every summary metric from the parsed CSV.
  double min_c = std::numeric_limits<double>::infinity(), sum_sq = 0.0, max_corr = 0.0;
  int fallback = 0, infeasible = 0;
  std::optional<double> t_goal;
  for (const io::LogRow& r : rows) {
    min_c = std::min({min_c, r.clearance, r.clearance_min});
    const double c = (r.a_assisted - r.a_operator).norm();
    sum_sq += c * c;
    max_corr = std::max(max_corr, c);
    const std::string st = assist::to_string(r.status);
    if (st == "fallback_previous_plan" || st == "fallback_previous_region" || st == "braking") ++fallback;
    if (st == "braking" || st == "invalid_input") ++infeasible;
    if (!t_goal && (r.state.p_W - Vec3(1.0, 0.0, 0.5)).norm() <= 0.2) t_goal = r.t;
  }
  const io::Summary& s = run.summary;
  EXPECT_EQ(s.steps, static_cast<int>(rows.size()));
  EXPECT_DOUBLE_EQ(s.min_clearance_m, min_c);
  EXPECT_EQ(s.collided, min_c < 0.0);
  EXPECT_NEAR(s.intervention_rms, std::sqrt(sum_sq / rows.size()), 1e-12);
  EXPECT_DOUBLE_EQ(s.max_corrective, max_corr);
  EXPECT_EQ(s.fallback_steps, fallback);
  EXPECT_EQ(s.infeasible_steps, infeasible);
  ASSERT_TRUE(t_goal.has_value());  // the straight flight passes x = 1 near the axis
  EXPECT_TRUE(s.reached_goal);
  EXPECT_DOUBLE_EQ(*s.time_to_goal_s, *t_goal);
  // And through summary.json.
  const io::Summary back = io::summary_from_json(nlohmann::json::parse(io::summary_to_json(s).dump()));
  EXPECT_EQ(back.steps, s.steps);
  EXPECT_DOUBLE_EQ(back.min_clearance_m, s.min_clearance_m);
  EXPECT_DOUBLE_EQ(back.intervention_rms, s.intervention_rms);
  EXPECT_EQ(back.collided, s.collided);
  EXPECT_EQ(back.time_to_goal_s, s.time_to_goal_s);
}

TEST(Runner, ClearanceMatchesBruteForceBoxDistanceAndCollisionIsSeen) {
  const RunOutput run = run_scenario(crash(), quiet());
  const Vec3 lo_a(2.0, -0.5, 0.0), hi_a(2.4, 0.5, 1.0), lo_b(0.5, 1.0, 0.0), hi_b(1.5, 1.4, 1.0);
  for (const io::LogRow& r : run.log) {
    const double brute =
        std::min(box_signed_distance(r.state.p_W, lo_a, hi_a), box_signed_distance(r.state.p_W, lo_b, hi_b)) -
        0.3;
    EXPECT_NEAR(r.clearance, brute, 1e-9) << "t = " << r.t;
    EXPECT_LE(r.clearance_min, r.clearance + 1e-15);
    // Over one cycle the vehicle moves at most |v| Ts + |a| Ts² / 2 (|v| <= ~2.5 m/s here).
    EXPECT_GE(r.clearance_min, r.clearance - 0.2);
  }
  // The physics-step positions (every 10th step) recomputed by brute force never go below the min.
  double brute_min = std::numeric_limits<double>::infinity();
  for (const Vec3& p : run.physics_positions_W) {
    brute_min = std::min(
        brute_min, std::min(box_signed_distance(p, lo_a, hi_a), box_signed_distance(p, lo_b, hi_b)) - 0.3);
  }
  EXPECT_GE(brute_min, run.summary.min_clearance_m - 1e-9);
  // Pass-through into the front box: penetration, reported as a collision.
  EXPECT_TRUE(run.summary.collided);
  EXPECT_LT(run.summary.min_clearance_m, 0.0);
  for (const io::LogRow& r : run.log) EXPECT_EQ(r.status, assist::Status::inactive);
}

TEST(Runner, DeterministicForASeedAndSeedMatters) {
  const std::string a = io::log_csv(run_scenario(crash(), quiet()).log);
  const std::string b = io::log_csv(run_scenario(crash(), quiet()).log);
  EXPECT_EQ(a, b);
  RunOptions other = quiet();
  other.seed = 4;
  const std::string c = io::log_csv(run_scenario(crash(), other).log);
  EXPECT_NE(a, c);  // the random disturbance depends on the run seed
}

TEST(Runner, NoDisturbanceConstantCommandMatchesClosedForm) {
  io::Scenario s = crash();
  s.disturbance.model = io::DisturbanceModel::none;
  s.obstacles.pop_back();
  RunOptions o = quiet();
  o.duration = 1.0;
  const RunOutput run = run_scenario(s, o);
  // p(t) = p0 + a t² / 2 with a = (0.6, 0.05, 0) (double integrator, exact discretisation).
  for (const io::LogRow& r : run.log) {
    const Vec3 expected = Vec3(0, 0, 0.5) + 0.5 * Vec3(0.6, 0.05, 0.0) * r.t * r.t;
    EXPECT_LT((r.state.p_W - expected).norm(), 1e-9) << "t = " << r.t;
    EXPECT_LT((r.a_assisted - Vec3(0.6, 0.05, 0.0)).norm(), 1e-15);
  }
}

TEST(Runner, PassThroughClipsToTheAccelerationBox) {
  io::Scenario s = crash();
  s.pilot.constant = Vec3(0.3, 0.9, 0.0);  // y beyond the 0.5 m/s² limit
  RunOptions o = quiet();
  o.duration = 0.5;
  const RunOutput run = run_scenario(s, o);
  for (const io::LogRow& r : run.log) {
    EXPECT_LE(r.a_assisted.y(), 0.5 + 1e-15);
    EXPECT_GE(r.a_assisted.y(), -0.5 - 1e-15);
  }
}

TEST(Runner, MovingObstacleStaysWithinItsMotionBoundsAndIsLogged) {
  io::Scenario s = crash();
  io::MotionSpec m;
  m.velocity = Vec3(0.0, -0.3, 0.0);
  m.acceleration_bound = Vec3(0.1, 0.1, 0.0);
  s.obstacles[1].motion = m;
  const RunOutput run = run_scenario(s, quiet());
  ASSERT_TRUE(run.obstacles_move);
  ASSERT_EQ(run.obstacle_log.size(), run.log.size());
  for (std::size_t k = 0; k < run.obstacle_log.size(); ++k) {
    const io::ObstacleRow& r = run.obstacle_log[k];
    EXPECT_EQ(r.obstacle, 1);
    EXPECT_DOUBLE_EQ(r.t, run.log[k].t);
    // |d - v t| <= a_max t² / 2 per axis.
    const Vec3 dev = r.offset_W - m.velocity * r.t;
    for (int i = 0; i < 3; ++i)
      EXPECT_LE(std::abs(dev(i)), 0.5 * m.acceleration_bound(i) * r.t * r.t + 1e-12);
    // The clearance uses the moved obstacle: brute force with the logged offset.
    const Vec3 lo_a(2.0, -0.5, 0.0), hi_a(2.4, 0.5, 1.0);
    const Vec3 lo_b = Vec3(0.5, 1.0, 0.0) + r.offset_W, hi_b = Vec3(1.5, 1.4, 1.0) + r.offset_W;
    const Vec3 p = run.log[k].state.p_W;
    EXPECT_NEAR(run.log[k].clearance,
                std::min(box_signed_distance(p, lo_a, hi_a), box_signed_distance(p, lo_b, hi_b)) - 0.3, 1e-9);
  }
  const std::string csv = io::obstacles_csv(run.obstacle_log, run.obstacle_names);
  EXPECT_EQ(csv.rfind("t,name,dx,dy,dz\n", 0), 0u);
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), run.obstacle_log.size() + 1);
  EXPECT_NE(csv.find(",side,"), std::string::npos);
}

TEST(Runner, PursuitOperatorReachesTheGoalWithoutObstacles) {
  io::Scenario s = crash();
  s.obstacles.clear();
  s.disturbance.model = io::DisturbanceModel::none;
  s.pilot = io::OperatorSpec{};
  s.pilot.model = io::OperatorModel::pursuit;
  s.pilot.path = {Vec3(0, 0, 0.5), Vec3(3, 0, 0.5)};
  s.pilot.speed = 0.8;
  s.goal = io::GoalSpec{Vec3(3, 0, 0.5), 0.3};
  s.duration = 10.0;
  const RunOutput run = run_scenario(s, quiet());
  EXPECT_TRUE(run.summary.reached_goal);
  EXPECT_FALSE(run.summary.collided);
  // No obstacle: clearance is +inf throughout.
  EXPECT_TRUE(std::isinf(run.summary.min_clearance_m));
}

TEST(Runner, BadOptionsThrowNamingTheField) {
  RunOptions o;
  o.duration = -1.0;
  try {
    (void)run_scenario(crash(), o);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("duration"), std::string::npos);
  }
  io::Scenario s = crash();
  s.physics.rate = 100.0;
  EXPECT_THROW((void)run_scenario(s, quiet()), InvalidArgument);
}

TEST(Runner, LogCsvRoundTripIsExact) {
  const RunOutput run = run_scenario(crash(), quiet());
  const std::vector<io::LogRow> rows = io::parse_log_csv(io::log_csv(run.log));
  ASSERT_EQ(rows.size(), run.log.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k].t, run.log[k].t);
    EXPECT_EQ(rows[k].state.p_W, run.log[k].state.p_W);
    EXPECT_EQ(rows[k].a_assisted, run.log[k].a_assisted);
    EXPECT_EQ(rows[k].clearance_min, run.log[k].clearance_min);
  }
  EXPECT_THROW((void)io::parse_log_csv("t,px\n1,2\n"), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::flight

namespace safeteleop::flight {
namespace {

TEST(RunnerWithAssistant, DefaultScenarioAssistedStaysClearWherePassThroughCollides) {
  const io::Scenario s = io::load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/default.yaml");
  RunOptions o;
  o.record_timing = false;
  o.method = assist::Method::none;
  const RunOutput raw = run_scenario(s, o);
  EXPECT_TRUE(raw.summary.collided);  // the operator flies into the end wall
  o.method = assist::Method::reach;
  o.dump_steps = true;
  const RunOutput assisted = run_scenario(s, o);
  EXPECT_FALSE(assisted.summary.collided);
  EXPECT_GT(assisted.summary.min_clearance_m, 0.0);
  EXPECT_GT(assisted.summary.correcting_steps, 0);
  // steps.jsonl: one parseable line per cycle, with N entries of half-spaces and N+1 planned positions.
  ASSERT_EQ(assisted.steps_jsonl.size(), assisted.log.size());
  const nlohmann::json j = nlohmann::json::parse(assisted.steps_jsonl.back());
  const int N = j.at("horizon").get<int>();
  EXPECT_EQ(N, 45);  // 1.5 s at 30 Hz
  EXPECT_EQ(static_cast<int>(j.at("halfspaces").size()), N);
  EXPECT_TRUE(j.at("planned_p").empty() || static_cast<int>(j.at("planned_p").size()) == N + 1);
  // The assisted command is a deterministic function of the seed too.
  EXPECT_EQ(io::log_csv(assisted.log), io::log_csv(run_scenario(s, o).log));
}

// Method none is the assistant's pass-through: each row's command is the operator's clipped to the
// acceleration box, status inactive, no active obstacle; steps.jsonl has one line per cycle.
TEST(RunnerWithAssistant, MethodNoneIsTheClippedCommandAndDumpsItsSteps) {
  io::Scenario s = io::load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/default.yaml");
  s.duration = 4.0;
  RunOptions o;
  o.record_timing = false;
  o.method = assist::Method::none;
  o.dump_steps = true;
  const RunOutput run = run_scenario(s, o);
  ASSERT_FALSE(run.log.empty());
  const assist::Box3& box = run.scenario.assist.acceleration;
  for (const io::LogRow& r : run.log) {
    EXPECT_EQ(r.a_assisted, Vec3(r.a_operator.cwiseMax(box.lower).cwiseMin(box.upper))) << r.t;
    EXPECT_EQ(r.status, assist::Status::inactive) << r.t;
    EXPECT_EQ(r.active_obstacles, 0) << r.t;
  }
  ASSERT_EQ(run.steps_jsonl.size(), run.log.size());
  const nlohmann::json j = nlohmann::json::parse(run.steps_jsonl.front());
  EXPECT_EQ(j.at("status").get<std::string>(), "inactive");
  EXPECT_TRUE(j.at("planned_p").empty());
  for (const Snapshot& snap : run.snapshots) {
    EXPECT_TRUE(snap.sets.planes.empty());
    EXPECT_TRUE(snap.sets.ellipsoids.empty());
    EXPECT_TRUE(snap.sets.planned_p_W.empty());
  }
}

}  // namespace
}  // namespace safeteleop::flight
