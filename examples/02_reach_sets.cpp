// 02: forward reach sets of the double integrator (Ch. 5, Algorithm 2) from the current state, with
// the input set the Löwner-John ellipsoid of the thesis's input box (4.8)-(4.21). Prints how far the
// vehicle could get along x within the horizon and checks it against the braking-free bound.
#include <cstdio>
#include <vector>

#include "safeteleop/geometry/lowner_john.hpp"
#include "safeteleop/reach/forward.hpp"

int main() {
  using namespace safeteleop;
  // Input box of Ch. 5: |a_x|, |a_z| <= 2, |a_y| <= 0.5 m/s^2. Its 8 corners -> Löwner-John ellipsoid.
  const Vec3 b_u(2.0, 0.5, 2.0);
  std::vector<Vec3> corners;
  for (int i = 0; i < 8; ++i) {
    corners.emplace_back((i & 1 ? 1 : -1) * b_u.x(), (i & 2 ? 1 : -1) * b_u.y(), (i & 4 ? 1 : -1) * b_u.z());
  }
  const auto lj = geometry::lowner_john_ellipsoid<3>(corners);
  std::printf("input ellipsoid: semi-axes %.3f %.3f %.3f (sqrt(3) * box = %.3f %.3f %.3f)\n",
              lj.ellipsoid.semi_extents().x(), lj.ellipsoid.semi_extents().y(),
              lj.ellipsoid.semi_extents().z(), 1.7320508 * b_u.x(), 1.7320508 * b_u.y(), 1.7320508 * b_u.z());

  reach::ForwardReachOptions options;
  options.Ts = 1.0 / 30.0;
  options.N = 45;  // 1.5 s
  const reach::ForwardReach reach_sets(options, lj.ellipsoid.shape());
  reach::ForwardReachSets sets = reach_sets.make_sets();
  const Vec6 x0 = (Vec6() << 0.0, 0.0, 1.0, 1.0, 0.0, 0.0).finished();  // 1 m/s along x
  if (reach_sets.update(x0, Vec3::Zero(), sets) != reach::ReachStatus::kOk) return 1;

  for (int k : {0, 15, 30, 45}) {
    const geometry::Ellipsoid3 E_p = reach_sets.position_ellipsoid(sets, k);
    const double t = k * options.Ts;
    std::printf("t = %.2f s: reach set spans x in [%.3f, %.3f] m (exact box bound %.3f)\n", t,
                -E_p.support(-Vec3::UnitX()), E_p.support(Vec3::UnitX()), 1.0 * t + 0.5 * b_u.x() * t * t);
  }
  // The reach ellipsoid must contain the exact extreme trajectory (full +x acceleration).
  const geometry::Ellipsoid3 E_end = reach_sets.position_ellipsoid(sets, options.N);
  const double T = options.N * options.Ts;
  const Vec3 p_extreme(1.0 * T + 0.5 * b_u.x() * T * T, 0.0, 1.0);
  const bool ok = E_end.contains(p_extreme, 1e-9);
  std::printf("extreme trajectory inside the reach ellipsoid at the horizon: %s\n", ok ? "yes" : "NO");
  return ok ? 0 : 1;
}
