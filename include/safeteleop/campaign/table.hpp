#pragma once
// The campaign table: per method, per family and in total, a pure function of the set of records
// (merged shards give exactly the unsharded table). table.json and table.md are its two renderings.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/campaign/runner.hpp"

namespace safeteleop::campaign {

/// Runs with moving obstacles are also grouped by how fast their obstacles moved (RunRecord::
/// obstacle_speed_ratio): at most half the speed the vehicle can fly in that direction (issue 13's target:
/// no collision for the default method), and faster ones, reported on their own.
inline constexpr double kSlowObstacleRatio = 0.5;
inline constexpr const char* kSlowMovingGroup = "moving, obstacles <= 0.5 v_max";
inline constexpr const char* kFastMovingGroup = "moving, obstacles > 0.5 v_max";

/// One row of the table (a method over one family, or over all families).
struct CampaignGroup {
  std::string method;
  /// The family; "all" for the method's total, "all (in scope)" for guaranteed runs, kSlowMovingGroup and
  /// kFastMovingGroup for the runs with moving obstacles by their speed.
  std::string family;
  std::int64_t runs = 0;
  std::int64_t errors = 0;
  std::int64_t collisions = 0;
  std::optional<double> min_clearance;  ///< worst over runs
  std::optional<double> clearance_p01, clearance_p05, clearance_p50;
  std::int64_t runs_with_fallback = 0;
  std::int64_t fallback_steps = 0;
  std::int64_t infeasible_steps = 0;
  std::int64_t steps = 0;
  std::int64_t free_cycles = 0;
  double free_rms = 0.0;  ///< sqrt(Σ free_sq_sum / Σ free_cycles)
  double free_max = 0.0;
  std::int64_t free_intervening = 0;
  std::int64_t stated_only_cycles = 0;       ///< RunRecord::stated_only_cycles summed
  std::int64_t stated_only_intervening = 0;  ///< RunRecord::stated_only_intervening summed
  std::array<std::int64_t, assist::kAllStatuses.size()> free_status{};
  std::int64_t all_free_runs = 0;
  double all_free_rms = 0.0;  ///< intervention_rms over runs where every cycle was free (RMS of RMS)
  double cycle_p99 = 0.0;     ///< from the merged histogram (bin upper edge) [µs]
  double cycle_max = 0.0;     ///< exact [µs]
  std::int64_t over_deadline = 0;
  std::int64_t over_deadline_fallback = 0;
  double mean_intervention_rms = 0.0;
};

struct CampaignTable {
  std::vector<CampaignGroup> groups;  ///< per method: per family (sorted by family order), then "all"
  /// Collisions of guaranteed methods in scope: the list the CI test fails on.
  std::vector<RunRecord> guaranteed_collisions;
  std::vector<RunRecord> other_collisions;
  std::int64_t records = 0;
};

/// Pure function of the records (sorted internally by (index, method)). Throws InvalidArgument if
/// two records share (index, method) but differ.
[[nodiscard]] CampaignTable campaign_table(std::vector<RunRecord> records);
[[nodiscard]] nlohmann::json table_to_json(const CampaignTable& table);
[[nodiscard]] std::string table_markdown(const CampaignTable& table);

}  // namespace safeteleop::campaign
