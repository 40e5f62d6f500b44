// Scenario files: the issue-5 example, every bad case named in the contract (error names file, line,
// key path and value), shipped scenarios, overlap warnings.

#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "safeteleop/geometry/distance.hpp"
#include "test_scenario_support.hpp"

namespace safeteleop::io {
namespace {

using testing::base_lines;
using ::testing::HasSubstr;
using testing::join;

TEST(Scenario, BaseFileParsesWithExpectedValues) {
  const Scenario s = parse_scenario(join(base_lines()), "test.yaml");
  EXPECT_EQ(s.name, "base");
  EXPECT_EQ(s.duration, 5.0);
  EXPECT_EQ(s.vehicle.model, sim::VehicleModel::kDoubleIntegrator);
  EXPECT_EQ(s.vehicle.radius, 0.3);
  EXPECT_EQ(s.assist.vehicle_radius, 0.3);
  EXPECT_TRUE(s.vehicle.initial.p_W.isApprox(Vec3(0, 0, 0.5)));
  EXPECT_EQ(s.assist.acceleration.lower, Vec3(-2, -0.5, -2));
  EXPECT_EQ(s.assist.velocity.upper, Vec3(1.5, 0.5, 1.5));
  EXPECT_EQ(s.assist.method, assist::Method::reach);
  EXPECT_EQ(s.assist.rate, 30.0);
  EXPECT_EQ(s.assist.horizon, 1.5);
  EXPECT_EQ(s.assist.safety_distance, 0.1);
  EXPECT_EQ(s.assist.disturbance.shape(), Vec3(0.75, 0.19, 1.47).asDiagonal().toDenseMatrix());
  ASSERT_EQ(s.obstacles.size(), 4u);
  EXPECT_EQ(s.obstacles[0].kind, GeometryKind::box);
  EXPECT_EQ(s.obstacles[1].kind, GeometryKind::vertices);
  EXPECT_EQ(s.obstacles[1].points.size(), 6u);
  EXPECT_EQ(s.obstacles[2].kind, GeometryKind::halfspaces);
  EXPECT_EQ(s.obstacles[2].A.rows(), 6);
  EXPECT_EQ(s.obstacles[2].b(0), 3.6);
  EXPECT_FALSE(s.obstacles[0].motion.has_value());
  ASSERT_TRUE(s.obstacles[3].motion.has_value());
  EXPECT_EQ(s.obstacles[3].motion->velocity, Vec3(0, -0.3, 0));
  EXPECT_EQ(s.obstacles[3].motion->acceleration_bound, Vec3(0.1, 0.1, 0));
  EXPECT_EQ(s.disturbance.model, DisturbanceModel::random);
  EXPECT_EQ(s.disturbance.seed, 7u);
  EXPECT_EQ(s.pilot.model, OperatorModel::pursuit);
  ASSERT_EQ(s.pilot.path.size(), 2u);
  EXPECT_EQ(s.pilot.path[1], Vec3(4, 0, 0.5));
  EXPECT_EQ(s.pilot.speed, 0.8);
  ASSERT_TRUE(s.goal.has_value());
  EXPECT_EQ(s.goal->tolerance, 0.3);
  // The obstacle c is the box [3.2, 3.6] x [-0.3, 0.3] x [0, 1]: check the built polytope.
  const geometry::Polytope c = make_polytope(s.obstacles[2]);
  EXPECT_EQ(c.num_vertices(), 8);
  EXPECT_TRUE(c.contains(Vec3(3.4, 0.0, 0.5)));
  EXPECT_FALSE(c.contains(Vec3(3.1, 0.0, 0.5)));
}

// The issue 5 YAML, verbatim (comments and the commented alternatives included).
TEST(Scenario, IssueExampleParses) {
  const char* text = R"(name: ch5-two-pairs-blocked
description: Fig. 5.6, the second pair moved in y to block the straight path
duration: 12.0                     # s
vehicle:
  model: double_integrator         # double_integrator | omnicopter | quadrotor
  radius: 0.3                      # m
  initial: { position: [0, 0, 1], velocity: [0, 0, 0] }
limits:                            # boxes; lower/upper per axis
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity:     { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist:
  method: reach                    # none | svm | brod | reach | robust | terminal | tube | default name
  rate: 30                         # Hz
  horizon: 1.5                     # s
  safety_distance: 0.1             # m
  disturbance: { center: [0, 0, 0], shape: [0.75, 0.19, 1.47] }   # diagonal or 3x3 matrix
obstacles:
  - { name: a, box: { min: [1.0, 0.4, 0.0], max: [1.5, 1.0, 1.0] } }
  - { name: b, vertices: [[2, -1, 0], [2.5, -1, 0], [2.2, -0.5, 0], [2, -1, 1], [2.5, -1, 1], [2.2, -0.5, 1]] }
  - { name: c, halfspaces: { A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                             b: [3.6, -3.2, 0.3, 0.3, 1.0, 0.0] } }      # A x <= b, must be bounded
  - name: d
    box: { min: [3, 1, 0], max: [3.4, 1.4, 1] }
    motion: { velocity: [0, -0.3, 0], acceleration_bound: [0.1, 0.1, 0] }
disturbance:                       # what the simulator applies (truth)
  model: random                    # none | random | worst_case | wind
  shape: [0.75, 0.19, 1.47]
  seed: 7
operator:
  model: pursuit                   # pursuit (Ch. 3 human model) | constant | script
  path: [[0, 0, 1], [4, 0, 1]]
  speed: 0.8                       # m/s
  # constant: [0.5, 0, 0]
  # script: [{ t: 0, acceleration: [0.5, 0, 0] }, { t: 2, acceleration: [0, 0, 0] }]
goal: { position: [4, 0, 1], tolerance: 0.3 }      # optional
)";
  const Scenario s = parse_scenario(text, "issue5.yaml");
  EXPECT_EQ(s.name, "ch5-two-pairs-blocked");
  EXPECT_EQ(s.description, "Fig. 5.6, the second pair moved in y to block the straight path");
  EXPECT_EQ(s.duration, 12.0);
  EXPECT_EQ(s.obstacles.size(), 4u);
  EXPECT_EQ(s.obstacles[2].b.size(), 6);
}

struct BadCase {
  const char* label;
  int line;             // 1-based line to replace (0: append `text` at the end)
  std::string text;     // replacement line
  int expected_line;    // line that the error must name
  std::string path;     // key path the error must contain
  std::string message;  // and this part of the message
};

class BadScenario : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScenario, ErrorNamesFileLineKeyPathAndValue) {
  const BadCase& c = GetParam();
  std::vector<std::string> lines = base_lines();
  if (c.line == 0) {
    lines.push_back(c.text);
  } else {
    lines.at(static_cast<std::size_t>(c.line - 1)) = c.text;
  }
  try {
    (void)parse_scenario(join(lines), "test.yaml");
    FAIL() << c.label << ": no error";
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr("test.yaml:" + std::to_string(c.expected_line) + ":")) << c.label;
    EXPECT_THAT(what, HasSubstr(c.path)) << c.label;
    EXPECT_THAT(what, HasSubstr(c.message)) << c.label;
  }
}

const std::string kBoxB = "  - { name: b, box: { min: [2, -1, 0], max: [2.5, -0.5, 1] } }";

INSTANTIATE_TEST_SUITE_P(
    Contract, BadScenario,
    ::testing::Values(
        BadCase{"typo top level", 2, "duraton: 5.0", 2, "duraton", "did you mean 'duration'"},
        BadCase{"typo nested", 13, "  horizn: 1.5", 13, "assist.horizn", "did you mean 'horizon'"},
        BadCase{"typo in obstacle", 17, "  - { name: a, bx: { min: [1.0, 0.4, 0.0], max: [1.5, 1.0, 1.0] } }",
                17, "obstacles[0].bx", "did you mean 'box'"},
        BadCase{"typo in enum", 11, "  method: reech", 11, "assist.method", "did you mean 'reach'"},
        BadCase{"typo in vehicle model", 4, "  model: omnicoptr", 4, "vehicle.model",
                "did you mean 'omnicopter'"},
        BadCase{"missing required key", 2, "seed: 3", 1, "duration", "missing required key"},
        BadCase{"missing nested key", 6, "  initial: { velocity: [0, 0, 0] }", 6, "vehicle.initial.position",
                "missing required key"},
        BadCase{"missing obstacle geometry", 17, "  - { name: a }", 17, "obstacles[0]", "missing geometry"},
        BadCase{"two geometries", 17,
                "  - { name: a, points: [[0, 1, 0], [1, 1, 0], [0, 2, 0], [0, 1, 1]], box: { min: [1, 1, 0], "
                "max: "
                "[2, 2, 1] } }",
                17, "obstacles[0]", "more than one geometry"},
        BadCase{"wrong type scalar", 12, "  rate: fast", 12, "assist.rate", "must be a number (got fast)"},
        BadCase{"wrong type list", 5, "  radius: [1, 2]", 5, "vehicle.radius",
                "must be a number, not a list"},
        BadCase{"wrong type map", 29, "  path: { a: 1 }", 29, "operator.path", "must be a list, not a map"},
        BadCase{"wrong vector size", 29, "  path: [[0, 0], [4, 0, 0.5]]", 29, "operator.path[0]",
                "exactly 3 entries"},
        BadCase{"NaN", 19,
                "  - { name: c, halfspaces: { A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], "
                "[0, 0, "
                "-1]], b: [.nan, -3.2, 0.3, 0.3, 1.0, 0.0] } }",
                19, "obstacles[2].halfspaces.b[0]", "must be finite (got .nan)"},
        BadCase{"Inf", 13, "  horizon: .inf", 13, "assist.horizon", "must be finite"},
        BadCase{"negative Inf", 6, "  initial: { position: [0, -.inf, 0.5] }", 6,
                "vehicle.initial.position[1]", "must be finite"},
        BadCase{"negative radius", 5, "  radius: -0.3", 5, "vehicle.radius", "must be > 0 (got -0.3)"},
        BadCase{"negative rate", 12, "  rate: -30", 12, "assist.rate", "must be > 0 (got -30)"},
        BadCase{"negative duration", 2, "duration: -1", 2, "duration", "must be > 0 (got -1)"},
        BadCase{"negative safety distance", 14, "  safety_distance: -0.1", 14, "assist.safety_distance",
                "must be >= 0"},
        BadCase{"negative tolerance", 31, "goal: { position: [4, 0, 0.5], tolerance: -0.3 }", 31,
                "goal.tolerance", "must be > 0"},
        BadCase{"negative acceleration bound", 22,
                "    motion: { velocity: [0, -0.3, 0], acceleration_bound: [-0.1, 0.1, 0] }", 22,
                "obstacles[3].motion.acceleration_bound[0]", "must be >= 0"},
        BadCase{"lower > upper", 8, "  acceleration: { lower: [-2, 0.6, -2], upper: [2, 0.5, 2] }", 8,
                "limits.acceleration.lower[1]", "lower must be <= upper on axis y (upper 0.5) (got 0.6)"},
        BadCase{"box min > max", 17, "  - { name: a, box: { min: [1.6, 0.4, 0.0], max: [1.5, 1.0, 1.0] } }",
                17, "obstacles[0].box.min[0]", "min must be <= max"},
        BadCase{
            "unbounded halfspaces", 19,
            "  - { name: c, halfspaces: { A: [[1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], b: "
            "[3.6, 0.3, 0.3, 1.0, 0.0] } }",
            19, "obstacles[2].halfspaces", "unbounded"},
        BadCase{"empty halfspaces", 19,
                "  - { name: c, halfspaces: { A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], "
                "[0, 0, "
                "-1]], b: [3.0, -3.2, 0.3, 0.3, 1.0, 0.0] } }",
                19, "obstacles[2].halfspaces.b", "empty"},
        BadCase{"A and b sizes differ", 19,
                "  - { name: c, halfspaces: { A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], "
                "[0, 0, "
                "-1]], b: [3.6, -3.2, 0.3, 0.3, 1.0] } }",
                19, "obstacles[2].halfspaces.b", "as many entries as A has rows"},
        BadCase{"degenerate vertices", 18,
                "  - { name: b, vertices: [[2, -1, 0], [2.5, -1, 0], [3, -1, 0]] }", 18,
                "obstacles[1].vertices", "affinely independent"},
        BadCase{"duplicate name", 18, "  - { name: a, box: { min: [2, -1, 0], max: [2.5, -0.5, 1] } }", 18,
                "obstacles[1].name", "duplicate obstacle name (got a)"},
        BadCase{"start inside obstacle", 6, "  initial: { position: [1.2, 0.5, 0.5] }", 6,
                "vehicle.initial.position is inside obstacle 'a'", "inflated by the vehicle radius 0.3"},
        BadCase{"start inside inflated obstacle only", 6, "  initial: { position: [1.2, 0.2, 0.5] }", 6,
                "vehicle.initial.position is inside obstacle 'a'", "distance to it 0.2"},
        BadCase{"shape not PSD", 15, "  disturbance: { shape: [[1, 2, 0], [2, 1, 0], [0, 0, 1]] }", 15,
                "assist.disturbance.shape", "positive semi-definite"},
        BadCase{"shape not symmetric", 15, "  disturbance: { shape: [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]] }",
                15, "assist.disturbance.shape", "symmetric"},
        BadCase{"negative diagonal", 25, "  shape: [0.75, -0.19, 1.47]", 25, "disturbance.shape[1]", ">= 0"},
        BadCase{"Q_state wrong size", 22, "    motion: { Q_state: [1, 1, 1] }", 22,
                "obstacles[3].motion.Q_state", "6 diagonal numbers or a 6x6 matrix"},
        BadCase{"negative seed", 26, "  seed: -7", 26, "disturbance.seed", "non-negative integer"},
        BadCase{"physics rate too low", 0, "physics: { rate: 100 }", 32, "physics.rate", ">= 500"},
        BadCase{"key of another operator model", 28, "  model: constant", 29, "operator.path",
                "only used with model: pursuit"},
        BadCase{"wind without acceleration", 24, "  model: wind", 25, "disturbance.shape",
                "only used with model: random | worst_case"},
        BadCase{"negative sensor noise", 0, "sensor_noise: { shape: [1e-4, 1e-4, 1e-4, 1e-4, 1e-4, -1e-4] }",
                32, "sensor_noise.shape[5]", ">= 0"},
        BadCase{"duplicate key", 0, "duration: 6.0", 32, "duration", "duplicate key"},
        BadCase{"malformed YAML", 8, "  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2]", 9,
                "malformed YAML", ""},
        BadCase{"root not a map", 1, "- just a list", 1, "<root>", "must be a map"}),
    [](const ::testing::TestParamInfo<BadCase>& info) {
      std::string name = info.param.label;
      for (char& ch : name) {
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      }
      return name;
    });

TEST(Scenario, ScriptEntriesMustIncrease) {
  std::vector<std::string> lines = base_lines();
  lines[27] = "  model: script";
  lines[28] = "  script: [{ t: 0, acceleration: [0.5, 0, 0] }, { t: 0, acceleration: [0, 0, 0] }]";
  lines[29] = "";
  try {
    (void)parse_scenario(join(lines), "test.yaml");
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("test.yaml:29:"));
    EXPECT_THAT(e.what(), HasSubstr("operator.script[1].t"));
    EXPECT_THAT(e.what(), HasSubstr("greater than the previous"));
  }
  lines[28] = "  script: [{ t: 0, acceleration: [0.5, 0, 0] }, { t: 2, acceleration: [0, 0, 0] }]";
  const Scenario s = parse_scenario(join(lines), "test.yaml");
  ASSERT_EQ(s.pilot.script.size(), 2u);
  EXPECT_EQ(s.pilot.script[1].t, 2.0);
  EXPECT_EQ(s.pilot.script[0].acceleration, Vec3(0.5, 0, 0));
}

TEST(Scenario, FullMatrixShapesAndDefaultsParse) {
  std::vector<std::string> lines = base_lines();
  lines[14] = "  disturbance: { center: [0.1, 0, 0], shape: [[1, 0.2, 0], [0.2, 0.5, 0], [0, 0, 0.3]] }";
  lines[21] =
      "    motion: { Q_state: [1, 2, 3, 4, 5, 6], Q_accel: [[0.1, 0, 0.01], [0, 0.1, 0], [0.01, 0, 0.1]] }";
  lines[10] = "  method: default";
  const Scenario s = parse_scenario(join(lines), "test.yaml");
  EXPECT_EQ(s.assist.method, assist::kDefaultMethod);
  EXPECT_EQ(s.assist.disturbance.shape()(0, 1), 0.2);
  EXPECT_EQ(s.assist.disturbance.center()(0), 0.1);
  EXPECT_EQ(s.obstacles[3].motion->Q_state(5, 5), 6.0);
  EXPECT_EQ(s.obstacles[3].motion->Q_state(0, 1), 0.0);
  EXPECT_EQ(s.obstacles[3].motion->Q_accel(2, 0), 0.01);
  EXPECT_EQ(s.obstacles[3].motion->velocity, Vec3::Zero());
  // Defaults of the keys not given.
  EXPECT_EQ(s.physics.rate, 1000.0);
  EXPECT_EQ(s.sensor_noise.shape, Mat6::Zero());
  EXPECT_EQ(s.assist.predictor, assist::Predictor::hold);
  EXPECT_EQ(s.seed, 0u);
}

TEST(Scenario, TouchingAndOverlappingObstaclesAreAllowedWithAWarning) {
  std::vector<std::string> lines = base_lines();
  // b touches a along the face y = 0.4? No: put b exactly against a's x = 1.5 face.
  lines[17] = "  - { name: b, box: { min: [1.5, 0.4, 0.0], max: [1.8, 1.0, 1.0] } }";
  Scenario s = parse_scenario(join(lines), "test.yaml");
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_THAT(s.warnings[0], HasSubstr("'a' and 'b' touch or overlap"));
  lines[17] = "  - { name: b, box: { min: [1.2, 0.5, 0.2], max: [1.8, 1.2, 1.0] } }";  // overlapping
  s = parse_scenario(join(lines), "test.yaml");
  ASSERT_EQ(s.warnings.size(), 1u);
  lines[17] = "  - { name: b, box: { min: [1.501, 0.4, 0.0], max: [1.8, 1.0, 1.0] } }";  // 1 mm apart
  s = parse_scenario(join(lines), "test.yaml");
  EXPECT_TRUE(s.warnings.empty());
}

TEST(Scenario, PointCloudIsTakenAsAVertexSet) {
  std::vector<std::string> lines = base_lines();
  // A cloud with interior points: the hull is the unit cube at (2, -1, 0).
  lines[17] =
      "  - { name: b, points: [[2, -1, 0], [3, -1, 0], [2, 0, 0], [3, 0, 0], [2, -1, 1], [3, -1, 1], [2, 0, "
      "1], "
      "[3, 0, 1], [2.5, -0.5, 0.5], [2.2, -0.7, 0.3]] }";
  const Scenario s = parse_scenario(join(lines), "test.yaml");
  EXPECT_EQ(s.obstacles[1].kind, GeometryKind::points);
  EXPECT_EQ(s.obstacles[1].points.size(), 10u);
  const geometry::Polytope P = make_polytope(s.obstacles[1]);
  EXPECT_EQ(P.num_vertices(), 8);
  EXPECT_TRUE(P.contains(Vec3(2.5, -0.5, 0.5)));
}

TEST(Scenario, CapacitiesAreChecked) {
  std::vector<std::string> lines = base_lines();
  lines[13] = "  safety_distance: 0.1\n  max_obstacles: 3";
  EXPECT_THROW((void)parse_scenario(join(lines), "test.yaml"), InvalidArgument);
  lines[13] = "  safety_distance: 0.1\n  max_obstacles: 4";
  EXPECT_NO_THROW((void)parse_scenario(join(lines), "test.yaml"));
}

TEST(Scenario, LoadScenarioNamesTheFile) {
  try {
    (void)load_scenario("/nonexistent/dir/x.yaml");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/dir/x.yaml"));
  }
  const std::string path = ::testing::TempDir() + "h7_bad.yaml";
  {
    std::vector<std::string> lines = base_lines();
    lines[4] = "  radius: -1";
    std::ofstream(path) << join(lines);
  }
  try {
    (void)load_scenario(path);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + ":5:"));
    EXPECT_THAT(e.what(), HasSubstr("vehicle.radius"));
  }
}

TEST(Scenario, ClosestKeySuggestsOnlyNearKeys) {
  EXPECT_EQ(closest_key("horizn", {"rate", "horizon", "method"}), "horizon");
  EXPECT_EQ(closest_key("Rate", {"rate", "horizon"}), "rate");
  EXPECT_EQ(closest_key("zzzzzz", {"rate", "horizon"}), "");
  EXPECT_EQ(closest_key("a", {"b", "box"}), "");
}

// ---- the shipped scenarios ----

struct ThesisParameters {
  double rate;
  Vec3 accel_upper;
  Vec3 velocity_upper;
  Vec3 disturbance_diagonal;  // assistant's modelled W (zero: none)
  assist::Method method;
};

TEST(ShippedScenarios, EveryFileParsesAndStartsFree) {
  const auto files = testing::shipped_scenarios();
  ASSERT_GE(files.size(), 11u);
  std::map<std::string, int> names;
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    const Scenario s = load_scenario(file.string());
    ++names[s.name];
    EXPECT_EQ(file.stem().string(), s.name) << "file name and scenario name should agree";
    EXPECT_FALSE(s.description.empty());
    // Independent oracle for the start: distance to each obstacle's vertices' hull.
    for (const ObstacleSpec& o : s.obstacles) {
      const geometry::Polytope P = make_polytope(o);
      EXPECT_GE(geometry::distance(P, s.vehicle.initial.p_W).distance,
                s.vehicle.radius + s.assist.safety_distance);
    }
    // Written back and parsed again: identical.
    const Scenario again = parse_scenario(write_scenario(s), "rewritten.yaml");
    testing::expect_equal(s, again);
  }
  for (const auto& [name, count] : names) EXPECT_EQ(count, 1) << name;
}

TEST(ShippedScenarios, ThesisExperimentsUseTheThesisParameters) {
  const double ts30 = 1.0 / 0.030, ts33 = 1.0 / 0.033;
  const Vec3 ch4_u(2, 0.3, 2), ch4_v(1.5, 0.3, 1.5), ch5_u(2, 0.5, 2), ch5_v(1.5, 0.5, 1.5);
  const Vec3 q6(0.75, 0.19, 1.47), q7(0.75, 0.75, 1.47);
  const std::map<std::string, ThesisParameters> expected = {
      {"ch4-fig4.4-side-obstacles", {40, ch4_u, ch4_v, Vec3::Zero(), assist::Method::brod}},
      {"ch4-fig4.7-three-obstacles", {40, ch4_u, ch4_v, Vec3::Zero(), assist::Method::brod}},
      {"ch5-fig5.4-two-pairs", {40, ch5_u, ch5_v, Vec3::Zero(), assist::Method::reach}},
      {"ch5-fig5.6-two-pairs-blocked", {40, ch5_u, ch5_v, Vec3::Zero(), assist::Method::reach}},
      {"ch6-fig6.2-disturbance", {ts30, ch5_u, ch5_v, q6, assist::Method::robust}},
      {"ch6-fig6.4-uncertain-obstacles", {ts30, ch5_u, ch5_v, q6, assist::Method::robust}},
      {"ch7-fig7.2-side-obstacles", {ts30, ch4_u, ch4_v, Vec3::Zero(), assist::Method::terminal}},
      {"ch7-fig7.4-blocking-obstacle", {ts30, ch4_u, ch4_v, Vec3::Zero(), assist::Method::terminal}},
      {"ch7-fig7.6-tube-two-pairs", {ts33, Vec3::Constant(3), Vec3::Constant(1.5), q7, assist::Method::tube}},
      {"ch7-fig7.8-tube-three-blocking",
       {ts33, Vec3::Constant(3), Vec3::Constant(1.5), q7, assist::Method::tube}},
  };
  const std::string dir = std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/";
  for (const auto& [name, p] : expected) {
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(dir + name + ".yaml");
    EXPECT_NEAR(s.assist.rate, p.rate, 1e-9);
    EXPECT_EQ(s.assist.horizon, 1.5);
    EXPECT_EQ(s.assist.acceleration.upper, p.accel_upper);
    EXPECT_EQ(s.assist.acceleration.lower, -p.accel_upper);
    EXPECT_EQ(s.assist.velocity.upper, p.velocity_upper);
    EXPECT_EQ(s.assist.velocity.lower, -p.velocity_upper);
    EXPECT_EQ(s.assist.disturbance.shape(), p.disturbance_diagonal.asDiagonal().toDenseMatrix());
    EXPECT_EQ(s.assist.method, p.method);
    if (p.disturbance_diagonal.squaredNorm() > 0) {
      // The simulated disturbance stays inside the modelled set (same shape).
      EXPECT_NE(s.disturbance.model, DisturbanceModel::none);
      EXPECT_EQ(s.disturbance.shape, s.assist.disturbance.shape());
    }
    // Layout: obstacles 1 m high standing on the floor, x within [0, 4.5] m; the flight is at a height
    // inside the obstacles' height.
    ASSERT_FALSE(s.obstacles.empty());
    for (const ObstacleSpec& o : s.obstacles) {
      const geometry::Polytope P = make_polytope(o);
      EXPECT_DOUBLE_EQ(P.vertices().row(2).minCoeff(), 0.0) << o.name;
      EXPECT_DOUBLE_EQ(P.vertices().row(2).maxCoeff(), 1.0) << o.name;
      EXPECT_GE(P.vertices().row(0).minCoeff(), 0.0) << o.name;
      EXPECT_LE(P.vertices().row(0).maxCoeff(), 4.5) << o.name;
    }
    EXPECT_GT(s.vehicle.initial.p_W.z(), 0.0);
    EXPECT_LT(s.vehicle.initial.p_W.z(), 1.0);
  }
  // Ch. 6 obstacle uncertainties (6.51)-(6.52).
  const Scenario s64 = load_scenario(dir + "ch6-fig6.4-uncertain-obstacles.yaml");
  for (const ObstacleSpec& o : s64.obstacles) {
    ASSERT_TRUE(o.motion.has_value()) << o.name;
    EXPECT_DOUBLE_EQ(o.motion->Q_state(0, 0), 0.05 * 0.05);
    EXPECT_DOUBLE_EQ(o.motion->Q_state(3, 3), 0.1 * 0.1);
    EXPECT_DOUBLE_EQ(o.motion->Q_accel(0, 0), 0.1 * 0.1);
  }
  // Fig. 7.4: the operator holds full forward acceleration.
  const Scenario s74 = load_scenario(dir + "ch7-fig7.4-blocking-obstacle.yaml");
  EXPECT_EQ(s74.pilot.model, OperatorModel::constant);
  EXPECT_EQ(s74.pilot.constant.x(), s74.assist.acceleration.upper.x());
}

TEST(ShippedScenarios, DefaultScenarioIsACorridorWithAWallAhead) {
  const Scenario s = load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/default.yaml");
  EXPECT_EQ(s.assist.method, assist::kDefaultMethod);
  ASSERT_EQ(s.pilot.model, OperatorModel::pursuit);
  // The operator's path runs into an obstacle (the end wall): some point of the path segment is inside.
  bool hits = false;
  for (const ObstacleSpec& o : s.obstacles) {
    const geometry::Polytope P = make_polytope(o);
    for (int k = 0; k <= 1000; ++k) {
      const Vec3 p = s.pilot.path.front() + (s.pilot.path.back() - s.pilot.path.front()) * (k / 1000.0);
      hits = hits || P.contains(p);
    }
  }
  EXPECT_TRUE(hits);
  EXPECT_EQ(s.warnings.size(), 2u);  // the end wall touches both corridor walls (allowed)
}

}  // namespace
}  // namespace safeteleop::io
