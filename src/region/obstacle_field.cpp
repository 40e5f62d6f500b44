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

geometry::Ellipsoid3 lowner_john_of(const Eigen::Ref<const geometry::VertexMatrix>& V) {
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
  require(slot_rows >= 0 && slot_rows <= 512, "slot_rows", "must be in [0, 512]", slot_rows);
}

void MovingObstacleModel::validate() const {
  (void)geometry::Ellipsoid<6>(Vec6::Zero(), Q_c0, "Q_c0");
  (void)geometry::Ellipsoid3(Vec3::Zero(), Q_uc, "Q_uc");
}

ObstacleField::ObstacleField(const ObstacleFieldOptions& options)
    : options_(options), A_d_(DoubleIntegrator::A_d(options.Ts)), B_d_(DoubleIntegrator::B_d(options.Ts)) {
  options_.validate();
  entries_.resize(static_cast<std::size_t>(options_.capacity));
  if (options_.slot_rows > 0) {
    const int rows = options_.slot_rows, vertices = 2 * options_.slot_rows;
    for (Entry& e : entries_) reserve_entry(e, 1, rows, vertices);
    inflation_ = std::make_unique<geometry::InflationWorkspace>(std::max(rows, 4));
    if (options_.lowner_john) {
      lj_solver_ = std::make_unique<geometry::LownerJohnSolver<3>>(vertices);
      lj_points_.reserve(static_cast<std::size_t>(vertices));
    }
  }
}

void ObstacleField::refresh_sweep(Entry& e) noexcept {
  e.sweep_lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  e.sweep_hi = -e.sweep_lo;
  for (std::size_t s = 0; s < static_cast<std::size_t>(e.steps); ++s) {
    e.sweep_lo = e.sweep_lo.cwiseMin(e.box_lo[s] + e.centers[s]);
    e.sweep_hi = e.sweep_hi.cwiseMax(e.box_hi[s] + e.centers[s]);
  }
}

void ObstacleField::reserve_entry(Entry& e, int steps, int rows, int vertices) const {
  const int row_cap = std::max({rows, options_.slot_rows, e.row_cap});
  const int vertex_cap = std::max({vertices, 2 * options_.slot_rows, e.vertex_cap});
  if (row_cap != e.row_cap || vertex_cap != e.vertex_cap) e.data.clear();  // a new layout
  e.row_cap = row_cap;
  e.vertex_cap = vertex_cap;
  const auto n = static_cast<std::size_t>(steps);
  if (e.data.size() < n * e.stride()) e.data.resize(n * e.stride(), 0.0);
  if (e.rows.size() < n) {
    e.rows.resize(n, 0);
    e.vertices.resize(n, 0);
    e.centers.resize(n, Vec3::Zero());
    e.box_lo.resize(n, Vec3::Zero());
    e.box_hi.resize(n, Vec3::Zero());
  }
}

void ObstacleField::store_step(Entry& e, std::size_t s, const Eigen::Ref<const geometry::HalfspaceMatrix>& A,
                               const Eigen::Ref<const VecX>& b,
                               const Eigen::Ref<const geometry::VertexMatrix>& V) noexcept {
  double* base = e.data.data() + s * e.stride();
  Eigen::Map<geometry::HalfspaceMatrix>(base, A.rows(), 3) = A;
  Eigen::Map<VecX>(base + 3 * e.row_cap, b.size()) = b;
  Eigen::Map<geometry::VertexMatrix>(base + 4 * e.row_cap, 3, V.cols()) = V;
  e.rows[s] = static_cast<int>(A.rows());
  e.vertices[s] = static_cast<int>(V.cols());
  e.box_lo[s] = V.rowwise().minCoeff();
  e.box_hi[s] = V.rowwise().maxCoeff();
}

void ObstacleField::finish_entry(Entry& e) noexcept {
  refresh_sweep(e);
  for (std::size_t s = 0; s < static_cast<std::size_t>(e.steps); ++s) {
    max_rows_ = std::max(max_rows_, e.rows[s]);
    max_vertices_ = std::max(max_vertices_, e.vertices[s]);
  }
}

void ObstacleField::fill_static(Entry& e, int id, const geometry::Polytope& shape_B) const {
  const geometry::Polytope U = sphere_inflated(shape_B, options_.inflation_radius());
  reserve_entry(e, 1, U.num_halfspaces(), U.num_vertices());
  e.id = id;
  e.moving = false;
  e.steps = 1;
  store_step(e, 0, U.A(), U.b(), U.vertices());
  e.centers[0] = Vec3::Zero();
  e.Q_pp.clear();
  e.lj_rel = options_.lowner_john ? lowner_john_of(U.vertices()) : geometry::Ellipsoid3{};
}

void ObstacleField::fill_moving(Entry& e, int id, const geometry::Polytope& shape_B,
                                const MovingObstacleModel& model) const {
  model.validate();
  reach::ForwardReachOptions ro;
  ro.Ts = options_.Ts;
  ro.N = options_.horizon;
  ro.form = reach::ForwardForm::kDiscrete;  // obstacle inputs are sampled like ours (6.30)-(6.31)
  const std::vector<Mat6> shapes = reach::forward_reach_shapes(ro, model.Q_uc, model.Q_c0);
  const auto n_steps = static_cast<std::size_t>(options_.horizon) + 1;
  std::vector<StepSet> sets;
  sets.reserve(n_steps);
  std::vector<Mat3> Q_pps;
  Q_pps.reserve(n_steps);
  int rows = 0, vertices = 0;
  // the numbers of inflate() / from_halfspaces() without their boundedness checks (the rows are those of a
  // bounded polytope: O(F^4) instead of O((F + 6)^4) per step); the Polytope path where they decline
  const int m = std::max(shape_B.num_halfspaces(), 4);
  geometry::InflationWorkspace ws_E(m), ws_U(m);
  const double r = options_.inflation_radius();
  VecX b_E(shape_B.num_halfspaces());
  // Exact support (options_.exact_obstacle_support): factors of the two shapes and the position rows of
  // A_d^k (state part) and of A_d^j B_d (input part, summed over j < k).
  const Eigen::LLT<Mat6> llt0(model.Q_c0);
  const Eigen::LLT<Mat3> lltu(model.Q_uc);
  const bool exact =
      options_.exact_obstacle_support && llt0.info() == Eigen::Success && lltu.info() == Eigen::Success;
  const Mat6 L0 = exact ? Mat6(llt0.matrixL()) : Mat6::Zero();
  const Mat3 Lu = exact ? Mat3(lltu.matrixL()) : Mat3::Zero();
  const geometry::HalfspaceMatrix& A_B = shape_B.A();
  VecX input_support = VecX::Zero(A_B.rows());  // sum over j < k of |L_u^T G_j^T a_r|, per facet r
  Mat6 Ak = Mat6::Identity();                   // A_d^k
  for (std::size_t k = 0; k < n_steps; ++k) {
    Mat3 Q_pp = shapes[k].topLeftCorner<3, 3>();  // shadow onto position (6.32)-(6.34), App. C.3
    Q_pp = 0.5 * (Q_pp + Q_pp.transpose());
    const geometry::Ellipsoid3 E(Vec3::Zero(), Q_pp, "Q_pp[" + std::to_string(k) + "]");
    // Proposition 1 (6.35)-(6.42): b + |A L|_row about the centre, then + R_u + d_s (4.5).
    if (exact) {
      // Same normals, offsets b + h(a): never larger than Proposition 1's (the ellipsoid contains the set).
      const Eigen::Matrix<double, 3, 6> Pk = Ak.topRows<3>();
      for (Eigen::Index row = 0; row < A_B.rows(); ++row) {
        const Vec3 a = A_B.row(row).transpose();
        b_E(row) = shape_B.b()(row) + (L0.transpose() * (Pk.transpose() * a)).norm() + input_support(row);
      }
      const Eigen::Matrix<double, 3, 3> Gk = (Ak * B_d_).topRows<3>();  // G_k joins the sum for k + 1
      for (Eigen::Index row = 0; row < A_B.rows(); ++row)
        input_support(row) += (Lu.transpose() * (Gk.transpose() * A_B.row(row).transpose())).norm();
      Ak = A_d_ * Ak;
    }
    bool fast = (exact || geometry::inflate_offsets(shape_B.A(), shape_B.b(), E, b_E) ==
                              geometry::InflationStatus::kOk) &&
                geometry::halfspaces_into(shape_B.A(), b_E, ws_E) == geometry::InflationStatus::kOk;
    if (fast && r > 0.0) {
      VecX b_U(ws_E.A().rows());
      fast = geometry::inflate_offsets(ws_E.A(), ws_E.b(), r, b_U) == geometry::InflationStatus::kOk &&
             geometry::halfspaces_into(ws_E.A(), b_U, ws_U) == geometry::InflationStatus::kOk;
    }
    if (fast) {
      const geometry::InflationWorkspace& ws = r > 0.0 ? ws_U : ws_E;
      sets.push_back({ws.A(), ws.b(), ws.V()});
    } else {
      geometry::Polytope inflated = geometry::inflate(shape_B, E);
      if (exact) {
        try {
          inflated = geometry::Polytope::from_halfspaces(A_B, b_E);
        } catch (const InvalidArgument&) {
          // a degenerate (flat) result keeps Proposition 1's polytope, a valid outer set
        }
      }
      const geometry::Polytope U = sphere_inflated(inflated, r);
      sets.push_back({U.A(), U.b(), U.vertices()});
    }
    Q_pps.push_back(Q_pp);
    rows = std::max(rows, static_cast<int>(sets.back().A.rows()));
    vertices = std::max(vertices, static_cast<int>(sets.back().V.cols()));
  }
  reserve_entry(e, static_cast<int>(n_steps), rows, vertices);
  e.id = id;
  e.moving = true;
  e.steps = static_cast<int>(n_steps);
  for (std::size_t k = 0; k < n_steps; ++k) {
    store_step(e, k, sets[k].A, sets[k].b, sets[k].V);
    e.centers[k] = Vec3::Zero();
  }
  e.Q_pp = std::move(Q_pps);
  e.lj_rel = options_.lowner_john ? lowner_john_of(sets[0].V) : geometry::Ellipsoid3{};
}

bool ObstacleField::try_fill_static(Entry& e, int id, const geometry::Polytope& shape_B) noexcept {
  if (!inflation_ || shape_B.num_halfspaces() > inflation_->max_rows()) return false;
  if (geometry::inflate_into(shape_B, options_.inflation_radius(), *inflation_) !=
      geometry::InflationStatus::kOk)
    return false;
  const auto A = inflation_->A();
  const auto b = inflation_->b();
  const auto V = inflation_->V();
  if (A.rows() > e.row_cap || V.cols() > e.vertex_cap || e.rows.empty() || e.data.size() < e.stride())
    return false;
  geometry::Ellipsoid3 lj;
  if (options_.lowner_john) {  // lowner_john_of(V) without allocating: the same solver, a reused one
    if (!lj_solver_ || V.cols() > static_cast<Eigen::Index>(lj_points_.capacity()) || !V.allFinite())
      return false;
    lj_points_.clear();
    for (Eigen::Index j = 0; j < V.cols(); ++j) lj_points_.push_back(V.col(j));
    geometry::LownerJohnResult<3> result;
    (void)lj_solver_->solve(std::span<const Vec3>(lj_points_.data(), lj_points_.size()), result);
    lj = result.ellipsoid;
  }
  e.id = id;
  e.moving = false;
  e.steps = 1;
  store_step(e, 0, A, b, V);
  e.centers[0] = Vec3::Zero();
  e.Q_pp.clear();  // no deallocation: keeps its capacity
  e.lj_rel = lj;
  return true;
}

template <typename Fill>
int ObstacleField::append_entry(int id, Fill&& fill) {
  require(size() < options_.capacity, "capacity", "obstacle field is full", options_.capacity);
  require(index_of(id) < 0, "id", "duplicate obstacle id", id);
  Entry e = std::move(entries_[static_cast<std::size_t>(size_)]);  // its preallocated storage
  try {
    fill(e);
  } catch (...) {
    entries_[static_cast<std::size_t>(size_)] = std::move(e);
    throw;
  }
  finish_entry(e);
  entries_[static_cast<std::size_t>(size_)] = std::move(e);
  return size_++;
}

int ObstacleField::add_static(int id, const geometry::Polytope& shape_B) {
  return append_entry(id, [&](Entry& e) { fill_static(e, id, shape_B); });
}

int ObstacleField::add_moving(int id, const geometry::Polytope& shape_B, const MovingObstacleModel& model) {
  return append_entry(id, [&](Entry& e) { fill_moving(e, id, shape_B, model); });
}

void ObstacleField::replace_static(int i, const geometry::Polytope& shape_B) {
  require(i >= 0 && i < size(), "i", "obstacle index out of range", i);
  Entry e;  // computed in full first: on a throw obstacle i is unchanged
  fill_static(e, id(i), shape_B);
  finish_entry(e);
  entries_[static_cast<std::size_t>(i)] = std::move(e);
}

void ObstacleField::replace_moving(int i, const geometry::Polytope& shape_B,
                                   const MovingObstacleModel& model) {
  require(i >= 0 && i < size(), "i", "obstacle index out of range", i);
  Entry e;
  fill_moving(e, id(i), shape_B, model);
  finish_entry(e);
  entries_[static_cast<std::size_t>(i)] = std::move(e);
}

bool ObstacleField::try_add_static(int id, const geometry::Polytope& shape_B) noexcept {
  if (size_ >= options_.capacity || index_of(id) >= 0) return false;
  Entry& e = entries_[static_cast<std::size_t>(size_)];
  if (!try_fill_static(e, id, shape_B)) return false;
  finish_entry(e);
  ++size_;
  return true;
}

bool ObstacleField::try_replace_static(int i, const geometry::Polytope& shape_B) noexcept {
  if (i < 0 || i >= size_) return false;
  Entry& e = entries_[static_cast<std::size_t>(i)];
  if (!try_fill_static(e, e.id, shape_B)) return false;
  finish_entry(e);
  return true;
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
  for (std::size_t k = 1; k < static_cast<std::size_t>(e.steps); ++k) {
    q = A_d_ * q + B_d_ * q_uc;  // centre recursion (6.12) of the obstacle's reach set
    e.centers[k] = q.head<3>();
  }
  refresh_sweep(e);
  return true;
}

int ObstacleField::index_of(int id) const noexcept {
  for (int i = 0; i < size_; ++i) {
    if (entries_[static_cast<std::size_t>(i)].id == id) return i;
  }
  return -1;
}

Eigen::Map<const geometry::HalfspaceMatrix> ObstacleField::normals(int i, int k) const noexcept {
  const Entry& e = entry(i);
  const std::size_t s = step_index(e, k);
  return {e.A(s), e.rows[s], 3};
}

Eigen::Map<const VecX> ObstacleField::offsets_relative(int i, int k) const noexcept {
  const Entry& e = entry(i);
  const std::size_t s = step_index(e, k);
  return {e.b(s), e.rows[s]};
}

Eigen::Map<const geometry::VertexMatrix> ObstacleField::vertices_relative(int i, int k) const noexcept {
  const Entry& e = entry(i);
  const std::size_t s = step_index(e, k);
  return {e.V(s), 3, e.vertices[s]};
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
  const Eigen::Map<const geometry::HalfspaceMatrix> A(e.A(s), e.rows[s], 3);
  const Eigen::Map<const VecX> b(e.b(s), e.rows[s]);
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
  const geometry::HalfspaceMatrix A = normals(i, k);
  const VecX b_rel = offsets_relative(i, k);
  const geometry::VertexMatrix V_rel = vertices_relative(i, k);
  // Rows stay unit norm and the vertex set is the same set translated: consistent by construction.
  VecX b = b_rel + A * d;
  geometry::VertexMatrix V = V_rel.colwise() + d;
  // A flat undesirable set only occurs for r = 0 and a flat shape: its first two rows are n and -n.
  const bool flat = V_rel.cols() >= 3 && A.rows() >= 2 && (A.row(0) + A.row(1)).norm() < 1e-12 &&
                    std::abs(b_rel(0) + b_rel(1)) < 1e-12;
  return geometry::Polytope::from_consistent(A, std::move(b), std::move(V), flat,
                                             flat ? Vec3(A.row(0).transpose()) : Vec3::Zero());
}

}  // namespace safeteleop::region
