// Scenario files at the edges a new user hits (issue 17): non-UTF-8 text, names that would leave the
// output folder, 10^5 obstacles refused before any is parsed, touch check without n² distances,
// bounds on duration / physics rate / assist rate, and the loader's warnings.

#include <chrono>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_scenario_support.hpp"

namespace safeteleop::io {
namespace {

using testing::base_lines;
using ::testing::HasSubstr;
using testing::join;

std::string error_of(const std::string& text) {
  try {
    (void)parse_scenario(text, "edge.yaml");
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioEdges, Utf8IsCheckedAndNeverEchoed) {
  EXPECT_TRUE(valid_utf8("plain ascii"));
  EXPECT_TRUE(valid_utf8("Wand \xc3\xa4 \xe2\x82\xac \xf0\x9f\x9a\x81"));
  EXPECT_FALSE(valid_utf8("\xff"));
  EXPECT_FALSE(valid_utf8("a\xc3"));             // truncated
  EXPECT_FALSE(valid_utf8("\xc0\xaf"));          // overlong '/'
  EXPECT_FALSE(valid_utf8("\xed\xa0\x80"));      // surrogate
  EXPECT_FALSE(valid_utf8("\xf4\x90\x80\x80"));  // beyond U+10FFFF
  std::vector<std::string> lines = base_lines();
  lines[16] = "  - { name: \"a\xff\xfe\", box: { min: [1.0, 0.4, 0.0], max: [1.5, 1.0, 1.0] } }";
  const std::string e = error_of(join(lines));
  EXPECT_THAT(e, HasSubstr("obstacles[0].name: must be valid UTF-8"));
  EXPECT_EQ(e.find('\xff'), std::string::npos);
  lines = base_lines();
  lines[0] = "name: \"caf\xe9\"";  // Latin-1
  EXPECT_THAT(error_of(join(lines)), HasSubstr("name: must be valid UTF-8"));
}

TEST(ScenarioEdges, NameMustBeADirectoryName) {
  for (const char* bad : {"../../..", "a/b", "..", ".", "a\\\\b"}) {
    std::vector<std::string> lines = base_lines();
    lines[0] = std::string("name: \"") + bad + "\"";
    EXPECT_THAT(error_of(join(lines)), HasSubstr("is used as a directory name")) << bad;
  }
  EXPECT_FALSE(valid_output_name("x\ty"));
  EXPECT_TRUE(valid_output_name("ch6-fig6.2 disturbance"));
  EXPECT_TRUE(valid_output_name("..x"));
}

TEST(ScenarioEdges, TooManyObstaclesAreRefusedBeforeTheyAreParsed) {
  std::vector<std::string> lines = base_lines();
  lines.resize(16);  // up to "obstacles:"
  for (int i = 0; i < 5000; ++i) {
    lines.push_back("  - { name: o" + std::to_string(i) + ", box: { min: [" + std::to_string(10 + i) +
                    ", 5, 0], max: [" + std::to_string(10 + i) + ".5, 6, 1] } }");
  }
  lines.push_back("operator: { model: constant, constant: [0, 0, 0] }");
  const std::string text = join(lines);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of(text);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_THAT(e, HasSubstr("5000 obstacles exceed assist.max_obstacles (64)"));
  // How fast is a benchmark's question, not a unit test's: the time is printed, not asserted.
  std::cerr << "5000 obstacles refused in " << s << " s\n";
}

TEST(ScenarioEdges, AHugeFileIsRefusedBeforeTheYamlParser) {
  // 10^5 obstacles (7 MB): refused by its size at once (68 s and 807 MB before).
  std::string text = join(base_lines());
  text.reserve(8u << 20);
  text += "# ";
  while (text.size() <= kMaxFileBytes)
    text += "padding padding padding padding padding padding padding padding\n# ";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of(text);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_THAT(e, HasSubstr("more than a scenario may"));
  std::cerr << "a " << text.size() << "-byte file refused in " << s << " s\n";
}

TEST(ScenarioEdges, TheLargestScenarioTheLimitsAllowFitsAQuarterOfTheFileBound) {
  // 64 obstacles at the vertex limit (32: prisms over a 16-gon, 18 faces), written as the writer
  // writes them (full precision): the file bound leaves room for four times that.
  Scenario big = parse_scenario(join(base_lines()), "base.yaml");
  ASSERT_EQ(big.assist.max_obstacles, 64);
  ASSERT_EQ(big.assist.max_vertices_per_obstacle, 32);
  big.obstacles.clear();
  for (int i = 0; i < 64; ++i) {
    ObstacleSpec o;
    o.name = "prism_" + std::to_string(i);
    std::vector<Vec3> v;
    for (int k = 0; k < 16; ++k) {
      const double th = 2.0 * 3.141592653589793 * (k + 0.1234567) / 16.0;
      const Vec3 c(10.0 + 3.0 * (i % 8), -12.0 + 3.0 * (i / 8), 0.0);
      v.push_back(c + Vec3(std::cos(th) / 3.0, std::sin(th) / 7.0, 0.0));
      v.push_back(c + Vec3(std::cos(th) / 3.0, std::sin(th) / 7.0, 1.0 / 3.0));
    }
    o.kind = GeometryKind::vertices;
    o.points = v;
    big.obstacles.push_back(o);
  }
  const std::string text = write_scenario(big);
  EXPECT_LT(text.size(), kMaxFileBytes / 4) << text.size() << " bytes";
  const Scenario back = parse_scenario(text, "big.yaml");
  ASSERT_EQ(back.obstacles.size(), 64u);
  std::cerr << "64 obstacles of 32 vertices: " << text.size() << " bytes\n";
}

TEST(ScenarioEdges, ADeviceOrAPipeIsReadOnlyUpToTheBoundAndADirectoryIsNamed) {
  // /dev/zero claims no size and never ends: read whole, it ended in std::bad_alloc (exit 1).
  try {
    (void)load_scenario("/dev/zero");
    ADD_FAILURE() << "/dev/zero loaded";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("/dev/zero: the file has more bytes than a scenario may"));
  }
  const std::string dir = ::testing::TempDir();
  try {
    (void)load_scenario(dir);
    ADD_FAILURE() << dir << " loaded";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("is a directory, not a scenario file"));
    EXPECT_EQ(std::string(e.what()).find("9223372036854775807"), std::string::npos);
  }
}

TEST(ScenarioEdges, TouchCheckIsNotQuadratic) {
  // 2000 boxes in a row, each touching the next: 1999 warnings, found in well under a second
  // (2·10^6 polytope distances before).
  std::vector<std::string> lines = base_lines();
  lines.resize(16);
  lines[12] = "  horizon: 1.5\n  max_obstacles: 2000";
  for (int i = 0; i < 2000; ++i) {
    lines.push_back("  - { name: o" + std::to_string(i) + ", box: { min: [" + std::to_string(10 + i) +
                    ", 5, 0], max: [" + std::to_string(11 + i) + ", 6, 1] } }");
  }
  lines.push_back("operator: { model: constant, constant: [0, 0, 0] }");
  const auto t0 = std::chrono::steady_clock::now();
  const Scenario sc = parse_scenario(join(lines), "row.yaml");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int touching = 0;
  for (const std::string& w : sc.warnings)
    touching += w.find("touch or overlap") != std::string::npos ? 1 : 0;
  EXPECT_EQ(touching, 1999);  // the sweep finds every touching pair; its cost is printed, not asserted
  std::cerr << "2000 touching boxes checked in " << s << " s\n";
}

TEST(ScenarioEdges, DurationAndRatesAreBounded) {
  std::vector<std::string> lines = base_lines();
  lines[1] = "duration: 1e7";
  EXPECT_THAT(error_of(join(lines)), HasSubstr("duration: must be <= 3600 s"));
  lines[1] = "duration: 3600";
  EXPECT_EQ(error_of(join(lines)), "");
  lines = base_lines();
  lines.push_back("physics: { rate: 1e9 }");
  EXPECT_THAT(error_of(join(lines)), HasSubstr("physics.rate: must be <= 10000 Hz"));
  lines.back() = "physics: { rate: 10000 }";
  lines[1] = "duration: 3000";
  EXPECT_THAT(error_of(join(lines)), HasSubstr("physics steps"));
  lines = base_lines();
  lines[11] = "  rate: 600";  // 1.5 s horizon = 900 steps (the assistant's own bound is 1000)
  lines.push_back("physics: { rate: 500 }");
  EXPECT_THAT(error_of(join(lines)), HasSubstr("assist.rate: must be <= physics.rate"));
}

TEST(ScenarioEdges, WarningsForStartsThatCannotEndWell) {
  std::vector<std::string> lines = base_lines();
  // 5 m/s towards obstacle a's neighbour c ahead on the x axis.
  lines[5] = "  initial: { position: [0, 0, 0.5], velocity: [5, 0, 0] }";
  Scenario s = parse_scenario(join(lines), "fast.yaml");
  bool cannot_stop = false, outside = false;
  for (const std::string& w : s.warnings) {
    cannot_stop = cannot_stop || w.find("to stop") != std::string::npos;
    outside = outside || w.find("outside limits.velocity") != std::string::npos;
  }
  EXPECT_TRUE(cannot_stop);
  EXPECT_TRUE(outside);
  lines = base_lines();
  lines[13] = "  safety_distance: 1e6";
  s = parse_scenario(join(lines), "huge.yaml");
  bool large = false;
  for (const std::string& w : s.warnings) large = large || w.find("very large") != std::string::npos;
  EXPECT_TRUE(large);
}

}  // namespace
}  // namespace safeteleop::io
