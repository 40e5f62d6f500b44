// SVG figures of a run: see include/safeteleop/report/svg.hpp.
#include "safeteleop/report/svg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::report {

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {

using Point2 = Eigen::Vector2d;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", std::isfinite(v) ? v : 0.0);
  return buf;
}

const std::array<const char*, 8> kPalette = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                                             "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
constexpr const char* kCollisionColor = "#d62728";

/// Data range -> pixel rectangle (y up in data, down in pixels).
struct Frame {
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;               // data range
  double px = 60, py = 30, width = 600, height = 400;  // pixel rectangle
  std::string clip_id = "plot";                        // <clipPath> of the data area
  bool equal = false;
  void fit_equal() {  // enlarge the data range so one metre is the same in x and y
    const double sx = (x1 - x0) / width, sy = (y1 - y0) / height;
    const double s = std::max(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * s * width;
    x1 = cx + 0.5 * s * width;
    y0 = cy - 0.5 * s * height;
    y1 = cy + 0.5 * s * height;
  }
  [[nodiscard]] double X(double x) const { return px + (x - x0) / (x1 - x0) * width; }
  [[nodiscard]] double Y(double y) const { return py + height - (y - y0) / (y1 - y0) * height; }
};

void pad_range(double& lo, double& hi, double fraction) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    lo = 0.0;
    hi = 1.0;
  }
  if (hi - lo < 1e-9) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double pad = fraction * (hi - lo);
  lo -= pad;
  hi += pad;
}

std::string header(double width, double height, const std::string& title) {
  std::string s =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" "
      "width=\"" +
      num(width) + "\" height=\"" + num(height) + "\" viewBox=\"0 0 " + num(width) + " " + num(height) +
      "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s += "<rect class=\"background\" x=\"0\" y=\"0\" width=\"" + num(width) + "\" height=\"" + num(height) +
       "\" fill=\"white\"/>\n";
  s += "<text class=\"title\" x=\"" + num(width / 2) +
       "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">" + xml_escape(title) + "</text>\n";
  return s;
}

std::string polyline(const Frame& f, const std::vector<Point2>& pts, const std::string& cls,
                     const std::string& color, double width = 1.5, const std::string& dash = "") {
  std::string s = "<polyline class=\"" + cls + "\" fill=\"none\" stroke=\"" + color + "\" stroke-width=\"" +
                  num(width) + "\"";
  if (!dash.empty()) s += " stroke-dasharray=\"" + dash + "\"";
  s += " points=\"";
  for (const Point2& p : pts) s += num(f.X(p.x())) + "," + num(f.Y(p.y())) + " ";
  s += "\"/>\n";
  return s;
}

std::string polygon(const Frame& f, const std::vector<Point2>& pts, const std::string& cls,
                    const std::string& fill, const std::string& stroke, const std::string& dash = "") {
  std::string s = "<polygon class=\"" + cls + "\" fill=\"" + fill + "\" stroke=\"" + stroke + "\"";
  if (!dash.empty()) s += " stroke-dasharray=\"" + dash + "\"";
  s += " points=\"";
  for (const Point2& p : pts) s += num(f.X(p.x())) + "," + num(f.Y(p.y())) + " ";
  s += "\"/>\n";
  return s;
}

/// A tick value with the decimals its step needs (no "-0").
std::string tick_text(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (std::abs(v) < 0.5 * step) v = 0.0;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

/// The frame's axes rectangle, nice ticks with grid lines, labels, and the <clipPath> of its data area.
/// Data drawn after it goes between clip_begin(f) and clip_end().
std::string axes(const Frame& f, const std::string& xlabel, const std::string& ylabel) {
  std::string s = "<defs><clipPath id=\"" + f.clip_id + "\"><rect x=\"" + num(f.px) + "\" y=\"" + num(f.py) +
                  "\" width=\"" + num(f.width) + "\" height=\"" + num(f.height) + "\"/></clipPath></defs>\n";
  s += "<rect class=\"axes\" x=\"" + num(f.px) + "\" y=\"" + num(f.py) + "\" width=\"" + num(f.width) +
       "\" height=\"" + num(f.height) + "\" fill=\"none\" stroke=\"black\"/>\n";
  const std::vector<double> xt = nice_ticks(f.x0, f.x1, std::max(3, static_cast<int>(f.width / 90.0)));
  const std::vector<double> yt = nice_ticks(f.y0, f.y1, std::max(3, static_cast<int>(f.height / 45.0)));
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1.0, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1.0;
  for (const double xv : xt) {
    s += "<line class=\"grid\" x1=\"" + num(f.X(xv)) + "\" y1=\"" + num(f.py) + "\" x2=\"" + num(f.X(xv)) +
         "\" y2=\"" + num(f.py + f.height) + "\" stroke=\"#e6e6e6\"/>\n";
    s += "<text class=\"tick\" x=\"" + num(f.X(xv)) + "\" y=\"" + num(f.py + f.height + 14) +
         "\" text-anchor=\"middle\">" + tick_text(xv, xstep) + "</text>\n";
  }
  for (const double yv : yt) {
    s += "<line class=\"grid\" x1=\"" + num(f.px) + "\" y1=\"" + num(f.Y(yv)) + "\" x2=\"" +
         num(f.px + f.width) + "\" y2=\"" + num(f.Y(yv)) + "\" stroke=\"#e6e6e6\"/>\n";
    s += "<text class=\"tick\" x=\"" + num(f.px - 4) + "\" y=\"" + num(f.Y(yv) + 4) +
         "\" text-anchor=\"end\">" + tick_text(yv, ystep) + "</text>\n";
  }
  s += "<text class=\"label\" x=\"" + num(f.px + f.width / 2) + "\" y=\"" + num(f.py + f.height + 30) +
       "\" text-anchor=\"middle\">" + xml_escape(xlabel) + "</text>\n";
  s += "<text class=\"label\" x=\"" + num(f.px - 45) + "\" y=\"" + num(f.py + f.height / 2) +
       "\" text-anchor=\"middle\" transform=\"rotate(-90 " + num(f.px - 45) + " " + num(f.py + f.height / 2) +
       ")\">" + xml_escape(ylabel) + "</text>\n";
  return s;
}

std::string clip_begin(const Frame& f) {
  return "<g class=\"data\" clip-path=\"url(#" + f.clip_id + ")\">\n";
}
std::string clip_end() { return "</g>\n"; }

/// One legend entry: a short line (dash pattern optional), a filled box or a marker, and its text.
struct LegendEntry {
  std::string label;
  std::string color;
  enum class Kind : std::uint8_t { line, dashed, box, dashed_box, circle, square, cross } kind = Kind::line;
  std::string fill = "none";
};

/// A legend row (wrapping at `width`) from (x, y): class legend-swatch for the symbols, legend for the text.
std::string legend(double x, double y, double width, const std::vector<LegendEntry>& entries) {
  std::string s;
  double cx = x, cy = y;
  for (const LegendEntry& e : entries) {
    const double w = 36.0 + 7.0 * static_cast<double>(e.label.size());
    if (cx + w > x + width && cx > x) {
      cx = x;
      cy += 16.0;
    }
    using K = LegendEntry::Kind;
    switch (e.kind) {
      case K::line:
      case K::dashed:
        s += "<line class=\"legend-swatch\" x1=\"" + num(cx) + "\" y1=\"" + num(cy - 4) + "\" x2=\"" +
             num(cx + 20) + "\" y2=\"" + num(cy - 4) + "\" stroke=\"" + e.color + "\" stroke-width=\"2\"" +
             (e.kind == K::dashed ? " stroke-dasharray=\"4,3\"" : "") + "/>\n";
        break;
      case K::box:
      case K::dashed_box:
        s += "<rect class=\"legend-swatch\" x=\"" + num(cx + 2) + "\" y=\"" + num(cy - 10) +
             "\" width=\"16\" height=\"10\" fill=\"" + e.fill + "\" stroke=\"" + e.color + "\"" +
             (e.kind == K::dashed_box ? " stroke-dasharray=\"4,3\"" : "") + "/>\n";
        break;
      case K::circle:
        s += "<circle class=\"legend-swatch\" cx=\"" + num(cx + 10) + "\" cy=\"" + num(cy - 4) +
             "\" r=\"5\" fill=\"" + e.fill + "\" stroke=\"" + e.color + "\"/>\n";
        break;
      case K::square:
        s += "<rect class=\"legend-swatch\" x=\"" + num(cx + 5) + "\" y=\"" + num(cy - 9) +
             "\" width=\"10\" height=\"10\" fill=\"" + e.fill + "\" stroke=\"" + e.color + "\"/>\n";
        break;
      case K::cross:
        s += "<path class=\"legend-swatch\" d=\"M" + num(cx + 5) + "," + num(cy - 9) +
             " l10,10 m-10,0 l10,-10\" stroke=\"" + e.color + "\" stroke-width=\"2.5\"/>\n";
        break;
    }
    s += "<text class=\"legend\" x=\"" + num(cx + 24) + "\" y=\"" + num(cy) + "\">" + xml_escape(e.label) +
         "</text>\n";
    cx += w;
  }
  return s;
}

/// Text labels that must not overlap each other nor what is `taken` (markers), nor leave `bounds`
/// (the plot area): each is tried above, below, right and left of its anchor, and left out when
/// every place is taken.
struct LabelPlacer {
  struct Box {
    double x0, y0, x1, y1;
  };
  std::vector<Box> taken;
  Box bounds{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
             std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  bool free(const Box& b) const {
    if (b.x0 < bounds.x0 || b.y0 < bounds.y0 || b.x1 > bounds.x1 || b.y1 > bounds.y1) return false;
    for (const Box& t : taken) {
      if (b.x0 < t.x1 && t.x0 < b.x1 && b.y0 < t.y1 && t.y0 < b.y1) return false;
    }
    return true;
  }
  /// SVG text or "" when no place is free. (x, y): anchor [px]; gap: distance from the anchor [px].
  /// Width: 7 px a character (the widest average of the 12 px sans-serif faces a viewer may pick).
  /// `rings` > 1 also tries farther out (one text line per ring); `fill` colours the text.
  std::string place(double x, double y, double gap, const std::string& text, const std::string& cls,
                    int rings = 1, const std::string& fill = "") {
    const double w = 7.0 * static_cast<double>(text.size()), h = 12.0;
    for (int k = 0; k < rings; ++k) {
      const double g = gap + (h + 2.0) * k;
      const std::array<Box, 4> tries = {
          Box{x - w / 2, y - g - h, x + w / 2, y - g}, Box{x - w / 2, y + g, x + w / 2, y + g + h},
          Box{x + g, y - h / 2, x + g + w, y + h / 2}, Box{x - g - w, y - h / 2, x - g, y + h / 2}};
      for (const Box& b : tries) {
        if (!free(b)) continue;
        taken.push_back(b);
        return "<text class=\"" + cls + "\" x=\"" + num(0.5 * (b.x0 + b.x1)) + "\" y=\"" + num(b.y1 - 2) +
               "\" text-anchor=\"middle\"" +
               (fill.empty()
                    ? ""
                    : " fill=\"" + fill + "\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\"") +
               ">" + xml_escape(text) + "</text>\n";
      }
    }
    return "";
  }
};

/// Convex hull (monotone chain) of 2-D points, counter-clockwise.
std::vector<Point2> hull2(std::vector<Point2> p) {
  std::sort(p.begin(), p.end(), [](const Point2& a, const Point2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  std::vector<Point2> h(2 * p.size());
  std::size_t k = 0;
  auto cross = [](const Point2& o, const Point2& a, const Point2& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

std::vector<Point2> footprint(const geometry::Polytope& P, const Vec3& offset, double inflation) {
  std::vector<Point2> pts;
  const auto& V = P.vertices();
  const int segments = inflation > 0.0 ? 24 : 1;
  for (int j = 0; j < V.cols(); ++j) {
    for (int s = 0; s < segments; ++s) {
      const double th = 2.0 * std::numbers::pi * s / segments;
      const double r = inflation > 0.0 ? inflation : 0.0;
      pts.emplace_back(V(0, j) + offset.x() + r * std::cos(th), V(1, j) + offset.y() + r * std::sin(th));
    }
  }
  return hull2(std::move(pts));
}

Frame top_frame(const std::vector<geometry::Polytope>& obstacles, double inflation,
                const std::vector<std::vector<Vec3>>& trajectories) {
  Frame f;
  f.x0 = f.y0 = std::numeric_limits<double>::infinity();
  f.x1 = f.y1 = -std::numeric_limits<double>::infinity();
  auto grow = [&](double x, double y) {
    f.x0 = std::min(f.x0, x);
    f.x1 = std::max(f.x1, x);
    f.y0 = std::min(f.y0, y);
    f.y1 = std::max(f.y1, y);
  };
  for (const auto& P : obstacles) {
    for (int j = 0; j < P.vertices().cols(); ++j) {
      grow(P.vertices()(0, j) - inflation, P.vertices()(1, j) - inflation);
      grow(P.vertices()(0, j) + inflation, P.vertices()(1, j) + inflation);
    }
  }
  for (const auto& tr : trajectories) {
    for (const Vec3& p : tr) grow(p.x(), p.y());
  }
  pad_range(f.x0, f.x1, 0.05);
  pad_range(f.y0, f.y1, 0.05);
  f.width = 700;
  f.height = 420;
  f.fit_equal();
  return f;
}

/// The part of a trajectory that sets a figure's extent: up to its first collision (after it the
/// simulated vehicle passes through the obstacle, which would shrink the scene to a corner).
std::vector<Vec3> until_collision(const std::vector<Vec3>& p_W, const std::optional<Vec3>& collision_W) {
  if (!collision_W || p_W.empty()) return p_W;
  std::size_t first = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p_W.size(); ++i) {
    const double d = (p_W[i] - *collision_W).squaredNorm();
    if (d < best) {
      best = d;
      first = i;
    }
    if (d == 0.0) break;
  }
  return {p_W.begin(), p_W.begin() + static_cast<std::ptrdiff_t>(first) + 1};
}

/// The first collision: a red cross (<path class="collision">).
std::string collision_cross(const Frame& f, const Vec3& p_W) {
  const double x = f.X(p_W.x()), y = f.Y(p_W.y());
  return "<path class=\"collision\" d=\"M" + num(x - 6) + "," + num(y - 6) +
         " l12,12 m-12,0 l12,-12\" stroke=\"" + kCollisionColor + "\" stroke-width=\"3\"/>\n";
}

/// The plot area of `f` as a label box.
LabelPlacer::Box plot_area(const Frame& f) { return {f.px, f.py, f.px + f.width, f.py + f.height}; }

std::string obstacles_layer(const Frame& f, const std::vector<geometry::Polytope>& obstacles,
                            const std::vector<Vec3>& offsets, double inflation) {
  std::string s;
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const Vec3 d = i < offsets.size() ? offsets[i] : Vec3::Zero();
    s += polygon(f, footprint(obstacles[i], d, inflation), "inflation", "none", "#888888", "4,3");
    s += polygon(f, footprint(obstacles[i], d, 0.0), "obstacle", "#bbbbbb", "#444444");
  }
  return s;
}

}  // namespace

std::string top_view_svg(const flight::RunOutput& run) {
  const double inflation = run.scenario.vehicle.radius + run.scenario.assist.safety_distance;
  const std::string method = assist::to_string(run.scenario.assist.method);
  const std::optional<Vec3> collision_W = labelled_trajectory(run, method).collision_W;
  const Frame f =
      top_frame(run.obstacles, inflation, {until_collision(run.physics_positions_W, collision_W)});
  const char* color = method_color(method);
  std::string s =
      header(f.width + 90, f.height + 120, "Top view: " + run.scenario.name + " (" + method + ")");
  s += axes(f, "x [m]", "y [m]");
  s += clip_begin(f);
  std::vector<Vec3> first_offsets(run.obstacles.size(), Vec3::Zero());
  if (!run.log.empty()) {
    for (const io::ObstacleRow& r : run.obstacle_log) {
      if (r.t == run.log.front().t) first_offsets[static_cast<std::size_t>(r.obstacle)] = r.offset_W;
    }
  }
  s += obstacles_layer(f, run.obstacles, first_offsets, inflation);
  if (run.obstacles_move) {
    for (const flight::Snapshot& snap : run.snapshots) {
      for (std::size_t i = 0; i < run.obstacles.size(); ++i) {
        if (!run.scenario.obstacles[i].motion) continue;
        s += polygon(f, footprint(run.obstacles[i], snap.obstacle_offsets_W[i], 0.0), "obstacle-moved",
                     "none", "#444444", "2,2");
      }
    }
  }
  std::vector<Point2> path;
  for (const Vec3& p : run.physics_positions_W) path.emplace_back(p.x(), p.y());
  s += polyline(f, path, "trajectory", color, 2.0);
  const double r_px = run.scenario.vehicle.radius / (f.x1 - f.x0) * f.width;
  std::string labels;
  LabelPlacer placer;
  placer.bounds = plot_area(f);
  for (const flight::Snapshot& snap : run.snapshots) {
    placer.taken.push_back({f.X(snap.p_W.x()) - r_px, f.Y(snap.p_W.y()) - r_px, f.X(snap.p_W.x()) + r_px,
                            f.Y(snap.p_W.y()) + r_px});
  }
  bool any_plane = false, any_reach = false, any_plan = false;
  for (const flight::Snapshot& snap : run.snapshots) {
    // Separating planes of horizon step 1, cut by the plane z = p_z: a_x x + a_y y = b - a_z p_z.
    for (const flight::SnapshotPlane& plane : snap.sets.planes) {
      const Point2 a_xy(plane.a.x(), plane.a.y());
      if (a_xy.norm() < 1e-6) continue;
      const double rhs = plane.b - plane.a.z() * snap.p_W.z();
      const Point2 p(snap.p_W.x(), snap.p_W.y());
      const Point2 foot = p - (a_xy.dot(p) - rhs) / a_xy.squaredNorm() * a_xy;
      const Point2 along = Point2(-a_xy.y(), a_xy.x()).normalized();
      s += polyline(f, {foot - 0.8 * along, foot + 0.8 * along}, "plane", "#2ca02c", 1.2);
      any_plane = true;
    }
    // Position reach ellipsoids projected on x-y: E(q_xy, Q_xy) (projection = the 2x2 block).
    for (const flight::SnapshotEllipsoid& e : snap.sets.ellipsoids) {
      const Eigen::Matrix2d Q = e.shape.topLeftCorner<2, 2>();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(Q);
      const Eigen::Matrix2d L = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
      std::vector<Point2> pts;
      for (int i = 0; i <= 48; ++i) {
        const double th = 2.0 * std::numbers::pi * i / 48;
        pts.push_back(e.center.head<2>() + L * Point2(std::cos(th), std::sin(th)));
      }
      s += polyline(f, pts, "reach", "#9467bd", 1.0);
      any_reach = true;
    }
    if (!snap.sets.planned_p_W.empty()) {
      std::vector<Point2> plan;
      for (const Vec3& p : snap.sets.planned_p_W) plan.emplace_back(p.x(), p.y());
      s += polyline(f, plan, "plan", "#ff7f0e", 1.0, "3,2");
      any_plan = true;
    }
    s += "<circle class=\"vehicle\" cx=\"" + num(f.X(snap.p_W.x())) + "\" cy=\"" + num(f.Y(snap.p_W.y())) +
         "\" r=\"" + num(r_px) + "\" fill=\"none\" stroke=\"black\"/>\n";
    char t[32];
    std::snprintf(t, sizeof t, "t = %.1f s", snap.t);
    if (f.X(snap.p_W.x()) >= f.px && f.X(snap.p_W.x()) <= f.px + f.width && f.Y(snap.p_W.y()) >= f.py &&
        f.Y(snap.p_W.y()) <= f.py + f.height) {
      labels += placer.place(f.X(snap.p_W.x()), f.Y(snap.p_W.y()), r_px + 3, t, "instant");
    }
  }
  if (collision_W) s += collision_cross(f, *collision_W);
  s += clip_end();
  s += labels;
  std::vector<LegendEntry> entries = {{"obstacle", "#444444", LegendEntry::Kind::box, "#bbbbbb"},
                                      {"inflated by R + d_s", "#888888", LegendEntry::Kind::dashed_box},
                                      {"trajectory (" + method + ")", color, LegendEntry::Kind::line}};
  if (collision_W) entries.push_back({"first collision", kCollisionColor, LegendEntry::Kind::cross});
  if (!run.snapshots.empty()) entries.push_back({"vehicle at t", "black", LegendEntry::Kind::circle});
  if (run.obstacles_move && !run.snapshots.empty())
    entries.push_back({"moving obstacle at t", "#444444", LegendEntry::Kind::dashed_box});
  if (any_plane) entries.push_back({"separating planes, step 1", "#2ca02c", LegendEntry::Kind::line});
  if (any_reach) entries.push_back({"reach sets k = N/4 ... N", "#9467bd", LegendEntry::Kind::line});
  if (any_plan) entries.push_back({"plan", "#ff7f0e", LegendEntry::Kind::dashed});
  s += legend(f.px, f.py + f.height + 52, f.width, entries);
  s += "</svg>\n";
  return s;
}

std::string commands_svg(const flight::RunOutput& run) {
  const double width = 700, panel_h = 150;
  std::string s = header(width + 90, 3 * (panel_h + 50) + 40,
                         "Commands: operator, corrective, assisted (" +
                             std::string(assist::to_string(run.scenario.assist.method)) + ")");
  const double t_end = run.log.empty() ? 1.0 : run.log.back().t;
  static constexpr std::array<const char*, 3> kAxis = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    Frame f;
    f.px = 60;
    f.py = 30 + axis * (panel_h + 50);
    f.width = width;
    f.height = panel_h;
    f.clip_id = "plot" + std::to_string(axis);
    f.x0 = 0.0;
    f.x1 = std::max(t_end, 1e-3);
    f.y0 = std::numeric_limits<double>::infinity();
    f.y1 = -f.y0;
    std::vector<Point2> op, corr, as;
    for (const io::LogRow& r : run.log) {
      const double c = r.a_assisted(axis) - r.a_operator(axis);
      op.emplace_back(r.t, r.a_operator(axis));
      corr.emplace_back(r.t, c);
      as.emplace_back(r.t, r.a_assisted(axis));
      f.y0 = std::min({f.y0, r.a_operator(axis), c, r.a_assisted(axis)});
      f.y1 = std::max({f.y1, r.a_operator(axis), c, r.a_assisted(axis)});
    }
    pad_range(f.y0, f.y1, 0.1);
    s += axes(f, "t [s]", std::string("a_") + kAxis[static_cast<std::size_t>(axis)] + " [m/s²]");
    s += clip_begin(f);
    s += polyline(f, op, "operator", kPalette[0]);
    s += polyline(f, corr, "corrective", kPalette[1]);
    s += polyline(f, as, "assisted", kPalette[2], 1.5, "5,3");
    s += clip_end();
  }
  const double ly = 3 * (panel_h + 50) + 25;
  s += legend(60, ly, width,
              {{"operator a_h", kPalette[0], LegendEntry::Kind::line},
               {"corrective a − a_h", kPalette[1], LegendEntry::Kind::line},
               {"assisted a", kPalette[2], LegendEntry::Kind::dashed}});
  s += "</svg>\n";
  return s;
}

std::string clearance_svg(const flight::RunOutput& run) {
  Frame f;
  f.width = 700;
  f.height = 300;
  f.x0 = 0.0;
  f.x1 = run.log.empty() ? 1.0 : std::max(run.log.back().t, 1e-3);
  f.y0 = 0.0;
  f.y1 = 0.0;
  std::vector<Point2> pts;
  for (const io::LogRow& r : run.log) {
    if (!std::isfinite(r.clearance_min)) continue;
    pts.emplace_back(r.t, r.clearance_min);
    f.y0 = std::min(f.y0, r.clearance_min);
    f.y1 = std::max(f.y1, r.clearance_min);
  }
  pad_range(f.y0, f.y1, 0.05);
  const std::string method = assist::to_string(run.scenario.assist.method);
  std::string s =
      header(f.width + 90, f.height + 100, "Clearance to the nearest true obstacle (" + method + ")");
  s += axes(f, "t [s]", "clearance [m]");
  s += clip_begin(f);
  s += polyline(f, {Point2(f.x0, 0.0), Point2(f.x1, 0.0)}, "zero", kCollisionColor, 1.0, "4,3");
  s += polyline(f, pts, "clearance", method_color(method), 2.0);
  s += clip_end();
  s += legend(f.px, f.py + f.height + 52, f.width,
              {{"clearance (min over each cycle)", method_color(method), LegendEntry::Kind::line},
               {"contact (below: collision)", kCollisionColor, LegendEntry::Kind::dashed}});
  s += "</svg>\n";
  return s;
}

std::string cycle_histogram_svg(const flight::RunOutput& run, int bins) {
  bins = std::max(bins, 1);
  std::vector<double> times;
  times.reserve(run.log.size());
  for (const io::LogRow& r : run.log) times.push_back(r.cycle_us);
  const double max_us = times.empty() ? 0.0 : *std::max_element(times.begin(), times.end());
  const bool recorded = max_us > 0.0;
  const double median = recorded ? io::percentile(times, 0.5) : 0.0;
  const double p99 = recorded ? io::percentile(times, 0.99) : 0.0;
  // The bins cover [0, hi): the whole range, or 2 × p90 when outliers (a cold first cycle) lie beyond
  // 4 × p90 and would squeeze every other cycle into one bin; those (< 10 %) go to one overflow bar.
  const double p90 = recorded ? io::percentile(times, 0.9) : 0.0;
  const double hi = !recorded ? 1.0 : max_us > 4.0 * p90 && p90 > 0.0 ? 2.0 * p90 : max_us;
  std::vector<int> count(static_cast<std::size_t>(bins), 0);
  int overflow = 0;
  for (const double t : times) {
    if (t > hi) {
      ++overflow;
      continue;
    }
    const int b = std::min(bins - 1, static_cast<int>(t / hi * bins));
    ++count[static_cast<std::size_t>(std::max(b, 0))];
  }
  Frame f;
  f.width = 700;
  f.height = 300;
  f.x0 = 0.0;
  f.x1 = overflow > 0 ? hi * (bins + 1.5) / bins : hi;
  f.y0 = 0.0;
  f.y1 = std::max({1, overflow, *std::max_element(count.begin(), count.end())}) * 1.05;
  std::string s =
      header(f.width + 90, f.height + 100,
             "Assistant cycle time (" + std::string(assist::to_string(run.scenario.assist.method)) + ")");
  s += axes(f, "cycle time [µs]", "cycles");
  if (!recorded) {
    // --no-timing (cycle_us = 0 on every row): no histogram of zeros that reads as "0 µs".
    s += "<text class=\"no-timing\" x=\"" + num(f.px + f.width / 2) + "\" y=\"" + num(f.py + f.height / 2) +
         "\" text-anchor=\"middle\" font-size=\"16\">cycle times not recorded (the run used "
         "--no-timing)</text>\n";
    s += legend(f.px, f.py + f.height + 52, f.width,
                {{"no data: cycle_us = 0 in log.csv", "#888888", LegendEntry::Kind::box, "none"},
                 {"rerun without --no-timing to measure", "#888888", LegendEntry::Kind::line}});
    s += "</svg>\n";
    return s;
  }
  s += clip_begin(f);
  for (int b = 0; b < bins; ++b) {
    const double xa = hi * b / bins, xb = hi * (b + 1) / bins;
    const double c = count[static_cast<std::size_t>(b)];
    s += "<rect class=\"bar\" x=\"" + num(f.X(xa)) + "\" y=\"" + num(f.Y(c)) + "\" width=\"" +
         num(f.X(xb) - f.X(xa)) + "\" height=\"" + num(f.Y(0.0) - f.Y(c)) + "\" fill=\"" + kPalette[0] +
         "\" stroke=\"white\"/>\n";
  }
  if (overflow > 0) {
    const double xa = hi * (bins + 0.5) / bins, xb = hi * (bins + 1.5) / bins;
    s += "<rect class=\"bar-overflow\" x=\"" + num(f.X(xa)) + "\" y=\"" + num(f.Y(overflow)) + "\" width=\"" +
         num(f.X(xb) - f.X(xa)) + "\" height=\"" + num(f.Y(0.0) - f.Y(overflow)) + "\" fill=\"" +
         kPalette[4] + "\" stroke=\"white\"/>\n";
  }
  s += polyline(f, {Point2(median, f.y0), Point2(median, f.y1)}, "median", "#2ca02c", 1.5);
  s += polyline(f, {Point2(p99, f.y0), Point2(p99, f.y1)}, "p99", kCollisionColor, 1.5, "4,3");
  s += clip_end();
  char m[64], q[64];
  std::snprintf(m, sizeof m, "median %.0f µs", median);
  std::snprintf(q, sizeof q, "p99 %.0f µs", p99);
  std::vector<LegendEntry> entries = {{"cycles per bin", kPalette[0], LegendEntry::Kind::box, kPalette[0]},
                                      {m, "#2ca02c", LegendEntry::Kind::line},
                                      {q, kCollisionColor, LegendEntry::Kind::dashed}};
  if (overflow > 0) {
    char o[96];
    std::snprintf(o, sizeof o, "%d cycle%s over %.0f µs (max %.0f µs)", overflow, overflow == 1 ? "" : "s",
                  hi, max_us);
    entries.push_back({o, kPalette[4], LegendEntry::Kind::box, kPalette[4]});
  }
  s += legend(f.px, f.py + f.height + 52, f.width, entries);
  s += "</svg>\n";
  return s;
}

std::string overlay_svg(const std::vector<geometry::Polytope>& obstacles, double inflation,
                        const std::vector<LabelledTrajectory>& trajectories, const std::string& title) {
  std::vector<std::vector<Vec3>> all;
  for (const auto& t : trajectories) all.push_back(until_collision(t.p_W, t.collision_W));
  const Frame f = top_frame(obstacles, inflation, all);
  std::string s =
      header(f.width + 90, f.height + 120 + 16.0 * static_cast<double>(trajectories.size()), title);
  s += axes(f, "x [m]", "y [m]");
  s += clip_begin(f);
  s += obstacles_layer(f, obstacles, {}, inflation);
  std::vector<LegendEntry> entries = {{"obstacle", "#444444", LegendEntry::Kind::box, "#bbbbbb"},
                                      {"inflated by R + d_s", "#888888", LegendEntry::Kind::dashed_box}};
  std::vector<std::string> colors;
  bool any_stop = false, any_collision = false;
  for (std::size_t i = 0; i < trajectories.size(); ++i) {
    const LabelledTrajectory& tr = trajectories[i];
    std::vector<Point2> pts;
    for (const Vec3& p : tr.p_W) pts.emplace_back(p.x(), p.y());
    const std::string color = !tr.color.empty() ? tr.color
                              : std::string_view(method_color(tr.label)) != "#000000"
                                  ? method_color(tr.label)
                                  : kPalette[i % kPalette.size()];
    colors.push_back(color);
    s += polyline(f, pts, "trajectory", color, 2.0);
    entries.push_back({tr.label, color, LegendEntry::Kind::line});
  }
  // Markers on top of every line: the end of each run, where it came to rest, its first collision.
  // Labels keep off every marker and stay inside the plot area.
  LabelPlacer placer;
  placer.bounds = plot_area(f);
  for (const LabelledTrajectory& tr : trajectories) {
    for (const std::optional<Vec3>& m :
         {tr.p_W.empty() ? std::optional<Vec3>() : tr.p_W.back(), tr.stop_W, tr.collision_W}) {
      if (m) placer.taken.push_back({f.X(m->x()) - 7, f.Y(m->y()) - 7, f.X(m->x()) + 7, f.Y(m->y()) + 7});
    }
  }
  std::string labels;
  for (std::size_t i = 0; i < trajectories.size(); ++i) {
    const LabelledTrajectory& tr = trajectories[i];
    const std::string& color = colors[i];
    if (!tr.p_W.empty()) {
      const Vec3& e = tr.p_W.back();
      s += "<circle class=\"end\" cx=\"" + num(f.X(e.x())) + "\" cy=\"" + num(f.Y(e.y())) +
           "\" r=\"4\" fill=\"" + color + "\" stroke=\"black\"/>\n";
    }
    if (tr.stop_W) {
      any_stop = true;
      const double x = f.X(tr.stop_W->x()), y = f.Y(tr.stop_W->y());
      s += "<rect class=\"stop\" x=\"" + num(x - 5) + "\" y=\"" + num(y - 5) +
           "\" width=\"10\" height=\"10\" fill=\"" + color + "\" stroke=\"black\"/>\n";
      char t[64];
      std::snprintf(t, sizeof t, "%s stops %.1f s", tr.label.c_str(), tr.stop_t.value_or(0.0));
      labels += placer.place(x, y, 8, t, "marker-label", 4, color);
    }
    if (tr.collision_W) {
      any_collision = true;
      const double x = f.X(tr.collision_W->x()), y = f.Y(tr.collision_W->y());
      s += collision_cross(f, *tr.collision_W);
      char t[64];
      std::snprintf(t, sizeof t, "%s hits %.1f s", tr.label.c_str(), tr.collision_t.value_or(0.0));
      labels += placer.place(x, y, 9, t, "marker-label", 4, color);
    }
  }
  s += clip_end();
  s += labels;
  entries.push_back({"end of run", "black", LegendEntry::Kind::circle, "#ffffff"});
  if (any_stop) entries.push_back({"came to rest", "black", LegendEntry::Kind::square, "#ffffff"});
  if (any_collision) entries.push_back({"first collision", kCollisionColor, LegendEntry::Kind::cross});
  s += legend(f.px, f.py + f.height + 52, f.width, entries);
  s += "</svg>\n";
  return s;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> out;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) return out;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double n = raw / mag;
  const double step = (n < 1.5 ? 1.0 : n < 3.0 ? 2.0 : n < 7.0 ? 5.0 : 10.0) * mag;
  const double first = std::ceil(lo / step - 1e-9);
  for (double k = first; k * step <= hi + 1e-9 * step && out.size() < 100; k += 1.0) out.push_back(k * step);
  return out;
}

const char* method_color(std::string_view method) noexcept {
  if (method == "none") return "#7f7f7f";
  if (method == "svm") return "#393b79";
  if (method == "brod") return "#8c564b";
  if (method == "reach") return "#d95f02";
  if (method == "robust") return "#bcbd22";
  if (method == "terminal") return "#17becf";
  if (method == "tube") return "#637939";
  if (method == "guarded" || method == "default") return "#1f77b4";
  return "#000000";
}

LabelledTrajectory labelled_trajectory(const flight::RunOutput& run, const std::string& label) {
  LabelledTrajectory out;
  out.label = label;
  out.p_W = run.physics_positions_W;
  for (const io::LogRow& r : run.log) {
    if (r.clearance_min < 0.0) {
      out.collision_W = r.state.p_W;
      out.collision_t = r.t;
      break;
    }
  }
  // At rest for good: slow from some cycle to the end, for at least 0.5 s.
  std::size_t rest = run.log.size();
  while (rest > 0 && run.log[rest - 1].state.v_W.norm() < 0.05) --rest;
  if (rest < run.log.size() && run.log.back().t - run.log[rest].t >= 0.5) {
    out.stop_W = run.log[rest].state.p_W;
    out.stop_t = run.log[rest].t;
  }
  return out;
}

}  // namespace safeteleop::report
