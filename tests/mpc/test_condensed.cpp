// Condensed double-integrator MPC QP and the benchmark sequence: the chain and dense forms agree,
// row values equal the simulated constraints, normalisation, errors, allocation-free builds, and
// every benchmark cycle is feasible (braking plan checked by simulation, and solved by the QP solver).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/mpc/benchmark_problem.hpp"
#include "safeteleop/mpc/condensed.hpp"
#include "safeteleop/qp/solver.hpp"

namespace st = safeteleop;
namespace mpc = safeteleop::mpc;
namespace qp = safeteleop::qp;

namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

void fill_random(mpc::CondensedDoubleIntegratorQp& builder, std::mt19937_64& rng, bool terminal) {
  const int N = builder.capacity().horizon;
  const int M = builder.capacity().max_halfspaces_per_step;
  auto& d = builder.data();
  d.Ts = uniform(rng, 0.01, 0.1);
  for (int i = 0; i < 6; ++i) d.x0(i) = uniform(rng, -1.0, 1.0);
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < 3; ++i) {
      d.u_operator(i, k) = uniform(rng, -2.0, 2.0);
      d.weights(i, k) = uniform(rng, 0.5, 1000.0);
    }
    d.halfspace_count(k) = static_cast<int>(rng() % static_cast<std::uint64_t>(M + 1));
    for (int j = 0; j < M; ++j) {
      for (int c = 0; c < 3; ++c) d.halfspace_A(k * M + j, c) = uniform(rng, -1.0, 1.0);
      d.halfspace_b(k * M + j) = uniform(rng, -1.0, 3.0);
    }
  }
  d.input_lower = st::Vec3(-2.0, -0.5, -2.0);
  d.input_upper = st::Vec3(2.0, 0.5, 2.0);
  d.velocity_lower = st::Vec3(-1.5, -0.5, -1.5);
  d.velocity_upper = st::Vec3(1.5, 0.5, 1.5);
  d.terminal_zero_velocity = terminal;
}

// Simulated trajectory y[0..N] of inputs u (3N) from x0, by the exact discretisation (3.28).
std::vector<st::Vec6> simulate(const mpc::CondensedQpData& d, const st::VecX& u) {
  std::vector<st::Vec6> y{d.x0};
  for (Eigen::Index k = 0; k < u.size() / 3; ++k)
    y.push_back(st::DoubleIntegrator::step(y.back(), u.segment<3>(3 * k), d.Ts));
  return y;
}

}  // namespace

TEST(Condensed, DenseAndChainFormsAgreeAndMatchSimulation) {
  std::mt19937_64 rng(7);
  mpc::CondensedDoubleIntegratorQp builder({12, 3});
  qp::DenseProblem dense;
  for (int trial = 0; trial < 200; ++trial) {
    fill_random(builder, rng, trial % 2 == 1);
    ASSERT_EQ(builder.build(), mpc::CondensedStatus::ok);
    builder.to_dense(dense);
    const auto& chain = builder.chain();
    const auto& d = builder.data();
    const int N = 12;
    ASSERT_EQ(dense.A.rows(), chain.rows);
    ASSERT_EQ(dense.A.cols(), 3 * N);
    // Independent dense construction of qp/ (to_dense) gives the same matrices.
    const qp::DenseProblem other = qp::to_dense(chain);
    EXPECT_LE((other.A - dense.A).cwiseAbs().maxCoeff(), 1e-12);
    for (int i = 0; i < chain.rows; ++i) {
      if (dense.u(i) < qp::kInfinity) {
        EXPECT_NEAR(other.u(i), dense.u(i), 1e-9 * (1.0 + std::abs(dense.u(i))));
      }
      if (dense.l(i) > -qp::kInfinity) {
        EXPECT_NEAR(other.l(i), dense.l(i), 1e-9 * (1.0 + std::abs(dense.l(i))));
      }
    }

    st::VecX u(3 * N);
    for (int i = 0; i < 3 * N; ++i) u(i) = uniform(rng, -2.0, 2.0);
    const auto y = simulate(d, u);
    const st::VecX Au = dense.A * u;
    int expected_rows = 0;
    for (int i = 0; i < chain.rows; ++i) {
      const int k = chain.stage(i);
      const double scale = builder.row_scale(i);
      // Dense rows are normalised to unit norm in u-space.
      EXPECT_NEAR(dense.A.row(i).norm(), 1.0, 1e-12);
      // Chain row value c_iᵀ y[k] equals the dense value A_i u plus the free response.
      EXPECT_NEAR(chain.C.row(i).dot(y[static_cast<std::size_t>(k)]) - chain.u(i), Au(i) - dense.u(i),
                  1e-9 * (1.0 + std::abs(Au(i))));
      // Physical meaning of the row (unnormalised constraint value = (A_i u − b_i) · scale).
      if (builder.row_kind(i) == mpc::RowKind::halfspace) {
        const int j = builder.row_index(i);
        const auto r = static_cast<Eigen::Index>(k - 1) * 3 + j;
        const double value =
            d.halfspace_A.row(r).dot(y[static_cast<std::size_t>(k)].head<3>()) - d.halfspace_b(r);
        EXPECT_NEAR(value, (Au(i) - dense.u(i)) * scale, 1e-9 * (1.0 + std::abs(value)));
        EXPECT_EQ(dense.l(i), -qp::kInfinity);
      } else {
        const int c = builder.row_index(i);
        const double v = y[static_cast<std::size_t>(k)](3 + c);
        if (builder.row_kind(i) == mpc::RowKind::terminal_velocity) {
          EXPECT_EQ(k, N);
          EXPECT_NEAR(v, (Au(i) - dense.u(i)) * scale, 1e-12);
          EXPECT_NEAR(v, (Au(i) - dense.l(i)) * scale, 1e-12);
        } else {
          EXPECT_NEAR(v - d.velocity_upper(c), (Au(i) - dense.u(i)) * scale, 1e-12);
          EXPECT_NEAR(v - d.velocity_lower(c), (Au(i) - dense.l(i)) * scale, 1e-12);
        }
      }
    }
    for (int k = 0; k < N; ++k) expected_rows += 3 + d.halfspace_count(k);
    EXPECT_EQ(chain.rows, expected_rows);
    // Objective: ½uᵀHu + fᵀu + Σ u_hᵀ R u_h = Σ (u − u_h)ᵀ R (u − u_h)   (4.25a)
    double cost = 0.0;
    double constant = 0.0;
    for (int k = 0; k < N; ++k) {
      for (int i = 0; i < 3; ++i) {
        const double e = u(3 * k + i) - d.u_operator(i, k);
        cost += d.weights(i, k) * e * e;
        constant += d.weights(i, k) * d.u_operator(i, k) * d.u_operator(i, k);
      }
    }
    EXPECT_NEAR(qp::objective(dense, u) + constant, cost, 1e-9 * (1.0 + cost));
    EXPECT_EQ(dense.lb(1), -0.5);
    EXPECT_EQ(dense.ub(3 * N - 1), 2.0);
  }
}

TEST(Condensed, CapacityAndInputErrors) {
  try {
    mpc::CondensedDoubleIntegratorQp bad({0, 4});
    FAIL() << "no exception";
  } catch (const st::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("capacity.horizon"), std::string::npos) << e.what();
  }
  EXPECT_THROW(mpc::CondensedDoubleIntegratorQp({10, -1}), st::InvalidArgument);
  mpc::CondensedDoubleIntegratorQp builder({5, 2});
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::ok);
  EXPECT_EQ(builder.chain().rows, 15);
  builder.data().halfspace_count(2) = 3;  // beyond capacity
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  builder.data().halfspace_count(2) = 1;  // a zero normal
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  builder.data().halfspace_A.row(4) = st::Vec3(0.0, 1.0, 0.0).transpose();
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::ok);
  EXPECT_EQ(builder.chain().rows, 16);
  builder.data().x0(2) = std::nan("");
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  EXPECT_EQ(builder.chain().rows, 16);  // unchanged on failure
  builder.data().x0(2) = 0.0;
  builder.data().weights(1, 3) = 0.0;
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  builder.data().weights(1, 3) = 1.0;
  builder.data().Ts = -0.1;
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  builder.data().Ts = 0.03;
  builder.data().input_lower.x() = 3.0;
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  EXPECT_STREQ(mpc::to_string(mpc::CondensedStatus::invalid_input), "invalid_input");
}

TEST(Condensed, FallingWeights) {
  mpc::CondensedDoubleIntegratorQp builder({50, 0});
  builder.data().set_falling_weights(1000.0, 1.0);
  EXPECT_DOUBLE_EQ(builder.data().weights(0, 0), 1000.0);
  EXPECT_DOUBLE_EQ(builder.data().weights(2, 49), 1.0);
  EXPECT_NEAR(builder.data().weights(1, 1), 1000.0 - 999.0 / 49.0, 1e-12);
}

TEST(Condensed, BuildAllocatesNothing) {
  std::mt19937_64 rng(3);
  mpc::CondensedDoubleIntegratorQp builder({50, 10});
  fill_random(builder, rng, true);
  st::testing::AllocationScope scope;
  const auto status = builder.build();
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(status, mpc::CondensedStatus::ok);
}

TEST(BenchmarkProblem, DeterministicForASeed) {
  mpc::BenchmarkProblemOptions o = mpc::BenchmarkProblemOptions::hard();
  o.cycles = 30;
  mpc::BenchmarkSequence a(o);
  mpc::BenchmarkSequence b(o);
  o.seed = 2;
  mpc::BenchmarkSequence c(o);
  for (int k = 0; k < 20; ++k) {
    a.advance();
    b.advance();
    c.advance();
  }
  const int rows = a.chain().rows;
  ASSERT_EQ(rows, b.chain().rows);
  EXPECT_EQ(a.chain().C.topRows(rows), b.chain().C.topRows(rows));
  EXPECT_EQ(a.chain().u.head(rows), b.chain().u.head(rows));
  EXPECT_EQ(a.chain().f, b.chain().f);
  EXPECT_NE(a.chain().u.head(rows), c.chain().u.head(std::min(rows, c.chain().rows)));
  EXPECT_THROW(
      [] {
        mpc::BenchmarkProblemOptions bad = mpc::BenchmarkProblemOptions::hard();
        bad.horizon = 10;  // 0.33 s: too short to brake for v[N] = 0
        mpc::BenchmarkSequence s(bad);
      }(),
      st::InvalidArgument);
}

// Solver-independent feasibility: the braking plan of every cycle satisfies every constraint of that
// cycle (checked on the simulated trajectory), over the full 1000-cycle open-loop sequence.
TEST(BenchmarkProblem, BrakingPlanIsFeasibleInEveryCycle) {
  for (const bool hard : {false, true}) {
    mpc::BenchmarkProblemOptions o =
        hard ? mpc::BenchmarkProblemOptions::hard() : mpc::BenchmarkProblemOptions::easy();
    mpc::BenchmarkSequence seq(o);
    int cycles = 0;
    while (true) {
      const auto& d = seq.qp().data();
      const int N = o.horizon;
      st::VecX u(3 * N);
      for (int k = 0; k < N; ++k) u.segment<3>(3 * k) = seq.reference_plan().col(k);
      const auto y = simulate(d, u);
      for (int k = 1; k <= N; ++k) {
        const auto& yk = y[static_cast<std::size_t>(k)];
        ASSERT_LE((yk.tail<3>().cwiseAbs() - o.velocity_max).maxCoeff(), 1e-12) << "cycle " << seq.cycle();
        for (int j = 0; j < d.halfspace_count(k - 1); ++j) {
          const auto r = static_cast<Eigen::Index>(k - 1) * o.halfspaces_per_step + j;
          ASSERT_LE(d.halfspace_A.row(r).dot(yk.head<3>()) - d.halfspace_b(r), -o.min_margin + 1e-9)
              << "cycle " << seq.cycle() << " step " << k;
        }
      }
      EXPECT_LE((u.cwiseAbs() - o.input_max.replicate(N, 1)).maxCoeff(), 0.0);
      if (o.terminal_zero_velocity) {
        ASSERT_LE(y.back().tail<3>().cwiseAbs().maxCoeff(), 1e-12);
      }
      EXPECT_EQ(d.halfspace_count.minCoeff(), o.halfspaces_per_step);
      ++cycles;
      if (seq.cycle() + 1 >= o.cycles) break;
      seq.advance();
    }
    EXPECT_EQ(cycles, o.cycles);
    // The vehicle made progress along the path.
    EXPECT_GT(seq.state().p_W.x(), 20.0);
  }
}

// Closed loop with the LTI-chain solver: every cycle solves, KKT residuals small (checked on the
// dense form by the solver-independent kkt_residuals), and the hard case has many active rows.
TEST(BenchmarkProblem, ClosedLoopCyclesAreSolved) {
  for (const bool hard : {false, true}) {
    mpc::BenchmarkProblemOptions o =
        hard ? mpc::BenchmarkProblemOptions::hard() : mpc::BenchmarkProblemOptions::easy();
    o.cycles = 300;
    mpc::BenchmarkSequence seq(o);
    qp::LtiChainSolver solver(o.horizon, 3, 6, o.horizon * (3 + o.halfspaces_per_step));
    double active_sum = 0.0;
    for (int c = 0; c < o.cycles; ++c) {
      const auto status = solver.solve(seq.chain());
      ASSERT_EQ(status, qp::Status::solved) << (hard ? "hard" : "easy") << " cycle " << c;
      active_sum += solver.info().active_constraints;
      if (c % 25 == 0) {
        qp::DenseProblem dense;
        seq.qp().to_dense(dense);
        const auto kkt = qp::kkt_residuals(dense, solver.x(), st::VecX(), solver.y(), solver.y_bounds());
        EXPECT_LE(kkt.primal, 1e-9) << "cycle " << c;
        EXPECT_LE(kkt.stationarity, 1e-8) << "cycle " << c;
      }
      if (c + 1 < o.cycles) seq.advance(st::Vec3(solver.x().head<3>()));
    }
    const double mean_active = active_sum / o.cycles;
    RecordProperty(hard ? "mean_active_hard" : "mean_active_easy", std::to_string(mean_active));
    std::printf("%s: mean active constraints %.1f, final x %.2f m\n", hard ? "hard" : "easy", mean_active,
                seq.state().p_W.x());
    EXPECT_GT(mean_active, hard ? 10.0 : 2.0);
  }
}

// Per-step velocity margins (6.44) and the first input's own box (the safety filter's pinned command).
namespace {
TEST(Condensed, PerStepVelocityMarginsAndFirstInputBox) {
  mpc::CondensedDoubleIntegratorQp builder({6, 0});
  auto& d = builder.data();
  d.Ts = 0.1;
  d.velocity_lower = st::Vec3::Constant(-1.0);
  d.velocity_upper = st::Vec3::Constant(1.0);
  for (int k = 0; k < 6; ++k) d.velocity_margin.col(k).setConstant(0.15 * k);  // stage k + 1
  ASSERT_EQ(builder.build(), mpc::CondensedStatus::ok);
  const auto& c = builder.chain();
  for (int i = 0; i < c.rows; ++i) {  // velocity rows only (no half-spaces): bounds ±(1 − m_k) / scale
    const int k = c.stage(i);
    const double m = 0.15 * (k - 1);
    EXPECT_NEAR(c.u(i) * builder.row_scale(i), 1.0 - m, 1e-12) << "row " << i;
    EXPECT_NEAR(c.l(i) * builder.row_scale(i), -1.0 + m, 1e-12) << "row " << i;
  }
  d.velocity_margin(1, 5) = 1.01;  // empties y at stage 6
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::empty_velocity_box);
  d.terminal_zero_velocity = true;  // ... unless the terminal row replaces that stage's box
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::ok);
  d.velocity_margin(1, 5) = -0.1;
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
  d.velocity_margin(1, 5) = 0.0;
  d.first_input_box = true;
  d.first_input_lower = st::Vec3(0.3, -0.2, 0.1);
  d.first_input_upper = st::Vec3(0.3, -0.2, 0.1);  // pinned
  ASSERT_EQ(builder.build(), mpc::CondensedStatus::ok);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.wl(i), d.first_input_lower(i));
    EXPECT_EQ(c.wu(i), d.first_input_upper(i));
    EXPECT_EQ(c.wl(3 + i), d.input_lower(i));  // later inputs keep the input box
  }
  d.first_input_upper.x() = 0.2;  // lower > upper
  EXPECT_EQ(builder.build(), mpc::CondensedStatus::invalid_input);
}
}  // namespace
