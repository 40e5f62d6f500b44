// `safeteleop compare SCENARIO --methods a,b,... [--seeds K] [--out DIR]`: flies the scenario with each
// method and K seeds (scenario seed + 0..K-1), writes every run into DIR/<method>-s<seed>/, the tables
// DIR/compare.md and DIR/compare.csv (one row per run, report::compare_markdown / compare_csv) and the
// overlay of the trajectories (first seed of each method) DIR/overlay.svg; prints the markdown.

#include <cstdint>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_method.hpp"
#include "commands.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/files.hpp"
#include "safeteleop/io/scenario.hpp"
#include "safeteleop/report/mcap_log.hpp"
#include "safeteleop/report/report.hpp"
#include "safeteleop/report/svg.hpp"

namespace safeteleop::cli {

namespace {

struct CompareArgs {
  std::string scenario;
  std::string methods;
  int seeds = 1;
  std::string out;
  double duration = 0.0;
  bool no_timing = false;
  bool mcap = false;
};

int run_compare(const CompareArgs& args) {
  const io::Scenario scenario = io::load_scenario(args.scenario);
  print_warnings(scenario, args.scenario);
  std::vector<assist::Method> methods;
  std::stringstream list(args.methods);
  std::string item;
  while (std::getline(list, item, ',')) {
    if (!item.empty()) methods.push_back(parse_method_arg(item, "--methods"));
  }
  if (methods.empty()) throw InvalidArgument("--methods: no method given (got '" + args.methods + "')");
  const std::string dir = args.out.empty() ? "runs/" + scenario.name + "-compare" : args.out;
  std::vector<io::Summary> summaries;
  std::vector<report::LabelledTrajectory> trajectories;
  std::vector<geometry::Polytope> obstacles;
  double inflation = 0.0;
  for (const assist::Method method : methods) {
    for (int k = 0; k < args.seeds; ++k) {
      flight::RunOptions options;
      options.method = method;
      options.seed = scenario.seed + static_cast<std::uint64_t>(k);
      options.record_timing = !args.no_timing;
      if (args.duration != 0.0) options.duration = args.duration;
      options.dump_steps = args.mcap;  // the scene's sets
      flight::RunOutput run = flight::run_scenario(scenario, options);
      const std::string run_dir = (std::filesystem::path(dir) /
                                   (std::string(assist::to_string(method)) + "-s" + std::to_string(run.seed)))
                                      .string();
      if (args.mcap) {
        std::filesystem::create_directories(run_dir);
        (void)report::write_mcap(run, run_dir + "/flight.mcap");
        run.steps_jsonl.clear();
      }
      (void)report::write_run(run, run_dir);
      summaries.push_back(run.summary);
      if (k == 0) {
        trajectories.push_back(report::labelled_trajectory(run, assist::to_string(method)));
        obstacles = run.obstacles;
        inflation = run.scenario.vehicle.radius + run.scenario.assist.safety_distance;
      }
      std::cerr << "[compare] " << assist::to_string(method) << " seed " << run.seed << " done\n";
    }
  }
  const std::string markdown = "# " + scenario.name + ": " + std::to_string(methods.size()) + " methods, " +
                               std::to_string(args.seeds) + " seed(s)\n\n" +
                               report::compare_markdown(summaries, scenario.goal.has_value());
  io::write_text_file((std::filesystem::path(dir) / "compare.md").string(), markdown);
  io::write_text_file((std::filesystem::path(dir) / "compare.csv").string(), report::compare_csv(summaries));
  io::write_text_file(
      (std::filesystem::path(dir) / "overlay.svg").string(),
      report::overlay_svg(obstacles, inflation, trajectories, "Trajectories: " + scenario.name));
  std::cout << markdown << "report: " << dir
            << "/ (compare.md, compare.csv, overlay.svg, one directory per run)\n";
  return kExitOk;
}

}  // namespace

void add_compare_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd =
      app.add_subcommand("compare", "fly a scenario with several methods and tabulate the results");
  cmd->add_option("scenario", args->scenario, "scenario file (YAML)")->required();
  cmd->add_option("--methods", args->methods, "comma-separated methods, e.g. none,svm,reach")->required();
  cmd->add_option("--seeds", args->seeds, "seeds per method (scenario seed + 0..K-1)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--out", args->out, "output directory (default runs/<name>-compare)");
  cmd->add_option("--duration", args->duration, "simulated duration [s] (default: the scenario's)")
      ->check(duration_check)
      ->default_str("");
  cmd->add_flag("--no-timing", args->no_timing, "write cycle_us = 0");
  cmd->add_flag("--mcap", args->mcap, "also write flight.mcap per run (Foxglove / Lichtblick; docs/mcap.md)");
  cmd->callback([args, &exit_code] { exit_code = run_compare(*args); });
}

}  // namespace safeteleop::cli
