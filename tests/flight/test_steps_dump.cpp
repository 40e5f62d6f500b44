// steps.jsonl checked field by field, independently of the assistant (issue 5: "so anyone can check them
// independently"). Every line of a `--dump-steps` run is parsed and compared with the scenario's true
// obstacle geometry and with log.csv:
//   - t and status are those of the log row of the same cycle;
//   - every half-space a^T p <= b of step k has |a| = 1, names an active obstacle, and the obstacle
//     inflated by the vehicle radius + safety distance lies entirely on its far side: every true vertex v
//     has a^T v >= b + r (the sphere of radius r around any allowed position misses the obstacle);
//   - the planned positions p[0..N] start at the observed position, satisfy every row of their step
//     (a^T p[k] <= b - margin), follow the double integrator with inputs in the acceleration box
//     (second differences within Ts^2 [a_min, a_max]), and, for the nominal methods, p[1] is the
//     position one period after applying the logged assisted command;
//   - the forward reach ellipsoids E_k (Ch. 5) are centred at the open-loop prediction and contain
//     the planned positions (a plan with inputs in the box is one of the reachable trajectories);
//   - the tube's RPI set S (Ch. 7) contains the deviation of the true position from the nominal p[0].
// Static scenes without sensor noise, so the observed state is the logged true state.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

Vec3 vec_of(const nlohmann::json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}
Mat3 mat_of(const nlohmann::json& j) {
  Mat3 m;
  for (int i = 0; i < 3; ++i) m.row(i) = vec_of(j.at(i)).transpose();
  return m;
}

struct DumpCounts {
  int lines = 0, planes = 0, vertex_checks = 0, plan_rows = 0, reach_checks = 0, rpi_checks = 0;
};

void check_dump(const std::string& file, assist::Method method, DumpCounts& n) {
  const io::Scenario s = io::load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/" + file);
  RunOptions o;
  o.record_timing = false;
  o.method = method;
  o.dump_steps = true;
  const RunOutput run = run_scenario(s, o);
  EXPECT_FALSE(run.obstacles_move) << file;
  const double r = s.assist.vehicle_radius + s.assist.safety_distance;
  const Vec3 a_min = s.assist.acceleration.lower, a_max = s.assist.acceleration.upper;
  const bool nominal_is_measured = method != assist::Method::tube && method != assist::Method::guarded;
  const double tol = 1e-7;  // m: QP tolerance 1e-9 on normalised rows, positions of order 1-10 m

  EXPECT_EQ(run.steps_jsonl.size(), run.log.size()) << file;
  for (std::size_t c = 0; c < run.steps_jsonl.size() && c < run.log.size(); ++c) {
    const nlohmann::json j = nlohmann::json::parse(run.steps_jsonl[c]);
    const io::LogRow& row = run.log[c];
    const std::string where = file + " cycle " + std::to_string(c) + " t=" + std::to_string(row.t);
    ++n.lines;
    EXPECT_DOUBLE_EQ(j.at("t").get<double>(), row.t) << where;
    EXPECT_EQ(j.at("status").get<std::string>(), assist::to_string(row.status)) << where;
    const int N = j.at("horizon").get<int>();
    const double Ts = j.at("Ts").get<double>();
    ASSERT_GE(N, 1) << where;
    std::set<int> active;
    for (const auto& id : j.at("active_obstacles")) {
      const int i = id.get<int>();
      ASSERT_TRUE(i >= 0 && i < static_cast<int>(run.obstacles.size())) << where;
      EXPECT_TRUE(active.insert(i).second) << where << ": obstacle " << i << " listed twice";
    }
    const nlohmann::json& steps = j.at("halfspaces");
    ASSERT_EQ(static_cast<int>(steps.size()), N) << where;
    const nlohmann::json& plan = j.at("planned_p");
    const bool has_plan = !plan.empty();
    if (has_plan) {
      ASSERT_EQ(static_cast<int>(plan.size()), N + 1) << where;
    }
    int rows = 0;
    for (int k = 1; k <= N; ++k) {
      const nlohmann::json& step = steps.at(static_cast<std::size_t>(k - 1));
      ASSERT_EQ(step.at("k").get<int>(), k) << where;
      for (const auto& h : step.at("halfspaces")) {
        ++rows;
        ++n.planes;
        const Vec3 a = vec_of(h.at("a"));
        const double b = h.at("b").get<double>();
        const double margin = h.at("margin").get<double>();
        const int id = h.at("obstacle").get<int>();
        EXPECT_NEAR(a.norm(), 1.0, 1e-9) << where << " k=" << k;
        EXPECT_GE(margin, 0.0) << where << " k=" << k;
        ASSERT_TRUE(active.count(id)) << where << " k=" << k << ": plane of an inactive obstacle " << id;
        const auto& V = run.obstacles[static_cast<std::size_t>(id)].vertices();
        for (int v = 0; v < V.cols(); ++v) {
          ++n.vertex_checks;
          EXPECT_GE(a.dot(V.col(v)), b + r - 1e-9)
              << where << " k=" << k << ": vertex " << v << " of obstacle " << id << " inside the plane";
        }
        if (has_plan) {
          ++n.plan_rows;
          const Vec3 p = vec_of(plan.at(static_cast<std::size_t>(k)));
          EXPECT_LE(a.dot(p), b - margin + tol) << where << " k=" << k << ": plan violates its row";
        }
      }
    }
    EXPECT_GE(j.at("qp").at("rows").get<int>(), has_plan ? rows : 0) << where;
    if (!has_plan) continue;

    const Vec3 p0 = vec_of(plan.at(0));
    if (nominal_is_measured) {
      EXPECT_LT((p0 - row.state.p_W).norm(), 1e-12) << where;
      // p[1] = p + v Ts + a Ts^2 / 2 with the logged assisted command a (ZOH).
      const Vec3 p1 = DoubleIntegrator::step(row.state.stacked(), row.a_assisted, Ts).head<3>();
      EXPECT_LT((vec_of(plan.at(1)) - p1).norm(), 1e-9) << where;
    }
    for (int k = 1; k < N;
         ++k) {  // inputs inside the box: Ts^2 a_min <= p[k+1] - 2 p[k] + p[k-1] <= Ts^2 a_max
      const Vec3 d2 = vec_of(plan.at(static_cast<std::size_t>(k + 1))) -
                      2.0 * vec_of(plan.at(static_cast<std::size_t>(k))) +
                      vec_of(plan.at(static_cast<std::size_t>(k - 1)));
      for (int i = 0; i < 3; ++i) {
        EXPECT_GE(d2(i), Ts * Ts * a_min(i) - 1e-12) << where << " k=" << k << " axis " << i;
        EXPECT_LE(d2(i), Ts * Ts * a_max(i) + 1e-12) << where << " k=" << k << " axis " << i;
      }
    }
    const nlohmann::json& reach = j.at("reach");
    if (!reach.empty() && nominal_is_measured) {
      ASSERT_EQ(static_cast<int>(reach.size()), N + 1) << where;
      EXPECT_LT((vec_of(reach.at(0).at("center")) - p0).norm(), 1e-12) << where;
      for (int k = 1; k <= N; ++k) {
        const nlohmann::json& e = reach.at(static_cast<std::size_t>(k));
        const Vec3 q = vec_of(e.at("center"));
        const Mat3 Q = mat_of(e.at("shape"));
        const Eigen::LLT<Mat3> llt(Q);
        ASSERT_EQ(llt.info(), Eigen::Success) << where << " k=" << k << ": reach shape not positive definite";
        const Vec3 d = vec_of(plan.at(static_cast<std::size_t>(k))) - q;
        ++n.reach_checks;
        EXPECT_LE(d.dot(llt.solve(d)), 1.0 + 1e-6) << where << " k=" << k << ": plan outside E_k";
      }
    }
    const nlohmann::json& rpi = j.at("rpi");
    if (!rpi.empty()) {
      const Mat3 S = mat_of(rpi.at(0).at("shape"));
      const Eigen::LLT<Mat3> llt(S);
      ASSERT_EQ(llt.info(), Eigen::Success) << where;
      const Vec3 e = row.state.p_W - p0 - vec_of(rpi.at(0).at("center"));
      ++n.rpi_checks;
      EXPECT_LE(e.dot(llt.solve(e)), 1.0 + 1e-6)
          << where << ": true position outside the tube around the nominal";
    }
  }
}

TEST(StepsDump, ReachPlanesSeparateTheInflatedObstaclesAndPlansStayInsideReachSets) {
  DumpCounts n;
  check_dump("ch5-fig5.4-two-pairs.yaml", assist::Method::reach, n);
  EXPECT_GT(n.lines, 300);
  EXPECT_GT(n.vertex_checks, 10000);  // the scene is not vacuous: planes, plans and reach sets exist
  EXPECT_GT(n.plan_rows, 1000);
  EXPECT_GT(n.reach_checks, 1000);
}

TEST(StepsDump, SvmPlanesOfTheDefaultCorridorSeparateEveryObstacle) {
  DumpCounts n;
  check_dump("default.yaml", assist::Method::svm, n);
  EXPECT_GT(n.vertex_checks, 10000);
  EXPECT_GT(n.plan_rows, 1000);
}

TEST(StepsDump, TerminalPlansAtTheBlockingObstacle) {
  DumpCounts n;
  check_dump("ch7-fig7.4-blocking-obstacle.yaml", assist::Method::terminal, n);
  EXPECT_GT(n.vertex_checks, 1000);
  EXPECT_GT(n.plan_rows, 1000);
}

TEST(StepsDump, TubeKeepsTheTruePositionInsideItsRpiSetUnderTheWorstCaseDisturbance) {
  DumpCounts n;
  check_dump("ch7-fig7.6-tube-two-pairs.yaml", assist::Method::tube, n);
  EXPECT_GT(n.vertex_checks, 1000);
  EXPECT_GT(n.plan_rows, 1000);
  EXPECT_GT(n.rpi_checks, 100);
}

}  // namespace
}  // namespace safeteleop::flight
