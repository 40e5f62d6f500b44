#include "safeteleop/qp/settings.hpp"

#include <algorithm>
#include <cmath>

#include "safeteleop/core/error.hpp"

namespace safeteleop::qp {

const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::solved:
      return "solved";
    case Status::infeasible:
      return "infeasible";
    case Status::max_iterations:
      return "max_iterations";
    case Status::time_limit:
      return "time_limit";
    case Status::infeasible_unverified:
      return "infeasible_unverified";
    case Status::invalid_input:
      return "invalid_input";
    case Status::not_solved:
      return "not_solved";
  }
  return "unknown";
}

void Settings::validate() const {
  require(max_iterations > 0, "max_iterations", "must be positive", max_iterations);
  require(std::isfinite(time_limit_us) && time_limit_us >= 0.0, "time_limit_us", "must be finite and >= 0",
          time_limit_us);
  require(std::isfinite(primal_tolerance) && primal_tolerance > 0.0, "primal_tolerance",
          "must be finite and > 0", primal_tolerance);
  require(std::isfinite(dual_tolerance) && dual_tolerance >= 0.0, "dual_tolerance", "must be finite and >= 0",
          dual_tolerance);
  require(std::isfinite(singular_tolerance) && singular_tolerance > 0.0 && singular_tolerance < 1.0,
          "singular_tolerance", "must be in (0, 1)", singular_tolerance);
  require(std::isfinite(unverified_retry_singular_factor) && unverified_retry_singular_factor >= 1.0 &&
              singular_tolerance * unverified_retry_singular_factor < 1.0,
          "unverified_retry_singular_factor", "must be >= 1 with singular_tolerance * factor < 1",
          unverified_retry_singular_factor);
}

double KktResiduals::max() const noexcept { return std::max({primal, dual, complementarity, stationarity}); }

}  // namespace safeteleop::qp
