#include "region_stage.hpp"

#include <algorithm>

#include "reach_stage.hpp"
#include "safeteleop/region/reach_region.hpp"

namespace safeteleop::assist::detail {

namespace {

/// svm: (4.24) from the current position for every step (moving obstacles: U[k]).
class SvmRegionStage final : public RegionStage {
 public:
  explicit SvmRegionStage(bool box_filter) : box_filter_(box_filter) {}
  void added(const region::ObstacleField& /*field*/, int /*i*/, bool /*in_cycle*/) override {}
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
      : N_(N), single_(capacity), brod_(capacity, velocity_set, input_set, brod_options(options, N)) {
    if (options.brod_box_refinement) brod_.set_box_refinement(box_reach_limits(options, N_));
  }
  void added(const region::ObstacleField& field, int i, bool in_cycle) override {
    brod_.set_obstacle(field, i, !in_cycle);  // a table is N x 1120 tight ellipsoids: setup only
  }
  void cleared() noexcept override { brod_.forget_tables(); }
  region::RegionInfo update(const region::ObstacleField& field, const RegionInput& in,
                            region::StepRegions& out) noexcept override {
    if (static_cast<int>(brod_.selector().obstacle_count()) != field.size())  // an added() failed
      return region::svm_step_regions(field, in.x0.head<3>(), out);           // conservative: every obstacle
    brod_.sync(field);
    const region::RegionInfo info = brod_.update(field, in.x0, single_);  // Ch. 4
    out.clear();
    for (int k = 1; k <= N_; ++k) {
      for (const auto& h : single_.rows()) out.step(k).push(h);
    }
    return info;
  }

 private:
  static reach::BrodOptions brod_options(const Options& options, int N) {
    reach::BrodOptions bo;
    bo.reach.horizon = N * (1.0 / options.rate);
    bo.reach.steps = N;
    return bo;
  }

  int N_;
  region::HalfspaceSet single_;
  region::BrodSvmRegion brod_;
};

/// reach: Algorithms 3-4 against the forward reach ellipsoids, one set per step; optionally the
/// reachable-box filter and the kept plan.
class ReachRegionStage final : public RegionStage {
 public:
  ReachRegionStage(const region::ObstacleField& field, const mpc::Formulation& form, int N,
                   int vertex_capacity)
      : form_(form), region_(field, N, {}, vertex_capacity) {}
  void added(const region::ObstacleField& field, int /*i*/, bool /*in_cycle*/) override {
    region_.reserve_vertices(field.max_vertices());  // no-op unless a shape exceeds Options' bound
  }
  region::RegionInfo update(const region::ObstacleField& field, const RegionInput& in,
                            region::StepRegions& out) noexcept override {
    if (form_.keep_plan_in_region) {
      return region_.update(field, in.E, in.predicted, in.box_lower, in.box_upper, out, in.keep_p,
                            in.keep_margin);
    }
    return form_.reach_box_filter ? region_.update(field, in.E, in.predicted, in.box_lower, in.box_upper, out)
                                  : region_.update(field, in.E, in.predicted, out);  // Alg. 3-4
  }

 private:
  mpc::Formulation form_;
  region::ReachRegion region_;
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
      // V <= 2 F - 4 for a 3-polytope (Euler), F <= the shape's faces: no workspace growth for any shape
      // within Options::max_halfspaces_per_obstacle
      return std::make_unique<ReachRegionStage>(field, form, N,
                                                std::max(2 * options.max_halfspaces_per_obstacle, 8));
    case mpc::RegionKind::none:
      break;
  }
  return nullptr;
}

}  // namespace safeteleop::assist::detail
