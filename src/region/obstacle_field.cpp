#include "safeteleop/region/obstacle_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/inflation.hpp"
#include "safeteleop/geometry/lowner_john.hpp"
#include "safeteleop/reach/forward.hpp"

namespace safeteleop::region {
namespace {

// Undesirable set of the shape inflated by the vehicle sphere (4.5) (no-op for r = 0).
geometry::Polytope sphere_inflated(const geometry::Polytope& P, double r) {
  return r > 0.0 ? geometry::inflate(P, r) : P;
}

geometry::Ellipsoid3 lowner_john_of(const geometry::VertexMatrix& V) {
  std::vector<Vec3> pts(static_cast<std::size_t>(V.cols()));
  for (Eigen::Index j = 0; j < V.cols(); ++j) pts[static_cast<std::size_t>(j)] = V.col(j);
  return geometry::lowner_john_ellipsoid<3>(pts).ellipsoid;
}

}  // namespace

void ObstacleFieldOptions::validate() const {
  require(std::isfinite(vehicle_radius) && vehicle_radius >= 0.0, "vehicle_radius", "must be finite and >= 0",
          vehicle_radius);
  require(std::isfinite(safety_distance) && safety_distance >= 0.0, "safety_distance",
          "must be finite and >= 0", safety_distance);
  require(std::isfinite(Ts) && Ts > 0.0, "Ts", "must be finite and > 0", Ts);
  require(horizon >= 1, "horizon", "must be >= 1", horizon);
  require(capacity >= 1, "capacity", "must be >= 1", capacity);
}

void MovingObstacleModel::validate() const {
  (void)geometry::Ellipsoid<6>(Vec6::Zero(), Q_c0, "Q_c0");
  (void)geometry::Ellipsoid3(Vec3::Zero(), Q_uc, "Q_uc");
}

ObstacleField::ObstacleField(const ObstacleFieldOptions& options)
    : options_(options), A_d_(DoubleIntegrator::A_d(options.Ts)), B_d_(DoubleIntegrator::B_d(options.Ts)) {
  options_.validate();
  entries_.reserve(static_cast<std::size_t>(options_.capacity));
}

void ObstacleField::refresh_sweep(Entry& e) noexcept {
  e.sweep_lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  e.sweep_hi = -e.sweep_lo;
  for (std::size_t s = 0; s < e.box_lo.size(); ++s) {
    e.sweep_lo = e.sweep_lo.cwiseMin(e.box_lo[s] + e.centers[s]);
    e.sweep_hi = e.sweep_hi.cwiseMax(e.box_hi[s] + e.centers[s]);
  }
}

void ObstacleField::finish_entry(Entry& e) {
  e.box_lo.resize(e.V_rel.size());
  e.box_hi.resize(e.V_rel.size());
  for (std::size_t s = 0; s < e.V_rel.size(); ++s) {
    e.box_lo[s] = e.V_rel[s].rowwise().minCoeff();
    e.box_hi[s] = e.V_rel[s].rowwise().maxCoeff();
  }
  refresh_sweep(e);
  for (std::size_t s = 0; s < e.A.size(); ++s) {
    max_rows_ = std::max(max_rows_, static_cast<int>(e.A[s].rows()));
    max_vertices_ = std::max(max_vertices_, static_cast<int>(e.V_rel[s].cols()));
  }
}

int ObstacleField::add_entry(Entry&& e) {
  finish_entry(e);
  entries_.push_back(std::move(e));
  return size() - 1;
}

void ObstacleField::replace_entry(int i, Entry&& e) {
  finish_entry(e);
  entries_[static_cast<std::size_t>(i)] = std::move(e);  // computed in full first: strong guarantee
}

ObstacleField::Entry ObstacleField::static_entry(int id, const geometry::Polytope& shape_B) const {
  const geometry::Polytope U = sphere_inflated(shape_B, options_.inflation_radius());
  Entry e;
  e.id = id;
  e.moving = false;
  e.A.push_back(U.A());
  e.b_rel.push_back(U.b());
  e.V_rel.push_back(U.vertices());
  e.centers.push_back(Vec3::Zero());
  if (options_.lowner_john) e.lj_rel = lowner_john_of(U.vertices());
  return e;
}

ObstacleField::Entry ObstacleField::moving_entry(int id, const geometry::Polytope& shape_B,
                                                 const MovingObstacleModel& model) const {
  model.validate();
  reach::ForwardReachOptions ro;
  ro.Ts = options_.Ts;
  ro.N = options_.horizon;
  ro.form = reach::ForwardForm::kDiscrete;  // obstacle inputs are sampled like ours (6.30)-(6.31)
  const std::vector<Mat6> shapes = reach::forward_reach_shapes(ro, model.Q_uc, model.Q_c0);
  Entry e;
  e.id = id;
  e.moving = true;
  const auto n_steps = static_cast<std::size_t>(options_.horizon) + 1;
  e.A.reserve(n_steps);
  e.b_rel.reserve(n_steps);
  e.V_rel.reserve(n_steps);
  for (std::size_t k = 0; k < n_steps; ++k) {
    Mat3 Q_pp = shapes[k].topLeftCorner<3, 3>();  // shadow onto position (6.32)-(6.34), App. C.3
    Q_pp = 0.5 * (Q_pp + Q_pp.transpose());
    const geometry::Ellipsoid3 E(Vec3::Zero(), Q_pp, "Q_pp[" + std::to_string(k) + "]");
    // Proposition 1 (6.35)-(6.42): b + |A L|_row about the centre, then + R_u + d_s (4.5).
    const geometry::Polytope U = sphere_inflated(geometry::inflate(shape_B, E), options_.inflation_radius());
    e.A.push_back(U.A());
    e.b_rel.push_back(U.b());
    e.V_rel.push_back(U.vertices());
    e.Q_pp.push_back(Q_pp);
  }
  e.centers.assign(n_steps, Vec3::Zero());
  if (options_.lowner_john) e.lj_rel = lowner_john_of(e.V_rel[0]);
  return e;
}

int ObstacleField::add_static(int id, const geometry::Polytope& shape_B) {
  require(size() < options_.capacity, "capacity", "obstacle field is full", options_.capacity);
  require(index_of(id) < 0, "id", "duplicate obstacle id", id);
  return add_entry(static_entry(id, shape_B));
}

int ObstacleField::add_moving(int id, const geometry::Polytope& shape_B, const MovingObstacleModel& model) {
  require(size() < options_.capacity, "capacity", "obstacle field is full", options_.capacity);
  require(index_of(id) < 0, "id", "duplicate obstacle id", id);
  return add_entry(moving_entry(id, shape_B, model));
}

void ObstacleField::replace_static(int i, const geometry::Polytope& shape_B) {
  require(i >= 0 && i < size(), "i", "obstacle index out of range", i);
  replace_entry(i, static_entry(id(i), shape_B));
}

void ObstacleField::replace_moving(int i, const geometry::Polytope& shape_B, const MovingObstacleModel& model) {
  require(i >= 0 && i < size(), "i", "obstacle index out of range", i);
  replace_entry(i, moving_entry(id(i), shape_B, model));
}

bool ObstacleField::set_translation(int i, const Vec3& d_W) noexcept {
  if (i < 0 || i >= size() || !d_W.allFinite()) return false;
  Entry& e = entries_[static_cast<std::size_t>(i)];
  if (!e.moving) {
    e.centers[0] = d_W;
    refresh_sweep(e);
    return true;
  }
  Vec6 x = Vec6::Zero();
  x.head<3>() = d_W;
  return set_state(i, x, Vec3::Zero());
}

bool ObstacleField::set_state(int i, const Vec6& x_c0, const Vec3& q_uc) noexcept {
  if (i < 0 || i >= size() || !x_c0.allFinite() || !q_uc.allFinite()) return false;
  Entry& e = entries_[static_cast<std::size_t>(i)];
  if (!e.moving) {
    e.centers[0] = x_c0.head<3>();
    refresh_sweep(e);
    return true;
  }
  Vec6 q = x_c0;
  e.centers[0] = q.head<3>();
  for (std::size_t k = 1; k < e.centers.size(); ++k) {
    q = A_d_ * q + B_d_ * q_uc;  // centre recursion (6.12) of the obstacle's reach set
    e.centers[k] = q.head<3>();
  }
  refresh_sweep(e);
  return true;
}

int ObstacleField::index_of(int id) const noexcept {
  for (int i = 0; i < size(); ++i) {
    if (entries_[static_cast<std::size_t>(i)].id == id) return i;
  }
  return -1;
}

const geometry::HalfspaceMatrix& ObstacleField::normals(int i, int k) const noexcept {
  const Entry& e = entry(i);
  return e.A[step_index(e, k)];
}

const VecX& ObstacleField::offsets_relative(int i, int k) const noexcept {
  const Entry& e = entry(i);
  return e.b_rel[step_index(e, k)];
}

const geometry::VertexMatrix& ObstacleField::vertices_relative(int i, int k) const noexcept {
  const Entry& e = entry(i);
  return e.V_rel[step_index(e, k)];
}

const Vec3& ObstacleField::translation(int i, int k) const noexcept {
  const Entry& e = entry(i);
  return e.centers[step_index(e, k)];
}

const Vec3& ObstacleField::box_lower_relative(int i, int k) const noexcept {
  const Entry& e = entry(i);
  return e.box_lo[step_index(e, k)];
}

const Vec3& ObstacleField::box_upper_relative(int i, int k) const noexcept {
  const Entry& e = entry(i);
  return e.box_hi[step_index(e, k)];
}

bool ObstacleField::box_overlaps(int i, int k, const Vec3& lo_W, const Vec3& hi_W) const noexcept {
  const Entry& e = entry(i);
  const std::size_t s = step_index(e, k);
  const Vec3& d = e.centers[s];
  return ((e.box_lo[s] + d).array() <= hi_W.array()).all() &&
         ((e.box_hi[s] + d).array() >= lo_W.array()).all();
}

double ObstacleField::max_violation(int i, int k, const Vec3& p_W) const noexcept {
  const Entry& e = entry(i);
  const std::size_t s = step_index(e, k);
  const Vec3 y = p_W - e.centers[s];
  const geometry::HalfspaceMatrix& A = e.A[s];
  const VecX& b = e.b_rel[s];
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index j = 0; j < A.rows(); ++j) worst = std::max(worst, A.row(j).dot(y) - b(j));
  return worst;
}

geometry::Ellipsoid3 ObstacleField::lowner_john(int i) const noexcept {
  const Entry& e = entry(i);
  geometry::Ellipsoid3 E;
  E.set_unchecked(e.lj_rel.center() + e.centers[0], e.lj_rel.shape());
  return E;
}

geometry::Ellipsoid3 ObstacleField::position_reach(int i, int k) const noexcept {
  const Entry& e = entry(i);
  geometry::Ellipsoid3 E;
  const std::size_t s = step_index(e, k);
  E.set_unchecked(e.centers[s], e.moving ? e.Q_pp[s] : Mat3::Zero());
  return E;
}

geometry::Polytope ObstacleField::undesirable_polytope(int i, int k) const {
  require(i >= 0 && i < size(), "i", "obstacle index out of range", i);
  require(k >= 0 && k <= horizon(), "k", "step out of range", k);
  const Entry& e = entry(i);
  const std::size_t s = step_index(e, k);
  const Vec3& d = e.centers[s];
  // Rows stay unit norm and the vertex set is the same set translated: consistent by construction.
  VecX b = e.b_rel[s] + e.A[s] * d;
  geometry::VertexMatrix V = e.V_rel[s].colwise() + d;
  // A flat undesirable set only occurs for r = 0 and a flat shape: its first two rows are n and -n.
  const bool flat = e.V_rel[s].cols() >= 3 && e.A[s].rows() >= 2 &&
                    (e.A[s].row(0) + e.A[s].row(1)).norm() < 1e-12 &&
                    std::abs(e.b_rel[s](0) + e.b_rel[s](1)) < 1e-12;
  return geometry::Polytope::from_consistent(e.A[s], std::move(b), std::move(V), flat,
                                             flat ? Vec3(e.A[s].row(0).transpose()) : Vec3::Zero());
}

}  // namespace safeteleop::region
