// Report files: SVG documents are well-formed XML with the expected elements; compare tables have
// one row per run; write_run writes the files it promises.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "safeteleop/io/report.hpp"
#include "safeteleop/io/runner.hpp"
#include "safeteleop/io/scenario.hpp"
#include "safeteleop/io/svg.hpp"

namespace safeteleop::io {
namespace {

constexpr const char* kYaml = R"(
name: report-case
duration: 2.0
vehicle: { model: double_integrator, radius: 0.3, initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] } }
assist: { method: none, rate: 30 }
obstacles:
  - { name: a, box: { min: [1.0, 0.4, 0.0], max: [1.5, 1.0, 1.0] } }
  - { name: b, vertices: [[2, -1, 0], [2.5, -1, 0], [2.2, -0.5, 0], [2, -1, 1], [2.5, -1, 1], [2.2, -0.5, 1]] }
  - name: d
    box: { min: [3, 1, 0], max: [3.4, 1.4, 1] }
    motion: { velocity: [0, -0.3, 0], acceleration_bound: [0.1, 0.1, 0] }
operator: { model: constant, constant: [0.5, 0, 0] }
)";

/// Minimal XML well-formedness check: prolog, balanced tags, quoted attributes; counts elements by
/// "name.class" and by name. Returns false with a reason on the first error.
struct XmlCheck {
  bool ok = true;
  std::string error;
  std::map<std::string, int> count;
};

XmlCheck check_xml(const std::string& doc) {
  XmlCheck r;
  std::vector<std::string> stack;
  std::size_t i = 0;
  auto fail = [&](const std::string& why) {
    r.ok = false;
    r.error = why + " at offset " + std::to_string(i);
    return r;
  };
  if (doc.rfind("<?xml", 0) != 0) return fail("no prolog");
  i = doc.find("?>") + 2;
  int roots = 0;
  while (i < doc.size()) {
    const std::size_t lt = doc.find('<', i);
    if (lt == std::string::npos) break;
    const std::string text = doc.substr(i, lt - i);
    if (text.find('>') != std::string::npos) return fail("stray '>' in text");
    const std::size_t gt = doc.find('>', lt);
    if (gt == std::string::npos) return fail("unterminated tag");
    std::string tag = doc.substr(lt + 1, gt - lt - 1);
    i = gt + 1;
    if (tag.empty()) return fail("empty tag");
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1)) return fail("mismatched </" + tag.substr(1) + ">");
      stack.pop_back();
      continue;
    }
    const bool self_closing = tag.back() == '/';
    if (self_closing) tag.pop_back();
    const std::string name = tag.substr(0, tag.find_first_of(" \n\t"));
    // attributes: name="value" pairs, quotes balanced, no '<' inside
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0) return fail("unbalanced quotes in <" + name + ">");
    if (tag.find('<') != std::string::npos) return fail("'<' inside a tag");
    std::string cls;
    const std::size_t c = tag.find(" class=\"");
    if (c != std::string::npos) cls = tag.substr(c + 8, tag.find('"', c + 8) - c - 8);
    ++r.count[name];
    if (!cls.empty()) ++r.count[name + "." + cls];
    if (stack.empty()) ++roots;
    if (!self_closing) stack.push_back(name);
  }
  if (!stack.empty()) return fail("unclosed <" + stack.back() + ">");
  if (roots != 1) return fail("expected one root element");
  return r;
}

RunOutput sample_run() {
  RunOptions o;
  o.record_timing = true;  // the histogram needs non-trivial values; its counts are still checked
  o.snapshots = 3;
  return run_scenario(parse_scenario(kYaml, "report.yaml"), o);
}

TEST(XmlChecker, RejectsBrokenDocuments) {
  EXPECT_FALSE(check_xml("<svg></svg>").ok);  // no prolog
  EXPECT_FALSE(check_xml("<?xml version=\"1.0\"?><svg><g></svg>").ok);
  EXPECT_FALSE(check_xml("<?xml version=\"1.0\"?><svg a=\"1></svg>").ok);
  EXPECT_TRUE(check_xml("<?xml version=\"1.0\"?><svg><g/><text>a &amp; b</text></svg>").ok);
}

TEST(Svg, TopViewHasObstaclesInflationTrajectoryAndSnapshots) {
  const RunOutput run = sample_run();
  const XmlCheck x = check_xml(top_view_svg(run));
  ASSERT_TRUE(x.ok) << x.error;
  EXPECT_EQ(x.count.at("svg"), 1);
  EXPECT_EQ(x.count.at("polygon.obstacle"), 3);
  EXPECT_EQ(x.count.at("polygon.inflation"), 3);
  EXPECT_EQ(x.count.at("polyline.trajectory"), 1);
  EXPECT_EQ(x.count.at("circle.vehicle"), 3);
  EXPECT_EQ(x.count.at("polygon.obstacle-moved"), 3);  // obstacle d at each of the 3 snapshots
}

TEST(Svg, CommandsHaveThreePolylinesPerAxis) {
  const XmlCheck x = check_xml(commands_svg(sample_run()));
  ASSERT_TRUE(x.ok) << x.error;
  EXPECT_EQ(x.count.at("polyline.operator"), 3);
  EXPECT_EQ(x.count.at("polyline.corrective"), 3);
  EXPECT_EQ(x.count.at("polyline.assisted"), 3);
}

TEST(Svg, ClearanceAndHistogram) {
  const RunOutput run = sample_run();
  const XmlCheck c = check_xml(clearance_svg(run));
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.count.at("polyline.clearance"), 1);
  const XmlCheck h = check_xml(cycle_histogram_svg(run, 20));
  ASSERT_TRUE(h.ok) << h.error;
  EXPECT_EQ(h.count.at("rect.bar"), 20);
}

TEST(Svg, OverlayHasOneTrajectoryPerRunAndEscapesLabels) {
  const RunOutput run = sample_run();
  std::vector<LabelledTrajectory> t = {{"none <a&b>", run.physics_positions_W},
                                       {"x", run.physics_positions_W}};
  const std::string doc = overlay_svg(run.obstacles, 0.4, t, "title \"q\"");
  const XmlCheck x = check_xml(doc);
  ASSERT_TRUE(x.ok) << x.error;
  EXPECT_EQ(x.count.at("polyline.trajectory"), 2);
  EXPECT_NE(doc.find("none &lt;a&amp;b&gt;"), std::string::npos);
}

TEST(Report, WriteRunWritesEveryPromisedFile) {
  const RunOutput run = sample_run();
  const auto dir = std::filesystem::temp_directory_path() / "safeteleop_test_report";
  std::filesystem::remove_all(dir);
  const auto files = write_run(run, dir.string());
  for (const char* name : {"log.csv", "summary.json", "obstacles.csv", "top_view.svg", "commands.svg",
                           "clearance.svg", "cycle_time.svg"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / name)) << name;
  }
  EXPECT_EQ(files.size(), 7u);
  std::ifstream in(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* key : {"scenario", "method", "seed", "duration_s", "steps", "collided", "min_clearance_m",
                          "intervention_rms", "max_corrective", "infeasible_steps", "fallback_steps",
                          "reached_goal", "time_to_goal_s", "cycle_us"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["steps"].get<int>(), static_cast<int>(run.log.size()));
  std::filesystem::remove_all(dir);
}

TEST(Report, CompareTablesHaveOneRowPerRunAndMeans) {
  std::vector<Summary> runs;
  for (const char* m : {"none", "reach"}) {
    for (int seed = 0; seed < 3; ++seed) {
      Summary s;
      s.scenario = "x";
      s.method = m;
      s.seed = static_cast<std::uint64_t>(seed);
      s.collided = seed == 1;
      runs.push_back(s);
    }
  }
  const std::string csv = compare_csv(runs);
  std::istringstream lines(csv);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    EXPECT_EQ(static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1,
              compare_columns().size());
    ++n;
  }
  EXPECT_EQ(n, 1 + 6);
  const std::string md = compare_markdown(runs);
  int rows = 0, means = 0;
  std::istringstream ml(md);
  while (std::getline(ml, line)) {
    if (line.rfind("| none", 0) == 0 || line.rfind("| reach", 0) == 0) ++rows;
    if (line.find("mean of 3") != std::string::npos) ++means;
  }
  EXPECT_EQ(rows, 6 + 2);
  EXPECT_EQ(means, 2);
  EXPECT_NE(md.find("| 1/3 |"), std::string::npos);  // one of three seeds collided
}

}  // namespace
}  // namespace safeteleop::io
