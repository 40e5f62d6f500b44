// SVG figures of a run: see include/safeteleop/io/svg.hpp.
#include "safeteleop/io/svg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "safeteleop/io/scenario.hpp"

namespace safeteleop::io {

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

/// Data range -> pixel rectangle (y up in data, down in pixels).
struct Frame {
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;               // data range
  double px = 60, py = 30, width = 600, height = 400;  // pixel rectangle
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

std::string axes(const Frame& f, const std::string& xlabel, const std::string& ylabel) {
  std::string s = "<rect class=\"axes\" x=\"" + num(f.px) + "\" y=\"" + num(f.py) + "\" width=\"" +
                  num(f.width) + "\" height=\"" + num(f.height) + "\" fill=\"none\" stroke=\"black\"/>\n";
  for (int i = 0; i <= 4; ++i) {
    const double xv = f.x0 + (f.x1 - f.x0) * i / 4.0, yv = f.y0 + (f.y1 - f.y0) * i / 4.0;
    s += "<text class=\"tick\" x=\"" + num(f.X(xv)) + "\" y=\"" + num(f.py + f.height + 14) +
         "\" text-anchor=\"middle\">" + num(xv) + "</text>\n";
    s += "<text class=\"tick\" x=\"" + num(f.px - 4) + "\" y=\"" + num(f.Y(yv) + 4) +
         "\" text-anchor=\"end\">" + num(yv) + "</text>\n";
  }
  s += "<text class=\"label\" x=\"" + num(f.px + f.width / 2) + "\" y=\"" + num(f.py + f.height + 30) +
       "\" text-anchor=\"middle\">" + xml_escape(xlabel) + "</text>\n";
  s += "<text class=\"label\" x=\"" + num(f.px - 45) + "\" y=\"" + num(f.py + f.height / 2) +
       "\" text-anchor=\"middle\" transform=\"rotate(-90 " + num(f.px - 45) + " " + num(f.py + f.height / 2) +
       ")\">" + xml_escape(ylabel) + "</text>\n";
  return s;
}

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

std::string top_view_svg(const RunOutput& run) {
  const double inflation = run.scenario.vehicle.radius + run.scenario.assist.safety_distance;
  const Frame f = top_frame(run.obstacles, inflation, {run.physics_positions_W});
  std::string s =
      header(f.width + 90, f.height + 80,
             "Top view: " + run.scenario.name + " (" + method_name(run.scenario.assist.method) + ")");
  s += axes(f, "x [m]", "y [m]");
  std::vector<Vec3> first_offsets(run.obstacles.size(), Vec3::Zero());
  if (!run.log.empty()) {
    for (const ObstacleRow& r : run.obstacle_log) {
      if (r.t == run.log.front().t) first_offsets[static_cast<std::size_t>(r.obstacle)] = r.offset_W;
    }
  }
  s += obstacles_layer(f, run.obstacles, first_offsets, inflation);
  if (run.obstacles_move) {
    for (const Snapshot& snap : run.snapshots) {
      for (std::size_t i = 0; i < run.obstacles.size(); ++i) {
        if (!run.scenario.obstacles[i].motion) continue;
        s += polygon(f, footprint(run.obstacles[i], snap.obstacle_offsets_W[i], 0.0), "obstacle-moved",
                     "none", "#444444", "2,2");
      }
    }
  }
  std::vector<Point2> path;
  for (const Vec3& p : run.physics_positions_W) path.emplace_back(p.x(), p.y());
  s += polyline(f, path, "trajectory", kPalette[0], 2.0);
  const double r_px = run.scenario.vehicle.radius / (f.x1 - f.x0) * f.width;
  for (const Snapshot& snap : run.snapshots) {
    // Separating planes of horizon step 1, cut by the plane z = p_z: a_x x + a_y y = b - a_z p_z.
    for (const SnapshotPlane& plane : snap.sets.planes) {
      const Point2 a_xy(plane.a.x(), plane.a.y());
      if (a_xy.norm() < 1e-6) continue;
      const double rhs = plane.b - plane.a.z() * snap.p_W.z();
      const Point2 p(snap.p_W.x(), snap.p_W.y());
      const Point2 foot = p - (a_xy.dot(p) - rhs) / a_xy.squaredNorm() * a_xy;
      const Point2 along = Point2(-a_xy.y(), a_xy.x()).normalized();
      s += polyline(f, {foot - 0.8 * along, foot + 0.8 * along}, "plane", "#2ca02c", 1.2);
    }
    // Position reach ellipsoids projected on x-y: E(q_xy, Q_xy) (projection = the 2x2 block).
    for (const SnapshotEllipsoid& e : snap.sets.ellipsoids) {
      const Eigen::Matrix2d Q = e.shape.topLeftCorner<2, 2>();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(Q);
      const Eigen::Matrix2d L = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
      std::vector<Point2> pts;
      for (int i = 0; i <= 48; ++i) {
        const double th = 2.0 * std::numbers::pi * i / 48;
        pts.push_back(e.center.head<2>() + L * Point2(std::cos(th), std::sin(th)));
      }
      s += polyline(f, pts, "reach", "#9467bd", 1.0);
    }
    if (!snap.sets.planned_p_W.empty()) {
      std::vector<Point2> plan;
      for (const Vec3& p : snap.sets.planned_p_W) plan.emplace_back(p.x(), p.y());
      s += polyline(f, plan, "plan", "#ff7f0e", 1.0, "3,2");
    }
    s += "<circle class=\"vehicle\" cx=\"" + num(f.X(snap.p_W.x())) + "\" cy=\"" + num(f.Y(snap.p_W.y())) +
         "\" r=\"" + num(r_px) + "\" fill=\"none\" stroke=\"" + kPalette[1] + "\"/>\n";
    s += "<text class=\"instant\" x=\"" + num(f.X(snap.p_W.x())) + "\" y=\"" +
         num(f.Y(snap.p_W.y()) - r_px - 3) + "\" text-anchor=\"middle\">t=" + num(snap.t) + "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

std::string commands_svg(const RunOutput& run) {
  const double width = 700, panel_h = 150;
  std::string s =
      header(width + 90, 3 * (panel_h + 50) + 40, "Commands: operator, corrective, assisted [m/s^2]");
  const double t_end = run.log.empty() ? 1.0 : run.log.back().t;
  static constexpr std::array<const char*, 3> kAxis = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    Frame f;
    f.px = 60;
    f.py = 30 + axis * (panel_h + 50);
    f.width = width;
    f.height = panel_h;
    f.x0 = 0.0;
    f.x1 = std::max(t_end, 1e-3);
    f.y0 = std::numeric_limits<double>::infinity();
    f.y1 = -f.y0;
    std::vector<Point2> op, corr, as;
    for (const LogRow& r : run.log) {
      const double c = r.a_assisted(axis) - r.a_operator(axis);
      op.emplace_back(r.t, r.a_operator(axis));
      corr.emplace_back(r.t, c);
      as.emplace_back(r.t, r.a_assisted(axis));
      f.y0 = std::min({f.y0, r.a_operator(axis), c, r.a_assisted(axis)});
      f.y1 = std::max({f.y1, r.a_operator(axis), c, r.a_assisted(axis)});
    }
    pad_range(f.y0, f.y1, 0.1);
    s += axes(f, "t [s]", std::string("a_") + kAxis[static_cast<std::size_t>(axis)]);
    s += polyline(f, op, "operator", kPalette[0]);
    s += polyline(f, corr, "corrective", kPalette[1]);
    s += polyline(f, as, "assisted", kPalette[2], 1.5, "5,3");
  }
  const double ly = 3 * (panel_h + 50) + 25;
  s += "<text class=\"legend\" x=\"60\" y=\"" + num(ly) + "\" fill=\"" + kPalette[0] +
       "\">operator a_h</text>\n";
  s += "<text class=\"legend\" x=\"200\" y=\"" + num(ly) + "\" fill=\"" + kPalette[1] +
       "\">corrective a - a_h</text>\n";
  s += "<text class=\"legend\" x=\"380\" y=\"" + num(ly) + "\" fill=\"" + kPalette[2] +
       "\">assisted a</text>\n";
  s += "</svg>\n";
  return s;
}

std::string clearance_svg(const RunOutput& run) {
  Frame f;
  f.width = 700;
  f.height = 300;
  f.x0 = 0.0;
  f.x1 = run.log.empty() ? 1.0 : std::max(run.log.back().t, 1e-3);
  f.y0 = 0.0;
  f.y1 = 0.0;
  std::vector<Point2> pts;
  for (const LogRow& r : run.log) {
    if (!std::isfinite(r.clearance_min)) continue;
    pts.emplace_back(r.t, r.clearance_min);
    f.y0 = std::min(f.y0, r.clearance_min);
    f.y1 = std::max(f.y1, r.clearance_min);
  }
  pad_range(f.y0, f.y1, 0.05);
  std::string s = header(f.width + 90, f.height + 80, "Clearance to the nearest true obstacle [m]");
  s += axes(f, "t [s]", "clearance [m]");
  s += polyline(f, {Point2(f.x0, 0.0), Point2(f.x1, 0.0)}, "zero", "#d62728", 1.0, "4,3");
  s += polyline(f, pts, "clearance", kPalette[0], 2.0);
  s += "</svg>\n";
  return s;
}

std::string cycle_histogram_svg(const RunOutput& run, int bins) {
  bins = std::max(bins, 1);
  double hi = 0.0;
  for (const LogRow& r : run.log) hi = std::max(hi, r.cycle_us);
  if (hi <= 0.0) hi = 1.0;
  std::vector<int> count(static_cast<std::size_t>(bins), 0);
  for (const LogRow& r : run.log) {
    const int b = std::min(bins - 1, static_cast<int>(r.cycle_us / hi * bins));
    ++count[static_cast<std::size_t>(std::max(b, 0))];
  }
  Frame f;
  f.width = 700;
  f.height = 300;
  f.x0 = 0.0;
  f.x1 = hi;
  f.y0 = 0.0;
  f.y1 = std::max(1, *std::max_element(count.begin(), count.end())) * 1.05;
  std::string s = header(f.width + 90, f.height + 80, "Assistant cycle time histogram");
  s += axes(f, "cycle time [us]", "cycles");
  for (int b = 0; b < bins; ++b) {
    const double xa = hi * b / bins, xb = hi * (b + 1) / bins;
    const double c = count[static_cast<std::size_t>(b)];
    s += "<rect class=\"bar\" x=\"" + num(f.X(xa)) + "\" y=\"" + num(f.Y(c)) + "\" width=\"" +
         num(f.X(xb) - f.X(xa)) + "\" height=\"" + num(f.Y(0.0) - f.Y(c)) + "\" fill=\"" + kPalette[0] +
         "\" stroke=\"white\"/>\n";
  }
  s += "</svg>\n";
  return s;
}

std::string overlay_svg(const std::vector<geometry::Polytope>& obstacles, double inflation,
                        const std::vector<LabelledTrajectory>& trajectories, const std::string& title) {
  std::vector<std::vector<Vec3>> all;
  for (const auto& t : trajectories) all.push_back(t.p_W);
  const Frame f = top_frame(obstacles, inflation, all);
  std::string s =
      header(f.width + 90, f.height + 80 + 16.0 * static_cast<double>(trajectories.size()), title);
  s += axes(f, "x [m]", "y [m]");
  s += obstacles_layer(f, obstacles, {}, inflation);
  for (std::size_t i = 0; i < trajectories.size(); ++i) {
    std::vector<Point2> pts;
    for (const Vec3& p : trajectories[i].p_W) pts.emplace_back(p.x(), p.y());
    const char* color = kPalette[i % kPalette.size()];
    s += polyline(f, pts, "trajectory", color, 2.0);
    s += "<text class=\"legend\" x=\"60\" y=\"" + num(f.py + f.height + 50 + 16.0 * static_cast<double>(i)) +
         "\" fill=\"" + color + "\">" + xml_escape(trajectories[i].label) + "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace safeteleop::io
