#pragma once
// Problem data of the QP solvers. qp/ knows nothing of MPC or obstacles: it solves
//
//   min_x ½ xᵀ H x + fᵀ x   s.t.  A_eq x = b_eq,   l ≤ A x ≤ u,   lb ≤ x ≤ ub
//
// with H symmetric positive definite. Bounds with |value| >= kInfinity are absent;
// l_i = u_i makes row i an equality.

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"

namespace safeteleop::qp {

/// Bounds at or beyond ±kInfinity are treated as infinite (the JSON format's ±1e30).
inline constexpr double kInfinity = 1e30;

/// General dense problem. Empty A_eq/A/lb/ub mean "none of those constraints".
struct DenseProblem {
  MatX H;     ///< n x n, symmetric positive definite
  VecX f;     ///< n
  MatX A_eq;  ///< m_eq x n
  VecX b_eq;  ///< m_eq
  MatX A;     ///< m x n
  VecX l;     ///< m
  VecX u;     ///< m
  VecX lb;    ///< n or empty: variable bounds (cheap path)
  VecX ub;    ///< n or empty
};

/// Structured problem whose general constraints act on the states of a linear time-invariant
/// chain driven by the decision variables (a condensed LTI system, e.g. an integrator chain):
///
///   x = [w_0; …; w_{N-1}],  w_k ∈ R^{nw}
///   y_0 given,  y_{k+1} = Φ y_k + Γ w_k   (y ∈ R^{ny}, k = 0 … N-1)
///   H = diag(h) (h > 0),  linear term f
///   wl ≤ x ≤ wu                                  (variable bounds)
///   l_i ≤ c_iᵀ y_{stage_i} ≤ u_i,  i = 0 … m-1,  1 ≤ stage_i ≤ N   (stage rows)
///
/// Every stage row is a row of the dense matrix A = C_stage * (prefix-sum operator), but
/// evaluating all rows costs O(N ny² + m ny) by simulating the chain, not O(m N nw).
/// Rows are stored in preallocated matrices; only the first `rows` entries are used, so a
/// problem can be refilled each cycle without allocation.
struct LtiChainProblem {
  int horizon = 0;        ///< N
  int nw = 0;             ///< decision variables per stage
  int ny = 0;             ///< chain state dimension
  MatX Phi;               ///< ny x ny
  MatX Gamma;             ///< ny x nw
  VecX y0;                ///< ny
  VecX h;                 ///< N*nw, diagonal of H (> 0)
  VecX f;                 ///< N*nw
  VecX wl;                ///< N*nw, lower variable bounds (-kInfinity for none)
  VecX wu;                ///< N*nw, upper variable bounds (+kInfinity for none)
  int rows = 0;           ///< number of stage rows in use (<= C.rows())
  MatX C;                 ///< capacity x ny, row i is c_iᵀ
  VecX l;                 ///< capacity
  VecX u;                 ///< capacity
  Eigen::VectorXi stage;  ///< capacity, values in 1..N
};

}  // namespace safeteleop::qp
