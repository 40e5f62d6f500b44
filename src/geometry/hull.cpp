#include "safeteleop/geometry/hull.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

#include <Eigen/Geometry>
#include <Eigen/QR>

namespace safeteleop::geometry {
namespace {

struct Triangle {
  std::array<int, 3> v;  // indices into the deduplicated points, counter-clockwise seen from outside
  Vec3 n;                // unit outward normal
  double d;              // n^T x = d on the plane
  bool alive = true;
};

Triangle make_triangle(const std::vector<Vec3>& pts, int a, int b, int c) {
  Triangle t;
  t.v = {a, b, c};
  const Vec3 cr = (pts[b] - pts[a]).cross(pts[c] - pts[a]);
  const double len = cr.norm();
  t.n = len > 0.0 ? Vec3(cr / len) : Vec3::Zero();
  t.d = t.n.dot(pts[a]);
  return t;
}

double distance_to_line(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 u = b - a;
  return u.cross(p - a).norm() / u.norm();
}

// Rank of a set of unit normals (numerical, relative threshold 1e-9).
int normal_rank(const std::vector<Vec3>& normals) {
  if (normals.empty()) return 0;
  Eigen::Matrix<double, Eigen::Dynamic, 3> M(static_cast<Eigen::Index>(normals.size()), 3);
  for (std::size_t i = 0; i < normals.size(); ++i)
    M.row(static_cast<Eigen::Index>(i)) = normals[i].transpose();
  Eigen::ColPivHouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, 3>> qr(M);
  qr.setThreshold(1e-9);
  return static_cast<int>(qr.rank());
}

// 2-D hull in the plane through the points (n unit normal): Andrew's monotone chain, collinear
// points dropped. Returns indices counter-clockwise about n.
std::vector<int> planar_hull(const std::vector<Vec3>& pts, const Vec3& n, double eps) {
  const Vec3 e1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
  const Vec3 e2 = n.cross(e1);
  std::vector<Vec2> uv(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) uv[i] = Vec2(e1.dot(pts[i]), e2.dot(pts[i]));
  std::vector<int> order(pts.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return uv[a].x() < uv[b].x() || (uv[a].x() == uv[b].x() && uv[a].y() < uv[b].y());
  });
  // Strict left turn o -> a -> b: a lies more than eps to the right of the line o -> b.
  auto left_turn = [&](int o, int a, int b) {
    const Vec2 oa = uv[a] - uv[o];
    const Vec2 ob = uv[b] - uv[o];
    const double cr = oa.x() * ob.y() - oa.y() * ob.x();
    return cr > eps * ob.norm();
  };
  std::vector<int> hull(2 * order.size());
  std::size_t k = 0;
  for (int i : order) {
    while (k >= 2 && !left_turn(hull[k - 2], hull[k - 1], i)) --k;
    hull[k++] = i;
  }
  for (std::size_t j = order.size() - 1, t = k + 1; j-- > 0;) {
    const int i = order[j];
    while (k >= t && !left_turn(hull[k - 2], hull[k - 1], i)) --k;
    hull[k++] = i;
  }
  hull.resize(k > 0 ? k - 1 : 0);
  return hull;
}

}  // namespace

ConvexHull convex_hull(std::span<const Vec3> points) {
  require(!points.empty(), "points", "must not be empty");
  for (std::size_t i = 0; i < points.size(); ++i)
    require_finite("points[" + std::to_string(i) + "]", points[i]);

  // Scale and tolerance.
  Vec3 lo = points[0];
  Vec3 hi = points[0];
  double max_abs = 0.0;
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    max_abs = std::max(max_abs, p.cwiseAbs().maxCoeff());
  }
  const double diag = (hi - lo).norm();
  const double eps = 1e-9 * diag + 1e-13 * max_abs;

  // Deduplicate (keep the first occurrence; `origin` maps back to the input index).
  std::vector<Vec3> pts;
  std::vector<int> origin;
  pts.reserve(points.size());
  {
    std::vector<int> order(points.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return points[a].x() < points[b].x(); });
    std::vector<char> dup(points.size(), 0);
    for (std::size_t ii = 0; ii < order.size(); ++ii) {
      const int i = order[ii];
      if (dup[i]) continue;
      for (std::size_t jj = ii + 1; jj < order.size() && points[order[jj]].x() - points[i].x() <= eps; ++jj) {
        const int j = order[jj];
        if (!dup[j] && (points[j] - points[i]).norm() <= eps) dup[j] = 1;
      }
    }
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (!dup[i]) {
        pts.push_back(points[i]);
        origin.push_back(static_cast<int>(i));
      }
    }
  }
  const int n = static_cast<int>(pts.size());
  require(n >= 3 && diag > 0.0, "points",
          "need at least 3 affinely independent points (distinct points after merging duplicates)", n);

  // Initial simplex.
  int i0 = 0;
  for (int i = 1; i < n; ++i)
    if (pts[i].x() < pts[i0].x()) i0 = i;
  int i1 = i0;
  double best = -1.0;
  for (int i = 0; i < n; ++i) {
    const double dd = (pts[i] - pts[i0]).norm();
    if (dd > best) best = dd, i1 = i;
  }
  int i2 = -1;
  best = -1.0;
  for (int i = 0; i < n; ++i) {
    const double dd = distance_to_line(pts[i], pts[i0], pts[i1]);
    if (dd > best) best = dd, i2 = i;
  }
  require(best > eps, "points", "need at least 3 affinely independent points (all are collinear)", best);
  const Vec3 n012 = (pts[i1] - pts[i0]).cross(pts[i2] - pts[i0]).normalized();
  int i3 = -1;
  best = -1.0;
  for (int i = 0; i < n; ++i) {
    const double dd = std::abs(n012.dot(pts[i] - pts[i0]));
    if (dd > best) best = dd, i3 = i;
  }

  ConvexHull out;
  out.tolerance = eps;

  if (best <= eps) {
    // Flat: planar polygon, H-form = two-sided plane + in-plane edge planes.
    out.flat = true;
    out.plane_normal = n012;
    const std::vector<int> ring = planar_hull(pts, n012, eps);
    require(ring.size() >= 3, "points", "need at least 3 affinely independent points (degenerate polygon)",
            static_cast<int>(ring.size()));
    const int m = static_cast<int>(ring.size()) + 2;
    out.A.resize(m, 3);
    out.b.resize(m);
    double dmax = -INFINITY;
    double dmin = INFINITY;
    for (const Vec3& p : points) {
      dmax = std::max(dmax, n012.dot(p));
      dmin = std::min(dmin, n012.dot(p));
    }
    out.A.row(0) = n012.transpose();
    out.b(0) = dmax;
    out.A.row(1) = -n012.transpose();
    out.b(1) = -dmin;
    for (std::size_t e = 0; e < ring.size(); ++e) {
      const Vec3& u = pts[ring[e]];
      const Vec3& w = pts[ring[(e + 1) % ring.size()]];
      const Vec3 normal = (w - u).cross(n012).normalized();  // outward for a counter-clockwise ring
      double off = -INFINITY;
      for (const Vec3& p : points) off = std::max(off, normal.dot(p));
      out.A.row(static_cast<Eigen::Index>(e) + 2) = normal.transpose();
      out.b(static_cast<Eigen::Index>(e) + 2) = off;
    }
    for (int r : ring) out.vertex_indices.push_back(origin[r]);
    return out;
  }

  // 3-D incremental hull, farthest-first insertion.
  std::vector<Triangle> tris;
  {
    int a = i0, b = i1, c = i2;
    if (n012.dot(pts[i3] - pts[i0]) > 0.0) std::swap(b, c);  // make (a, b, c) face away from i3
    tris.push_back(make_triangle(pts, a, b, c));
    tris.push_back(make_triangle(pts, a, i3, b));
    tris.push_back(make_triangle(pts, b, i3, c));
    tris.push_back(make_triangle(pts, c, i3, a));
  }
  const Vec3 interior = 0.25 * (pts[i0] + pts[i1] + pts[i2] + pts[i3]);
  std::vector<int> order;
  for (int i = 0; i < n; ++i)
    if (i != i0 && i != i1 && i != i2 && i != i3) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return (pts[a] - interior).squaredNorm() > (pts[b] - interior).squaredNorm();
  });

  std::vector<std::pair<int, int>> edges;
  std::vector<std::size_t> visible;
  for (int pi : order) {
    visible.clear();
    for (std::size_t t = 0; t < tris.size(); ++t) {
      if (tris[t].alive && tris[t].n.dot(pts[pi]) - tris[t].d > eps) visible.push_back(t);
    }
    if (visible.empty()) continue;
    edges.clear();
    for (std::size_t t : visible) {
      const auto& v = tris[t].v;
      for (int e = 0; e < 3; ++e) edges.emplace_back(v[e], v[(e + 1) % 3]);
    }
    // Horizon: directed edges of visible triangles whose reverse is not also a visible edge.
    std::vector<std::pair<int, int>> horizon;
    for (const auto& [a, b] : edges) {
      bool shared = false;
      for (const auto& [c, d] : edges) {
        if (c == b && d == a) {
          shared = true;
          break;
        }
      }
      if (!shared) horizon.emplace_back(a, b);
    }
    for (std::size_t t : visible) tris[t].alive = false;
    for (const auto& [a, b] : horizon) tris.push_back(make_triangle(pts, a, b, pi));
  }

  // Merge coplanar triangles into facets (equal outward normals).
  std::vector<Vec3> facet_normals;
  std::vector<Vec3> facet_accum;
  std::vector<int> hull_points;
  std::vector<char> on_hull(n, 0);
  for (const Triangle& t : tris) {
    if (!t.alive) continue;
    for (int v : t.v) on_hull[v] = 1;
    const Vec3 cr = (pts[t.v[1]] - pts[t.v[0]]).cross(pts[t.v[2]] - pts[t.v[0]]);
    if (t.n.isZero()) continue;
    bool merged = false;
    for (std::size_t f = 0; f < facet_normals.size(); ++f) {
      if ((facet_normals[f] - t.n).norm() <= 1e-8) {
        facet_accum[f] += cr;
        merged = true;
        break;
      }
    }
    if (!merged) {
      facet_normals.push_back(t.n);
      facet_accum.push_back(cr);
    }
  }
  const int m = static_cast<int>(facet_normals.size());
  out.A.resize(m, 3);
  out.b.resize(m);
  for (int f = 0; f < m; ++f) {
    const Vec3 nf = facet_accum[f].norm() > 0.0 ? Vec3(facet_accum[f].normalized()) : facet_normals[f];
    double off = -INFINITY;
    for (const Vec3& p : points) off = std::max(off, nf.dot(p));
    out.A.row(f) = nf.transpose();
    out.b(f) = off;
  }
  // Vertices: hull points on >= 3 facets with independent normals.
  const double on_tol = 10.0 * eps;
  std::vector<Vec3> incident;
  for (int i = 0; i < n; ++i) {
    if (!on_hull[i]) continue;
    incident.clear();
    for (int f = 0; f < m; ++f) {
      if (std::abs(out.A.row(f).dot(pts[i]) - out.b(f)) <= on_tol)
        incident.push_back(out.A.row(f).transpose());
    }
    if (incident.size() >= 3 && normal_rank(incident) == 3) out.vertex_indices.push_back(origin[i]);
  }
  return out;
}

}  // namespace safeteleop::geometry
