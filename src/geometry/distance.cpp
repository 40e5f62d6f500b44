#include "safeteleop/geometry/distance.hpp"

#include <array>
#include <cmath>
#include <limits>

#include <Eigen/QR>

namespace safeteleop::geometry {
namespace {

constexpr int kMaxIterations = 200;

struct Corral {
  std::array<Eigen::Index, 4> index{};
  std::array<double, 4> weight{};
  int size = 0;
};

// Affine minimum-norm point of {P_i = V_{S_i} - p}: y = sum alpha_i P_i, sum alpha_i = 1.
// K = size - 1 >= 1 columns of Q = [P_1 - P_0, ...]; least squares Q c = -P_0 by fixed-size QR.
template <int K>
bool affine_min_norm(const Eigen::Ref<const VertexMatrix>& V, const Vec3& p, const Corral& S,
                     std::array<double, 4>& alpha, Vec3& y) noexcept {
  const Vec3 P0 = V.col(S.index[0]) - p;
  Mat<3, K> Q;
  for (int i = 0; i < K; ++i) Q.col(i) = V.col(S.index[i + 1]) - p - P0;
  Eigen::ColPivHouseholderQR<Mat<3, K>> qr(Q);
  qr.setThreshold(1e-12);
  if (qr.rank() < K) return false;
  const Vec<K> c = qr.solve(-P0);
  double sum = 0.0;
  for (int i = 0; i < K; ++i) {
    alpha[i + 1] = c(i);
    sum += c(i);
  }
  alpha[0] = 1.0 - sum;
  y = P0 + Q * c;
  return true;
}

bool affine_min_norm(const Eigen::Ref<const VertexMatrix>& V, const Vec3& p, const Corral& S,
                     std::array<double, 4>& alpha, Vec3& y) noexcept {
  switch (S.size) {
    case 1:
      alpha[0] = 1.0;
      y = V.col(S.index[0]) - p;
      return true;
    case 2:
      return affine_min_norm<1>(V, p, S, alpha, y);
    case 3:
      return affine_min_norm<2>(V, p, S, alpha, y);
    case 4:
      return affine_min_norm<3>(V, p, S, alpha, y);
    default:
      return false;
  }
}

Vec3 combination(const Eigen::Ref<const VertexMatrix>& V, const Vec3& p, const Corral& S) noexcept {
  Vec3 x = Vec3::Zero();
  double sum = 0.0;
  for (int i = 0; i < S.size; ++i) {
    x += S.weight[i] * V.col(S.index[i]);
    sum += S.weight[i];
  }
  return x / sum - p;
}

}  // namespace

PointDistance nearest_point_in_hull(const Eigen::Ref<const VertexMatrix>& V, const Vec3& p_W) noexcept {
  PointDistance out;
  const Eigen::Index n = V.cols();
  if (n == 0 || !p_W.allFinite() || !V.allFinite()) {
    out.status = DistanceStatus::kInvalidInput;
    out.distance = 0.0;
    out.nearest_W = n > 0 && V.allFinite() ? Vec3(V.col(0)) : Vec3::Zero();
    return out;
  }
  // Start at the closest vertex.
  Eigen::Index j0 = 0;
  double best = std::numeric_limits<double>::infinity();
  double max2 = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double d2 = (V.col(j) - p_W).squaredNorm();
    max2 = std::max(max2, d2);
    if (d2 < best) best = d2, j0 = j;
  }
  const double tol = 1e-12 * max2;
  Corral S;
  S.index[0] = j0;
  S.weight[0] = 1.0;
  S.size = 1;
  Vec3 x = V.col(j0) - p_W;
  out.status = DistanceStatus::kMaxIterations;
  int it = 0;
  while (it < kMaxIterations) {
    ++it;
    // Major cycle: the vertex most opposite to x.
    const double xx = x.squaredNorm();
    Eigen::Index jmin = 0;
    double mindot = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < n; ++j) {
      const double d = x.dot(V.col(j) - p_W);
      if (d < mindot) mindot = d, jmin = j;
    }
    if (xx - mindot <= tol) {  // optimality: x^T (P_j - x) >= -tol for all j
      out.status = DistanceStatus::kOk;
      break;
    }
    bool in_corral = false;
    for (int i = 0; i < S.size; ++i) in_corral = in_corral || S.index[i] == jmin;
    if (in_corral || S.size == 4) break;  // no progress possible in floating point
    S.index[S.size] = jmin;
    S.weight[S.size] = 0.0;
    ++S.size;
    // Minor cycles: move towards the affine minimum-norm point, dropping vertices that leave.
    bool stalled = false;
    while (it < kMaxIterations) {
      ++it;
      std::array<double, 4> alpha{};
      Vec3 y;
      if (!affine_min_norm(V, p_W, S, alpha, y)) {
        stalled = true;  // affinely dependent corral (rounding): keep x
        break;
      }
      bool interior = true;
      for (int i = 0; i < S.size; ++i) interior = interior && alpha[i] > 0.0;
      if (interior) {
        for (int i = 0; i < S.size; ++i) S.weight[i] = alpha[i];
        x = y;
        break;
      }
      double theta = 1.0;
      int leaving = -1;
      for (int i = 0; i < S.size; ++i) {
        if (alpha[i] <= 0.0) {
          const double t = S.weight[i] / (S.weight[i] - alpha[i]);
          if (t < theta || leaving < 0) theta = t, leaving = i;
        }
      }
      for (int i = 0; i < S.size; ++i) S.weight[i] = theta * alpha[i] + (1.0 - theta) * S.weight[i];
      S.weight[leaving] = 0.0;
      int kept = 0;
      for (int i = 0; i < S.size; ++i) {
        if (S.weight[i] > 0.0) {
          S.index[kept] = S.index[i];
          S.weight[kept] = S.weight[i];
          ++kept;
        }
      }
      S.size = kept;
      x = combination(V, p_W, S);
      bool added_kept = false;
      for (int i = 0; i < S.size; ++i) added_kept = added_kept || S.index[i] == jmin;
      if (theta == 0.0 && !added_kept) {
        stalled = true;  // the vertex just added left at once: x is optimal to rounding
        break;
      }
    }
    if (stalled) break;
  }
  out.iterations = it;
  out.nearest_W = p_W + x;
  out.distance = x.norm();
  return out;
}

PointDistance distance(const Polytope& P, const Vec3& p_W) noexcept {
  if (!p_W.allFinite() || P.num_vertices() == 0) {
    PointDistance out;
    out.status = DistanceStatus::kInvalidInput;
    out.nearest_W = P.centroid();
    return out;
  }
  if (P.max_violation(p_W) <= 0.0) {
    PointDistance out;
    out.inside = true;
    out.nearest_W = p_W;
    return out;
  }
  return nearest_point_in_hull(P.vertices(), p_W);
}

PointDistance signed_distance(const Polytope& P, const Vec3& p_W) noexcept {
  if (!p_W.allFinite() || P.num_vertices() == 0) return distance(P, p_W);
  double worst = -std::numeric_limits<double>::infinity();
  Eigen::Index facet = 0;
  for (Eigen::Index i = 0; i < P.A().rows(); ++i) {
    const double v = P.A().row(i).dot(p_W) - P.b()(i);
    if (v > worst) worst = v, facet = i;
  }
  if (worst > 0.0) return nearest_point_in_hull(P.vertices(), p_W);
  PointDistance out;
  out.inside = true;
  out.distance = P.is_flat() ? 0.0 : worst;  // -min_i (b_i - a_i^T p): penetration depth
  out.nearest_W = p_W - worst * P.A().row(facet).transpose();
  return out;
}

namespace {
PointDistance minus_radius(PointDistance d, double radius) noexcept {
  if (!std::isfinite(radius) || radius < 0.0) {
    d.status = DistanceStatus::kInvalidInput;
    d.distance = 0.0;
    return d;
  }
  if (d.status != DistanceStatus::kInvalidInput) d.distance -= radius;
  return d;
}
}  // namespace

PointDistance sphere_distance(const Polytope& P, const Vec3& centre_W, double radius) noexcept {
  return minus_radius(distance(P, centre_W), radius);
}

PointDistance sphere_signed_distance(const Polytope& P, const Vec3& centre_W, double radius) noexcept {
  return minus_radius(signed_distance(P, centre_W), radius);
}

}  // namespace safeteleop::geometry
