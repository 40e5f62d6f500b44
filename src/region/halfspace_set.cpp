#include "safeteleop/region/halfspace_set.hpp"

#include <cmath>
#include <limits>

#include "safeteleop/core/error.hpp"

namespace safeteleop::region {

const char* to_string(HalfspaceSource source) noexcept {
  switch (source) {
    case HalfspaceSource::kSvm:
      return "svm";
    case HalfspaceSource::kReachOptimal:
      return "reach_optimal";
    case HalfspaceSource::kReachFace:
      return "reach_face";
    case HalfspaceSource::kInsideObstacle:
      return "inside_obstacle";
    case HalfspaceSource::kFacet:
      return "facet";
  }
  return "unknown";
}

HalfspaceSet::HalfspaceSet(int capacity) {
  require(capacity >= 0, "capacity", "must be >= 0", capacity);
  rows_.resize(static_cast<std::size_t>(capacity));
}

bool HalfspaceSet::push(const Halfspace& h) noexcept {
  if (!h.a.allFinite() || !std::isfinite(h.b) || std::abs(h.a.norm() - 1.0) > 1e-9) return false;
  if (size_ >= capacity()) {
    ++overflow_;
    return false;
  }
  rows_[static_cast<std::size_t>(size_)] = h;
  ++size_;
  return true;
}

double HalfspaceSet::max_violation(const Vec3& p_W) const noexcept {
  double worst = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < size_; ++i) worst = std::max(worst, rows_[static_cast<std::size_t>(i)].violation(p_W));
  return worst;
}

StepRegions::StepRegions(int horizon, int capacity_per_step) : capacity_per_step_(capacity_per_step) {
  require(horizon >= 1, "horizon", "must be >= 1", horizon);
  require(capacity_per_step >= 0, "capacity_per_step", "must be >= 0", capacity_per_step);
  steps_.reserve(static_cast<std::size_t>(horizon) + 1);
  steps_.emplace_back(0);
  for (int k = 1; k <= horizon; ++k) steps_.emplace_back(capacity_per_step);
}

void StepRegions::clear() noexcept {
  for (auto& s : steps_) s.clear();
}

int StepRegions::total_size() const noexcept {
  int n = 0;
  for (int k = 1; k <= horizon(); ++k) n += step(k).size();
  return n;
}

int StepRegions::total_overflow() const noexcept {
  int n = 0;
  for (int k = 1; k <= horizon(); ++k) n += step(k).overflow();
  return n;
}

}  // namespace safeteleop::region
