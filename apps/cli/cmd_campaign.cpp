// `safeteleop campaign`: the randomized safety campaign (docs/safety.md). Parses the arguments, calls
// campaign::run / campaign::merge / campaign::run_soundness (include/safeteleop/campaign/campaign.hpp)
// and prints the table and progress.
//   safeteleop campaign [--runs N] [--seed S] [--methods a,b] [--families f,g] [--threads T] [--out DIR]
//                       [--shard i/n] [--duration D] [--no-timing] [--ground] [--fail-on-collision]
//   safeteleop campaign --soundness [--samples N] [--seed S] [--threads T] [--out DIR]
//   safeteleop campaign merge DIR... --out DIR [--fail-on-collision]
//   safeteleop campaign [--seed S] [--families ...] scenario INDEX [--out FILE]   (one generated scenario)
// Output DIR: runs.jsonl (one record per run and method), table.json, table.md, campaign.json (what
// was run) and collisions/<scenario>-<method>.yaml (replay: `safeteleop run FILE --no-timing`).
// Exit 0; 1 when a run threw or, with --fail-on-collision, when a guaranteed method collided in scope.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include "cli_method.hpp"
#include "commands.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/campaign/campaign.hpp"
#include "safeteleop/io/files.hpp"
#include "safeteleop/io/scenario.hpp"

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

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream list(text);
  std::string item;
  while (std::getline(list, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

int default_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

/// Prints the markdown table; returns the exit code (errors; with fail_on_collision, guaranteed collisions).
int finish(const fs::path& dir, const campaign::Result& result, bool fail_on_collision) {
  std::cout << result.markdown << "\nreport: " << dir.string()
            << "/ (table.md, table.json, runs.jsonl, collisions/)\n";
  if (result.errors > 0) {
    std::cerr << "[campaign] " << result.errors << " run(s) failed with an error (see runs.jsonl)\n";
    return kExitFailure;
  }
  if (fail_on_collision && !result.table.guaranteed_collisions.empty()) {
    std::cerr << "[campaign] " << result.table.guaranteed_collisions.size()
              << " collision(s) of guaranteed methods in scope:\n";
    for (const campaign::RunRecord& r : result.table.guaranteed_collisions) {
      std::cerr << "  run " << r.index << " " << r.family << " " << r.method << " seed " << r.seed
                << " min clearance " << (r.min_clearance_m ? *r.min_clearance_m : 0.0) << " m, replay "
                << (dir / r.replay).string() << "\n";
    }
    return kExitFailure;
  }
  return kExitOk;
}

int run_soundness(const CampaignArgs& a) {
  campaign::SoundnessOptions o;
  o.seed = a.seed;
  o.trajectories = a.samples;
  o.configurations = a.configurations;
  o.threads = a.threads > 0 ? a.threads : default_threads();
  const fs::path dir =
      a.out.empty() ? fs::path("runs/soundness-s" + std::to_string(a.seed)) : fs::path(a.out);
  const campaign::SoundnessRun run = campaign::run_soundness(o, dir);
  const campaign::SoundnessReport& report = run.report;
  std::cout << "soundness: " << report.trajectories() << " sampled trajectories over "
            << report.configurations << " configurations, " << report.violations()
            << " states outside their ellipsoid (" << run.wall_s << " s)\n";
  for (const campaign::SoundnessKind& k : report.kinds) {
    std::cout << "  " << k.kind << ": " << k.trajectories << " trajectories, " << k.states_checked
              << " states, " << k.violations << " violations, max level " << k.max_level << "\n";
  }
  std::cout << "report: " << run.file.string() << "\n";
  return report.violations() == 0 ? kExitOk : kExitFailure;
}

int run_campaign(const CampaignArgs& a) {
  if (a.soundness) return run_soundness(a);
  campaign::RunSettings settings;
  campaign::CampaignOptions& o = settings.options;
  o.seed = a.seed;
  o.runs = a.runs;
  o.duration = a.duration;
  o.record_timing = !a.no_timing;
  o.ground = a.ground;
  o.methods.clear();
  for (const std::string& m : split(a.methods)) o.methods.push_back(parse_method_arg(m, "--methods"));
  for (const std::string& f : split(a.families)) o.families.push_back(campaign::parse_family(f));
  o.validate();
  settings.shard = campaign::parse_shard(a.shard);
  settings.threads = a.threads;
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  settings.progress_interval_s = tty ? 0.25 : 1.0;
  const fs::path dir = a.out.empty() ? fs::path("runs/campaign-s" + std::to_string(a.seed)) : fs::path(a.out);

  std::size_t last_reported = 0;
  auto progress = [&](const campaign::Progress& p) {
    const double rate = p.elapsed_s > 0.0 ? static_cast<double>(p.done) / p.elapsed_s : 0.0;
    const double eta = rate > 0.0 ? static_cast<double>(p.total - p.done) / rate : 0.0;
    char line[256];
    std::snprintf(line, sizeof line,
                  "[campaign] %zu/%zu scenarios x %zu methods, %lld collisions (%lld guaranteed in scope), "
                  "%.1f scen/s, elapsed %.0f s, eta %.0f s",
                  p.done, p.total, p.methods, static_cast<long long>(p.collisions),
                  static_cast<long long>(p.guaranteed_collisions), rate, p.elapsed_s, eta);
    if (tty) {
      std::cerr << '\r' << line << (p.final ? "\n" : "") << std::flush;
    } else if (p.final ||
               p.done >= last_reported + std::max<std::size_t>(1, p.total / (a.progress ? 100 : 10))) {
      std::cerr << line << '\n' << std::flush;
      last_reported = p.done;
    }
  };
  const campaign::Result result = campaign::run(settings, dir, progress);
  return finish(dir, result, a.fail_on_collision);
}

int run_merge(const MergeArgs& a) {
  std::vector<fs::path> dirs(a.dirs.begin(), a.dirs.end());
  const fs::path out(a.out);
  return finish(out, campaign::merge(dirs, out), a.fail_on_collision);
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

  auto show = std::make_shared<std::pair<std::int64_t, std::string>>(0, "");
  CLI::App* sc = cmd->add_subcommand("scenario", "write the generated scenario of one run index (YAML)");
  sc->add_option("index", show->first, "run index")->required()->check(CLI::NonNegativeNumber);
  sc->add_option("--out", show->second, "file (default: stdout)");
  sc->callback([show, args, &exit_code] {
    campaign::CampaignOptions o;
    o.seed = args->seed;
    o.duration = args->duration;
    o.ground = args->ground;
    for (const std::string& f : split(args->families)) o.families.push_back(campaign::parse_family(f));
    const campaign::GeneratedScenario g = campaign::generate_scenario(o.seed, show->first, o);
    const std::string text = "# " + g.scenario.description + "\n" + io::write_scenario(g.scenario);
    if (show->second.empty()) {
      std::cout << text;
    } else {
      io::write_text_file(show->second, text);
    }
    exit_code = kExitOk;
  });

  cmd->callback([args, cmd, &exit_code] {
    if (cmd->got_subcommand("merge") || cmd->got_subcommand("scenario")) return;
    exit_code = run_campaign(*args);
  });
}

}  // namespace safeteleop::cli
