// `safeteleop campaign`: the randomized safety campaign (docs/safety.md).
//   safeteleop campaign [--runs N] [--seed S] [--methods a,b] [--families f,g] [--threads T] [--out DIR]
//                       [--shard i/n] [--duration D] [--no-timing] [--ground] [--fail-on-collision]
//   safeteleop campaign --soundness [--samples N] [--seed S] [--threads T] [--out DIR]
//   safeteleop campaign merge DIR... --out DIR [--fail-on-collision]
//   safeteleop campaign alloc-probe [--cycles N] [--method M]      (the zero-allocation check)
//   safeteleop campaign [--seed S] [--families ...] scenario INDEX [--out FILE]   (one generated scenario)
// Output DIR: runs.jsonl (one record per run and method), table.json, table.md, campaign.json (what
// was run) and collisions/<scenario>-<method>.yaml (replay: `safeteleop run FILE --no-timing`).
// Exit 0; 1 when a run threw or, with --fail-on-collision, when a guaranteed method collided in scope.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include "cli_method.hpp"
#include "commands.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/io/campaign.hpp"
#include "safeteleop/io/report.hpp"
#include "safeteleop/io/runner.hpp"
#include "safeteleop/io/scenario.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SAFETELEOP_CLI_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SAFETELEOP_CLI_ASAN 1
#endif
#endif

#ifdef SAFETELEOP_CLI_ASAN
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif

namespace safeteleop::cli {

namespace {

namespace fs = std::filesystem;

struct CampaignArgs {
  std::int64_t runs = 100;
  std::uint64_t seed = 1;
  std::string methods = "terminal,tube,guarded";
  std::string families;
  int threads = 0;
  std::string out;
  std::string shard = "0/1";
  double duration = 8.0;
  bool no_timing = false;
  bool ground = false;
  bool fail_on_collision = false;
  bool progress = false;
  bool soundness = false;
  std::int64_t samples = 1000000;
  int configurations = 100;
};

struct MergeArgs {
  std::vector<std::string> dirs;
  std::string out;
  bool fail_on_collision = false;
};

struct ProbeArgs {
  int cycles = 1000;
  std::string method = "guarded";
  std::uint64_t seed = 1;
};

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream list(text);
  std::string item;
  while (std::getline(list, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::pair<std::int64_t, std::int64_t> parse_shard(const std::string& text) {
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
    throw InvalidArgument("--shard: expected i/n with 0 <= i < n (got '" + text + "')");
  return {i, n};
}

int default_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

std::string jsonl_of(const std::vector<io::RunRecord>& records) {
  std::string text;
  for (const io::RunRecord& r : records) text += io::record_to_json(r).dump() + "\n";
  return text;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument(path.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Writes runs.jsonl, table.json, table.md; prints the markdown; returns the exit code.
int write_outputs(const fs::path& dir, std::vector<io::RunRecord> records, const std::string& title,
                  bool fail_on_collision) {
  std::sort(records.begin(), records.end(), [](const io::RunRecord& a, const io::RunRecord& b) {
    return std::make_pair(a.index, a.method) < std::make_pair(b.index, b.method);
  });
  const io::CampaignTable table = io::campaign_table(records);
  io::write_text_file((dir / "runs.jsonl").string(), jsonl_of(records));
  io::write_text_file((dir / "table.json").string(), io::table_to_json(table).dump(2) + "\n");
  const std::string md = "# " + title + "\n" + io::table_markdown(table);
  io::write_text_file((dir / "table.md").string(), md);
  std::cout << md << "\nreport: " << dir.string() << "/ (table.md, table.json, runs.jsonl, collisions/)\n";
  std::int64_t errors = 0;
  for (const io::RunRecord& r : records) errors += r.error.empty() ? 0 : 1;
  if (errors > 0) {
    std::cerr << "[campaign] " << errors << " run(s) failed with an error (see runs.jsonl)\n";
    return kExitFailure;
  }
  if (fail_on_collision && !table.guaranteed_collisions.empty()) {
    std::cerr << "[campaign] " << table.guaranteed_collisions.size()
              << " collision(s) of guaranteed methods in scope:\n";
    for (const io::RunRecord& r : table.guaranteed_collisions) {
      std::cerr << "  run " << r.index << " " << r.family << " " << r.method << " seed " << r.seed
                << " min clearance " << (r.min_clearance_m ? *r.min_clearance_m : 0.0) << " m, replay "
                << (dir / r.replay).string() << "\n";
    }
    return kExitFailure;
  }
  return kExitOk;
}

int run_soundness(const CampaignArgs& a) {
  io::SoundnessOptions o;
  o.seed = a.seed;
  o.trajectories = a.samples;
  o.configurations = a.configurations;
  o.threads = a.threads > 0 ? a.threads : default_threads();
  const auto t0 = std::chrono::steady_clock::now();
  const io::SoundnessReport report = io::soundness_check(o);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j = io::soundness_to_json(report);
  j["seed"] = a.seed;
  j["wall_s"] = secs;
  const fs::path dir =
      a.out.empty() ? fs::path("runs/soundness-s" + std::to_string(a.seed)) : fs::path(a.out);
  fs::create_directories(dir);
  io::write_text_file((dir / "soundness.json").string(), j.dump(2) + "\n");
  std::cout << "soundness: " << report.trajectories() << " sampled trajectories over "
            << report.configurations << " configurations, " << report.violations()
            << " states outside their ellipsoid (" << secs << " s)\n";
  for (const io::SoundnessKind& k : report.kinds) {
    std::cout << "  " << k.kind << ": " << k.trajectories << " trajectories, " << k.states_checked
              << " states, " << k.violations << " violations, max level " << k.max_level << "\n";
  }
  std::cout << "report: " << (dir / "soundness.json").string() << "\n";
  return report.violations() == 0 ? kExitOk : kExitFailure;
}

int run_campaign(const CampaignArgs& a) {
  if (a.soundness) return run_soundness(a);
  io::CampaignOptions o;
  o.seed = a.seed;
  o.runs = a.runs;
  o.duration = a.duration;
  o.record_timing = !a.no_timing;
  o.ground = a.ground;
  o.methods.clear();
  for (const std::string& m : split(a.methods)) o.methods.push_back(parse_method_arg(m, "--methods"));
  for (const std::string& f : split(a.families)) o.families.push_back(io::parse_family(f));
  o.validate();
  const auto [shard, shards] = parse_shard(a.shard);
  const int threads = a.threads > 0 ? a.threads : default_threads();
  const fs::path dir = a.out.empty() ? fs::path("runs/campaign-s" + std::to_string(a.seed)) : fs::path(a.out);
  fs::create_directories(dir / "collisions");

  std::vector<std::int64_t> indices;
  for (std::int64_t i = shard; i < o.runs; i += shards) indices.push_back(i);
  std::vector<std::vector<io::RunRecord>> results(indices.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<std::int64_t> collisions{0}, guaranteed_collisions{0};
  std::mutex file_mutex;
  auto worker = [&] {
    for (;;) {
      const std::size_t slot = next.fetch_add(1);
      if (slot >= indices.size()) return;
      const std::int64_t index = indices[slot];
      std::vector<io::RunRecord>& out = results[slot];
      std::optional<io::GeneratedScenario> g;
      std::string gen_error;
      try {
        g = io::generate_scenario(o.seed, index, o);
      } catch (const std::exception& e) {
        gen_error = e.what();
      }
      for (const assist::Method method : o.methods) {
        io::RunRecord r;
        if (!g) {
          r.index = index;
          r.method = io::method_name(method);
          r.family = io::to_string(io::campaign_family(index, o));
          r.seed = io::campaign_run_seed(o.seed, index);
          r.error = "generator: " + gen_error;
          out.push_back(std::move(r));
          continue;
        }
        try {
          r = io::run_campaign_case(*g, method, o);
          r.index = index;
          if (r.collided) {
            ++collisions;
            if (r.guaranteed) ++guaranteed_collisions;
            const io::Scenario replay = io::replay_scenario(*g, method, o.duration);
            r.replay = "collisions/" + g->scenario.name + "-" + io::method_name(method) + ".yaml";
            {
              const std::lock_guard lock(file_mutex);
              io::write_text_file((dir / r.replay).string(),
                                  "# safeteleop campaign collision: " + g->scenario.description +
                                      "\n# replay: " + "safeteleop run " + r.replay + " --no-timing\n" +
                                      io::write_scenario(replay));
            }
            // the file, loaded back and flown deterministically, must give the same minimum clearance
            io::RunOptions ro;
            ro.record_timing = false;
            ro.snapshots = 0;
            const io::RunOutput again =
                io::run_scenario(io::parse_scenario(io::write_scenario(replay), r.replay), ro);
            r.replay_reproduces = again.summary.collided && r.min_clearance_m.has_value() &&
                                  again.summary.min_clearance_m == *r.min_clearance_m;
          }
        } catch (const std::exception& e) {
          r.index = index;
          r.method = io::method_name(method);
          r.family = io::to_string(g->family);
          r.scenario = g->scenario.name;
          r.seed = g->scenario.seed;
          r.error = e.what();
        }
        out.push_back(std::move(r));
      }
      ++done;
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  std::size_t last_reported = 0;
  auto report = [&](bool final) {
    const std::size_t d = done.load();
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rate = secs > 0.0 ? static_cast<double>(d) / secs : 0.0;
    const double eta = rate > 0.0 ? static_cast<double>(indices.size() - d) / rate : 0.0;
    char line[256];
    std::snprintf(line, sizeof line,
                  "[campaign] %zu/%zu scenarios x %zu methods, %lld collisions (%lld guaranteed in scope), "
                  "%.1f scen/s, elapsed %.0f s, eta %.0f s",
                  d, indices.size(), o.methods.size(), static_cast<long long>(collisions.load()),
                  static_cast<long long>(guaranteed_collisions.load()), rate, secs, eta);
    if (tty) {
      std::cerr << '\r' << line << (final ? "\n" : "") << std::flush;
    } else if (final ||
               d >= last_reported + std::max<std::size_t>(1, indices.size() / (a.progress ? 100 : 10))) {
      std::cerr << line << '\n' << std::flush;
      last_reported = d;
    }
  };
  while (done.load() < indices.size()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(tty ? 250 : 1000));
    report(false);
  }
  for (std::thread& t : pool) t.join();
  report(true);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<io::RunRecord> records;
  for (auto& rs : results) {
    for (auto& r : rs) records.push_back(std::move(r));
  }
  nlohmann::json meta;
  meta["seed"] = o.seed;
  meta["runs"] = o.runs;
  meta["shard"] = a.shard;
  meta["scenarios_in_shard"] = indices.size();
  meta["methods"] = split(a.methods);
  meta["families"] = split(a.families);
  meta["duration_s"] = o.duration;
  meta["timing"] = o.record_timing;
  meta["ground"] = o.ground;
  meta["threads"] = threads;
  meta["wall_s"] = wall;
  io::write_text_file((dir / "campaign.json").string(), meta.dump(2) + "\n");
  const std::string title = "Campaign seed " + std::to_string(o.seed) + ", runs " + std::to_string(o.runs) +
                            (shards > 1 ? ", shard " + a.shard : "") + ", " + std::to_string(o.duration) +
                            " s each" + (o.record_timing ? "" : " (timing off)");
  return write_outputs(dir, std::move(records), title, a.fail_on_collision);
}

int run_merge(const MergeArgs& a) {
  std::vector<io::RunRecord> records;
  const fs::path out(a.out);
  fs::create_directories(out / "collisions");
  for (const std::string& d : a.dirs) {
    const fs::path dir(d);
    std::vector<io::RunRecord> rs =
        io::parse_records(read_file(dir / "runs.jsonl"), (dir / "runs.jsonl").string());
    for (io::RunRecord& r : rs) {
      if (!r.replay.empty() && fs::exists(dir / r.replay) && fs::absolute(dir) != fs::absolute(out)) {
        fs::copy_file(dir / r.replay, out / r.replay, fs::copy_options::overwrite_existing);
      }
      records.push_back(std::move(r));
    }
  }
  return write_outputs(out, std::move(records),
                       "Campaign merged from " + std::to_string(a.dirs.size()) + " dirs",
                       a.fail_on_collision);
}

#ifdef SAFETELEOP_CLI_ASAN
std::atomic<bool> g_counting{false};
std::atomic<long> g_mallocs{0};
void on_malloc(const volatile void*, std::size_t) {
  if (g_counting.load(std::memory_order_relaxed)) g_mallocs.fetch_add(1, std::memory_order_relaxed);
}
void on_free(const volatile void*) {}
#endif

/// Steps the assistant over a campaign scene with no allocation expected after prepare(). Prints
/// "alloc-probe: cycles N" and, under AddressSanitizer, the malloc count of the stepping phase
/// (exit 1 if non-zero). Without ASan the count is taken by the ctest under valgrind (total heap
/// allocations must not depend on N).
int run_probe(const ProbeArgs& a) {
  io::CampaignOptions o;
  o.families = {io::CampaignFamily::pillar_forest, io::CampaignFamily::moving_crossing,
                io::CampaignFamily::disturbance, io::CampaignFamily::wall_head_on,
                io::CampaignFamily::gap_narrow};
  std::vector<io::GeneratedScenario> scenes;
  for (int i = 0; i < 5; ++i) scenes.push_back(io::generate_scenario(a.seed, i, o));
  const assist::Method method = parse_method_arg(a.method, "--method");
  struct Setup {
    std::vector<geometry::Polytope> shapes;
    std::vector<assist::Obstacle> obstacles;
    std::unique_ptr<assist::Assistant> assistant;
    State state;
  };
  std::vector<Setup> setups(scenes.size());
  for (std::size_t s = 0; s < scenes.size(); ++s) {
    const io::Scenario& sc = scenes[s].scenario;
    Setup& u = setups[s];
    for (const io::ObstacleSpec& spec : sc.obstacles) u.shapes.push_back(io::make_polytope(spec));
    for (std::size_t i = 0; i < u.shapes.size(); ++i) {
      assist::Obstacle ob;
      ob.shape = &u.shapes[i];
      ob.id = static_cast<int>(i);
      if (sc.obstacles[i].motion) {
        ob.velocity_W = sc.obstacles[i].motion->velocity;
        ob.Q_accel = sc.obstacles[i].motion->Q_accel;
      }
      u.obstacles.push_back(ob);
    }
    assist::Options opt = sc.assist;
    opt.method = method;
    opt.deadline_us = 1e9;
    u.assistant = std::make_unique<assist::Assistant>(opt);
    u.assistant->prepare(u.obstacles);
    u.state = sc.vehicle.initial;
  }
  long statuses[assist::kAllStatuses.size()] = {};
#ifdef SAFETELEOP_CLI_ASAN
  __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
  g_counting = true;
#endif
  // ---- stepping phase: nothing below may allocate ----
  for (int k = 0; k < a.cycles; ++k) {
    for (std::size_t s = 0; s < setups.size(); ++s) {
      Setup& u = setups[s];
      const double Ts = 1.0 / u.assistant->options().rate;
      const double t = k * Ts;
      for (assist::Obstacle& ob : u.obstacles) ob.offset_W = t * ob.velocity_W;
      const Vec3 a_h(u.assistant->options().acceleration.upper.x(), (k / 20) % 2 == 0 ? 0.3 : -0.3, 0.0);
      const assist::Result r = u.assistant->step(t, u.state, a_h, u.obstacles);
      ++statuses[static_cast<int>(r.status)];
      const Vec6 x = DoubleIntegrator::A_d(Ts) * u.state.stacked() + DoubleIntegrator::B_d(Ts) * r.a_assisted;
      u.state.p_W = x.head<3>();
      u.state.v_W = x.tail<3>();
    }
  }
#ifdef SAFETELEOP_CLI_ASAN
  g_counting = false;
  const long mallocs = g_mallocs.load();
#endif
  std::printf("alloc-probe: cycles %d, statuses", a.cycles * static_cast<int>(setups.size()));
  for (std::size_t i = 0; i < assist::kAllStatuses.size(); ++i)
    std::printf(" %s %ld", assist::to_string(assist::kAllStatuses[i]), statuses[i]);
  std::printf("\n");
#ifdef SAFETELEOP_CLI_ASAN
  std::printf("alloc-probe: mallocs during stepping (ASan hooks) %ld\n", mallocs);
  return mallocs == 0 ? kExitOk : kExitFailure;
#else
  return kExitOk;
#endif
}

}  // namespace

void add_campaign_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* cmd = app.add_subcommand("campaign", "randomized safety campaign (docs/safety.md)");
  cmd->add_option("--runs", args->runs, "scenarios (each flown by every method)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--seed", args->seed, "campaign seed");
  cmd->add_option("--methods", args->methods, "comma-separated methods (default terminal,tube,guarded)");
  cmd->add_option("--families", args->families, "comma-separated families (default: all)");
  cmd->add_option("--threads", args->threads, "worker threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", args->out, "output directory (default runs/campaign-s<seed>)");
  cmd->add_option("--shard", args->shard, "run the slice i/n: indices j with j mod n == i (default 0/1)");
  cmd->add_option("--duration", args->duration, "simulated seconds per run (default 8)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-timing", args->no_timing,
                "cycle_us = 0 and no wall-clock deadline (exactly reproducible)");
  cmd->add_flag("--ground", args->ground,
                "a ground slab under every scene (z <= 0), so flying below the obstacles' base collides");
  cmd->add_flag("--fail-on-collision", args->fail_on_collision,
                "exit 1 if a guaranteed method (terminal, tube, guarded) collides in scope");
  cmd->add_flag("--progress", args->progress,
                "progress every 1% instead of 10% when stderr is not a terminal");
  cmd->add_flag("--soundness", args->soundness,
                "sample trajectories in the reach / deviation / mRPI ellipsoids");
  cmd->add_option("--samples", args->samples, "--soundness: total sampled trajectories (default 1e6)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--configurations", args->configurations,
                  "--soundness: generator configurations (default 100)")
      ->check(CLI::PositiveNumber);
  cmd->require_subcommand(0, 1);

  auto merge = std::make_shared<MergeArgs>();
  CLI::App* m = cmd->add_subcommand("merge", "combine shard outputs (runs.jsonl) into one table");
  m->add_option("dirs", merge->dirs, "shard output directories")->required();
  m->add_option("--out", merge->out, "output directory")->required();
  m->add_flag("--fail-on-collision", merge->fail_on_collision, "exit 1 on a guaranteed collision in scope");
  m->callback([merge, &exit_code] { exit_code = run_merge(*merge); });

  auto probe = std::make_shared<ProbeArgs>();
  CLI::App* p = cmd->add_subcommand("alloc-probe", "step the assistant with no allocation expected (check)");
  p->add_option("--cycles", probe->cycles, "cycles per scene")->check(CLI::PositiveNumber);
  p->add_option("--method", probe->method, "assistance method (default guarded)");
  p->add_option("--seed", probe->seed, "generator seed");
  p->callback([probe, &exit_code] { exit_code = run_probe(*probe); });

  auto show = std::make_shared<std::pair<std::int64_t, std::string>>(0, "");
  CLI::App* sc = cmd->add_subcommand("scenario", "write the generated scenario of one run index (YAML)");
  sc->add_option("index", show->first, "run index")->required()->check(CLI::NonNegativeNumber);
  sc->add_option("--out", show->second, "file (default: stdout)");
  sc->callback([show, args, &exit_code] {
    io::CampaignOptions o;
    o.seed = args->seed;
    o.duration = args->duration;
    o.ground = args->ground;
    for (const std::string& f : split(args->families)) o.families.push_back(io::parse_family(f));
    const io::GeneratedScenario g = io::generate_scenario(o.seed, show->first, o);
    const std::string text = "# " + g.scenario.description + "\n" + io::write_scenario(g.scenario);
    if (show->second.empty()) {
      std::cout << text;
    } else {
      io::write_text_file(show->second, text);
    }
    exit_code = kExitOk;
  });

  cmd->callback([args, cmd, &exit_code] {
    if (cmd->got_subcommand("merge") || cmd->got_subcommand("alloc-probe") || cmd->got_subcommand("scenario"))
      return;
    exit_code = run_campaign(*args);
  });
}

}  // namespace safeteleop::cli
