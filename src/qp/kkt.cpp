#include "safeteleop/qp/kkt.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "safeteleop/core/error.hpp"

namespace safeteleop::qp {
namespace {

bool finite_bound(double v) { return std::isfinite(v) && std::abs(v) < kInfinity; }

void check_sizes(const DenseProblem& p, const VecX& x, const VecX& y_eq, const VecX& y, const VecX& y_b) {
  const auto n = p.H.rows();
  require(p.H.cols() == n && p.f.size() == n, "problem.H/f", "inconsistent sizes", n);
  require(x.size() == n, "x", "size must equal n", x.size());
  require(y_eq.size() == p.A_eq.rows(), "y_eq", "size must equal m_eq", y_eq.size());
  require(y.size() == p.A.rows(), "y", "size must equal m", y.size());
  require(y_b.size() == 0 || y_b.size() == n, "y_bounds", "size must be 0 or n", y_b.size());
  require(p.lb.size() == 0 || p.lb.size() == n, "problem.lb", "size must be 0 or n", p.lb.size());
  require(p.ub.size() == 0 || p.ub.size() == n, "problem.ub", "size must be 0 or n", p.ub.size());
}

VecX adjoint(const DenseProblem& p, const VecX& y_eq, const VecX& y, const VecX& y_b) {
  VecX g = VecX::Zero(p.H.rows());
  if (y_eq.size() > 0) g += p.A_eq.transpose() * y_eq;
  if (y.size() > 0) g += p.A.transpose() * y;
  if (y_b.size() > 0) g += y_b;
  return g;
}

}  // namespace

double objective(const DenseProblem& p, const VecX& x) { return 0.5 * x.dot(p.H * x) + p.f.dot(x); }

KktResiduals kkt_residuals(const DenseProblem& p, const VecX& x, const VecX& y_eq, const VecX& y,
                           const VecX& y_b) {
  check_sizes(p, x, y_eq, y, y_b);
  const auto n = x.size();
  KktResiduals r;
  const VecX Hx = p.H * x;
  const VecX g = adjoint(p, y_eq, y, y_b);
  const double y_scale =
      std::max({1.0, y_eq.size() ? y_eq.cwiseAbs().maxCoeff() : 0.0, y.size() ? y.cwiseAbs().maxCoeff() : 0.0,
                y_b.size() ? y_b.cwiseAbs().maxCoeff() : 0.0});
  const double obj_scale =
      std::max(1.0, x.cwiseAbs().maxCoeff() * std::max(Hx.cwiseAbs().maxCoeff(), p.f.cwiseAbs().maxCoeff()));
  r.stationarity =
      (Hx + p.f + g).cwiseAbs().maxCoeff() /
      std::max({1.0, Hx.cwiseAbs().maxCoeff(), p.f.cwiseAbs().maxCoeff(), g.cwiseAbs().maxCoeff()});

  auto side = [&](double value, double lo, double up, double mult, double norm) {
    const double nrm = norm > 0.0 ? norm : 1.0;
    const bool has_lo = finite_bound(lo), has_up = finite_bound(up);
    double viol = 0.0;
    if (has_up) viol = std::max(viol, (value - up) / nrm);
    if (has_lo) viol = std::max(viol, (lo - value) / nrm);
    r.primal = std::max(r.primal, viol);
    if (mult > 0.0) {
      if (!has_up) {
        r.dual = std::max(r.dual, mult / y_scale);
      } else {
        r.complementarity = std::max(r.complementarity, mult * std::abs(up - value) / obj_scale);
      }
    } else if (mult < 0.0) {
      if (!has_lo) {
        r.dual = std::max(r.dual, -mult / y_scale);
      } else {
        r.complementarity = std::max(r.complementarity, -mult * std::abs(value - lo) / obj_scale);
      }
    }
  };
  for (Eigen::Index i = 0; i < p.A_eq.rows(); ++i) {
    const double v = p.A_eq.row(i).dot(x);
    const double nrm = p.A_eq.row(i).norm();
    r.primal = std::max(r.primal, std::abs(v - p.b_eq[i]) / (nrm > 0.0 ? nrm : 1.0));
  }
  for (Eigen::Index i = 0; i < p.A.rows(); ++i)
    side(p.A.row(i).dot(x), p.l[i], p.u[i], y[i], p.A.row(i).norm());
  if (p.lb.size() == n || p.ub.size() == n) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const double lo = p.lb.size() == n ? p.lb[i] : -kInfinity;
      const double up = p.ub.size() == n ? p.ub[i] : kInfinity;
      side(x[i], lo, up, y_b.size() == n ? y_b[i] : 0.0, 1.0);
    }
  } else if (y_b.size() == n) {
    for (Eigen::Index i = 0; i < n; ++i) r.dual = std::max(r.dual, std::abs(y_b[i]) / y_scale);
  }
  return r;
}

FarkasCheck farkas_check(const DenseProblem& p, const VecX& y_eq, const VecX& y, const VecX& y_b) {
  check_sizes(p, VecX::Zero(p.H.rows()), y_eq, y, y_b);
  const auto n = p.H.rows();
  FarkasCheck c;
  const double y_inf =
      std::max({y_eq.size() ? y_eq.cwiseAbs().maxCoeff() : 0.0, y.size() ? y.cwiseAbs().maxCoeff() : 0.0,
                y_b.size() ? y_b.cwiseAbs().maxCoeff() : 0.0});
  if (!(y_inf > 0.0)) {
    c.residual = 0.0;
    c.support = 0.0;
    return c;
  }
  double max_norm = 1.0;
  double max_bound = 1.0;
  for (Eigen::Index i = 0; i < p.A_eq.rows(); ++i) {
    max_norm = std::max(max_norm, p.A_eq.row(i).norm());
    max_bound = std::max(max_bound, std::abs(p.b_eq[i]));
  }
  for (Eigen::Index i = 0; i < p.A.rows(); ++i) max_norm = std::max(max_norm, p.A.row(i).norm());
  c.residual = adjoint(p, y_eq, y, y_b).cwiseAbs().maxCoeff() / (y_inf * max_norm);
  double support = 0.0;
  bool unbounded = false;
  auto add = [&](double mult, double lo, double up) {
    if (mult > 0.0) {
      if (!finite_bound(up))
        unbounded = true;
      else {
        support += mult * up;
        max_bound = std::max(max_bound, std::abs(up));
      }
    } else if (mult < 0.0) {
      if (!finite_bound(lo))
        unbounded = true;
      else {
        support += mult * lo;
        max_bound = std::max(max_bound, std::abs(lo));
      }
    }
  };
  for (Eigen::Index i = 0; i < p.A_eq.rows(); ++i) support += y_eq[i] * p.b_eq[i];
  for (Eigen::Index i = 0; i < p.A.rows(); ++i) add(y[i], p.l[i], p.u[i]);
  if (y_b.size() == n) {
    for (Eigen::Index i = 0; i < n; ++i)
      add(y_b[i], p.lb.size() == n ? p.lb[i] : -kInfinity, p.ub.size() == n ? p.ub[i] : kInfinity);
  }
  c.support = unbounded ? std::numeric_limits<double>::infinity() : support / (y_inf * max_bound);
  return c;
}

DenseProblem to_dense(const LtiChainProblem& p) {
  const int N = p.horizon, nw = p.nw, ny = p.ny, n = N * nw;
  require(N > 0 && nw > 0 && ny > 0, "problem.horizon/nw/ny", "must be positive", N);
  require(p.Phi.rows() == ny && p.Phi.cols() == ny, "problem.Phi", "must be ny x ny", p.Phi.rows());
  require(p.Gamma.rows() == ny && p.Gamma.cols() == nw, "problem.Gamma", "must be ny x nw", p.Gamma.rows());
  require(p.y0.size() == ny, "problem.y0", "size must be ny", p.y0.size());
  require(p.h.size() == n && p.f.size() == n && p.wl.size() == n && p.wu.size() == n, "problem.h/f/wl/wu",
          "size must be N*nw", p.h.size());
  require(p.rows >= 0 && p.rows <= p.C.rows() && p.C.cols() == ny && p.l.size() >= p.rows &&
              p.u.size() >= p.rows && p.stage.size() >= p.rows,
          "problem.rows", "exceeds the row storage", p.rows);
  // Stage responses to unit inputs: S[s] (ny x n) = ∂y_s/∂x, free response y_s^0 = Φ^s y0.
  std::vector<MatX> S(N + 1, MatX::Zero(ny, n));
  std::vector<VecX> y_free(N + 1, VecX::Zero(ny));
  y_free[0] = p.y0;
  for (int s = 1; s <= N; ++s) {
    S[s] = p.Phi * S[s - 1];
    S[s].block(0, (s - 1) * nw, ny, nw) += p.Gamma;
    y_free[s] = p.Phi * y_free[s - 1];
  }
  DenseProblem d;
  d.H = p.h.asDiagonal();
  d.f = p.f;
  d.A_eq.resize(0, n);
  d.b_eq.resize(0);
  d.A.resize(p.rows, n);
  d.l.resize(p.rows);
  d.u.resize(p.rows);
  for (int i = 0; i < p.rows; ++i) {
    const int s = p.stage[i];
    require(s >= 1 && s <= N, "problem.stage", "must be in 1..N", s);
    d.A.row(i) = p.C.row(i) * S[s];
    const double off = p.C.row(i).dot(y_free[s]);
    d.l[i] = p.l[i] <= -kInfinity ? -kInfinity : p.l[i] - off;
    d.u[i] = p.u[i] >= kInfinity ? kInfinity : p.u[i] - off;
  }
  d.lb = p.wl;
  d.ub = p.wu;
  return d;
}

}  // namespace safeteleop::qp
