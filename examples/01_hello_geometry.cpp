// 01: the vocabulary of the project — an ellipsoid, its support function and a projection.
#include <cstdio>

#include "safeteleop/core/version.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"

int main() {
  using namespace safeteleop;
  const geometry::Ellipsoid6 E(Vec6::Zero(), Vec6(1, 2, 3, 0.5, 0.5, 0.5).asDiagonal().toDenseMatrix());
  const geometry::Ellipsoid3 E_p = E.project<3>({0, 1, 2});
  std::printf("safeteleop %s\n", version());
  std::printf("support of the position shadow along x: %.3f m (expect 1)\n", E_p.support(Vec3::UnitX()));
  std::printf("volume of the position shadow: %.3f m^3\n", E_p.volume());
  return E_p.support(Vec3::UnitX()) > 0.0 ? 0 : 1;
}
