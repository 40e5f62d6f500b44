#include <gtest/gtest.h>

#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/version.hpp"

namespace st = safeteleop;

TEST(DoubleIntegrator, DiscretisationMatchesExactIntegrationOfConstantInput) {
  const double Ts = 0.033;
  const st::Vec6 x0 = (st::Vec6() << 0.1, -0.2, 1.0, 0.5, 0.0, -0.3).finished();
  const st::Vec3 u(1.0, -2.0, 0.5);
  // Independent oracle: p(t) = p0 + v0 t + u t^2 / 2, v(t) = v0 + u t.
  const st::Vec6 x1 = st::DoubleIntegrator::step(x0, u, Ts);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(x1(i), x0(i) + x0(3 + i) * Ts + 0.5 * u(i) * Ts * Ts, 1e-15);
    EXPECT_NEAR(x1(3 + i), x0(3 + i) + u(i) * Ts, 1e-15);
  }
  // A_d = exp(A Ts) for the nilpotent A: I + A Ts.
  EXPECT_TRUE(st::DoubleIntegrator::A_d(Ts).isApprox(st::Mat6::Identity() + st::DoubleIntegrator::A() * Ts));
}

TEST(Error, RequireFiniteNamesFieldAndIndex) {
  st::Vec3 v(1.0, std::nan(""), 2.0);
  try {
    st::require_finite("limits.acceleration.upper", v);
    FAIL() << "no exception";
  } catch (const st::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("limits.acceleration.upper[1]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nan"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(st::require_finite("x", st::Vec3(1, 2, 3)));
  EXPECT_THROW(st::require(false, "assist.rate", "must be > 0", -3.0), st::InvalidArgument);
}

TEST(AllocationCounter, CountsHeapAllocationsOfThisThread) {
  st::testing::AllocationScope scope;
  EXPECT_EQ(scope.allocations(), 0u);
  std::vector<double> v(10);
  v[0] = 1.0;
  EXPECT_EQ(scope.allocations(), 1u);
}

TEST(Version, MatchesProject) { EXPECT_STRNE(st::version(), "unknown"); }
