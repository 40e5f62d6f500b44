// Report files: SVG documents are well-formed XML with the expected elements; compare tables have
// one row per run; write_run writes the files it promises.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"
#include "safeteleop/report/report.hpp"
#include "safeteleop/report/svg.hpp"

namespace safeteleop::report {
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

flight::RunOutput sample_run() {
  flight::RunOptions o;
  o.record_timing = true;  // the histogram needs non-trivial values; its counts are still checked
  o.snapshots = 3;
  return flight::run_scenario(io::parse_scenario(kYaml, "report.yaml"), o);
}

TEST(XmlChecker, RejectsBrokenDocuments) {
  EXPECT_FALSE(check_xml("<svg></svg>").ok);  // no prolog
  EXPECT_FALSE(check_xml("<?xml version=\"1.0\"?><svg><g></svg>").ok);
  EXPECT_FALSE(check_xml("<?xml version=\"1.0\"?><svg a=\"1></svg>").ok);
  EXPECT_TRUE(check_xml("<?xml version=\"1.0\"?><svg><g/><text>a &amp; b</text></svg>").ok);
}

TEST(Svg, TopViewHasObstaclesInflationTrajectoryAndSnapshots) {
  const flight::RunOutput run = sample_run();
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
  const flight::RunOutput run = sample_run();
  const XmlCheck c = check_xml(clearance_svg(run));
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.count.at("polyline.clearance"), 1);
  const XmlCheck h = check_xml(cycle_histogram_svg(run, 20));
  ASSERT_TRUE(h.ok) << h.error;
  EXPECT_EQ(h.count.at("rect.bar"), 20);
}

TEST(Svg, OverlayHasOneTrajectoryPerRunAndEscapesLabels) {
  const flight::RunOutput run = sample_run();
  std::vector<LabelledTrajectory> t = {labelled_trajectory(run, "none <a&b>"), labelled_trajectory(run, "x")};
  const std::string doc = overlay_svg(run.obstacles, 0.4, t, "title \"q\"");
  const XmlCheck x = check_xml(doc);
  ASSERT_TRUE(x.ok) << x.error;
  EXPECT_EQ(x.count.at("polyline.trajectory"), 2);
  EXPECT_NE(doc.find("none &lt;a&amp;b&gt;"), std::string::npos);
}

TEST(Report, WriteRunWritesEveryPromisedFile) {
  const flight::RunOutput run = sample_run();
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
  std::vector<io::Summary> runs;
  for (const char* m : {"none", "reach"}) {
    for (int seed = 0; seed < 3; ++seed) {
      io::Summary s;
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

/// The cells of a markdown table row ("| a | b |" -> {"a", "b"}).
std::vector<std::string> cells(const std::string& row) {
  std::vector<std::string> out;
  std::size_t at = row.find('|');
  while (at != std::string::npos) {
    const std::size_t next = row.find('|', at + 1);
    if (next == std::string::npos) break;
    std::string c = row.substr(at + 1, next - at - 1);
    c.erase(0, c.find_first_not_of(' '));
    c.erase(c.find_last_not_of(' ') + 1);
    out.push_back(c);
    at = next;
  }
  return out;
}

// Issue 17: "reached goal: no" when the scenario has no goal, and "0 / 0" µs when no time was
// recorded, said what is not there; compare.md says "– (no goal)" and "–".
TEST(Report, CompareMarkdownSaysNoGoalAndNoTimingAsSuch) {
  std::vector<io::Summary> runs(3);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].method = i == 2 ? "reach" : "none";
    runs[i].seed = i;
  }
  runs[2].cycle_us.median = 47.0;
  runs[2].cycle_us.p99 = 150.0;
  const std::vector<std::string> header =
      cells(compare_markdown(runs).substr(0, compare_markdown(runs).find('\n')));
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t goal = col("reached goal"), cycle = col("cycle median/p99 [µs]");
  ASSERT_LT(goal, header.size());
  ASSERT_LT(cycle, header.size());
  for (const bool has_goal : {false, true}) {
    std::istringstream md(compare_markdown(runs, has_goal));
    std::string line;
    int rows = 0;
    while (std::getline(md, line)) {
      const std::vector<std::string> c = cells(line);
      if (c.empty() || (c[0] != "none" && c[0] != "reach")) continue;
      ++rows;
      ASSERT_EQ(c.size(), header.size()) << line;
      EXPECT_EQ(c[goal], has_goal ? (c[1] == "mean of 2" ? "0/2" : "no")
                                  : "–" + std::string(c[1] == "mean of 2" ? "" : " (no goal)"))
          << line;
      if (c[0] == "none") {
        EXPECT_EQ(c[cycle], "–") << line;
      } else {
        EXPECT_EQ(c[cycle], "47 / 150") << line;
      }
    }
    EXPECT_EQ(rows, 3 + 1);  // three runs and the mean of the two "none" runs
  }
}

// ---- issue 17: figures a user would put in a paper ----------------------------------------------

std::vector<std::string> texts_of_class(const std::string& doc, const std::string& cls) {
  std::vector<std::string> out;
  const std::string key = "<text class=\"" + cls + "\"";
  for (std::size_t at = doc.find(key); at != std::string::npos; at = doc.find(key, at + 1)) {
    const std::size_t open = doc.find('>', at) + 1;
    out.push_back(doc.substr(open, doc.find("</text>", open) - open));
  }
  return out;
}

double attr(const std::string& doc, std::size_t element, const std::string& name) {
  const std::size_t at = doc.find(" " + name + "=\"", element) + name.size() + 3;
  return std::stod(doc.substr(at, doc.find('"', at) - at));
}

/// Every <polyline>/<polygon> (the data) lies inside a <g class="data" clip-path=...>.
bool data_is_clipped(const std::string& doc, std::string& why) {
  for (const char* tag : {"<polyline", "<polygon"}) {
    for (std::size_t at = doc.find(tag); at != std::string::npos; at = doc.find(tag, at + 1)) {
      const std::size_t open = doc.rfind("<g class=\"data\" clip-path=", at);
      const std::size_t close = doc.rfind("</g>", at);
      if (open == std::string::npos || (close != std::string::npos && close > open)) {
        why = doc.substr(at, 60);
        return false;
      }
    }
  }
  return true;
}

constexpr const char* kWall = R"(
name: wall-case
duration: 3.0
vehicle: { model: double_integrator, radius: 0.3, initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] } }
assist: { method: none, rate: 30 }
obstacles:
  - { name: wall, box: { min: [1.5, -1.0, 0.0], max: [1.7, 1.0, 1.0] } }
operator: { model: constant, constant: [1.0, 0, 0] }
)";

TEST(Figures, EveryFigureClipsItsDataHasNiceTicksAndALegend) {
  flight::RunOutput run = sample_run();
  const std::vector<std::pair<std::string, std::string>> docs = {
      {"top_view", top_view_svg(run)},
      {"commands", commands_svg(run)},
      {"clearance", clearance_svg(run)},
      {"cycle_time", cycle_histogram_svg(run)},
      {"overlay", overlay_svg(run.obstacles, 0.4, {labelled_trajectory(run, "none")}, "overlay")}};
  for (const auto& [name, doc] : docs) {
    const XmlCheck x = check_xml(doc);
    ASSERT_TRUE(x.ok) << name << ": " << x.error;
    EXPECT_NE(doc.find("<clipPath id="), std::string::npos) << name;
    std::string why;
    EXPECT_TRUE(data_is_clipped(doc, why)) << name << ": unclipped " << why;
    EXPECT_GE(texts_of_class(doc, "legend").size(), 2u) << name;
    // Ticks: consecutive values differ by one step of 1, 2 or 5 times a power of ten, written with
    // no more decimals than the step needs (e.g. no "-0.66" or "13.39").
    const std::vector<std::string> ticks = texts_of_class(doc, "tick");
    ASSERT_GE(ticks.size(), 4u) << name;
    for (const std::string& t : ticks) {
      const double v = std::stod(t);
      const std::size_t dot = t.find('.');
      const std::size_t decimals = dot == std::string::npos ? 0 : t.size() - dot - 1;
      const double scaled = v * std::pow(10.0, static_cast<double>(decimals));
      EXPECT_NEAR(scaled, std::round(scaled), 1e-6) << name << " tick " << t;
      EXPECT_LE(decimals, 3u) << name << " tick " << t;
      EXPECT_NE(t, "-0") << name;
    }
  }
  const std::vector<double> t = nice_ticks(-0.66, 13.39, 6);
  EXPECT_EQ(t, (std::vector<double>{0, 2, 4, 6, 8, 10, 12}));
  const std::vector<double> u = nice_ticks(0.0, 1.0, 5);
  ASSERT_EQ(u.size(), 6u);
  for (std::size_t i = 0; i < u.size(); ++i) EXPECT_NEAR(u[i], 0.2 * static_cast<double>(i), 1e-12);
}

TEST(Figures, TheTopViewLegendNamesTheMovedObstacleOutlines) {
  const flight::RunOutput run = sample_run();  // obstacle d moves
  ASSERT_TRUE(run.obstacles_move);
  const std::string doc = top_view_svg(run);
  ASSERT_GT(check_xml(doc).count["polygon.obstacle-moved"], 0);
  const std::vector<std::string> legend = texts_of_class(doc, "legend");
  EXPECT_NE(std::find(legend.begin(), legend.end(), "moving obstacle at t"), legend.end());
}

TEST(Figures, AxisLabelsCarryUnits) {
  const flight::RunOutput run = sample_run();
  for (const std::string& doc : {top_view_svg(run), commands_svg(run), clearance_svg(run)}) {
    for (const std::string& label : texts_of_class(doc, "label")) {
      EXPECT_NE(label.find('['), std::string::npos) << label;
    }
  }
}

TEST(Figures, SnapshotLabelsNeverOverlap) {
  flight::RunOptions o;
  o.snapshots = 16;  // a slow run: the instants crowd together
  o.record_timing = false;
  const flight::RunOutput run = flight::run_scenario(io::parse_scenario(kYaml, "report.yaml"), o);
  const std::string doc = top_view_svg(run);
  std::vector<std::pair<double, double>> at;
  for (std::size_t i = doc.find("<text class=\"instant\""); i != std::string::npos;
       i = doc.find("<text class=\"instant\"", i + 1)) {
    at.emplace_back(attr(doc, i, "x"), attr(doc, i, "y"));
  }
  ASSERT_GE(at.size(), 2u);
  for (std::size_t i = 0; i < at.size(); ++i) {
    for (std::size_t j = i + 1; j < at.size(); ++j) {
      const bool apart =
          std::abs(at[i].first - at[j].first) >= 55.0 || std::abs(at[i].second - at[j].second) >= 11.5;
      EXPECT_TRUE(apart) << "labels " << i << " and " << j << " overlap";
    }
  }
}

TEST(Figures, OverlayMarksStopsCollisionsAndEndsInTheMethodsColours) {
  flight::RunOptions o;
  o.record_timing = false;
  const flight::RunOutput crash = flight::run_scenario(io::parse_scenario(kWall, "wall.yaml"), o);
  ASSERT_TRUE(crash.summary.collided);
  std::string still_yaml = kWall;
  still_yaml.replace(still_yaml.find("constant: [1.0, 0, 0]"), 21, "constant: [0.0, 0, 0]");
  const flight::RunOutput still = flight::run_scenario(io::parse_scenario(still_yaml, "still.yaml"), o);
  const LabelledTrajectory a = labelled_trajectory(crash, "none");
  const LabelledTrajectory b = labelled_trajectory(still, "guarded");
  ASSERT_TRUE(a.collision_W.has_value());
  EXPECT_GT(a.collision_W->x(), 0.9);
  EXPECT_FALSE(b.collision_W.has_value());
  ASSERT_TRUE(b.stop_W.has_value());
  const std::string doc = overlay_svg(crash.obstacles, 0.4, {a, b}, "overlay");
  const XmlCheck x = check_xml(doc);
  ASSERT_TRUE(x.ok) << x.error;
  EXPECT_EQ(x.count.at("path.collision"), 1);
  EXPECT_EQ(x.count.at("rect.stop"), 1);
  EXPECT_EQ(x.count.at("circle.end"), 2);
  EXPECT_NE(doc.find("stroke=\"" + std::string(method_color("none")) + "\""), std::string::npos);
  EXPECT_NE(doc.find("stroke=\"" + std::string(method_color("guarded")) + "\""), std::string::npos);
  // The top view of the crash run draws its trajectory in the colour of its method too.
  const std::string top = top_view_svg(crash);
  const std::size_t traj = top.find("<polyline class=\"trajectory\"");
  ASSERT_NE(traj, std::string::npos);
  EXPECT_NE(top.substr(traj, 120).find(method_color("none")), std::string::npos);
  // ... and marks where it first collided.
  EXPECT_EQ(check_xml(top).count["path.collision"], 1);
  EXPECT_STRNE(method_color("none"), method_color("guarded"));
}

/// Points of the first <polygon class="cls">: the x extent [px].
double polygon_width(const std::string& doc, const std::string& cls) {
  const std::size_t at = doc.find("<polygon class=\"" + cls + "\"");
  if (at == std::string::npos) return 0.0;
  const std::size_t p = doc.find("points=\"", at) + 8;
  std::istringstream pts(doc.substr(p, doc.find('"', p) - p));
  double lo = 1e300, hi = -1e300, x = 0.0, y = 0.0;
  char comma = 0;
  while (pts >> x >> comma >> y) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  return hi - lo;
}

// A crowd of runs that stop side by side before a wall and one that hits it and flies on 60 m
// through it (the simulator has no contact): the scene keeps the wall readable, and every label of
// a stop or a collision lies inside the plot, off the other labels and markers.
TEST(Figures, OverlayLabelsStayInThePlotOffEachOtherAndTheSceneIsNotLostToAPassThrough) {
  const std::vector<geometry::Polytope> wall = {
      geometry::Polytope::box(Vec3(1.5, -1.0, 0.0), Vec3(1.7, 1.0, 1.0))};
  std::vector<LabelledTrajectory> runs;
  LabelledTrajectory through;
  through.label = "none";
  for (int i = 0; i <= 600; ++i) through.p_W.emplace_back(0.1 * i, 0.0, 0.5);
  through.collision_W = Vec3(1.2, 0.0, 0.5);
  through.collision_t = 1.2;
  runs.push_back(through);
  const std::vector<std::string> methods = {"svm", "reach", "terminal", "tube", "guarded"};
  for (std::size_t k = 0; k < methods.size(); ++k) {
    LabelledTrajectory r;
    r.label = methods[k];
    const double end = 0.9 + 0.03 * static_cast<double>(k);
    for (int i = 0; i <= 20; ++i) r.p_W.emplace_back(end * i / 20.0, 0.01 * static_cast<double>(k), 0.5);
    r.stop_W = r.p_W.back();
    r.stop_t = 3.0 + 0.1 * static_cast<double>(k);
    runs.push_back(r);
  }
  const std::string doc = overlay_svg(wall, 0.4, runs, "crowd");
  ASSERT_TRUE(check_xml(doc).ok);
  // The 0.2 m wall is drawn at least 10 px wide (the pass-through's 60 m would make it 2 px).
  EXPECT_GE(polygon_width(doc, "obstacle"), 10.0);
  // The plot area: the clip rectangle.
  const std::size_t clip = doc.find("<clipPath id=");
  ASSERT_NE(clip, std::string::npos);
  const std::size_t rect = doc.find("<rect", clip);
  const double px = attr(doc, rect, "x"), py = attr(doc, rect, "y");
  const double pw = attr(doc, rect, "width"), ph = attr(doc, rect, "height");
  struct Box {
    double x0, y0, x1, y1;
  };
  std::vector<Box> labels;
  const std::string key = "<text class=\"marker-label\"";
  for (std::size_t at = doc.find(key); at != std::string::npos; at = doc.find(key, at + 1)) {
    const std::size_t open = doc.find('>', at) + 1;
    const std::string text = doc.substr(open, doc.find("</text>", open) - open);
    // 6 px a character: a lower bound of the 12 px sans-serif text width (middle-anchored).
    const double half = 3.0 * static_cast<double>(text.size());
    const double x = attr(doc, at, "x"), y = attr(doc, at, "y");
    labels.push_back({x - half, y - 10.0, x + half, y});
    EXPECT_GE(x - half, px) << text;
    EXPECT_LE(x + half, px + pw) << text;
    EXPECT_GE(y - 10.0, py) << text;
    EXPECT_LE(y, py + ph) << text;
  }
  // Every stop and the collision is labelled (there is room beside the wall).
  EXPECT_EQ(labels.size(), runs.size());
  auto overlap = [](const Box& a, const Box& b) {
    return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
  };
  for (std::size_t i = 0; i < labels.size(); ++i) {
    for (std::size_t j = i + 1; j < labels.size(); ++j) {
      EXPECT_FALSE(overlap(labels[i], labels[j])) << "labels " << i << " and " << j;
    }
  }
  // Off the stop squares: each <rect class="stop"> against every label.
  for (std::size_t at = doc.find("<rect class=\"stop\""); at != std::string::npos;
       at = doc.find("<rect class=\"stop\"", at + 1)) {
    const Box m{attr(doc, at, "x"), attr(doc, at, "y"), attr(doc, at, "x") + attr(doc, at, "width"),
                attr(doc, at, "y") + attr(doc, at, "height")};
    for (const Box& l : labels) EXPECT_FALSE(overlap(m, l)) << "a label covers a stop marker";
  }
}

// One cold first cycle of 4 ms among 20-80 µs ones: the bins still resolve the bulk (before, all but
// the outlier fell into the first of 20 bins of 200 µs), the outlier is one overflow bar, named.
TEST(Figures, CycleTimeResolvesTheBulkBesideAnOutlier) {
  flight::RunOutput run = sample_run();
  ASSERT_GE(run.log.size(), 50u);
  for (std::size_t i = 0; i < run.log.size(); ++i) run.log[i].cycle_us = 20.0 + static_cast<double>(i % 61);
  run.log[0].cycle_us = 4000.0;
  const std::string doc = cycle_histogram_svg(run, 20);
  const XmlCheck x = check_xml(doc);
  ASSERT_TRUE(x.ok) << x.error;
  int filled = 0;
  for (std::size_t at = doc.find("<rect class=\"bar\""); at != std::string::npos;
       at = doc.find("<rect class=\"bar\"", at + 1)) {
    filled += attr(doc, at, "height") > 0.0 ? 1 : 0;
  }
  EXPECT_GE(filled, 5);
  EXPECT_EQ(x.count.count("rect.bar-overflow") ? x.count.at("rect.bar-overflow") : 0, 1);
  const std::vector<std::string> legend = texts_of_class(doc, "legend");
  EXPECT_NE(std::find_if(legend.begin(), legend.end(),
                         [](const std::string& t) {
                           return t.find("1 cycle over") != std::string::npos &&
                                  t.find("max 4000") != std::string::npos;
                         }),
            legend.end());
  // Without an outlier: no overflow bar.
  run.log[0].cycle_us = 50.0;
  EXPECT_EQ(check_xml(cycle_histogram_svg(run, 20)).count.count("rect.bar-overflow"), 0u);
}

TEST(Figures, CycleTimeSaysWhenTimingWasNotRecorded) {
  flight::RunOptions o;
  o.record_timing = false;
  const flight::RunOutput run = flight::run_scenario(io::parse_scenario(kYaml, "report.yaml"), o);
  const std::string doc = cycle_histogram_svg(run);
  ASSERT_TRUE(check_xml(doc).ok);
  EXPECT_EQ(check_xml(doc).count.count("rect.bar"), 0u);  // no bars of zeros reading as 0 µs
  EXPECT_EQ(texts_of_class(doc, "no-timing").size(), 1u);
  EXPECT_EQ(doc.find("median 0"), std::string::npos);
}

}  // namespace
}  // namespace safeteleop::report
