#pragma once
// Closed-loop run logs and their summary (what `safeteleop run` writes: log.csv, obstacles.csv,
// summary.json). The summary is a pure function of the log rows (summarize()), so anyone can
// recompute it from log.csv (tests/flight/test_runner.cpp does).
//
// log.csv: one row per assistant cycle k at t_k = k Ts, columns (SI units, world frame, z up)
//   t, px,py,pz, vx,vy,vz      TRUE vehicle state at t_k [s, m, m/s]
//   ahx,ahy,ahz                operator command a_operator held over the cycle [m/s²]
//   ax,ay,az                   assisted command a_assisted held over the cycle [m/s²]
//   status                     assist::Status name ("inactive", "correcting", ...)
//   cycle_us                   wall time of the assistant call [µs] (0 when timing is off)
//   clearance                  min over TRUE obstacles of the exact signed distance between the
//                              vehicle sphere at p(t_k) and the obstacle [m], < 0 = penetration
//   clearance_min              the same minimised over every physics step of the cycle [t_k, t_k+1]
//   active                     obstacles that shaped the region this cycle
// Summary (summary.json):
//   steps = rows; duration_s = simulated time; min_clearance_m = min clearance_min;
//   collided = min_clearance_m < 0; a_c = a − a_h per row: intervention_rms = sqrt(mean |a_c|²),
//   max_corrective = max |a_c| [m/s²]; fallback_steps = rows whose status is a fallback
//   (fallback_previous_plan, fallback_previous_region, braking, tightening_empty); infeasible_steps =
//   rows where no QP answer was used (braking, invalid_input, tightening_empty); correcting_steps =
//   rows where an obstacle changed the command (assist::is_obstacle_status, a ≠ a_h); limited_steps =
//   rows where only the limits changed it (a limit clip); monitoring_steps = rows with status
//   monitoring (obstacles near, command passed through); tightening_empty_steps = rows with status
//   tightening_empty (robust margins leave no plan); reached_goal / time_to_goal_s = first logged t with
//   |p − goal| <= tolerance (cycle resolution); cycle_us: nearest-rank median, p99 and max.
// Numbers are written with 17 significant digits ("%.17g"), so parse_log_csv(log_csv(r)) == r.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/types.hpp"

namespace safeteleop::io {

struct LogRow {
  double t = 0.0;                  ///< s
  State state{};                   ///< true state at t [m, m/s]
  Vec3 a_operator = Vec3::Zero();  ///< m/s²
  Vec3 a_assisted = Vec3::Zero();  ///< m/s²
  assist::Status status = assist::Status::inactive;
  double cycle_us = 0.0;       ///< µs
  double clearance = 0.0;      ///< m, at t
  double clearance_min = 0.0;  ///< m, over the cycle's physics steps
  int active_obstacles = 0;
};

/// One row of obstacles.csv: translation of obstacle `name` from the file's geometry at t.
struct ObstacleRow {
  double t = 0.0;
  int obstacle = 0;  ///< index into the scenario's obstacles
  Vec3 offset_W = Vec3::Zero();
  Vec3 velocity_W =
      Vec3::Zero();  ///< the velocity the assistant was told this cycle [m/s] (not in obstacles.csv)
};

struct CycleTimeStats {
  double median = 0.0, p99 = 0.0, max = 0.0;  ///< µs
};

struct Summary {
  std::string scenario;
  std::string method;
  std::uint64_t seed = 0;
  double duration_s = 0.0;
  int steps = 0;
  bool collided = false;
  double min_clearance_m = 0.0;
  double intervention_rms = 0.0;
  double max_corrective = 0.0;
  int infeasible_steps = 0;
  int fallback_steps = 0;
  /// rows in which an obstacle changed the command (assist::is_obstacle_status and a_assisted ≠ a_operator)
  int correcting_steps = 0;
  /// rows in which only the limits changed it (input box, next-sample velocity box): limit clips
  int limited_steps = 0;
  int monitoring_steps = 0;  ///< rows with status monitoring (obstacles near, the command passed through)
  int tightening_empty_steps = 0;  ///< rows with status tightening_empty (robust margins leave no plan)
  bool reached_goal = false;
  std::optional<double> time_to_goal_s;
  CycleTimeStats cycle_us;
};

/// Goal used by summarize (absent: reached_goal = false).
struct SummaryGoal {
  Vec3 position_W = Vec3::Zero();
  double tolerance = 0.3;
};

/// The summary of a run from its rows (see the header comment for every definition).
[[nodiscard]] Summary summarize(const std::vector<LogRow>& rows, std::string scenario, std::string method,
                                std::uint64_t seed, double duration_s,
                                const std::optional<SummaryGoal>& goal);

/// Nearest-rank percentile q in (0, 1] of `values` (0 for an empty vector).
[[nodiscard]] double percentile(std::vector<double> values, double q);

[[nodiscard]] std::string log_csv(const std::vector<LogRow>& rows);
/// Parses log_csv() output (header checked); throws InvalidArgument naming the line.
[[nodiscard]] std::vector<LogRow> parse_log_csv(std::string_view text);
[[nodiscard]] std::string obstacles_csv(const std::vector<ObstacleRow>& rows,
                                        const std::vector<std::string>& names);

[[nodiscard]] nlohmann::json summary_to_json(const Summary& summary);
/// Throws InvalidArgument naming the missing/mistyped key.
[[nodiscard]] Summary summary_from_json(const nlohmann::json& json);

}  // namespace safeteleop::io
