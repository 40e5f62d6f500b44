#pragma once
// Deviation sets of the state under disturbance (6.8): x_e[k+1] = A_d x_e[k] + D_d w[k],
// w in E(q_w, Q_w), x_e[0] in E(q_e0, Q_e0) = X_0 - xbar_0 (initial-state uncertainty), with
// D_d = B_d (3.28). One outer ellipsoid E(q_e[k], Q_e[k]) per step k = 0..N by (6.12)-(6.13) (either
// ForwardForm: kDiscrete for a disturbance held over each sample, kContinuous for any measurable
// disturbance), and its projection onto position. Everything is time invariant, so the whole set is
// computed in the constructor; the accessors are noexcept and allocation-free.
//
// total_input_set(): the total input set U_t = B_d U (+) D_d W of (6.19)-(6.29). Because D_d = B_d for
// this model, B_d U (+) D_d W = B_d (U (+) W) exactly, so the outer ellipsoid is computed in the 3-D
// input space (non-degenerate, no eps^2 I of (6.28)-(6.29) needed) and mapped by B_d.

#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/reach/forward.hpp"

namespace safeteleop::reach {

class DeviationSets {
 public:
  /// Throws InvalidArgument naming the field (options.*, disturbance.*, initial_error.*).
  DeviationSets(const ForwardReachOptions& options, const geometry::Ellipsoid3& disturbance,
                const geometry::Ellipsoid6& initial_error);

  [[nodiscard]] int horizon() const noexcept { return static_cast<int>(sets_.size()) - 1; }
  /// Outer ellipsoid of the deviation at step k (k = 0..N).
  [[nodiscard]] const geometry::Ellipsoid6& ellipsoid(int k) const noexcept {
    return sets_[static_cast<std::size_t>(k)];
  }
  /// Its projection onto position (App. C.3).
  [[nodiscard]] const geometry::Ellipsoid3& position_ellipsoid(int k) const noexcept {
    return position_sets_[static_cast<std::size_t>(k)];
  }
  [[nodiscard]] const geometry::MinkowskiInfo& setup_info(int k) const noexcept {
    return infos_[static_cast<std::size_t>(k)];
  }

 private:
  std::vector<geometry::Ellipsoid6> sets_;
  std::vector<geometry::Ellipsoid3> position_sets_;
  std::vector<geometry::MinkowskiInfo> infos_;
};

/// (6.23)-(6.27): outer ellipsoid of B_d E(q_u, Q_u) (+) D_d E(q_w, Q_w) for sample time Ts (D_d = B_d),
/// centre B_d q_u + D_d q_w. Throws InvalidArgument if Ts <= 0 or not finite.
[[nodiscard]] geometry::Ellipsoid6 total_input_set(const geometry::Ellipsoid3& input,
                                                   const geometry::Ellipsoid3& disturbance, double Ts,
                                                   const geometry::MinkowskiOptions& options = {});

}  // namespace safeteleop::reach
