#pragma once
// One campaign run: a generated scenario flown by one method (flight::run_scenario), evaluated
// independently of the assistant, as one record (one JSON line of runs.jsonl).
//
// Reachability (evaluate_cycles): a cycle is "free" when NO obstacle is reachable within the horizon
// T = N Ts, decided from the true logged state only: the vehicle's reachable positions over [0, T] lie
// in the box p + [d-, d+] (per axis, initial velocity +- velocity noise, acceleration in the input box
// widened by the disturbance bound, no velocity cap), widened by the position noise; a moving obstacle
// is displaced by at most [min(0, v T), max(0, v T)] +- spread, v the velocity the assistant was told this
// cycle and the spread that of the uncertainty stated to the assistant (per-axis extents of E(0, Q_state)
// and (T²/2) E(0, Q_accel), at least the true bound a_bound T²/2). Cycles that are free only against the
// true bound (the stated ellipsoid is larger than the simulated box of accelerations) are counted on their
// own (RunRecord::stated_only_cycles, stated_only_intervening): the assistant acts on what it was told. Not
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
// Units: SI. Failure modes: a record that does not parse throws InvalidArgument naming the key / line.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/campaign/generator.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::campaign {

/// Per-cycle evaluation of a run (see the header comment).
struct CycleEvaluation {
  std::vector<std::uint8_t> reachable;  ///< per log row: 1 = an obstacle may be reachable
  std::vector<std::uint8_t> free;       ///< per log row: 1 = free cycle
  /// The same with moving obstacles judged by the true bound of their simulated motion instead of the
  /// uncertainty stated to the assistant (a superset of `free`: stated sets contain the true motion).
  std::vector<std::uint8_t> reachable_true;
  std::vector<std::uint8_t> free_true;
};
[[nodiscard]] CycleEvaluation evaluate_cycles(const flight::RunOutput& run);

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
  /// Moving obstacles: the largest speed any of them reached in the run, as a share of the speed the vehicle
  /// can fly in that direction (max over cycles and axes of |v_i| / v_max,i, v the logged velocity of the
  /// obstacle, v_max from the velocity box on the side of the motion). 0 with static obstacles only.
  double obstacle_speed_ratio = 0.0;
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
  /// Cycles free against the moving obstacles' true motion bounds but not against the uncertainty stated to
  /// the assistant (CycleEvaluation::free_true and not free), and of those the ones with |a − a_h| > 1e-9.
  int stated_only_cycles = 0;
  int stated_only_intervening = 0;
  /// Free cycles by assist::Status (in assist::kAllStatuses order): why the assistant acted when nothing
  /// was reachable.
  std::array<int, assist::kAllStatuses.size()> free_status{};
  bool all_free = false;           ///< every cycle of the run was free
  double deadline_us = 0.0;        ///< the effective per-cycle deadline
  int over_deadline = 0;           ///< cycles with cycle_us > deadline_us
  int over_deadline_fallback = 0;  ///< of those, cycles whose status was a fallback or braking
  io::CycleTimeStats cycle_us;
  CycleHistogram cycle_histogram;
  bool reached_goal = false;
  std::string replay;                     ///< collision file (relative to the campaign dir), "" if none
  std::optional<bool> replay_reproduces;  ///< a deterministic re-run gave the same min clearance
};

/// RunRecord::obstacle_speed_ratio of a flown scenario from its obstacle log
/// (flight::RunOutput::obstacle_log).
[[nodiscard]] double obstacle_speed_ratio(const io::Scenario& scenario,
                                          const std::vector<io::ObstacleRow>& obstacle_log);

[[nodiscard]] nlohmann::json record_to_json(const RunRecord& record);
/// Throws InvalidArgument naming the key.
[[nodiscard]] RunRecord record_from_json(const nlohmann::json& json);
/// Parses runs.jsonl text (one record per non-empty line); throws InvalidArgument naming the line.
[[nodiscard]] std::vector<RunRecord> parse_records(std::string_view jsonl,
                                                   std::string_view source = "runs.jsonl");

/// Flies `generated` with `method` and evaluates it (the record has no replay set; the caller saves it).
[[nodiscard]] RunRecord run_campaign_case(const GeneratedScenario& generated, assist::Method method,
                                          const CampaignOptions& options,
                                          flight::RunOutput* output = nullptr);

/// The scenario of a record as a replayable file: method and seed set, duration = the campaign's.
[[nodiscard]] io::Scenario replay_scenario(const GeneratedScenario& generated, assist::Method method,
                                           double duration);

}  // namespace safeteleop::campaign
