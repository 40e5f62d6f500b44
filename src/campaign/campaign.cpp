// The campaign as one call (thread pool, shards, collision replay files, outputs, merge): see
// include/safeteleop/campaign/campaign.hpp.
#include "safeteleop/campaign/campaign.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "safeteleop/core/error.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/files.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::campaign {

namespace fs = std::filesystem;

std::string Shard::to_string() const { return std::to_string(index) + "/" + std::to_string(count); }

Shard parse_shard(std::string_view text_in, std::string_view field) {
  const std::string text(text_in);
  const auto slash = text.find('/');
  std::int64_t i = -1, n = -1;
  try {
    if (slash != std::string::npos) {
      std::size_t used = 0;
      i = std::stoll(text.substr(0, slash), &used);
      if (used != slash) i = -1;
      n = std::stoll(text.substr(slash + 1), &used);
      if (used != text.size() - slash - 1) n = -1;
    }
  } catch (const std::exception&) {
    i = n = -1;
  }
  if (n < 1 || i < 0 || i >= n)
    throw InvalidArgument(std::string(field) + ": expected i/n with 0 <= i < n (got '" + text + "')");
  return {i, n};
}

void RunSettings::validate() const {
  options.validate();
  require(shard.count >= 1 && shard.index >= 0 && shard.index < shard.count, "shard",
          "expected i/n with 0 <= i < n", static_cast<double>(shard.index));
  require(threads >= 0, "threads", "must be >= 0", threads);
  require(progress_interval_s > 0.0, "progress_interval_s", "must be > 0 s", progress_interval_s);
}

namespace {

std::string jsonl_of(const std::vector<RunRecord>& records) {
  std::string text;
  for (const RunRecord& r : records) text += record_to_json(r).dump() + "\n";
  return text;
}

/// Sorts the records, writes runs.jsonl, table.json, table.md.
Result write_outputs(const fs::path& dir, std::vector<RunRecord> records, const std::string& title) {
  std::sort(records.begin(), records.end(), [](const RunRecord& a, const RunRecord& b) {
    return std::make_pair(a.index, a.method) < std::make_pair(b.index, b.method);
  });
  Result result;
  result.table = campaign_table(records);
  io::write_text_file((dir / "runs.jsonl").string(), jsonl_of(records));
  io::write_text_file((dir / "table.json").string(), table_to_json(result.table).dump(2) + "\n");
  result.markdown = "# " + title + "\n" + table_markdown(result.table);
  io::write_text_file((dir / "table.md").string(), result.markdown);
  for (const RunRecord& r : records) result.errors += r.error.empty() ? 0 : 1;
  result.records = std::move(records);
  return result;
}

void make_dirs(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InvalidArgument(dir.string() + ": cannot create directory (" + ec.message() + ")");
}

/// Scenario `index` flown by every method of `o`; collision files written into `dir` under `file_mutex`.
std::vector<RunRecord> run_index(std::int64_t index, const CampaignOptions& o, const fs::path& dir,
                                 std::mutex& file_mutex, std::atomic<std::int64_t>& collisions,
                                 std::atomic<std::int64_t>& guaranteed_collisions) {
  std::vector<RunRecord> out;
  std::optional<GeneratedScenario> g;
  std::string gen_error;
  try {
    g = generate_scenario(o.seed, index, o);
  } catch (const std::exception& e) {
    gen_error = e.what();
  }
  for (const assist::Method method : o.methods) {
    RunRecord r;
    if (!g) {
      r.index = index;
      r.method = assist::to_string(method);
      r.family = to_string(campaign_family(index, o));
      r.seed = campaign_run_seed(o.seed, index);
      r.error = "generator: " + gen_error;
      out.push_back(std::move(r));
      continue;
    }
    try {
      r = run_campaign_case(*g, method, o);
      r.index = index;
      if (r.collided) {
        ++collisions;
        if (r.guaranteed) ++guaranteed_collisions;
        const io::Scenario replay = replay_scenario(*g, method, o.duration);
        r.replay = "collisions/" + g->scenario.name + "-" + assist::to_string(method) + ".yaml";
        {
          const std::lock_guard lock(file_mutex);
          io::write_text_file((dir / r.replay).string(),
                              "# safeteleop campaign collision: " + g->scenario.description +
                                  "\n# replay: " + "safeteleop run " + r.replay + " --no-timing\n" +
                                  io::write_scenario(replay));
        }
        // the file, loaded back and flown deterministically, must give the same minimum clearance
        flight::RunOptions ro;
        ro.record_timing = false;
        ro.snapshots = 0;
        const flight::RunOutput again =
            flight::run_scenario(io::parse_scenario(io::write_scenario(replay), r.replay), ro);
        r.replay_reproduces = again.summary.collided && r.min_clearance_m.has_value() &&
                              again.summary.min_clearance_m == *r.min_clearance_m;
      }
    } catch (const std::exception& e) {
      r.index = index;
      r.method = assist::to_string(method);
      r.family = to_string(g->family);
      r.scenario = g->scenario.name;
      r.seed = g->scenario.seed;
      r.error = e.what();
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

Result run(const RunSettings& settings, const fs::path& dir, const ProgressCallback& progress) {
  settings.validate();
  const CampaignOptions& o = settings.options;
  const int threads = settings.threads > 0
                          ? settings.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  make_dirs(dir / "collisions");

  std::vector<std::int64_t> indices;
  for (std::int64_t i = settings.shard.index; i < o.runs; i += settings.shard.count) indices.push_back(i);
  std::vector<std::vector<RunRecord>> results(indices.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<std::int64_t> collisions{0}, guaranteed_collisions{0};
  std::mutex file_mutex;
  auto worker = [&] {
    for (;;) {
      const std::size_t slot = next.fetch_add(1);
      if (slot >= indices.size()) return;
      results[slot] = run_index(indices[slot], o, dir, file_mutex, collisions, guaranteed_collisions);
      ++done;
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  const auto report = [&](bool final) {
    if (!progress) return;
    Progress p;
    p.done = done.load();
    p.total = indices.size();
    p.methods = o.methods.size();
    p.collisions = collisions.load();
    p.guaranteed_collisions = guaranteed_collisions.load();
    p.elapsed_s = elapsed();
    p.final = final;
    progress(p);
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  while (done.load() < indices.size()) {
    std::this_thread::sleep_for(std::chrono::duration<double>(settings.progress_interval_s));
    report(false);
  }
  for (std::thread& t : pool) t.join();
  report(true);
  const double wall = elapsed();

  std::vector<RunRecord> records;
  for (auto& rs : results) {
    for (auto& r : rs) records.push_back(std::move(r));
  }
  nlohmann::json meta;
  meta["seed"] = o.seed;
  meta["runs"] = o.runs;
  meta["shard"] = settings.shard.to_string();
  meta["scenarios_in_shard"] = indices.size();
  std::vector<std::string> methods, families;
  for (const assist::Method m : o.methods) methods.emplace_back(assist::to_string(m));
  for (const CampaignFamily f : o.families) families.emplace_back(to_string(f));
  meta["methods"] = methods;
  meta["families"] = families;
  meta["duration_s"] = o.duration;
  meta["timing"] = o.record_timing;
  meta["ground"] = o.ground;
  meta["threads"] = threads;
  meta["wall_s"] = wall;
  io::write_text_file((dir / "campaign.json").string(), meta.dump(2) + "\n");
  const std::string title = "Campaign seed " + std::to_string(o.seed) + ", runs " + std::to_string(o.runs) +
                            (settings.shard.count > 1 ? ", shard " + settings.shard.to_string() : "") + ", " +
                            std::to_string(o.duration) + " s each" + (o.record_timing ? "" : " (timing off)");
  Result result = write_outputs(dir, std::move(records), title);
  result.scenarios = indices.size();
  result.threads = threads;
  result.wall_s = wall;
  return result;
}

Result merge(const std::vector<fs::path>& dirs, const fs::path& out) {
  std::vector<RunRecord> records;
  make_dirs(out / "collisions");
  for (const fs::path& dir : dirs) {
    const fs::path file = dir / "runs.jsonl";
    std::vector<RunRecord> rs = parse_records(io::read_text_file(file.string()), file.string());
    for (RunRecord& r : rs) {
      if (!r.replay.empty() && fs::exists(dir / r.replay) && fs::absolute(dir) != fs::absolute(out)) {
        fs::copy_file(dir / r.replay, out / r.replay, fs::copy_options::overwrite_existing);
      }
      records.push_back(std::move(r));
    }
  }
  return write_outputs(out, std::move(records),
                       "Campaign merged from " + std::to_string(dirs.size()) + " dirs");
}

SoundnessRun run_soundness(const SoundnessOptions& options, const fs::path& dir) {
  SoundnessRun out;
  const auto t0 = std::chrono::steady_clock::now();
  out.report = soundness_check(options);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j = soundness_to_json(out.report);
  j["seed"] = options.seed;
  j["wall_s"] = out.wall_s;
  make_dirs(dir);
  out.file = dir / "soundness.json";
  io::write_text_file(out.file.string(), j.dump(2) + "\n");
  return out;
}

}  // namespace safeteleop::campaign
