#pragma once
// Outer ellipsoids of Minkowski sums of ellipsoids (6.23)-(6.29), (7.23)-(7.25) and the discrete form of
// (B.22).
//
// Every member of the family
//     Q(p) = (sum_i p_i) (sum_i Q_i / p_i),   p_i > 0                                   (B.19)/(B.22)
// is an outer ellipsoid of E(0,Q_1) (+) ... (+) E(0,Q_m): by Cauchy-Schwarz its support function
// satisfies h(l)^2 = (sum p_i)(sum l'Q_i l / p_i) >= (sum sqrt(l'Q_i l))^2, with equality in the directions
// where sqrt(l'Q_i l) is proportional to p_i. For two summands, p = (1, 1/beta) gives (6.24):
//     Q = (1 + 1/beta) Q_1 + (1 + beta) Q_2.
// Containment therefore never depends on convergence: any parameter the iteration stops at is sound.
//
// Parameter choices (MinkowskiCriterion):
//  - kVolume: the volume-minimal member. Two summands: the stationarity condition of log det Q(beta),
//    which is exactly the fixed point (6.27) (eigenvalues of Q_1^-1 Q_2; the text's Q_ub^-1 Q_vb is read
//    Q_ub^-1 Q_ud), solved by safeguarded Newton in log(beta) on the generalised eigenvalues
//    mu_i of (Q_1, Q_1 + Q_2) -- this needs Q_1 + Q_2 > 0 only, so a flat summand (B_d Q_u B_d^T, rank 3
//    in R^6) needs no regularisation; if Q_1 + Q_2 is singular the problem is solved exactly on its range.
//    Many summands: the fixed point p_i = sqrt(tr(Q(p)^-1 Q_i)) of (B.22) (pseudo-inverse if singular),
//    stopped on relative volume change < tolerance (Algorithm 2's rule); the smallest-volume iterate
//    is returned.
//  - kTrace: the trace-minimal member, closed form p_i = sqrt(tr Q_i) (beta = sqrt(tr Q_1 / tr Q_2)).
//
// Point summands (Q_i = 0) are exact shifts and are dropped from the shape computation; one remaining
// summand is returned exactly. MinkowskiOptions::regularisation = eps > 0 reproduces the thesis's
// (6.28)-(6.29) (eps^2 I added to every non-point summand); the default 0 does not need it.
//
// All functions are noexcept and allocation-free (fixed-size Eigen types, spans of caller storage).
// They never return NaN: non-finite input gives MinkowskiStatus::kNonFiniteInput and a zero shape.

#include <span>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"

namespace safeteleop::geometry {

enum class MinkowskiCriterion { kVolume, kTrace };

struct MinkowskiOptions {
  MinkowskiCriterion criterion = MinkowskiCriterion::kVolume;
  double tolerance = 1e-12;   ///< relative change of volume (many) / of the Newton step in log beta (two)
  int max_iterations = 200;   ///< iteration cap of the fixed point / Newton
  double regularisation = 0;  ///< eps of (6.28)-(6.29); 0 = exact handling of degenerate shapes

  /// Throws InvalidArgument naming the field (tolerance > 0 finite, max_iterations >= 1,
  /// regularisation >= 0 finite).
  void validate() const;
};

enum class MinkowskiStatus {
  kConverged,       ///< parameter iteration met the tolerance (or closed form)
  kExact,           ///< at most one non-point summand: the sum is an ellipsoid, returned exactly
  kMaxIterations,   ///< iteration cap reached; the result is still an outer ellipsoid (best iterate)
  kNonFiniteInput,  ///< a centre or shape was not finite; output is E(0, 0)
};

struct MinkowskiInfo {
  MinkowskiStatus status = MinkowskiStatus::kExact;
  int iterations = 0;
  /// Two summands: beta of (6.24) (0 if not applicable). Many summands: unused (0).
  double beta = 0.0;
  /// Rank of sum_i Q_i used (dimension of the subspace the sum spans).
  int rank = 0;
};

template <int N>
struct MinkowskiResult {
  Ellipsoid<N> ellipsoid;
  MinkowskiInfo info;
};

/// (6.24)/(7.24) for a given beta > 0: (1 + 1/beta) Q_1 + (1 + beta) Q_2.
template <int N>
[[nodiscard]] Mat<N, N> minkowski_shape(const Mat<N, N>& Q1, const Mat<N, N>& Q2, double beta) noexcept {
  return (1.0 + 1.0 / beta) * Q1 + (1.0 + beta) * Q2;
}

/// Outer ellipsoid of E1 (+) E2: centre q1 + q2 (6.23)/(7.23), shape (6.24) with beta chosen by the
/// criterion. Precondition: shapes symmetric PSD (as Ellipsoid guarantees).
template <int N>
[[nodiscard]] MinkowskiResult<N> minkowski_sum(const Ellipsoid<N>& e1, const Ellipsoid<N>& e2,
                                               const MinkowskiOptions& options = {}) noexcept;

/// Outer ellipsoid of E_1 (+) ... (+) E_m (discrete form of (B.22)); m = 0 gives the point {0}.
template <int N>
[[nodiscard]] MinkowskiResult<N> minkowski_sum(std::span<const Ellipsoid<N>> summands,
                                               const MinkowskiOptions& options = {}) noexcept;

/// Shape-only form of the above for centred summands E(0, shapes[i]) (used by the reach-set code,
/// where the summands are integrals of shapes rather than ellipsoids with centres).
template <int N>
[[nodiscard]] MinkowskiInfo minkowski_sum_shape(std::span<const Mat<N, N>> shapes,
                                                const MinkowskiOptions& options,
                                                Mat<N, N>& shape_out) noexcept;

extern template MinkowskiResult<2> minkowski_sum<2>(const Ellipsoid<2>&, const Ellipsoid<2>&,
                                                    const MinkowskiOptions&) noexcept;
extern template MinkowskiResult<3> minkowski_sum<3>(const Ellipsoid<3>&, const Ellipsoid<3>&,
                                                    const MinkowskiOptions&) noexcept;
extern template MinkowskiResult<6> minkowski_sum<6>(const Ellipsoid<6>&, const Ellipsoid<6>&,
                                                    const MinkowskiOptions&) noexcept;
extern template MinkowskiResult<2> minkowski_sum<2>(std::span<const Ellipsoid<2>>,
                                                    const MinkowskiOptions&) noexcept;
extern template MinkowskiResult<3> minkowski_sum<3>(std::span<const Ellipsoid<3>>,
                                                    const MinkowskiOptions&) noexcept;
extern template MinkowskiResult<6> minkowski_sum<6>(std::span<const Ellipsoid<6>>,
                                                    const MinkowskiOptions&) noexcept;
extern template MinkowskiInfo minkowski_sum_shape<2>(std::span<const Mat<2, 2>>, const MinkowskiOptions&,
                                                     Mat<2, 2>&) noexcept;
extern template MinkowskiInfo minkowski_sum_shape<3>(std::span<const Mat<3, 3>>, const MinkowskiOptions&,
                                                     Mat<3, 3>&) noexcept;
extern template MinkowskiInfo minkowski_sum_shape<6>(std::span<const Mat<6, 6>>, const MinkowskiOptions&,
                                                     Mat<6, 6>&) noexcept;

}  // namespace safeteleop::geometry
