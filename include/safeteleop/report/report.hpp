#pragma once
// Writing a run to disk and the tables of `run` / `compare`.
//   write_run(run, dir) creates dir and writes: log.csv, summary.json, obstacles.csv (only when
//   obstacles move), steps.jsonl (only when run.steps_jsonl is not empty), top_view.svg, commands.svg,
//   clearance.svg, cycle_time.svg; returns the paths written. Throws InvalidArgument naming the path
//   when a file cannot be written.
//   summary_table(summary): a short human-readable table (the stdout of `safeteleop run`).
//   run_notes(run): why a run looks the way it does when that is not obvious (summary.json "notes").
//   compare_markdown / compare_csv: one row per (method, seed) run with the summary metrics; the
//   markdown adds, when a method has several seeds, a "mean" row per method (collided counted).

#include <string>
#include <vector>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/log.hpp"

namespace safeteleop::report {

[[nodiscard]] std::vector<std::string> write_run(const flight::RunOutput& run, const std::string& dir);

/// has_goal = false: "reached goal" reads "– (no goal in the scenario)" instead of "no".
[[nodiscard]] std::string summary_table(const io::Summary& summary, bool has_goal = true);

/// Plain-language notes on a run a user would otherwise puzzle over (empty when there is nothing
/// to say), e.g. why the vehicle never moved. `safeteleop run` prints them; summary.json carries
/// them as "notes".
[[nodiscard]] std::vector<std::string> run_notes(const flight::RunOutput& run);

/// Column names of compare_csv (first line).
[[nodiscard]] std::vector<std::string> compare_columns();
[[nodiscard]] std::string compare_csv(const std::vector<io::Summary>& runs);
/// has_goal = false: "reached goal" reads "– (no goal)"; cycle times not recorded (all 0) read "–".
[[nodiscard]] std::string compare_markdown(const std::vector<io::Summary>& runs, bool has_goal = true);

}  // namespace safeteleop::report
