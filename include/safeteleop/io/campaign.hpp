#pragma once
// The randomized safety campaign (docs/safety.md): randomized scenarios from documented families,
// flown by several methods, evaluated independently of the assistant, tabulated per family and method.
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
// Reachability (cycle_flags): a cycle is "free" when NO obstacle is reachable within the horizon
// T = N Ts, decided from the true logged state only: the vehicle's reachable positions over [0, T] lie
// in the box p + [d-, d+] (per axis, initial velocity +- velocity noise, acceleration in the input box
// widened by the disturbance bound, no velocity cap), widened by the position noise; a moving obstacle
// is displaced by at most [min(0, v T), max(0, v T)] +- (a_bound T²/2 + its stated uncertainty). Not
// reachable = exact distance between that box (minus the obstacle displacement box) and the obstacle's
// undesirable set U = {y : A y <= b + (R + d_s) |a|} (4.5) > 0.05 m. U is the set the assistant keeps
// the vehicle out of (region::ObstacleField); it contains obstacle (+) ball(R + d_s) and exceeds it
// near edges and corners (by up to (R + d_s)(sqrt 3 - 1) at a vertex), where the assistant does act.
// A free cycle also needs the operator command inside the input box and the velocity v +- noise,
// now and at the next sample (v +- noise + a_h Ts), inside the velocity box shrunk by the tube velocity
// margin: the limits a user asked for, as far as they bind in this cycle (the assistant's own
// free-space rule, docs/methods.md "Out of the way"). Needless intervention = a free cycle with
// |a - a_h| > 1e-9 m/s²; the target is exactly zero (the CI campaign test fails otherwise).
//
// Units: SI. Failure modes: bad options throw InvalidArgument naming the field; a run that throws is
// recorded with `error` set (never silently dropped).

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/runner.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::io {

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
[[nodiscard]] StartCheck check_start(const Scenario& scenario);

struct GeneratedScenario {
  Scenario scenario;  ///< method = guarded (overridden per run), seed = campaign_run_seed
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

/// Per-cycle evaluation of a run (see the header comment).
struct CycleEvaluation {
  std::vector<std::uint8_t> reachable;  ///< per log row: 1 = an obstacle may be reachable
  std::vector<std::uint8_t> free;       ///< per log row: 1 = free cycle
};
[[nodiscard]] CycleEvaluation evaluate_cycles(const RunOutput& run);

/// Log-binned cycle-time histogram: bin b holds t in [2^((b-1)/8), 2^(b/8)) µs (bin 0: t < 1 µs).
struct CycleHistogram {
  std::map<int, std::int64_t> bins;
  void add(double us);
  void merge(const CycleHistogram& other);
  [[nodiscard]] std::int64_t count() const;
  /// Upper edge of the bin holding the nearest-rank q-quantile (0 when empty) [µs].
  [[nodiscard]] double quantile(double q) const;
};

/// One (run index, method) result: one JSON line of runs.jsonl.
struct RunRecord {
  std::int64_t index = 0;
  std::string scenario;  ///< generated name
  std::string family;
  std::string pilot;
  std::string method;
  std::uint64_t seed = 0;
  bool guaranteed = false;  ///< method in {terminal, tube, guarded} and the run inside its scope
  bool static_obstacles = true;
  bool disturbed = false;
  int attempts = 1;
  std::string error;  ///< non-empty: the run threw (message)
  bool collided = false;
  std::optional<double> min_clearance_m;  ///< absent = +inf (no obstacle)
  double intervention_rms = 0.0;
  double max_corrective = 0.0;
  int steps = 0;
  int correcting_steps = 0;
  int fallback_steps = 0;
  int infeasible_steps = 0;
  int vehicle_failures = 0;
  int free_cycles = 0;
  double free_sq_sum = 0.0;  ///< Σ |a − a_h|² over free cycles [m²/s⁴]
  double free_max = 0.0;     ///< max |a − a_h| over free cycles [m/s²]
  int free_intervening = 0;  ///< free cycles with |a − a_h| > 1e-9 m/s²
  /// Free cycles by assist::Status (in assist::kAllStatuses order): why the assistant acted when nothing
  /// was reachable.
  std::array<int, assist::kAllStatuses.size()> free_status{};
  bool all_free = false;           ///< every cycle of the run was free
  double deadline_us = 0.0;        ///< the effective per-cycle deadline
  int over_deadline = 0;           ///< cycles with cycle_us > deadline_us
  int over_deadline_fallback = 0;  ///< of those, cycles whose status was a fallback or braking
  CycleTimeStats cycle_us;
  CycleHistogram cycle_histogram;
  bool reached_goal = false;
  std::string replay;                     ///< collision file (relative to the campaign dir), "" if none
  std::optional<bool> replay_reproduces;  ///< a deterministic re-run gave the same min clearance
};

[[nodiscard]] nlohmann::json record_to_json(const RunRecord& record);
/// Throws InvalidArgument naming the key.
[[nodiscard]] RunRecord record_from_json(const nlohmann::json& json);
/// Parses runs.jsonl text (one record per non-empty line); throws InvalidArgument naming the line.
[[nodiscard]] std::vector<RunRecord> parse_records(std::string_view jsonl,
                                                   std::string_view source = "runs.jsonl");

/// Flies `generated` with `method` and evaluates it (the record has no replay set; the caller saves it).
[[nodiscard]] RunRecord run_campaign_case(const GeneratedScenario& generated, assist::Method method,
                                          const CampaignOptions& options, RunOutput* output = nullptr);

/// The scenario of a record as a replayable file: method and seed set, duration = the campaign's.
[[nodiscard]] Scenario replay_scenario(const GeneratedScenario& generated, assist::Method method,
                                       double duration);

/// One row of the table (a method over one family, or over all families).
struct CampaignGroup {
  std::string method;
  std::string family;  ///< "all" for the method's total, "all (in scope)" for guaranteed runs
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

// ---- soundness at scale ----
struct SoundnessOptions {
  std::uint64_t seed = 1;
  std::int64_t trajectories = 1000000;  ///< total over all configurations and set kinds
  int configurations = 100;             ///< configurations drawn by generate_scenario(seed, i)
  int threads = 1;
};
struct SoundnessKind {
  std::string kind;  ///< "forward_reach", "forward_reach_robust", "deviation", "mrpi"
  std::int64_t trajectories = 0;
  std::int64_t states_checked = 0;
  std::int64_t violations = 0;  ///< states outside their ellipsoid by more than 1e-9 relative
  double max_level = 0.0;       ///< max (x − q)ᵀ Q⁻¹ (x − q) seen (1 = boundary)
};
struct SoundnessReport {
  std::vector<SoundnessKind> kinds;
  int configurations = 0;
  [[nodiscard]] std::int64_t trajectories() const;
  [[nodiscard]] std::int64_t violations() const;
};
/// Samples trajectories inside the sets the assistant uses: forward reach ellipsoids (Ch. 5, inputs
/// around the operator command inside the input box), deviation ellipsoids (Ch. 6, disturbance in W)
/// and the tube's mRPI ellipsoid (Ch. 7, e[k+1] = A_K e[k] + B_d w from e[0] in S), for the configurations
/// (rate, horizon, limits, W) of the campaign generator.
[[nodiscard]] SoundnessReport soundness_check(const SoundnessOptions& options);
[[nodiscard]] nlohmann::json soundness_to_json(const SoundnessReport& report);

}  // namespace safeteleop::io
