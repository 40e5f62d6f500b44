#pragma once
// The scenario generator of the randomized safety campaign (docs/safety.md): documented families,
// adversarial pilots, a feasible start.
//
// Determinism and scale-out. Run i of a campaign with seed S is a pure function of (S, i): its scenario
// is generate_scenario(S, i) (family = i mod the number of families in use, everything else drawn from
// an RNG seeded with mix_seed(S, i)) and its run seed is campaign_run_seed(S, i). A shard i/n runs the
// indices j with j mod n == i; per-run results are JSON lines (record_to_json), so merging shards is a
// concatenation and the table (campaign_table) is a pure function of the set of records, computed in
// the canonical order (index, method): merged shards give exactly the unsharded table.
//
// Feasible start (check_start): the generator only emits scenarios from which the vehicle can still
// stop: (1) the configuration can stop within the horizon on every axis, v_max,i / b_i <= T - 2 Ts, with
// the braking budget b_i = min(|a_lo,i|, a_hi,i) - w_i - m_u,i (w_i = disturbance bound on axis i, m_u,i
// the tube input margin of K S (7.27)); (2) the initial velocity lies inside the velocity box shrunk by
// the tube velocity margin and the sensor's velocity noise; (3) the axis-aligned box spanned by the
// start and the point reached by maximum braking on every axis (plus one cycle at the initial speed)
// keeps a distance > R + d_s + m_p + 0.05 m from every obstacle (m_p = tube position margin + position
// noise), moving obstacles swept over the braking time with their velocity and acceleration bound.
// A candidate that fails is redrawn (attempts are recorded); the rule is independent of the method.
//
// Units: SI. Failure modes: bad options throw InvalidArgument naming the field; a run that throws is
// recorded with `error` set (never silently dropped).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::campaign {

/// Scenario families (docs/safety.md describes each).
enum class CampaignFamily : std::uint8_t {
  corridor,            ///< straight corridor, optional end wall
  l_turn,              ///< corridor with a 90° turn
  pillar_forest,       ///< random pillars (boxes, prisms, point clouds) in a field
  gap_wide,            ///< wall with a gap wider than the inflated vehicle
  gap_narrow,          ///< wall with a gap narrower than the vehicle: it must stop
  wall_head_on,        ///< wall (possibly tilted) ahead, start at up to full speed
  overhead_beam,       ///< 3-D: a beam across the path at or just above flight height, pilot climbs
  moving_crossing,     ///< obstacles crossing the path
  moving_approaching,  ///< an obstacle approaching head-on (slower than the vehicle)
  other_vehicles,      ///< several small moving vehicles with random velocities
  disturbance,         ///< worst-case / random disturbance inside the modelled set W (assist knows W)
  sensor_noise,        ///< bounded sensor noise, stated to the assistant as state uncertainty
  open_field,          ///< obstacles far away: the "does not get in the way" population
};
inline constexpr int kCampaignFamilyCount = 13;
[[nodiscard]] const char* to_string(CampaignFamily family) noexcept;
/// Throws InvalidArgument naming `field` for an unknown name.
[[nodiscard]] CampaignFamily parse_family(std::string_view text, std::string_view field = "--families");
[[nodiscard]] std::vector<CampaignFamily> all_families();

/// Adversarial operators.
enum class CampaignPilot : std::uint8_t {
  full_acceleration,  ///< constant command at the input-box limit, towards the obstacle
  random_stick,       ///< piecewise-constant random commands (script), corners and interior
  pursuit,            ///< the Ch. 3 model along a path (through the gap, down the corridor)
};
[[nodiscard]] const char* to_string(CampaignPilot pilot) noexcept;

struct CampaignOptions {
  std::uint64_t seed = 1;
  std::int64_t runs = 100;  ///< scenarios (each flown by every method)
  std::vector<assist::Method> methods{assist::Method::terminal, assist::Method::tube,
                                      assist::Method::guarded};
  std::vector<CampaignFamily> families;  ///< empty = all
  double duration = 8.0;                 ///< simulated seconds per run
  bool record_timing = true;             ///< false: cycle_us = 0 and no wall-clock deadline (byte-exact runs)
  /// A ground slab `ground` (x in [-30, 60], y in [-30, 30], z in [-1, 0]) under every scene: the scenes'
  /// obstacles stand on it, and flying below z = R is a collision like any other. No random draw
  /// depends on it, so the rest of every scene is the same with and without it. Off by default (the
  /// published campaign tables are without it; docs/safety.md has both).
  bool ground = false;
  void validate() const;
};

/// Methods whose zero-collision target is checked (in scope): terminal, tube, guarded (default).
[[nodiscard]] bool is_guaranteed_method(assist::Method method) noexcept;

struct StartCheck {
  bool feasible = false;
  std::string reason;         ///< why not (empty when feasible)
  double braking_margin = 0;  ///< min distance of the braking box to an obstacle minus the required one [m]
  Vec3 braking_budget = Vec3::Zero();  ///< b_i [m/s²]
  double position_margin = 0;          ///< m_p [m]
};
/// The feasible-start rule of the header comment.
[[nodiscard]] StartCheck check_start(const io::Scenario& scenario);

struct GeneratedScenario {
  io::Scenario scenario;  ///< method = guarded (overridden per run), seed = campaign_run_seed
  CampaignFamily family = CampaignFamily::corridor;
  CampaignPilot pilot = CampaignPilot::pursuit;
  /// The guarantee scope of the run for `terminal` (no disturbance, no noise, static obstacles) and for
  /// `tube` / `guarded` (disturbance inside the modelled set allowed). See docs/safety.md.
  bool static_obstacles = true;
  bool disturbed = false;  ///< disturbance or sensor noise present
  int attempts = 1;        ///< candidates drawn until check_start passed
  StartCheck start;
};

[[nodiscard]] std::uint64_t campaign_run_seed(std::uint64_t campaign_seed, std::int64_t index) noexcept;
/// Family of run `index`: options.families (or all) cycled by index.
[[nodiscard]] CampaignFamily campaign_family(std::int64_t index, const CampaignOptions& options);
/// Scenario of run `index`. Throws InvalidArgument only if no feasible candidate is found in 200 draws
/// (a generator bug).
[[nodiscard]] GeneratedScenario generate_scenario(std::uint64_t campaign_seed, std::int64_t index,
                                                  const CampaignOptions& options);

}  // namespace safeteleop::campaign
