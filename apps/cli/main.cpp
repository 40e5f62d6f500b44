// `safeteleop`: command-line front end. Exit codes: 0 success, 1 failure, 2 bad input (one-line
// message on stderr).

#include <exception>
#include <iostream>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/version.hpp"

namespace safeteleop::cli {
void add_run_command(CLI::App& app, int& exit_code);          // cmd_run.cpp
void add_compare_command(CLI::App& app, int& exit_code);      // cmd_compare.cpp
void add_campaign_command(CLI::App& app, int& exit_code);     // cmd_campaign.cpp
void add_serve_command(CLI::App& app, int& exit_code);        // apps/serve/cmd_serve.cpp
void add_bridge_command(CLI::App& app, int& exit_code);       // cmd_bridge.cpp
void add_sim_vehicle_command(CLI::App& app, int& exit_code);  // cmd_sim_vehicle.cpp
}  // namespace safeteleop::cli

int main(int argc, char** argv) {
  namespace cli = safeteleop::cli;
  CLI::App app{"safeteleop: collision-avoidance assistance for UAV teleoperation"};
  app.set_version_flag("--version", std::string(safeteleop::version()));
  app.require_subcommand(1);
  app.footer(
      "Commands: run, compare, campaign, serve, bridge, sim-vehicle, qp. `safeteleop COMMAND --help` lists "
      "its options.");
  // Every option's help shows its default ([...]); the subcommands inherit this.
  app.option_defaults()->always_capture_default();
  int exit_code = cli::kExitOk;
  cli::add_qp_command(app, exit_code);
  cli::add_run_command(app, exit_code);
  cli::add_compare_command(app, exit_code);
  cli::add_campaign_command(app, exit_code);
  cli::add_serve_command(app, exit_code);
  cli::add_bridge_command(app, exit_code);
  cli::add_sim_vehicle_command(app, exit_code);
  const auto command_names = [&app] {
    std::string names;
    for (const CLI::App* sub : app.get_subcommands({}))
      names += (names.empty() ? "" : ", ") + sub->get_name();
    return names;
  };
  if (argc > 1 && argv[1][0] != '-') {
    const std::string_view first = argv[1];
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) known = known || sub->check_name(std::string(first));
    if (!known) {
      std::cerr << "error: unknown command '" << first << "'; the commands are " << command_names()
                << " (safeteleop --help)\n";
      return cli::kExitBadInput;
    }
  }
  if (argc < 2) {  // no command at all: the same list, not CLI11's bare "A subcommand is required"
    std::cerr << "error: a command is required; the commands are " << command_names()
              << " (safeteleop --help)\n";
    return cli::kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << '\n';
    return cli::kExitBadInput;
  } catch (const safeteleop::InvalidArgument& e) {
    std::cerr << "error: " << e.what() << '\n';
    return cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return cli::kExitFailure;
  }
  return exit_code;
}
