// Tests of the tiny exact min-norm QP solver (4.24)/(5.8) against independent oracles:
// brute-force enumeration of active sets, analytic distances to boxes, Farkas certificates.

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "alloc_counter.hpp"
#include "safeteleop/qp/min_norm.hpp"

namespace st = safeteleop;
namespace qp = safeteleop::qp;

namespace {

template <int D>
using RowsD = Eigen::Matrix<double, Eigen::Dynamic, D>;

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

template <int D>
st::Vec<D> random_vec(std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> n(0.0, scale);
  st::Vec<D> v;
  for (int i = 0; i < D; ++i) v(i) = n(rng);
  return v;
}

// Brute force: try every subset S of at most D rows as the active set; the unique optimum is the
// one whose equality-constrained projection is primal feasible with λ ≥ 0.
template <int D>
std::optional<st::Vec<D>> brute_force(const RowsD<D>& G, const st::VecX& h, const st::Vec<D>& a0) {
  const int m = static_cast<int>(G.rows());
  std::optional<st::Vec<D>> best;
  double best_value = std::numeric_limits<double>::infinity();
  std::vector<int> subset;
  const auto check = [&](const std::vector<int>& S) {
    const int k = static_cast<int>(S.size());
    st::Vec<D> a = a0;
    Eigen::VectorXd lambda;
    if (k > 0) {
      Eigen::MatrixXd GS(k, D);
      Eigen::VectorXd hS(k);
      for (int i = 0; i < k; ++i) {
        GS.row(i) = G.row(S[i]);
        hS(i) = h(S[i]);
      }
      Eigen::FullPivLU<Eigen::MatrixXd> lu(GS * GS.transpose());
      lu.setThreshold(1e-10);
      if (lu.rank() < k) return;
      lambda = lu.solve(GS * a0 - hS);
      if (lambda.minCoeff() < -1e-9) return;
      a = a0 - GS.transpose() * lambda;
    }
    const double scale = 1.0 + a.norm();
    for (int i = 0; i < m; ++i) {
      if (G.row(i).dot(a) - h(i) > 1e-9 * (scale * G.row(i).norm() + std::abs(h(i)))) return;
    }
    const double value = (a - a0).squaredNorm();
    if (value < best_value) {
      best_value = value;
      best = a;
    }
  };
  // Enumerate subsets of size 0..min(D, m) by bitmask (m is small in these tests).
  for (std::uint32_t mask = 0; mask < (1u << m); ++mask) {
    if (std::popcount(mask) > D) continue;
    subset.clear();
    for (int i = 0; i < m; ++i) {
      if (mask & (1u << i)) subset.push_back(i);
    }
    check(subset);
  }
  return best;
}

// Independent KKT check of a kSolved answer: primal feasibility, λ ≥ 0, complementarity,
// stationarity a − a0 + Gᵀλ = 0.
template <int D>
void expect_kkt(const RowsD<D>& G, const st::VecX& h, const st::Vec<D>& a0, const qp::MinNormResult<D>& res) {
  const double scale = 1.0 + res.a.norm() + a0.norm();
  for (int i = 0; i < G.rows(); ++i) {
    EXPECT_LE(G.row(i).dot(res.a) - h(i), 1e-9 * (scale * G.row(i).norm() + std::abs(h(i)))) << "row " << i;
  }
  st::Vec<D> grad = res.a - a0;
  for (int j = 0; j < res.active_count; ++j) {
    const int i = res.active[j];
    const double lambda = res.multipliers[j];
    EXPECT_GE(lambda, 0.0);
    EXPECT_NEAR(lambda * (G.row(i).dot(res.a) - h(i)), 0.0, 1e-9 * scale * (1.0 + lambda));
    grad += lambda * G.row(i).transpose();
  }
  EXPECT_LE(grad.norm(), 1e-9 * scale);
}

// Verified Farkas certificate: y ≥ 0, Gᵀy = 0, hᵀy < 0.
template <int D>
void expect_farkas(const RowsD<D>& G, const st::VecX& h, const qp::MinNormResult<D>& res) {
  ASSERT_GT(res.active_count, 0);
  st::Vec<D> Gty = st::Vec<D>::Zero();
  double hty = 0.0;
  double ysum = 0.0;
  double gscale = 0.0;
  for (int j = 0; j < res.active_count; ++j) {
    const int i = res.active[j];
    const double y = res.multipliers[j];
    EXPECT_GE(y, 0.0);
    Gty += y * G.row(i).transpose();
    hty += y * h(i);
    ysum += y;
    gscale += y * G.row(i).norm();
  }
  EXPECT_LE(Gty.norm(), 1e-9 * gscale);
  EXPECT_LT(hty, 0.0);
  EXPECT_GT(ysum, 0.0);
}

template <int D>
void random_against_brute_force(std::uint64_t seed, int instances, int max_rows) {
  std::mt19937_64 rng(seed);
  int solved = 0;
  int infeasible = 0;
  for (int t = 0; t < instances; ++t) {
    const int m = 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(max_rows));
    RowsD<D> G(m, D);
    for (int i = 0; i < m; ++i) G.row(i) = random_vec<D>(rng).transpose();
    const st::Vec<D> a_feasible = random_vec<D>(rng);
    st::VecX h = G * a_feasible;
    for (int i = 0; i < m; ++i) h(i) += uniform(rng, -0.3 * D, 1.0);  // negative slack can make it infeasible
    const st::Vec<D> a0 = random_vec<D>(rng, 2.0);

    const qp::MinNormResult<D> res = qp::solve_min_norm<D>(G, h, a0);
    const auto oracle = brute_force<D>(G, h, a0);
    if (oracle) {
      ASSERT_EQ(res.status, qp::MinNormStatus::kSolved) << "instance " << t;
      EXPECT_LE((res.a - *oracle).norm(), 1e-8 * (1.0 + oracle->norm())) << "instance " << t;
      expect_kkt<D>(G, h, a0, res);
      ++solved;
    } else {
      ASSERT_EQ(res.status, qp::MinNormStatus::kInfeasible) << "instance " << t;
      expect_farkas<D>(G, h, res);
      ++infeasible;
    }
  }
  // The generator must exercise both outcomes.
  EXPECT_GT(solved, instances / 10);
  EXPECT_GT(infeasible, instances / 40);
}

// Vertices of the box c + R diag(half) [±1]^D (columns).
template <int D>
Eigen::Matrix<double, D, Eigen::Dynamic> box_vertices(const st::Vec<D>& c, const st::Mat<D>& R,
                                                      const st::Vec<D>& half) {
  Eigen::Matrix<double, D, Eigen::Dynamic> V(D, 1 << D);
  for (int k = 0; k < (1 << D); ++k) {
    st::Vec<D> s;
    for (int i = 0; i < D; ++i) s(i) = (k & (1 << i)) ? half(i) : -half(i);
    V.col(k) = c + R * s;
  }
  return V;
}

template <int D>
st::Mat<D> random_rotation(std::mt19937_64& rng) {
  st::Mat<D> M;
  for (int j = 0; j < D; ++j) M.col(j) = random_vec<D>(rng);
  Eigen::HouseholderQR<st::Mat<D>> qr(M);
  return qr.householderQ();
}

// (4.24) on boxes: 1/‖a‖ equals the analytic point-to-box distance, the plane passes through the
// nearest point, η = −max aᵀv = 1 − aᵀp, infeasible exactly when the point is inside.
template <int D>
void svm_against_box_distance(std::uint64_t seed, int instances) {
  std::mt19937_64 rng(seed);
  int inside = 0;
  for (int t = 0; t < instances; ++t) {
    const st::Vec<D> c = random_vec<D>(rng);
    const st::Mat<D> R = random_rotation<D>(rng);
    st::Vec<D> half;
    for (int i = 0; i < D; ++i) half(i) = uniform(rng, 0.1, 1.0);
    const auto V = box_vertices<D>(c, R, half);
    const st::Vec<D> p = c + random_vec<D>(rng, 1.0);
    const st::Vec<D> local = R.transpose() * (p - c);
    const st::Vec<D> nearest_local = local.cwiseMax(-half).cwiseMin(half);
    const double distance = (local - nearest_local).norm();
    const bool is_inside = (local.cwiseAbs() - half).maxCoeff() < 0.0;
    const auto plane = qp::svm_separating_plane<D>(p, V);
    if (is_inside) {
      ++inside;
      EXPECT_EQ(plane.status, qp::MinNormStatus::kInfeasible) << "instance " << t;
      continue;
    }
    if (distance < 1e-6) continue;  // grazing: conditioning, covered by the degenerate tests
    ASSERT_EQ(plane.status, qp::MinNormStatus::kSolved) << "instance " << t;
    EXPECT_NEAR(1.0 / plane.a.norm(), distance, 1e-9 * (1.0 + distance));
    EXPECT_NEAR(plane.a.dot(p) + plane.eta, 1.0, 1e-9);
    double max_side = -1e300;
    for (int j = 0; j < V.cols(); ++j) max_side = std::max(max_side, plane.a.dot(V.col(j)) + plane.eta);
    EXPECT_NEAR(max_side, 0.0, 1e-9);
    const st::Vec<D> nearest = c + R * nearest_local;
    EXPECT_NEAR(plane.a.dot(nearest) + plane.eta, 0.0, 1e-8);
    // a* = (p − x*)/‖p − x*‖²
    EXPECT_LE((plane.a - (p - nearest) / (distance * distance)).norm(), 1e-8 * plane.a.norm());
  }
  EXPECT_GT(inside, 0);
  EXPECT_LT(inside, instances);
}

}  // namespace

TEST(MinNorm, AgreesWithBruteForceOnRandomInstances2D) { random_against_brute_force<2>(11, 4000, 8); }
TEST(MinNorm, AgreesWithBruteForceOnRandomInstances3D) { random_against_brute_force<3>(12, 4000, 10); }
TEST(MinNorm, AgreesWithBruteForceOnRandomInstances6D) { random_against_brute_force<6>(13, 3000, 10); }

TEST(MinNorm, SvmPlaneMatchesAnalyticBoxDistance3D) { svm_against_box_distance<3>(21, 3000); }
TEST(MinNorm, SvmPlaneMatchesAnalyticBoxDistance6D) { svm_against_box_distance<6>(22, 500); }

TEST(MinNorm, SvmPlaneAgreesWithBruteForceOnRandomPolytopes) {
  std::mt19937_64 rng(31);
  for (int t = 0; t < 2000; ++t) {
    const int n = 1 + static_cast<int>(rng() % 9);
    Eigen::Matrix<double, 3, Eigen::Dynamic> V(3, n);
    for (int j = 0; j < n; ++j) V.col(j) = random_vec<3>(rng);
    const st::Vec3 p = random_vec<3>(rng, 1.5);
    RowsD<3> G(n, 3);
    for (int j = 0; j < n; ++j) G.row(j) = -(p - V.col(j)).transpose();
    const st::VecX h = st::VecX::Constant(n, -1.0);
    const auto oracle = brute_force<3>(G, h, st::Vec3::Zero());
    const auto plane = qp::svm_separating_plane<3>(p, V);
    if (oracle) {
      ASSERT_EQ(plane.status, qp::MinNormStatus::kSolved);
      EXPECT_LE((plane.a - *oracle).norm(), 1e-8 * (1.0 + oracle->norm()));
      EXPECT_NEAR(plane.eta, 1.0 - plane.a.dot(p), 1e-8 * (1.0 + plane.a.norm() * p.norm()));
    } else {
      EXPECT_EQ(plane.status, qp::MinNormStatus::kInfeasible);
    }
  }
}

TEST(MinNorm, ReachPlaneAnalyticAndBruteForce) {
  // Box x ∈ [2, 3]: the plane farthest from the origin keeping the origin and the target safe is
  // x = 2, i.e. a = (−1/2, 0, 0), η = 1.
  const auto V = box_vertices<3>(st::Vec3(2.5, 0.0, 0.0), st::Mat3::Identity(), st::Vec3(0.5, 1.0, 1.0));
  const auto plane = qp::reach_separating_plane<3>(st::Vec3(-0.3, 0.2, 0.1), V);
  ASSERT_EQ(plane.status, qp::MinNormStatus::kSolved);
  EXPECT_LE((plane.a - st::Vec3(-0.5, 0.0, 0.0)).norm(), 1e-12);
  EXPECT_EQ(plane.eta, 1.0);
  // Target behind the box: no plane separates origin and target from it.
  EXPECT_EQ(qp::reach_separating_plane<3>(st::Vec3(5.0, 0.0, 0.0), V).status, qp::MinNormStatus::kInfeasible);
  // Origin inside the box.
  const auto V0 = box_vertices<3>(st::Vec3(0.2, 0.0, 0.0), st::Mat3::Identity(), st::Vec3(0.5, 0.5, 0.5));
  EXPECT_EQ(qp::reach_separating_plane<3>(st::Vec3(2.0, 0.0, 0.0), V0).status,
            qp::MinNormStatus::kInfeasible);

  std::mt19937_64 rng(41);
  for (int t = 0; t < 1000; ++t) {
    const int n = 1 + static_cast<int>(rng() % 8);
    Eigen::Matrix<double, 6, Eigen::Dynamic> W(6, n);
    for (int j = 0; j < n; ++j) W.col(j) = random_vec<6>(rng) + st::Vec<6>::Constant(1.0);
    const st::Vec<6> y_t = random_vec<6>(rng);
    RowsD<6> G(n + 1, 6);
    st::VecX h(n + 1);
    G.row(0) = -y_t.transpose();
    h(0) = 1.0;
    for (int j = 0; j < n; ++j) {
      G.row(j + 1) = W.col(j).transpose();
      h(j + 1) = -1.0;
    }
    const auto oracle = brute_force<6>(G, h, st::Vec<6>::Zero());
    const auto res = qp::reach_separating_plane<6>(y_t, W);
    if (oracle) {
      ASSERT_EQ(res.status, qp::MinNormStatus::kSolved);
      EXPECT_LE((res.a - *oracle).norm(), 1e-8 * (1.0 + oracle->norm()));
    } else {
      EXPECT_EQ(res.status, qp::MinNormStatus::kInfeasible);
    }
  }
}

TEST(MinNorm, DegenerateVertexSetsAreHandled) {
  // Duplicated vertices (each of a unit cube's vertices three times, interleaved).
  const auto cube = box_vertices<3>(st::Vec3::Zero(), st::Mat3::Identity(), st::Vec3::Constant(0.5));
  Eigen::Matrix<double, 3, Eigen::Dynamic> dup(3, 24);
  for (int r = 0; r < 3; ++r) {
    for (int j = 0; j < 8; ++j) dup.col(r * 8 + (j * 3 + r) % 8) = cube.col(j);
  }
  const st::Vec3 p(2.0, 0.0, 0.0);
  const auto plane = qp::svm_separating_plane<3>(p, dup);
  ASSERT_EQ(plane.status, qp::MinNormStatus::kSolved);
  EXPECT_LE((plane.a - st::Vec3(1.0 / 1.5, 0.0, 0.0)).norm(), 1e-12);  // distance 1.5 to the face x = 0.5
  EXPECT_NEAR(plane.eta, -0.5 / 1.5, 1e-12);

  // Point straight above a face: four coplanar nearest vertices, the answer is the face normal.
  const auto above = qp::svm_separating_plane<3>(st::Vec3(0.0, 0.0, 1.25), cube);
  ASSERT_EQ(above.status, qp::MinNormStatus::kSolved);
  EXPECT_LE((above.a - st::Vec3(0.0, 0.0, 1.0 / 0.75)).norm(), 1e-12);

  // Coplanar vertex set (a flat square) and a point in its plane, outside it: nearest point on an edge.
  Eigen::Matrix<double, 3, Eigen::Dynamic> square(3, 4);
  square << 0, 1, 1, 0, 0, 0, 1, 1, 0, 0, 0, 0;
  const auto side = qp::svm_separating_plane<3>(st::Vec3(0.5, -2.0, 0.0), square);
  ASSERT_EQ(side.status, qp::MinNormStatus::kSolved);
  EXPECT_LE((side.a - st::Vec3(0.0, -0.5, 0.0)).norm(), 1e-12);
  // A point inside the flat square (on the boundary of its 3-D hull) cannot be separated strictly.
  EXPECT_EQ(qp::svm_separating_plane<3>(st::Vec3(0.5, 0.5, 0.0), square).status,
            qp::MinNormStatus::kInfeasible);
  // Point on a vertex, on an edge, on a face of the cube: infeasible.
  EXPECT_EQ(qp::svm_separating_plane<3>(st::Vec3(0.5, 0.5, 0.5), cube).status,
            qp::MinNormStatus::kInfeasible);
  EXPECT_EQ(qp::svm_separating_plane<3>(st::Vec3(0.5, 0.5, 0.0), cube).status,
            qp::MinNormStatus::kInfeasible);
  EXPECT_EQ(qp::svm_separating_plane<3>(st::Vec3(0.5, 0.1, 0.2), cube).status,
            qp::MinNormStatus::kInfeasible);
  // Colinear vertices: the nearest point is an interior point of the segment.
  Eigen::Matrix<double, 3, Eigen::Dynamic> line(3, 3);
  line << -1, 0, 1, 0, 0, 0, 0, 0, 0;
  const auto off_line = qp::svm_separating_plane<3>(st::Vec3(0.25, 0.0, 2.0), line);
  ASSERT_EQ(off_line.status, qp::MinNormStatus::kSolved);
  EXPECT_LE((off_line.a - st::Vec3(0.0, 0.0, 0.5)).norm(), 1e-12);

  // General form: many copies of the same row, plus linearly dependent rows.
  RowsD<3> G(6, 3);
  G << 1, 1, 0, 1, 1, 0, 2, 2, 0, 1, 1, 0, 0, 0, 1, 0, 0, 2;
  st::VecX h(6);
  h << -1, -1, -2, -1, -1, -2;
  const auto res = qp::solve_min_norm<3>(G, h);
  ASSERT_EQ(res.status, qp::MinNormStatus::kSolved);
  EXPECT_LE((res.a - st::Vec3(-0.5, -0.5, -1.0)).norm(), 1e-12);
  expect_kkt<3>(G, h, st::Vec3::Zero(), res);
  // Zero rows: 0 ≤ h is fine when h ≥ 0, infeasible otherwise.
  RowsD<3> Z = RowsD<3>::Zero(2, 3);
  st::VecX hz(2);
  hz << 1.0, 0.0;
  EXPECT_EQ(qp::solve_min_norm<3>(Z, hz).status, qp::MinNormStatus::kSolved);
  hz(1) = -1.0;
  const auto zres = qp::solve_min_norm<3>(Z, hz);
  EXPECT_EQ(zres.status, qp::MinNormStatus::kInfeasible);
  expect_farkas<3>(Z, hz, zres);
  // Opposite parallel rows x ≥ 1 and x ≤ −1: infeasible with a certificate.
  RowsD<3> P(2, 3);
  P << -1, 0, 0, 1, 0, 0;
  st::VecX hp(2);
  hp << -1, -1;
  const auto pres = qp::solve_min_norm<3>(P, hp);
  EXPECT_EQ(pres.status, qp::MinNormStatus::kInfeasible);
  expect_farkas<3>(P, hp, pres);
}

TEST(MinNorm, InvalidInputGivesStatusAndNoNaN) {
  RowsD<3> G = RowsD<3>::Identity(3, 3);
  st::VecX h = st::VecX::Ones(3);
  h(1) = std::nan("");
  const auto res = qp::solve_min_norm<3>(G, h);
  EXPECT_EQ(res.status, qp::MinNormStatus::kInvalidInput);
  EXPECT_TRUE(res.a.allFinite());
  EXPECT_EQ(qp::solve_min_norm<3>(G, st::VecX::Ones(2)).status, qp::MinNormStatus::kInvalidInput);
  const auto plane = qp::svm_separating_plane<3>(st::Vec3(std::nan(""), 0, 0), Eigen::Matrix3d::Identity());
  EXPECT_EQ(plane.status, qp::MinNormStatus::kInvalidInput);
  EXPECT_TRUE(plane.a.allFinite());
  EXPECT_STREQ(qp::to_string(qp::MinNormStatus::kInfeasible), "infeasible");
}

TEST(MinNorm, IterationBoundIsHonoured) {
  const auto cube = box_vertices<3>(st::Vec3::Zero(), st::Mat3::Identity(), st::Vec3::Constant(0.5));
  qp::MinNormOptions options;
  options.max_iterations = 0;
  const auto plane = qp::svm_separating_plane<3>(st::Vec3(2.0, 1.5, 1.0), cube, options);
  EXPECT_EQ(plane.status, qp::MinNormStatus::kMaxIterations);
}

TEST(MinNorm, SolvesAllocateNothing) {
  std::mt19937_64 rng(51);
  const auto V3 = box_vertices<3>(st::Vec3::Zero(), random_rotation<3>(rng), st::Vec3(0.3, 0.5, 0.7));
  const auto V6 = box_vertices<6>(st::Vec<6>::Zero(), random_rotation<6>(rng), st::Vec<6>::Constant(0.4));
  RowsD<6> G(10, 6);
  for (int i = 0; i < 10; ++i) G.row(i) = random_vec<6>(rng).transpose();
  const st::VecX h = st::VecX::Constant(10, -0.5);
  const st::Vec3 p3(2.0, 1.0, 0.5);
  st::Vec<6> p6 = st::Vec<6>::Constant(1.0);
  st::testing::AllocationScope scope;
  const auto a = qp::svm_separating_plane<3>(p3, V3);
  const auto b = qp::svm_separating_plane<6>(p6, V6);
  const auto c = qp::reach_separating_plane<3>(p3, V3);
  const auto d = qp::solve_min_norm<6>(G, h);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(a.status, qp::MinNormStatus::kSolved);
  EXPECT_EQ(b.status, qp::MinNormStatus::kSolved);
  EXPECT_NE(c.status, qp::MinNormStatus::kInvalidInput);
  EXPECT_NE(d.status, qp::MinNormStatus::kInvalidInput);
}
