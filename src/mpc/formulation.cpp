#include "safeteleop/mpc/formulation.hpp"

namespace safeteleop::mpc {

const char* to_string(RegionKind kind) noexcept {
  switch (kind) {
    case RegionKind::none:
      return "none";
    case RegionKind::svm:
      return "svm";
    case RegionKind::brod:
      return "brod";
    case RegionKind::reach:
      return "reach";
  }
  return "unknown";
}

const char* to_string(Robustness robustness) noexcept {
  switch (robustness) {
    case Robustness::none:
      return "none";
    case Robustness::deviation:
      return "deviation";
    case Robustness::tube:
      return "tube";
  }
  return "unknown";
}

}  // namespace safeteleop::mpc
