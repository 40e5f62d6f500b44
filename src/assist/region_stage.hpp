#pragma once
// Step 5 of the cycle (assistant.hpp): the obstacle-free region, one set of half-spaces per horizon step,
// behind one interface chosen once at construction from the formulation (mpc::RegionKind):
//   svm    region::svm_step_regions            (4.24) from the current position, every step
//   brod   region::BrodSvmRegion               Ch. 4: BROD selects, SVM separates; one set for every step
//   reach  region::ReachRegion                 Algorithms 3-4 (5.8)-(5.9), one set per step
// with the reachable-box filter (no row where U misses or only touches the box of step k) and the kept
// plan (reach with Formulation::keep_plan_in_region) when the formulation asks for them.
// Obstacles are added one at a time: added(field, i) after obstacle i of the field was added or replaced
// (a registration) does the stage's setup work for that obstacle alone (svm: none; reach: at most a larger
// vertex workspace; brod: that obstacle's BROD data, reach::BrodSelector::set_obstacle, whose table is only
// built at setup), never a rebuild
// of the others. update() is noexcept and allocation-free. Internal to the assist module.

#include <memory>
#include <span>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/mpc/formulation.hpp"
#include "safeteleop/region/halfspace_set.hpp"
#include "safeteleop/region/obstacle_field.hpp"
#include "safeteleop/region/svm_region.hpp"

namespace safeteleop::assist::detail {

/// What every region construction reads (spans of size N + 1, index k; empty = not used).
struct RegionInput {
  Vec6 x0 = Vec6::Zero();                      ///< state the plan starts from [p; v]
  std::span<const geometry::Ellipsoid3> E;     ///< position reach ellipsoids (reach)
  std::span<const Vec3> predicted;             ///< targets of 5.3.3 (reach)
  std::span<const Vec3> box_lower, box_upper;  ///< reachable boxes (Formulation::reach_box_filter)
  std::span<const Vec3> keep_p;                ///< kept plan positions (Formulation::keep_plan_in_region)
  std::span<const double> keep_margin;         ///< slack each kept position needs [m]
};

class RegionStage {
 public:
  virtual ~RegionStage() = default;
  /// Setup work for obstacle i of `field`, just added or replaced (may allocate and throw; on a throw the
  /// stage is unchanged and obstacle i must not be used). `in_cycle`: called from Assistant::step (brod
  /// then builds no BackwardReach table for a new shape: the obstacle is pending, i.e. dangerous unless
  /// the exact box refinement clears it, until prepare() registers the shape), else from prepare().
  virtual void added(const region::ObstacleField& field, int i, bool in_cycle) = 0;
  /// The registry retired every obstacle (Assistant::clear_obstacles): forget what could make the stage
  /// answer differently from a new one (brod: no table is shared any more). noexcept, no allocation.
  virtual void cleared() noexcept {}
  /// Writes the region of every step k = 1..N into `out` (cleared first).
  virtual region::RegionInfo update(const region::ObstacleField& field, const RegionInput& in,
                                    region::StepRegions& out) noexcept = 0;
};

/// The stage of `form.region` (svm, brod or reach; nullptr for none) for the obstacles of `field` (empty:
/// added() for each obstacle as it is registered). `capacity`: registry capacity;
/// velocity_set / input_set: Löwner-John ellipsoids of the velocity and input boxes (4.18)-(4.21), for BROD.
[[nodiscard]] std::unique_ptr<RegionStage> make_region_stage(const region::ObstacleField& field,
                                                             const mpc::Formulation& form,
                                                             const Options& options, int N, int capacity,
                                                             const geometry::Ellipsoid3& velocity_set,
                                                             const geometry::Ellipsoid3& input_set);

}  // namespace safeteleop::assist::detail
