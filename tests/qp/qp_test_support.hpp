#pragma once
// Random problem generators shared by the qp/ tests (test-only, allocating).

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/problem.hpp"

namespace safeteleop::qp::testing {

inline double uniform(std::mt19937_64& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}
inline int uniform_int(std::mt19937_64& rng, int a, int b) {
  return std::uniform_int_distribution<int>(a, b)(rng);
}

inline MatX random_matrix(std::mt19937_64& rng, int r, int c) {
  MatX m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = uniform(rng, -1.0, 1.0);
  return m;
}

/// Random strictly convex QP, feasible by construction (bounds placed around A x0) unless
/// `allow_infeasible`; mixes equalities, two-sided/one-sided/zero-width rows and variable bounds.
inline DenseProblem random_feasible_qp(std::mt19937_64& rng, int n, int m_eq, int m, bool bounds,
                                       bool diagonal) {
  DenseProblem p;
  if (diagonal) {
    p.H = MatX::Zero(n, n);
    for (int i = 0; i < n; ++i) p.H(i, i) = std::pow(10.0, uniform(rng, -1.0, 2.0));
  } else {
    const MatX G = random_matrix(rng, n, n);
    p.H = G * G.transpose() + 0.1 * MatX::Identity(n, n);
  }
  p.f = 3.0 * random_matrix(rng, n, 1);
  const VecX x0 = random_matrix(rng, n, 1);
  p.A_eq = random_matrix(rng, m_eq, n);
  p.b_eq = p.A_eq * x0;
  p.A = random_matrix(rng, m, n);
  const VecX ax = p.A * x0;
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < m; ++i) {
    const int kind = uniform_int(rng, 0, 9);
    const double lo = ax[i] - uniform(rng, 0.0, 1.0);
    const double up = ax[i] + uniform(rng, 0.0, 1.0);
    if (kind == 0) {
      p.l[i] = p.u[i] = ax[i];
    } else if (kind <= 3) {
      p.l[i] = -kInfinity;
      p.u[i] = up;
    } else if (kind <= 5) {
      p.l[i] = lo;
      p.u[i] = kInfinity;
    } else {
      p.l[i] = lo;
      p.u[i] = up;
    }
  }
  if (bounds) {
    p.lb.resize(n);
    p.ub.resize(n);
    for (int i = 0; i < n; ++i) {
      const int kind = uniform_int(rng, 0, 4);
      p.lb[i] = kind == 1 ? -kInfinity : x0[i] - uniform(rng, 0.0, 0.8);
      p.ub[i] = kind == 2 ? kInfinity : x0[i] + uniform(rng, 0.0, 0.8);
    }
  }
  return p;
}

}  // namespace safeteleop::qp::testing

namespace safeteleop::qp::testing {

/// MPC-like chain problem of the benchmark family: double integrator (3.28) with sample time
/// ts, inputs in ±input_box, velocity rows ±vel_box at every stage, `halfspaces` random position
/// half-spaces per stage placed around a feasible braking plan, optional v[N] = 0 and falling weights.
inline LtiChainProblem random_chain_qp(std::mt19937_64& rng, int N, int halfspaces, bool terminal,
                                       bool falling_weights, double ts = 0.03) {
  LtiChainProblem p;
  p.horizon = N;
  p.nw = 3;
  p.ny = 6;
  p.Phi = MatX::Identity(6, 6);
  p.Phi.block(0, 3, 3, 3) = ts * Eigen::Matrix3d::Identity();
  p.Gamma = MatX::Zero(6, 3);
  p.Gamma.topRows(3) = 0.5 * ts * ts * Eigen::Matrix3d::Identity();
  p.Gamma.bottomRows(3) = ts * Eigen::Matrix3d::Identity();
  const Eigen::Vector3d in_box(2.0, 0.5, 2.0), vel_box(1.5, 0.5, 1.5);
  p.y0 = VecX::Zero(6);
  for (int j = 0; j < 3; ++j) {
    p.y0[j] = uniform(rng, -1.0, 1.0);
    p.y0[3 + j] = uniform(rng, -0.9, 0.9) * std::min(vel_box[j], 0.5 * in_box[j] * N * ts);
  }
  const int n = 3 * N;
  p.h.resize(n);
  p.f.resize(n);
  p.wl.resize(n);
  p.wu.resize(n);
  const Eigen::Vector3d u_h(uniform(rng, -3, 3), uniform(rng, -1, 1), uniform(rng, -3, 3));
  for (int k = 0; k < N; ++k) {
    const double weight = falling_weights ? 1000.0 - 999.0 * k / std::max(1, N - 1) : 1.0;
    for (int j = 0; j < 3; ++j) {
      p.h[3 * k + j] = 2.0 * weight;
      p.f[3 * k + j] = -2.0 * weight * (u_h[j] + 0.2 * uniform(rng, -1, 1));
      p.wl[3 * k + j] = -in_box[j];
      p.wu[3 * k + j] = in_box[j];
    }
  }
  // Feasible braking plan: constant deceleration to rest at N.
  const Eigen::Vector3d u_brake = -p.y0.tail<3>() / (N * ts);
  std::vector<VecX> y_plan(N + 1, VecX(6));
  y_plan[0] = p.y0;
  for (int k = 0; k < N; ++k) y_plan[k + 1] = p.Phi * y_plan[k] + p.Gamma * u_brake;
  const int rows = N * (3 + halfspaces) + (terminal ? 3 : 0);
  p.C = MatX::Zero(rows, 6);
  p.l.resize(rows);
  p.u.resize(rows);
  p.stage.resize(rows);
  int r = 0;
  for (int s = 1; s <= N; ++s) {
    for (int j = 0; j < 3; ++j, ++r) {
      p.C(r, 3 + j) = 1.0;
      p.l[r] = -vel_box[j];
      p.u[r] = vel_box[j];
      p.stage[r] = s;
    }
    for (int h = 0; h < halfspaces; ++h, ++r) {
      Eigen::Vector3d a(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -0.3, 0.3));
      a.normalize();
      p.C.block(r, 0, 1, 3) = a.transpose();
      p.l[r] = -kInfinity;
      p.u[r] = a.dot(y_plan[s].head<3>()) + uniform(rng, 0.0, 0.3);
      p.stage[r] = s;
    }
  }
  if (terminal) {
    for (int j = 0; j < 3; ++j, ++r) {
      p.C(r, 3 + j) = 1.0;
      p.l[r] = p.u[r] = 0.0;
      p.stage[r] = N;
    }
  }
  p.rows = r;
  return p;
}

// Oracle: enumerate every assignment (inactive / lower / upper / equality) of the rows, solve the
// equality-constrained QP of each, keep the best primal-feasible point. Exponential; n ≤ 4, m ≤ 6.
inline double brute_force(const DenseProblem& p, VecX* best_x) {
  const int n = static_cast<int>(p.H.rows()), m = static_cast<int>(p.A.rows()),
            me = static_cast<int>(p.A_eq.rows());
  double best = std::numeric_limits<double>::infinity();
  int combos = 1;
  for (int i = 0; i < m; ++i) combos *= 3;
  for (int code = 0; code < combos; ++code) {
    std::vector<int> rows, sides;
    int c = code;
    bool skip = false;
    for (int i = 0; i < m; ++i, c /= 3) {
      const int s = c % 3;
      if (s == 0) continue;
      const double b = s == 1 ? p.u[i] : p.l[i];
      if (std::abs(b) >= kInfinity) skip = true;
      rows.push_back(i);
      sides.push_back(s);
    }
    if (skip || static_cast<int>(rows.size()) + me > n) continue;
    const int k = static_cast<int>(rows.size()) + me;
    MatX K = MatX::Zero(n + k, n + k);
    VecX rhs = VecX::Zero(n + k);
    K.topLeftCorner(n, n) = p.H;
    rhs.head(n) = -p.f;
    for (int i = 0; i < me; ++i) {
      K.block(n + i, 0, 1, n) = p.A_eq.row(i);
      K.block(0, n + i, n, 1) = p.A_eq.row(i).transpose();
      rhs[n + i] = p.b_eq[i];
    }
    for (std::size_t j = 0; j < rows.size(); ++j) {
      K.block(n + me + j, 0, 1, n) = p.A.row(rows[j]);
      K.block(0, n + me + j, n, 1) = p.A.row(rows[j]).transpose();
      rhs[n + me + j] = sides[j] == 1 ? p.u[rows[j]] : p.l[rows[j]];
    }
    Eigen::FullPivLU<MatX> lu(K);
    if (lu.rank() < n + k) continue;
    const VecX x = lu.solve(rhs).head(n);
    bool feasible = true;
    for (int i = 0; i < m; ++i) {
      const double v = p.A.row(i).dot(x);
      if (v > p.u[i] + 1e-9 || v < p.l[i] - 1e-9) feasible = false;
    }
    for (int i = 0; i < me; ++i)
      if (std::abs(p.A_eq.row(i).dot(x) - p.b_eq[i]) > 1e-9) feasible = false;
    if (!feasible) continue;
    const double obj = objective(p, x);
    if (obj < best) {
      best = obj;
      *best_x = x;
    }
  }
  return best;
}

/// The same problem with the variable bounds as general rows (for brute_force, which enumerates rows).
inline DenseProblem bounds_as_rows(const DenseProblem& p) {
  DenseProblem q = p;
  const Eigen::Index n = p.H.rows(), m = p.A.rows();
  q.A.conservativeResize(m + n, n);
  q.l.conservativeResize(m + n);
  q.u.conservativeResize(m + n);
  q.A.bottomRows(n).setIdentity();
  q.l.tail(n) = p.lb;
  q.u.tail(n) = p.ub;
  q.lb.resize(0);
  q.ub.resize(0);
  return q;
}

/// Appends x_N >= x_0 + 10 m + the reach of the input box of random_chain_qp: infeasible.
inline void make_infeasible(LtiChainProblem& p) {
  p.C.conservativeResize(p.rows + 1, 6);
  p.l.conservativeResize(p.rows + 1);
  p.u.conservativeResize(p.rows + 1);
  p.stage.conservativeResize(p.rows + 1);
  p.C.row(p.rows).setZero();
  p.C(p.rows, 0) = 1.0;
  p.l[p.rows] = p.y0[0] + 10.0 + p.horizon * 0.03 * 2.0;
  p.u[p.rows] = kInfinity;
  p.stage[p.rows] = p.horizon;
  ++p.rows;
}

}  // namespace safeteleop::qp::testing
