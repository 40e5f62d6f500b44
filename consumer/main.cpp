// Uses the installed safeteleop package; CI builds and runs it.
#include <cstdio>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/version.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"

int main() {
  using namespace safeteleop;
  const Vec6 x1 = DoubleIntegrator::step(Vec6::Zero(), Vec3(1, 0, 0), 0.1);
  const auto ball = geometry::Ellipsoid3::ball(Vec3::Zero(), 2.0);
  std::printf("consumer of safeteleop %s: x1 = %.4f, support = %.1f\n", version(), x1(0),
              ball.support(Vec3::UnitZ()));
  return (x1(0) > 0.0 && ball.support(Vec3::UnitZ()) == 2.0) ? 0 : 1;
}
