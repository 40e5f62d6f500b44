#include "safeteleop/region/reach_region.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "region_detail.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/qp/min_norm.hpp"

namespace safeteleop::region {
namespace {

// Padding of the broad-phase boxes [m]: covers the rounding between a set's H-form and its vertices.
constexpr double kBoxPad = 1e-9;

// L^-1 of a lower-triangular, invertible 3x3 factor (fixed size: no heap).
Mat3 lower_inverse(const Mat3& L) noexcept {
  Mat3 inv = Mat3::Identity();
  L.triangularView<Eigen::Lower>().solveInPlace(inv);
  return inv;
}

// Nearest point outside the world undesirable set U(i, k) for a point t in it: the projection onto the
// facet plane of least depth pushed out by `margin`, preferring facets whose projection lies in E_k
// (unit ball after y = Linv (x - q)). Returns t unchanged if t is outside U by at least 0.
Vec3 push_out(const ObstacleField& field, int i, int k, const Vec3& t, const Vec3& q, const Mat3& Linv,
              const Vec3* box_lo, const Vec3* box_hi, double margin, bool& moved) noexcept {
  const auto A = field.normals(i, k);
  const auto b = field.offsets_relative(i, k);
  const Vec3 y = t - field.translation(i, k);
  double best_in = std::numeric_limits<double>::infinity();
  double best_any = std::numeric_limits<double>::infinity();
  double best_box = std::numeric_limits<double>::infinity();
  Vec3 c_in = t;
  Vec3 c_any = t;
  Vec3 c_box = t;
  for (Eigen::Index j = 0; j < A.rows(); ++j) {
    const double depth = b(j) - A.row(j).dot(y);  // >= 0 for every row when t is inside
    const double move = std::max(depth, 0.0) + margin;
    const Vec3 c = t + move * A.row(j).transpose();
    if (move < best_any) {
      best_any = move;
      c_any = c;
    }
    const bool in_E = (Linv * (c - q)).squaredNorm() <= 1.0;
    if (move < best_in && in_E) {
      best_in = move;
      c_in = c;
    }
    if (box_lo != nullptr && move < best_box && in_E && (c.array() >= box_lo->array()).all() &&
        (c.array() <= box_hi->array()).all()) {
      best_box = move;
      c_box = c;
    }
  }
  moved = true;
  if (std::isfinite(best_box)) return c_box;
  return std::isfinite(best_in) ? c_in : c_any;
}

}  // namespace

bool conservative_intersection(const Eigen::Ref<const geometry::HalfspaceMatrix>& A,
                               const Eigen::Ref<const VecX>& b, const Vec3& d_W, const Vec3& q_W,
                               const Mat3& L) noexcept {
  // Algorithm 3: mapped rows (A L) y <= b + A d - A q; origin in the polytope inflated by |L^T a_j|.
  const Vec3 shift = d_W - q_W;
  for (Eigen::Index j = 0; j < A.rows(); ++j) {
    const Vec3 a = A.row(j).transpose();
    const double b_y = b(j) + a.dot(shift);
    const double inflation = (L.transpose() * a).norm();
    if (b_y + inflation < 0.0) return false;  // the unit ball lies strictly beyond this face
  }
  return true;
}

const char* to_string(SeparationOutcome outcome) noexcept {
  switch (outcome) {
    case SeparationOutcome::kNoIntersection:
      return "no_intersection";
    case SeparationOutcome::kReachMisses:
      return "reach_misses";
    case SeparationOutcome::kOptimalPlane:
      return "optimal_plane";
    case SeparationOutcome::kFacePlane:
      return "face_plane";
    case SeparationOutcome::kTargetInside:
      return "target_inside";
    case SeparationOutcome::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

void ReachRegionOptions::validate() const {
  require(std::isfinite(target_margin) && target_margin > 0.0, "target_margin", "must be finite and > 0",
          target_margin);
  require(target_passes >= 1, "target_passes", "must be >= 1", target_passes);
}

ReachRegion::ReachRegion(const ObstacleField& field, int horizon, const ReachRegionOptions& options,
                         int vertex_capacity)
    : options_(options), vertex_capacity_(std::max(field.max_vertices(), vertex_capacity)) {
  options_.validate();
  require(horizon >= 1, "horizon", "must be >= 1", horizon);
  mapped_vertices_.setZero(3, std::max(vertex_capacity_, 1));
  steps_.resize(static_cast<std::size_t>(horizon) + 1);
  E_scratch_.resize(static_cast<std::size_t>(horizon) + 1);
  target_scratch_.resize(static_cast<std::size_t>(horizon) + 1, Vec3::Zero());
  const int capacity = field.options().capacity;
  candidates_.reserve(static_cast<std::size_t>(capacity));
  all_.resize(static_cast<std::size_t>(capacity));
  for (int i = 0; i < capacity; ++i) all_[static_cast<std::size_t>(i)] = i;
}

void ReachRegion::reserve_vertices(int vertices) {
  if (vertices <= vertex_capacity_) return;
  vertex_capacity_ = vertices;
  mapped_vertices_.setZero(3, vertex_capacity_);
}

SeparationOutcome ReachRegion::separate(const ObstacleField& field, int i, int k, const Vec3& q_W,
                                        const Mat3& L, const Vec3& target_W, Halfspace& out,
                                        bool* solver_fallback) noexcept {
  if (solver_fallback != nullptr) *solver_fallback = false;
  if (i < 0 || i >= field.size() || k < 0 || k > field.horizon() || !q_W.allFinite() || !L.allFinite() ||
      !target_W.allFinite()) {
    return SeparationOutcome::kInvalidInput;
  }
  const Mat3 Linv = lower_inverse(L);
  if (!Linv.allFinite()) return SeparationOutcome::kInvalidInput;
  const auto A = field.normals(i, k);
  const auto b = field.offsets_relative(i, k);
  const auto V = field.vertices_relative(i, k);
  const Vec3& d = field.translation(i, k);
  const auto n = V.cols();
  if (n > vertex_capacity_ || n == 0) return SeparationOutcome::kInvalidInput;

  if (!conservative_intersection(A, b, d, q_W, L)) return SeparationOutcome::kNoIntersection;  // Alg. 3

  out.obstacle_id = field.id(i);
  out.step = k;
  // Target in U: no visible face. Plane through the target along the nearest facet normal.
  const Vec3 t_rel = target_W - d;
  Eigen::Index j_near = 0;
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index j = 0; j < A.rows(); ++j) {
    const double v = A.row(j).dot(t_rel) - b(j);
    if (v > worst) {
      worst = v;
      j_near = j;
    }
  }
  if (worst <= 0.0) {
    out.a = -A.row(j_near).transpose();
    out.b = out.a.dot(target_W);
    out.source = HalfspaceSource::kInsideObstacle;
    return SeparationOutcome::kTargetInside;
  }

  // (5.6) map the target and the vertices into the reach-set frame.
  const Vec3 shift = d - q_W;
  const Vec3 y_t = Linv * (target_W - q_W);
  for (Eigen::Index j = 0; j < n; ++j) mapped_vertices_.col(j) = Linv * (V.col(j) + shift);

  // (5.8) OSH_a.
  const qp::SeparatingPlane<3> sp = qp::reach_separating_plane<3>(y_t, mapped_vertices_.leftCols(n));
  if (sp.status == qp::MinNormStatus::kSolved && std::isfinite(sp.eta) && sp.a.allFinite()) {
    const double norm_y = sp.a.norm();
    if (std::abs(sp.eta) > norm_y) return SeparationOutcome::kReachMisses;  // d_y > 1: E_k misses U
    // Algorithm 4: alpha = L^-T alpha_y, eta = eta_y - alpha_y^T L^-1 q.
    const Vec3 alpha = Linv.transpose() * sp.a;
    const double eta = sp.eta - sp.a.dot(Linv * q_W);
    const double norm = alpha.norm();
    if (norm > 0.0 && std::isfinite(eta)) {
      out.a = -alpha / norm;  // safe: alpha^T x + eta >= 0
      out.b = eta / norm;
      out.source = HalfspaceSource::kReachOptimal;
      return SeparationOutcome::kOptimalPlane;
    }
  }
  if (sp.status != qp::MinNormStatus::kInfeasible && solver_fallback != nullptr) *solver_fallback = true;

  // (5.9) OSH_b: visible facet (a_j^T t > b_j) of least mapped distance |b_j - a_j^T q| / |L^T a_j|.
  double best = std::numeric_limits<double>::infinity();
  Eigen::Index j_best = -1;
  const Vec3 q_rel = q_W - d;
  for (Eigen::Index j = 0; j < A.rows(); ++j) {
    const Vec3 a = A.row(j).transpose();
    if (a.dot(t_rel) <= b(j)) continue;  // not visible from the target
    const double g = (L.transpose() * a).norm();
    const double dist = std::abs(b(j) - a.dot(q_rel)) / std::max(g, 1e-300);
    if (dist < best) {
      best = dist;
      j_best = j;
    }
  }
  if (j_best < 0) {  // cannot happen for a target outside U; keep the contract anyway
    out.a = -A.row(j_near).transpose();
    out.b = out.a.dot(target_W);
    out.source = HalfspaceSource::kInsideObstacle;
    return SeparationOutcome::kTargetInside;
  }
  out.a = -A.row(j_best).transpose();  // the facet plane, flipped: -a_j^T x <= -(b_j + a_j^T d)
  out.b = -(b(j_best) + A.row(j_best).dot(d));
  out.source = HalfspaceSource::kReachFace;
  return SeparationOutcome::kFacePlane;
}

Vec3 ReachRegion::target_point(const ObstacleField& field, int k, const geometry::Ellipsoid3& E_k,
                               const Vec3& predicted_W, bool* moved, int* inside_obstacle) const noexcept {
  const auto n = static_cast<std::size_t>(std::min<int>(field.size(), static_cast<int>(all_.size())));
  return target_among(field, std::span<const int>(all_.data(), n), k, E_k, predicted_W, nullptr, nullptr,
                      moved, inside_obstacle);
}

Vec3 ReachRegion::target_among(const ObstacleField& field, std::span<const int> candidates, int k,
                               const geometry::Ellipsoid3& E_k, const Vec3& predicted_W, const Vec3* box_lo,
                               const Vec3* box_hi, bool* moved, int* inside_obstacle) const noexcept {
  const Mat3 Linv = lower_inverse(E_k.cholesky_factor());
  Vec3 t = predicted_W;
  bool any_moved = false;
  const Vec3 pad = Vec3::Constant(kBoxPad);
  for (int pass = 0; pass < options_.target_passes; ++pass) {
    bool changed = false;
    for (const int i : candidates) {
      if (!field.box_overlaps(i, k, t - pad, t + pad)) continue;  // outside U_i's box
      if (field.max_violation(i, k, t) > 0.0) continue;           // outside U_i
      bool m = false;
      t = push_out(field, i, k, t, E_k.center(), Linv, box_lo, box_hi, options_.target_margin, m);
      changed = changed || m;
    }
    any_moved = any_moved || changed;
    if (!changed) break;
  }
  if (moved != nullptr) *moved = any_moved;
  if (inside_obstacle != nullptr) {
    int count = 0;
    for (const int i : candidates) count += field.max_violation(i, k, t) <= 0.0 ? 1 : 0;
    *inside_obstacle = count;
  }
  return t;
}

RegionInfo ReachRegion::update_step(const ObstacleField& field, int k, const geometry::Ellipsoid3& E_k,
                                    const Vec3& predicted_W, const Vec3* box_lo, const Vec3* box_hi,
                                    const Vec3* keep_W, double keep_margin, HalfspaceSet& out) noexcept {
  RegionInfo info;
  ReachStepInfo& si = steps_[static_cast<std::size_t>(k)];
  si = ReachStepInfo{};
  if (!E_k.center().allFinite() || !E_k.shape().allFinite() || !predicted_W.allFinite()) {
    info.status = RegionStatus::kInvalidInput;
    si.target_W = E_k.center().allFinite() ? E_k.center() : Vec3::Zero();
    return info;
  }
  const Mat3 L = E_k.cholesky_factor();
  bool moved = false;
  const Vec3 t = target_among(field, candidates_, k, E_k, predicted_W, box_lo, box_hi, &moved, nullptr);
  si.target_moved = moved;
  si.target_W = t;
  // Box of E_k and the target (a moved target may sit just outside E_k).
  const Vec3 e = E_k.semi_extents();
  const Vec3 lo = (E_k.center() - e).cwiseMin(t) - Vec3::Constant(kBoxPad);
  const Vec3 hi = (E_k.center() + e).cwiseMax(t) + Vec3::Constant(kBoxPad);
  Halfspace h;
  for (const int i : candidates_) {
    if (!field.box_overlaps(i, k, lo, hi)) continue;  // exact: U_i misses E_k (kNoIntersection)
    // exact: the vehicle cannot be in U_i at step k under its input and velocity boxes
    if (box_lo != nullptr && !undesirable_meets_box(field, i, k, *box_lo, *box_hi)) continue;
    bool fb = false;
    SeparationOutcome o = separate(field, i, k, E_k.center(), L, t, h, &fb);
    info.solver_fallbacks += fb ? 1 : 0;
    const bool is_row = o == SeparationOutcome::kOptimalPlane || o == SeparationOutcome::kFacePlane ||
                        o == SeparationOutcome::kTargetInside;
    if (is_row && keep_W != nullptr && h.b - h.a.dot(*keep_W) < keep_margin) {
      // Kept plan: re-separate with the kept position as the target (Algorithm 4; pushed out of U(i, k)
      // by the target rule when the measured state put it just inside), keep the row that leaves the
      // kept position more slack. Both rows exclude U(i, k).
      Vec3 keep_target = *keep_W;
      if (field.max_violation(i, k, keep_target) <= 0.0) {
        bool m = false;
        keep_target = push_out(field, i, k, keep_target, E_k.center(), lower_inverse(L), box_lo, box_hi,
                               options_.target_margin, m);
      }
      Halfspace kept;
      bool fb_keep = false;
      const SeparationOutcome o_keep = separate(field, i, k, E_k.center(), L, keep_target, kept, &fb_keep);
      info.solver_fallbacks += fb_keep ? 1 : 0;
      if ((o_keep == SeparationOutcome::kOptimalPlane || o_keep == SeparationOutcome::kFacePlane) &&
          kept.b - kept.a.dot(*keep_W) > h.b - h.a.dot(*keep_W)) {
        h = kept;  // counted and pushed below like any plane of its kind
        o = o_keep;
        ++si.kept_rows;
      }
    }
    switch (o) {
      case SeparationOutcome::kNoIntersection:
        break;
      case SeparationOutcome::kReachMisses:
        ++si.intersecting;
        ++si.reach_misses;
        break;
      case SeparationOutcome::kOptimalPlane:
        ++si.intersecting;
        ++si.optimal_planes;
        (void)detail::push_row(out, h, false, info);
        break;
      case SeparationOutcome::kFacePlane:
        ++si.intersecting;
        ++si.face_planes;
        (void)detail::push_row(out, h, false, info);
        break;
      case SeparationOutcome::kTargetInside:
        ++si.intersecting;
        ++si.target_inside;
        (void)detail::push_row(out, h, true, info);
        break;
      case SeparationOutcome::kInvalidInput:
        detail::combine(info, RegionStatus::kInvalidInput);
        break;
    }
  }
  info.dangerous = si.intersecting;
  return info;
}

RegionInfo ReachRegion::update(const ObstacleField& field, std::span<const geometry::Ellipsoid3> E,
                               std::span<const Vec3> predicted_W, StepRegions& out) noexcept {
  return update(field, E, predicted_W, {}, {}, out);
}

RegionInfo ReachRegion::update(const ObstacleField& field, std::span<const geometry::Ellipsoid3> E,
                               std::span<const Vec3> predicted_W, std::span<const Vec3> box_lo,
                               std::span<const Vec3> box_hi, StepRegions& out, std::span<const Vec3> keep_W,
                               std::span<const double> keep_margin) noexcept {
  RegionInfo info;
  out.clear();
  const int N = horizon();
  const bool boxes =
      box_lo.size() > static_cast<std::size_t>(N) && box_hi.size() > static_cast<std::size_t>(N);
  const bool keep =
      keep_W.size() > static_cast<std::size_t>(N) && keep_margin.size() > static_cast<std::size_t>(N);
  bool any_moving = false;
  for (int i = 0; i < field.size(); ++i) any_moving = any_moving || field.is_moving(i);
  if (out.horizon() != N || E.size() < static_cast<std::size_t>(N) + 1 ||
      predicted_W.size() < static_cast<std::size_t>(N) + 1 || (any_moving && N > field.horizon()) ||
      field.max_vertices() > vertex_capacity_) {
    info.status = RegionStatus::kInvalidInput;
    return info;
  }
  // Broad phase: the box of every E_k and target, then the obstacles whose swept box meets it.
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (int k = 1; k <= N; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const Vec3 e = E[s].semi_extents();
    lo = lo.cwiseMin(E[s].center() - e).cwiseMin(predicted_W[s]);
    hi = hi.cwiseMax(E[s].center() + e).cwiseMax(predicted_W[s]);
  }
  lo -= Vec3::Constant(kBoxPad);
  hi += Vec3::Constant(kBoxPad);
  candidates_.clear();
  for (int i = 0; i < field.size() && candidates_.size() < candidates_.capacity(); ++i) {
    if ((field.sweep_lower(i).array() <= hi.array()).all() &&
        (field.sweep_upper(i).array() >= lo.array()).all())
      candidates_.push_back(i);
  }
  for (int k = 1; k <= N; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const bool keep_k = keep && keep_W[s].allFinite() && std::isfinite(keep_margin[s]);
    const RegionInfo r = update_step(field, k, E[s], predicted_W[s], boxes ? &box_lo[s] : nullptr,
                                     boxes ? &box_hi[s] : nullptr, keep_k ? &keep_W[s] : nullptr,
                                     keep_k ? std::max(0.0, keep_margin[s]) : 0.0, out.step(k));
    info.rows += r.rows;
    info.inside_obstacle += r.inside_obstacle;
    info.dangerous += r.dangerous;
    info.solver_fallbacks += r.solver_fallbacks;
    info.dropped += r.dropped;
    detail::combine(info, r.status);
  }
  return info;
}

RegionInfo ReachRegion::update(const ObstacleField& field, const reach::ForwardReach& reach,
                               const reach::ForwardReachSets& sets, StepRegions& out) noexcept {
  const int N = horizon();
  if (sets.horizon() < N || reach.horizon() < N) {
    out.clear();
    RegionInfo info;
    info.status = RegionStatus::kInvalidInput;
    return info;
  }
  for (int k = 0; k <= N; ++k) {
    const auto s = static_cast<std::size_t>(k);
    E_scratch_[s] = reach.position_ellipsoid(sets, k);
    target_scratch_[s] = E_scratch_[s].center();
  }
  return update(field, E_scratch_, target_scratch_, out);
}

}  // namespace safeteleop::region
