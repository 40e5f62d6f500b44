// `safeteleop run SCENARIO.yaml [--method M] [--seed S] [--out DIR] [--dump-steps] [--duration T]`:
// flies a scenario in closed loop (flight::run_scenario) and writes the report (report::write_run).
// Exit 0 when the run completed, whatever happened in it; 2 for bad input (one line naming the
// file/field, printed by main).

#include <cstdint>
#include <filesystem>
#include <iostream>
#include <string>

#include <unistd.h>

#include "cli_method.hpp"
#include "commands.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"
#include "safeteleop/report/mcap_log.hpp"
#include "safeteleop/report/report.hpp"

namespace safeteleop::cli {

namespace {

struct RunArgs {
  std::string scenario;
  std::string method;
  std::uint64_t seed = 0;
  bool seed_set = false;
  std::string out;
  bool dump_steps = false;
  double duration = 0.0;
  bool progress = false;
  bool no_timing = false;
  bool mcap = false;
};

int run_run(const RunArgs& args) {
  const io::Scenario scenario = io::load_scenario(args.scenario);
  print_warnings(scenario, args.scenario);
  flight::RunOptions options;
  if (!args.method.empty()) options.method = parse_method_arg(args.method, "--method");
  if (args.seed_set) options.seed = args.seed;
  if (args.duration != 0.0) options.duration = args.duration;
  options.dump_steps = args.dump_steps || args.mcap;  // flight.mcap draws each cycle's sets from them
  options.record_timing = !args.no_timing;
  const bool terminal = ::isatty(STDERR_FILENO) == 1;
  const double duration = args.duration != 0.0 ? args.duration : scenario.duration;
  if (args.progress || terminal) {
    options.progress = [](double t, double total) {
      std::cerr << "\r[run] t = " << t << " / " << total << " s" << std::flush;
    };
  } else if (duration >= kLongRun) {
    // Off a terminal (a log file, CI): a line at every tenth of a long run.
    auto next = std::make_shared<double>(0.1 * duration);
    options.progress = [next](double t, double total) {
      if (t + 1e-9 < *next) return;
      std::cerr << "[run] t = " << t << " / " << total << " s (" << static_cast<int>(100.0 * t / total + 0.5)
                << " %)\n";
      *next += 0.1 * total;
    };
  }
  flight::RunOutput run = flight::run_scenario(scenario, options);
  if (options.progress && (args.progress || terminal)) std::cerr << '\n';
  const std::string dir =
      args.out.empty() ? "runs/" + run.scenario.name + "-" + assist::to_string(run.scenario.assist.method)
                       : args.out;
  if (args.mcap) {
    std::filesystem::create_directories(dir);
    (void)report::write_mcap(run, dir + "/flight.mcap");
    if (!args.dump_steps) run.steps_jsonl.clear();  // steps.jsonl only when asked
  }
  (void)report::write_run(run, dir);
  std::cout << report::summary_table(run.summary, run.scenario.goal.has_value());
  for (const std::string& note : report::run_notes(run)) std::cout << "  note: " << note << '\n';
  if (run.vehicle_failures > 0) {
    std::cout << "  vehicle step failures  " << run.vehicle_failures << '\n';
  }
  std::cout << "report: " << dir << "/ (log.csv, summary.json, top_view.svg, commands.svg, clearance.svg, "
            << "cycle_time.svg" << (run.obstacles_move ? ", obstacles.csv" : "")
            << (args.mcap ? ", flight.mcap" : "") << ")\n";
  return kExitOk;
}

}  // namespace

void add_run_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "fly a scenario in closed loop and write its report");
  run->add_option("scenario", args->scenario, "scenario file (YAML)")->required();
  run->add_option(
      "--method", args->method,
      "assistance method: none | svm | brod | reach | robust | terminal | tube | guarded | default");
  run->add_option("--seed", args->seed, "run seed (default: the scenario's seed)")
      ->check(non_negative_integer)
      ->default_str("")  // the default is the file's, not 0
      ->each([args](const std::string&) { args->seed_set = true; });
  run->add_option("--out", args->out, "output directory (default runs/<name>-<method>)");
  run->add_flag("--dump-steps", args->dump_steps, "write steps.jsonl (per-cycle regions and sets)");
  run->add_option("--duration", args->duration, "simulated duration [s] (default: the scenario's)")
      ->check(duration_check)
      ->default_str("");
  run->add_flag("--progress", args->progress, "progress line on stderr even when it is not a terminal");
  run->add_flag("--mcap", args->mcap, "also write flight.mcap (Foxglove / Lichtblick; docs/mcap.md)");
  run->add_flag("--no-timing", args->no_timing, "write cycle_us = 0 (byte-identical logs for a seed)");
  run->callback([args, &exit_code] { exit_code = run_run(*args); });
}

}  // namespace safeteleop::cli
