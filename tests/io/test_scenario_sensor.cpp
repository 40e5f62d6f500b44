// The scenario file's `sensor:` section (issue 19): parsing, defaults, errors naming the key and its file
// position, the writer's round trip, and the shipped sensor scenario.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "safeteleop/io/scenario.hpp"
#include "test_scenario_support.hpp"

namespace safeteleop::io {
namespace {

using testing::base_lines;
using ::testing::HasSubstr;
using testing::join;

// base_lines() (31 lines) + a sensor section starting at line 32.
std::string with_sensor(const std::vector<std::string>& section) {
  std::vector<std::string> lines = base_lines();
  lines.insert(lines.end(), section.begin(), section.end());
  return join(lines);
}

TEST(ScenarioSensor, AbsentByDefault) {
  const Scenario s = parse_scenario(join(base_lines()), "test.yaml");
  EXPECT_FALSE(s.sensor.has_value());
  EXPECT_EQ(write_scenario(s).find("sensor:\n"), std::string::npos);
}

TEST(ScenarioSensor, KeysAreReadIntoTheDepthSensorAndSensorObstacles) {
  const Scenario s = parse_scenario(
      with_sensor({"sensor:", "  rate: 10",
                   "  depth: { width: 32, height: 8, fov_horizontal: 1.2, fov_vertical: 0.4, yaw: 0.1,",
                   "           max_range: 8, range_noise: 0.03, dropout: 0.2, outlier_rate: 0.01,",
                   "           nan_dropouts: true, seed: 5 }",
                   "  obstacles: { voxel_size: 0.2, keep_frames: 5, confirm_frames: 1, max_obstacles: 16 }"}),
      "test.yaml");
  ASSERT_TRUE(s.sensor.has_value());
  const SensorSpec& k = *s.sensor;
  EXPECT_EQ(k.rate, 10.0);
  EXPECT_EQ(k.depth.width, 32);
  EXPECT_EQ(k.depth.height, 8);
  EXPECT_EQ(k.depth.fov_horizontal, 1.2);
  EXPECT_EQ(k.depth.fov_vertical, 0.4);
  EXPECT_EQ(k.depth.yaw, 0.1);
  EXPECT_EQ(k.depth.max_range, 8.0);
  EXPECT_EQ(k.depth.range_noise, 0.03);
  EXPECT_EQ(k.depth.dropout, 0.2);
  EXPECT_EQ(k.depth.outlier_rate, 0.01);
  EXPECT_TRUE(k.depth.nan_dropouts);
  EXPECT_EQ(k.depth.seed, 5u);
  EXPECT_EQ(k.obstacles.voxel_size, 0.2);
  EXPECT_EQ(k.obstacles.keep_frames, 5);
  EXPECT_EQ(k.obstacles.confirm_frames, 1);
  EXPECT_EQ(k.obstacles.max_obstacles, 16);
  EXPECT_EQ(k.obstacles.max_points, 32 * 8) << "a frame's capacity defaults to the sensor's rays";
  const region::SensorObstaclesOptions defaults;
  EXPECT_EQ(k.obstacles.confirm_window, defaults.confirm_window);
}

TEST(ScenarioSensor, AnEmptySectionTakesEveryDefault) {
  const Scenario s = parse_scenario(with_sensor({"sensor: {}"}), "test.yaml");
  ASSERT_TRUE(s.sensor.has_value());
  const sim::DepthSensorOptions d;
  EXPECT_EQ(s.sensor->rate, 15.0);
  EXPECT_EQ(s.sensor->depth.width, d.width);
  EXPECT_EQ(s.sensor->depth.dropout, d.dropout);
  EXPECT_EQ(s.sensor->obstacles.max_points, d.width * d.height);
}

TEST(ScenarioSensor, WriterRoundTripsTheSection) {
  Scenario s =
      parse_scenario(with_sensor({"sensor: { rate: 7.5, depth: { width: 3, seed: 99 } }"}), "test.yaml");
  s.sensor->depth.yaw = 1.0 / 3.0;
  s.sensor->depth.range_noise = 0.1 + 0.2;
  s.sensor->obstacles.chunk_size = 0.0;
  s.sensor->obstacles.link_voxels = 2;
  const std::string text = write_scenario(s);
  const Scenario back = parse_scenario(text, "roundtrip.yaml");
  testing::expect_equal(s, back);
  EXPECT_EQ(write_scenario(back), text);
}

TEST(ScenarioSensor, TheShippedSensorScenarioLoadsAndRoundTrips) {
  const Scenario s =
      load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/sensor/wall-depth-camera.yaml");
  ASSERT_TRUE(s.sensor.has_value());
  EXPECT_EQ(s.sensor->rate, 15.0);
  EXPECT_EQ(s.sensor->obstacles.max_points, 64 * 32);
  EXPECT_TRUE(s.warnings.empty());
  const Scenario back = parse_scenario(write_scenario(s), "roundtrip.yaml");
  testing::expect_equal(s, back);
}

struct BadSensor {
  const char* label;
  std::vector<std::string> section;  // from line 32
  int line;                          // the line the error must name
  std::string path;
  std::string message;
};

class BadSensorSection : public ::testing::TestWithParam<BadSensor> {};

TEST_P(BadSensorSection, ErrorNamesFileLineKeyAndValue) {
  const BadSensor& c = GetParam();
  try {
    (void)parse_scenario(with_sensor(c.section), "test.yaml");
    FAIL() << c.label << ": no error";
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr("test.yaml:" + std::to_string(c.line) + ":")) << c.label;
    EXPECT_THAT(what, HasSubstr(c.path)) << c.label;
    EXPECT_THAT(what, HasSubstr(c.message)) << c.label;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadSensorSection,
    ::testing::Values(
        BadSensor{"unknown key", {"sensor:", "  rat: 10"}, 33, "sensor.rat", "did you mean 'rate'"},
        BadSensor{"rate above assist.rate", {"sensor:", "  rate: 60"}, 33, "sensor.rate", "assist.rate"},
        BadSensor{"negative rate", {"sensor: { rate: -1 }"}, 32, "sensor.rate", "(got -1)"},
        BadSensor{"NaN noise",
                  {"sensor:", "  depth:", "    range_noise: .nan"},
                  34,
                  "sensor.depth.range_noise",
                  "finite"},
        BadSensor{"dropout above 1",
                  {"sensor:", "  depth: { dropout: 1.5 }"},
                  33,
                  "sensor.depth.dropout",
                  "(got 1.5)"},
        BadSensor{"zero width", {"sensor:", "  depth: { width: 0 }"}, 33, "sensor.depth.width", "(got 0)"},
        BadSensor{"fov over 2 pi",
                  {"sensor:", "  depth: { fov_horizontal: 7 }"},
                  33,
                  "depth.fov_horizontal",
                  "2 pi"},
        BadSensor{"unknown depth key",
                  {"sensor:", "  depth: { rays: 10 }"},
                  33,
                  "sensor.depth.rays",
                  "unknown key"},
        BadSensor{"voxel size",
                  {"sensor:", "  obstacles:", "    voxel_size: 0"},
                  34,
                  "sensor.obstacles.voxel_size",
                  "(got 0)"},
        BadSensor{"confirm frames beyond the window",
                  {"sensor:", "  obstacles: { confirm_window: 2, confirm_frames: 3 }"},
                  33,
                  "confirm_frames",
                  "(got 3)"},
        BadSensor{"frame capacity below the rays",
                  {"sensor:", "  depth: { width: 10, height: 10 }", "  obstacles: { max_points: 50 }"},
                  34,
                  "sensor.obstacles.max_points",
                  "(got 50)"},
        BadSensor{"more sensor obstacles than assist.max_obstacles",
                  {"sensor:", "  obstacles: { max_obstacles: 100 }"},
                  33,
                  "sensor.obstacles.max_obstacles",
                  "assist.max_obstacles (64)"}));

TEST(ScenarioSensor, TheAssistantMustHoldASensorObstacle) {
  std::vector<std::string> lines = base_lines();
  lines.insert(lines.begin() + 14, "  max_vertices_per_obstacle: 12");  // inside assist:
  lines.push_back("sensor: {}");
  try {
    (void)parse_scenario(join(lines), "test.yaml");
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("test.yaml:33:"));
    EXPECT_THAT(e.what(), HasSubstr("max_vertices_per_obstacle >= 16"));
  }
}

}  // namespace
}  // namespace safeteleop::io
