#include "safeteleop/region/svm_region.hpp"

#include <cmath>
#include <limits>

#include "region_detail.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/qp/min_norm.hpp"

namespace safeteleop::region {
namespace {

// Nearest facet j = argmax (a_j^T y - b_j) of the relative set; returns the violation.
double nearest_facet(const Eigen::Ref<const geometry::HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                     const Vec3& y, Eigen::Index& j_best) noexcept {
  double worst = -std::numeric_limits<double>::infinity();
  j_best = 0;
  for (Eigen::Index j = 0; j < A.rows(); ++j) {
    const double v = A.row(j).dot(y) - b(j);
    if (v > worst) {
      worst = v;
      j_best = j;
    }
  }
  return worst;
}

void push_row(HalfspaceSet& out, const Halfspace& h, PlaneStatus ps, RegionInfo& info) noexcept {
  if (ps == PlaneStatus::kInvalidInput) {
    detail::combine(info, RegionStatus::kInvalidInput);
    return;
  }
  (void)detail::push_row(out, h, ps == PlaneStatus::kInsideObstacle, info);
}

std::vector<geometry::Ellipsoid3> field_ellipsoids(const ObstacleField& field) {
  require(field.size() > 0, "field", "has no obstacles", field.size());
  require(field.options().lowner_john, "field",
          "was built without Loewner-John ellipsoids (options.lowner_john)");
  std::vector<geometry::Ellipsoid3> out;
  out.reserve(static_cast<std::size_t>(field.size()));
  for (int i = 0; i < field.size(); ++i) out.push_back(field.lowner_john(i));
  return out;
}

std::size_t checked_capacity(int capacity) {
  require(capacity >= 0, "capacity", "must be >= 0", capacity);
  return static_cast<std::size_t>(capacity);
}

}  // namespace

const char* to_string(RegionStatus status) noexcept {
  switch (status) {
    case RegionStatus::kOk:
      return "ok";
    case RegionStatus::kInsideObstacle:
      return "inside_obstacle";
    case RegionStatus::kCapacityExceeded:
      return "capacity_exceeded";
    case RegionStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

PlaneStatus svm_halfspace(const ObstacleField& field, int i, int k, const Vec3& p_W, Halfspace& out,
                          bool* solver_fallback) noexcept {
  if (solver_fallback != nullptr) *solver_fallback = false;
  if (i < 0 || i >= field.size() || k < 0 || k > field.horizon() || !p_W.allFinite()) {
    return PlaneStatus::kInvalidInput;
  }
  const auto A = field.normals(i, k);
  const auto b = field.offsets_relative(i, k);
  const auto V = field.vertices_relative(i, k);
  const Vec3& d = field.translation(i, k);
  const Vec3 y = p_W - d;  // obstacle frame
  out.obstacle_id = field.id(i);
  out.step = k;

  auto inside_row = [&](Eigen::Index j) {
    // Through p, nearest-facet normal, pushing out: -a_j^T x <= -a_j^T p.
    out.a = -A.row(j).transpose();
    out.b = out.a.dot(p_W);
    out.source = HalfspaceSource::kInsideObstacle;
    return PlaneStatus::kInsideObstacle;
  };

  Eigen::Index j_near = 0;
  if (nearest_facet(A, b, y, j_near) <= 1e-9) {  // in U or on its boundary
    if (k > 0 && field.is_moving(i)) {
      // A moving obstacle's predicted set U[k] will cover p: a plane through p would only forbid going
      // deeper, and the vehicle would wait there to be hit. Use a facet of U[k] itself,
      // a_j^T (x − d) >= b_j: the plan must be out of U[k] at step k (obstacle-free, may be infeasible).
      // The facet is the one p is farthest outside of NOW (U[0]), the same for every step, so the rows of
      // successive steps agree on the side to leave by (the nearest facet of U[k] flips to the back face
      // once the obstacle's centre has passed p, which no plan could satisfy together with the front).
      Eigen::Index j = j_near;
      const auto A0 = field.normals(i, 0);
      if (A0.rows() == A.rows())
        (void)nearest_facet(A0, field.offsets_relative(i, 0), p_W - field.translation(i, 0), j);
      out.a = -A.row(j).transpose();
      out.b = -(b(j) + A.row(j).dot(d));
      out.source = HalfspaceSource::kFacet;
      return PlaneStatus::kInsideObstacle;
    }
    return inside_row(j_near);
  }

  // (4.24) in the obstacle frame.
  const qp::SeparatingPlane<3> sp = qp::svm_separating_plane<3>(y, V);
  const double norm = sp.a.norm();
  if (sp.status == qp::MinNormStatus::kSolved && norm > 0.0 && std::isfinite(sp.eta)) {
    // Safe side alpha^T y + eta >= 0  <=>  (-alpha/|alpha|)^T y <= eta/|alpha|.
    out.a = -sp.a / norm;
    out.b = sp.eta / norm + out.a.dot(d);
    out.source = HalfspaceSource::kSvm;
    return PlaneStatus::kOk;
  }
  // Rounding trouble in the QP: the same plane from the exact nearest point (dual of (4.24)).
  if (solver_fallback != nullptr) *solver_fallback = true;
  const geometry::PointDistance pd = geometry::nearest_point_in_hull(V, y);
  if (pd.status == geometry::DistanceStatus::kInvalidInput || !(pd.distance > 0.0)) return inside_row(j_near);
  out.a = (pd.nearest_W - y) / pd.distance;
  out.b = out.a.dot(pd.nearest_W + d);
  out.source = HalfspaceSource::kSvm;
  return PlaneStatus::kOk;
}

RegionInfo svm_region(const ObstacleField& field, const Vec3& p_W, HalfspaceSet& out) noexcept {
  RegionInfo info;
  out.clear();
  if (!p_W.allFinite()) {
    info.status = RegionStatus::kInvalidInput;
    return info;
  }
  Halfspace h;
  for (int i = 0; i < field.size(); ++i) {
    bool fb = false;
    const PlaneStatus ps = svm_halfspace(field, i, 0, p_W, h, &fb);
    info.solver_fallbacks += fb ? 1 : 0;
    push_row(out, h, ps, info);
  }
  return info;
}

RegionInfo svm_step_regions(const ObstacleField& field, const Vec3& p_W, StepRegions& out, SvmAnchor anchor,
                            std::span<const Vec3> predicted_W, std::span<const Vec3> box_lo,
                            std::span<const Vec3> box_hi) noexcept {
  RegionInfo info;
  out.clear();
  const int N = out.horizon();
  bool any_moving = false;
  for (int i = 0; i < field.size(); ++i) any_moving = any_moving || field.is_moving(i);
  const bool bad_sizes =
      (any_moving && N > field.horizon()) ||
      (anchor == SvmAnchor::kPredicted && predicted_W.size() < static_cast<std::size_t>(N) + 1);
  if (N < 1 || bad_sizes || !p_W.allFinite()) {
    info.status = RegionStatus::kInvalidInput;
    return info;
  }
  if (anchor == SvmAnchor::kPredicted) {
    for (int k = 1; k <= N; ++k) {
      if (!predicted_W[static_cast<std::size_t>(k)].allFinite()) {
        info.status = RegionStatus::kInvalidInput;
        return info;
      }
    }
  }
  const bool boxes =
      box_lo.size() > static_cast<std::size_t>(N) && box_hi.size() > static_cast<std::size_t>(N);
  Halfspace h;
  for (int i = 0; i < field.size(); ++i) {
    const bool constant = !field.is_moving(i) && anchor == SvmAnchor::kCurrent;
    PlaneStatus ps = PlaneStatus::kOk;
    for (int k = 1; k <= N; ++k) {
      const int k_field = field.is_moving(i) ? k : 0;
      if (boxes && !undesirable_meets_box(field, i, k_field, box_lo[static_cast<std::size_t>(k)],
                                          box_hi[static_cast<std::size_t>(k)])) {
        if (constant && k == 1) ps = svm_halfspace(field, i, 0, p_W, h, nullptr);  // reused by later steps
        continue;  // exact: no admissible plan is in U_i at step k
      }
      if (!constant || k == 1) {
        const Vec3& p = anchor == SvmAnchor::kCurrent ? p_W : predicted_W[static_cast<std::size_t>(k)];
        bool fb = false;
        ps = svm_halfspace(field, i, field.is_moving(i) ? k : 0, p, h, &fb);
        info.solver_fallbacks += fb ? 1 : 0;
      }
      h.step = k;
      push_row(out.step(k), h, ps, info);
    }
  }
  return info;
}

BrodSvmRegion::BrodSvmRegion(const ObstacleField& field, const geometry::Ellipsoid3& velocity_set,
                             const geometry::Ellipsoid3& input_set, const reach::BrodOptions& options)
    : selector_(field_ellipsoids(field), velocity_set, input_set, options),
      first_step_(static_cast<std::size_t>(field.size()), -1),
      moving_(static_cast<std::size_t>(field.size()), 0) {
  for (int i = 0; i < field.size(); ++i) moving_[static_cast<std::size_t>(i)] = field.is_moving(i) ? 1 : 0;
}

BrodSvmRegion::BrodSvmRegion(int capacity, const geometry::Ellipsoid3& velocity_set,
                             const geometry::Ellipsoid3& input_set, const reach::BrodOptions& options)
    : selector_(velocity_set, input_set, options, checked_capacity(capacity)),
      first_step_(checked_capacity(capacity), -1),
      moving_(checked_capacity(capacity), 0) {}

void BrodSvmRegion::set_obstacle(const ObstacleField& field, int i, bool build_table) {
  require(field.options().lowner_john, "field",
          "was built without Loewner-John ellipsoids (options.lowner_john)");
  require(i >= 0 && i < field.size() && static_cast<std::size_t>(i) <= selector_.obstacle_count(), "i",
          "must index an obstacle of the field, at most one past those known", i);
  selector_.set_obstacle(static_cast<std::size_t>(i), field.lowner_john(i), build_table);
  const auto s = static_cast<std::size_t>(i);
  if (s >= first_step_.size()) {  // beyond the capacity given at construction (setup only)
    first_step_.resize(s + 1, -1);
    moving_.resize(s + 1, 0);
  }
  first_step_[s] = -1;
  moving_[s] = field.is_moving(i) ? 1 : 0;
}

void BrodSvmRegion::sync(const ObstacleField& field) noexcept {
  const int n = std::min(field.size(), static_cast<int>(selector_.obstacle_count()));
  for (int i = 0; i < n; ++i)
    (void)selector_.set_obstacle_center(static_cast<std::size_t>(i), field.lowner_john(i).center());
}

namespace {

// Largest position reachable at time t on one axis from velocity v0 with a <= a_hi (a_hi >= 0) and
// v <= v_hi (v_hi >= v0): full acceleration until v_hi, then coasting.
double reach_max(double v0, double a_hi, double v_hi, double t) noexcept {
  if (a_hi <= 0.0) return v0 * t;
  const double t1 = (v_hi - v0) / a_hi;
  if (t <= t1) return v0 * t + 0.5 * a_hi * t * t;
  return v0 * t1 + 0.5 * a_hi * t1 * t1 + v_hi * (t - t1);
}

}  // namespace

void reachable_box(const Vec6& x, const BoxReachLimits& limits, double t, Vec3& lo, Vec3& hi) noexcept {
  const Vec3 p0 = x.head<3>();
  const Vec3 v0 = x.tail<3>();
  const Vec3 v_hi = limits.v_upper.cwiseMax(v0);
  const Vec3 v_lo = limits.v_lower.cwiseMin(v0);
  const Vec3 a_hi = limits.a_upper.cwiseMax(0.0);
  const Vec3 a_lo = limits.a_lower.cwiseMin(0.0);
  for (int a = 0; a < 3; ++a) {
    hi(a) = p0(a) + reach_max(v0(a), a_hi(a), v_hi(a), t);
    lo(a) = p0(a) - reach_max(-v0(a), -a_lo(a), -v_lo(a), t);
  }
}

bool box_reachable(const ObstacleField& field, int i, const Vec6& x, const BoxReachLimits& limits) noexcept {
  if (i < 0 || i >= field.size() || !x.allFinite()) return true;  // conservative
  const Vec3 v0 = x.tail<3>();
  const Vec3 v_hi = limits.v_upper.cwiseMax(v0);
  const Vec3 v_lo = limits.v_lower.cwiseMin(v0);
  const Vec3 pad = v_hi.cwiseAbs().cwiseMax(v_lo.cwiseAbs()) * limits.Ts + Vec3::Constant(1e-9);
  for (int k = 0; k <= limits.steps; ++k) {
    Vec3 lo, hi;
    reachable_box(x, limits, k * limits.Ts, lo, hi);
    lo -= pad;
    hi += pad;
    if (undesirable_meets_box(field, i, 0, lo, hi)) return true;
  }
  return false;
}

bool undesirable_meets_box(const ObstacleField& field, int i, int k, const Vec3& lo_W,
                           const Vec3& hi_W) noexcept {
  if (!field.box_overlaps(i, k, lo_W, hi_W)) return false;
  const auto A = field.normals(i, k);
  const auto b = field.offsets_relative(i, k);
  const Vec3 c = 0.5 * (lo_W + hi_W) - field.translation(i, k);  // box centre in the obstacle frame
  const Vec3 h = 0.5 * (hi_W - lo_W);
  for (Eigen::Index j = 0; j < A.rows(); ++j) {
    // min over the box of a_j^T x >= b_j − tol: the whole box is beyond facet j or only touches it.
    // Touching is not reaching: on the boundary of U the clearance is still d_s (4.5), so no row is
    // needed there (a corridor wall exactly at the lateral reach does not make the assistant act).
    const double gap = A.row(j).dot(c) - A.row(j).cwiseAbs().dot(h.transpose()) - b(j);
    if (gap >= -kTouchTolerance * A.row(j).norm()) return false;
  }
  return true;
}

RegionInfo BrodSvmRegion::update(const ObstacleField& field, const Vec6& x, HalfspaceSet& out) noexcept {
  RegionInfo info;
  out.clear();
  if (field.size() != static_cast<int>(selector_.obstacle_count()) || !x.allFinite()) {
    std::fill(first_step_.begin(), first_step_.end(), 0);  // conservative: everything dangerous
    info.status = RegionStatus::kInvalidInput;
    return info;
  }
  const reach::BrodResult r = selector_.select(x, first_step_);
  if (r.status != reach::BrodStatus::kOk) {
    info.status = RegionStatus::kInvalidInput;
    return info;
  }
  const Vec3 p = x.head<3>();
  Halfspace h;
  refined_out_ = 0;
  for (int i = 0; i < field.size(); ++i) {
    const auto s = static_cast<std::size_t>(i);
    if (first_step_[s] < 0 && moving_[s] == 0) continue;
    if (refine_ && moving_[s] == 0 && !box_reachable(field, i, x, limits_)) {
      first_step_[s] = -1;
      ++refined_out_;
      continue;
    }
    ++info.dangerous;
    bool fb = false;
    const PlaneStatus ps = svm_halfspace(field, i, 0, p, h, &fb);
    info.solver_fallbacks += fb ? 1 : 0;
    push_row(out, h, ps, info);
  }
  return info;
}

}  // namespace safeteleop::region
