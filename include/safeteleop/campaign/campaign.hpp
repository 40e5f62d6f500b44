#pragma once
// The randomized safety campaign (docs/safety.md) as one call: randomized scenarios from documented
// families (generator.hpp), flown by several methods and evaluated independently of the assistant
// (runner.hpp), tabulated per family and method (table.hpp); soundness sampling in soundness.hpp.
//
// run(settings, dir, progress) flies the runs of one shard on a thread pool and writes into dir:
//   runs.jsonl      one record per (run index, method), sorted by (index, method)
//   table.json      table_to_json of the records; table.md its markdown under a title line
//   campaign.json   what was run (seed, runs, shard, methods, families, duration, timing, ground,
//                   threads, wall_s: the only field that depends on the machine)
//   collisions/<scenario>-<method>.yaml   per collision, a replayable scenario (`safeteleop run FILE
//                   --no-timing`); it is written, parsed back and flown again deterministically, and
//                   the record says whether that gives the same minimum clearance (replay_reproduces)
// merge(dirs, out) combines the runs.jsonl of shard directories (copying their collision files) and
// writes runs.jsonl, table.json and table.md: merged shards give exactly the unsharded table and records.
// run_soundness(options, dir) runs soundness_check and writes dir/soundness.json.
//
// Determinism: with CampaignOptions::record_timing = false the records, the tables and the collision
// files are a function of (CampaignOptions, shard) only, byte for byte, whatever the thread count.
// Threads: run() starts `threads` workers (0 = std::thread::hardware_concurrency()); `progress` is
// called on the calling thread, about every progress_interval_s and once at the end (final = true).
// Failure modes: bad settings throw InvalidArgument naming the field (before any run); a directory or
// file that cannot be written / read throws InvalidArgument naming the path; a run that throws is a
// record with `error` set (counted in Result::errors), never dropped.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "safeteleop/campaign/generator.hpp"
#include "safeteleop/campaign/runner.hpp"
#include "safeteleop/campaign/soundness.hpp"
#include "safeteleop/campaign/table.hpp"

namespace safeteleop::campaign {

/// The slice i/n of a campaign: the run indices j with j mod n == i.
struct Shard {
  std::int64_t index = 0;
  std::int64_t count = 1;
  [[nodiscard]] std::string to_string() const;  ///< "i/n"
};
/// Parses "i/n" with 0 <= i < n; throws InvalidArgument naming `field`.
[[nodiscard]] Shard parse_shard(std::string_view text, std::string_view field = "--shard");

struct RunSettings {
  CampaignOptions options;
  Shard shard;
  int threads = 0;                   ///< worker threads; 0 = all cores
  double progress_interval_s = 1.0;  ///< how often `progress` is called while the runs go on
  void validate() const;
};

/// Where a campaign is (for progress lines).
struct Progress {
  std::size_t done = 0;     ///< scenarios finished (each flown by every method)
  std::size_t total = 0;    ///< scenarios in the shard
  std::size_t methods = 0;  ///< methods per scenario
  std::int64_t collisions = 0;
  std::int64_t guaranteed_collisions = 0;  ///< of guaranteed methods in scope
  double elapsed_s = 0.0;
  bool final = false;  ///< the last call, after every worker has finished
};
using ProgressCallback = std::function<void(const Progress&)>;

/// What run() / merge() wrote.
struct Result {
  std::vector<RunRecord> records;  ///< sorted by (index, method), as in runs.jsonl
  CampaignTable table;
  std::string markdown;       ///< table.md
  std::int64_t errors = 0;    ///< records with `error` set
  std::size_t scenarios = 0;  ///< run(): scenarios of the shard
  int threads = 0;            ///< run(): workers used
  double wall_s = 0.0;        ///< run(): wall time of the runs [s]
};

/// Runs the shard of `settings` into `dir` (created; see the header comment).
[[nodiscard]] Result run(const RunSettings& settings, const std::filesystem::path& dir,
                         const ProgressCallback& progress = {});
/// Merges the runs.jsonl (and collision files) of `dirs` into `out` (created). Throws InvalidArgument
/// naming the file for an unreadable or malformed runs.jsonl, or for two different records of one
/// (index, method).
[[nodiscard]] Result merge(const std::vector<std::filesystem::path>& dirs, const std::filesystem::path& out);

struct SoundnessRun {
  SoundnessReport report;
  double wall_s = 0.0;
  std::filesystem::path file;  ///< the soundness.json written
};
/// soundness_check(options) and dir/soundness.json (its soundness_to_json plus seed and wall_s).
[[nodiscard]] SoundnessRun run_soundness(const SoundnessOptions& options, const std::filesystem::path& dir);

}  // namespace safeteleop::campaign
