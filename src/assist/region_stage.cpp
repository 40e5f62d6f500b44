#include "region_stage.hpp"

#include <optional>

#include "reach_stage.hpp"
#include "safeteleop/region/reach_region.hpp"

namespace safeteleop::assist::detail {

namespace {

/// svm: (4.24) from the current position for every step (moving obstacles: U[k]).
class SvmRegionStage final : public RegionStage {
 public:
  explicit SvmRegionStage(bool box_filter) : box_filter_(box_filter) {}
  void rebuild(const region::ObstacleField& /*field*/) override {}
  region::RegionInfo update(const region::ObstacleField& field, const RegionInput& in,
                            region::StepRegions& out) noexcept override {
    if (box_filter_) {
      return region::svm_step_regions(field, in.x0.head<3>(), out, region::SvmAnchor::kCurrent, {},
                                      in.box_lower, in.box_upper);
    }
    return region::svm_step_regions(field, in.x0.head<3>(), out);
  }

 private:
  bool box_filter_;
};

/// brod: BROD selection (Ch. 4, optionally refined by exact box reachability), SVM rows for the
/// dangerous obstacles, the same set for every step.
class BrodRegionStage final : public RegionStage {
 public:
  BrodRegionStage(const Options& options, int N, int capacity, const geometry::Ellipsoid3& velocity_set,
                  const geometry::Ellipsoid3& input_set)
      : options_(options), N_(N), velocity_set_(velocity_set), input_set_(input_set), single_(capacity) {}
  void rebuild(const region::ObstacleField& field) override {
    brod_.reset();
    reach::BrodOptions bo;
    bo.reach.horizon = N_ * (1.0 / options_.rate);
    bo.reach.steps = N_;
    brod_.emplace(field, velocity_set_, input_set_, bo);
    if (options_.brod_box_refinement) brod_->set_box_refinement(box_reach_limits(options_, N_));
  }
  region::RegionInfo update(const region::ObstacleField& field, const RegionInput& in,
                            region::StepRegions& out) noexcept override {
    if (!brod_) return region::svm_step_regions(field, in.x0.head<3>(), out);  // rebuild failed: conservative
    brod_->sync(field);
    const region::RegionInfo info = brod_->update(field, in.x0, single_);  // Ch. 4
    out.clear();
    for (int k = 1; k <= N_; ++k) {
      for (const auto& h : single_.rows()) out.step(k).push(h);
    }
    return info;
  }

 private:
  Options options_;
  int N_;
  geometry::Ellipsoid3 velocity_set_, input_set_;
  region::HalfspaceSet single_;
  std::optional<region::BrodSvmRegion> brod_;
};

/// reach: Algorithms 3-4 against the forward reach ellipsoids, one set per step; optionally the
/// reachable-box filter and the kept plan.
class ReachRegionStage final : public RegionStage {
 public:
  ReachRegionStage(const region::ObstacleField& field, const mpc::Formulation& form, int N)
      : form_(form), N_(N) {
    region_.emplace(field, N);  // the field may still be empty; rebuilt when shapes are registered
  }
  void rebuild(const region::ObstacleField& field) override {
    region_.reset();
    region_.emplace(field, N_);
  }
  region::RegionInfo update(const region::ObstacleField& field, const RegionInput& in,
                            region::StepRegions& out) noexcept override {
    if (!region_)
      return region::svm_step_regions(field, in.x0.head<3>(), out);  // rebuild failed: conservative
    if (form_.keep_plan_in_region) {
      return region_->update(field, in.E, in.predicted, in.box_lower, in.box_upper, out, in.keep_p,
                             in.keep_margin);
    }
    return form_.reach_box_filter
               ? region_->update(field, in.E, in.predicted, in.box_lower, in.box_upper, out)
               : region_->update(field, in.E, in.predicted, out);  // Alg. 3-4
  }

 private:
  mpc::Formulation form_;
  int N_;
  std::optional<region::ReachRegion> region_;
};

}  // namespace

std::unique_ptr<RegionStage> make_region_stage(const region::ObstacleField& field,
                                               const mpc::Formulation& form, const Options& options, int N,
                                               int capacity, const geometry::Ellipsoid3& velocity_set,
                                               const geometry::Ellipsoid3& input_set) {
  switch (form.region) {
    case mpc::RegionKind::svm:
      return std::make_unique<SvmRegionStage>(form.reach_box_filter);
    case mpc::RegionKind::brod:
      return std::make_unique<BrodRegionStage>(options, N, capacity, velocity_set, input_set);
    case mpc::RegionKind::reach:
      return std::make_unique<ReachRegionStage>(field, form, N);
    case mpc::RegionKind::none:
      break;
  }
  return nullptr;
}

}  // namespace safeteleop::assist::detail
