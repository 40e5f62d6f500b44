#include "safeteleop/reach/deviation.hpp"

#include <cmath>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/minkowski.hpp"

namespace safeteleop::reach {

DeviationSets::DeviationSets(const ForwardReachOptions& options, const geometry::Ellipsoid3& disturbance,
                             const geometry::Ellipsoid6& initial_error) {
  // Re-validate the ellipsoids (they may have been built with set_unchecked).
  const geometry::Ellipsoid3 w(disturbance.center(), disturbance.shape(), "disturbance");
  const geometry::Ellipsoid6 e0(initial_error.center(), initial_error.shape(), "initial_error");
  const std::vector<Mat6> shapes = forward_reach_shapes(options, w.shape(), e0.shape(), &infos_);
  const Mat6 A_d = DoubleIntegrator::A_d(options.Ts);
  const Mat63 D_d = DoubleIntegrator::B_d(options.Ts);
  sets_.resize(shapes.size());
  position_sets_.resize(shapes.size());
  Vec6 q = e0.center();
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    if (k > 0) q = A_d * q + D_d * w.center();  // (6.12) with the disturbance centre
    sets_[k].set_unchecked(q, shapes[k]);
    position_sets_[k].set_unchecked(q.head<3>(), shapes[k].topLeftCorner<3, 3>());
  }
}

geometry::Ellipsoid6 total_input_set(const geometry::Ellipsoid3& input,
                                     const geometry::Ellipsoid3& disturbance, double Ts,
                                     const geometry::MinkowskiOptions& options) {
  require(std::isfinite(Ts) && Ts > 0.0, "Ts", "must be finite and > 0", Ts);
  options.validate();
  const geometry::Ellipsoid3 u(input.center(), input.shape(), "input");
  const geometry::Ellipsoid3 w(disturbance.center(), disturbance.shape(), "disturbance");
  const auto sum = geometry::minkowski_sum<3>(u, w, options);  // U (+) W in input space
  const Mat63 B_d = DoubleIntegrator::B_d(Ts);
  return sum.ellipsoid.affine_image<6>(B_d, Vec6::Zero());  // (6.23): B_d q_u + D_d q_w
}

}  // namespace safeteleop::reach
