#pragma once
// Internal helpers shared by the region/ sources (not installed).

#include "safeteleop/region/svm_region.hpp"

namespace safeteleop::region::detail {

inline int rank(RegionStatus r) noexcept {
  switch (r) {
    case RegionStatus::kOk:
      return 0;
    case RegionStatus::kInsideObstacle:
      return 1;
    case RegionStatus::kCapacityExceeded:
      return 2;
    case RegionStatus::kInvalidInput:
      return 3;
  }
  return 3;
}

/// Keeps the most severe status.
inline void combine(RegionInfo& info, RegionStatus s) noexcept {
  if (rank(s) > rank(info.status)) info.status = s;
}

/// Pushes a row and books it in info (inside-obstacle rows raise kInsideObstacle).
inline bool push_row(HalfspaceSet& out, const Halfspace& h, bool inside, RegionInfo& info) noexcept {
  if (out.push(h)) {
    ++info.rows;
    if (inside) {
      ++info.inside_obstacle;
      combine(info, RegionStatus::kInsideObstacle);
    }
    return true;
  }
  ++info.dropped;
  combine(info, RegionStatus::kCapacityExceeded);
  return false;
}

}  // namespace safeteleop::region::detail
