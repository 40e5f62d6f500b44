#pragma once
// Minimum-volume enclosing (Löwner-John) ellipsoid of a point set, (4.8)-(4.21).
//
//   min_{c, Q} log det Q   s.t.  (x_i - c)^T Q^-1 (x_i - c) <= 1,  i = 1..m
//
// (the thesis writes it with L = Q^-1/2, c_L = -L q, (4.8)-(4.11), and solves an SDP offline
// with Mosek). Here: the Khachiyan / Kumar-Yildirim / Todd-Yildirim first-order method on the
// dual (D-optimal design) problem  max_u log det M(u),  M(u) = sum_i u_i z_i z_i^T,
// z_i = [y_i; 1], u in the unit simplex, WITH AWAY STEPS (Wolfe-Atwood): at each iteration the
// weight of the most violated point j (max omega_j, omega_i = z_i^T M^-1 z_i) is increased, or,
// if that gains less, the weight of the least useful support point is decreased (possibly to 0),
// with exact line search; M^-1 and omega are updated by Sherman-Morrison (O(m d) per iteration)
// and recomputed from scratch every `refresh_interval` iterations and before convergence is
// declared. The points are first centred and whitened (y = D^-1 V^T (x - mean)) from their
// scatter matrix, which makes the method affine invariant and well conditioned.
//
// Certificate (weak duality, derived in docs/geometry-ellipsoid.md): for ANY weights u with
// centre c_u = sum u_i y_i and covariance S_u = sum u_i (y_i - c_u)(y_i - c_u)^T, every enclosing
// ellipsoid has det Q >= det(k S_u) (k the affine dimension). The returned ellipsoid is
// E(c_u, kappa S_u), kappa = max_i (y_i - c_u)^T S_u^-1 (y_i - c_u) >= k, which contains every
// point by construction (the scale at the end), so
//
//   vol(E) / vol(E_LJ) - 1  <=  (kappa / k)^(k/2) - 1  =: volume_gap     (reported, certified)
//   epsilon := (kappa + 1) / (k + 1) - 1   (the Khachiyan "(1+eps)" measure: max omega = (1+eps) d)
//
// and the iteration stops when epsilon <= options.tolerance (volume_gap ~ epsilon (k+1)/2).
//
// Affinely dependent points (all in a plane, on a line, or coincident): the affine hull is found
// from the scatter matrix (directions with standard deviation <= affine_rank_tolerance times the
// largest are dropped) and the problem is solved in the hull (k < N), giving a flat ellipsoid
// that is the Löwner-John ellipsoid of the points *within their hull* (the N-dimensional one has
// zero volume). Residual thickness h_j of the points in a dropped direction (round-off, or
// points genuinely that thin) is covered so that containment still holds exactly: with t in
// (0, 1) the product E_k x Box(h) lies in blkdiag(Q_k / (1 - t), (N-k) diag(h^2) / t); we take
// t = min(1/2, sqrt(h_max / extent)), so both the in-hull inflation and the thickness stay of
// the order of sqrt(h_max * extent). volume_gap then refers to the k-dimensional volume in the
// hull and includes the (1 - t)^(-k/2) inflation.
//
// Real-time contract: LownerJohnSolver<N> allocates only in its constructor (capacity points);
// solve() is noexcept, allocation-free and returns a status (never NaN; on kInvalidInput the
// result holds the point {0} and zero counters). lowner_john_ellipsoid() is the allocating,
// throwing convenience form. Instantiated for N = 2, 3, 6.

#include <span>
#include <vector>

#include "safeteleop/geometry/ellipsoid.hpp"

namespace safeteleop::geometry {

/// Plain options struct; validated by the solver constructor (InvalidArgument naming the field).
struct LownerJohnOptions {
  double tolerance = 1e-7;              ///< stop when epsilon <= tolerance (> 0)
  int max_iterations = 100000;          ///< iteration cap (> 0); kMaxIterations if reached
  bool use_away_steps = true;           ///< false: plain Khachiyan / Kumar-Yildirim toward steps
  int refresh_interval = 64;            ///< recompute M^-1 and omega from scratch every n iterations
  double affine_rank_tolerance = 1e-9;  ///< relative standard deviation below which a direction is
                                        ///< treated as outside the affine hull, in (0, 1)

  /// Throws InvalidArgument naming the bad field and value.
  void validate() const;
};

enum class LownerJohnStatus {
  kConverged,      ///< epsilon <= tolerance
  kMaxIterations,  ///< cap reached; the ellipsoid still contains every point, gap is still valid
  kInvalidInput,   ///< no points, more points than the capacity, or a non-finite coordinate
};

template <int N>
struct LownerJohnResult {
  Ellipsoid<N> ellipsoid;  ///< contains every input point (exact arithmetic; see tests)
  LownerJohnStatus status = LownerJohnStatus::kInvalidInput;
  int iterations = 0;              ///< toward + away steps taken
  int away_steps = 0;              ///< of which away (including drop) steps
  int affine_dimension = 0;        ///< k: dimension of the affine hull that was used (0..N)
  double epsilon = 0.0;            ///< (kappa + 1)/(k + 1) - 1 at the returned weights (>= 0)
  double volume_gap = 0.0;         ///< certified bound on vol(E)/vol(E_LJ) - 1 (k-dim volume)
  double containment_scale = 1.0;  ///< kappa / k: factor applied to k S_u to contain every point
};

/// Workspace for up to `capacity` points in R^N. Setup allocates; solve() does not.
template <int N>
class LownerJohnSolver {
 public:
  using Vector = Vec<N>;
  using Points = Eigen::Matrix<double, N, Eigen::Dynamic>;

  /// Throws InvalidArgument naming "capacity" (must be >= 1) or the bad option field.
  explicit LownerJohnSolver(int capacity, const LownerJohnOptions& options = {});

  [[nodiscard]] int capacity() const noexcept { return capacity_; }
  [[nodiscard]] const LownerJohnOptions& options() const noexcept { return options_; }

  /// Löwner-John ellipsoid of the points (one per element / column). noexcept, allocation-free.
  LownerJohnStatus solve(std::span<const Vector> points, LownerJohnResult<N>& result) noexcept;
  LownerJohnStatus solve(const Points& points, LownerJohnResult<N>& result) noexcept;

  /// Weights u of the last successful solve (the dual certificate), one per input point.
  [[nodiscard]] Eigen::Ref<const Eigen::VectorXd> weights() const noexcept { return u_.head(count_); }

 private:
  using Lifted = Vec<N + 1>;
  using LiftedMatrix = Mat<N + 1, N + 1>;

  LownerJohnStatus solve_loaded(int m, LownerJohnResult<N>& result) noexcept;
  void refresh(int m) noexcept;
  void finish(int m, int iterations, int away_steps, LownerJohnStatus status,
              LownerJohnResult<N>& result) noexcept;

  LownerJohnOptions options_;
  int capacity_ = 0;
  int count_ = 0;
  int k_ = 0;                                       // affine dimension
  Points x_;                                        // input points (N x capacity)
  Eigen::Matrix<double, N + 1, Eigen::Dynamic> z_;  // lifted whitened points [y; 1], zero in
                                                    // dropped coordinates
  Eigen::VectorXd u_, omega_, g_;                   // weights, z^T M^-1 z, z^T M^-1 z_j
  LiftedMatrix M_inv_;
  Lifted active_;  // 1 for used coordinates (and the lifting one), else 0
  Vector mean_;
  Mat<N, N> basis_;     // V D: maps whitened y back to x - mean (dropped cols 0)
  Mat<N, N> rotation_;  // V (eigenvectors of the scatter)
  Vector thickness_;    // h_j for dropped directions (0 for used ones)
};

extern template class LownerJohnSolver<2>;
extern template class LownerJohnSolver<3>;
extern template class LownerJohnSolver<6>;

/// Allocating convenience form. Throws InvalidArgument naming "points" (empty) or
/// "points[i]" (non-finite coordinate), or the bad option field.
template <int N>
[[nodiscard]] LownerJohnResult<N> lowner_john_ellipsoid(std::span<const Vec<N>> points,
                                                        const LownerJohnOptions& options = {});
template <int N>
[[nodiscard]] LownerJohnResult<N> lowner_john_ellipsoid(const std::vector<Vec<N>>& points,
                                                        const LownerJohnOptions& options = {}) {
  return lowner_john_ellipsoid<N>(std::span<const Vec<N>>(points.data(), points.size()), options);
}

extern template LownerJohnResult<2> lowner_john_ellipsoid<2>(std::span<const Vec<2>>,
                                                             const LownerJohnOptions&);
extern template LownerJohnResult<3> lowner_john_ellipsoid<3>(std::span<const Vec<3>>,
                                                             const LownerJohnOptions&);
extern template LownerJohnResult<6> lowner_john_ellipsoid<6>(std::span<const Vec<6>>,
                                                             const LownerJohnOptions&);

}  // namespace safeteleop::geometry
