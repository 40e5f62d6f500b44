// `safeteleop serve SCENARIO.yaml [--port 8080] [--host 127.0.0.1] [--web-root DIR] [--out DIR]`:
// fly a scenario yourself in the browser, with the assistant in the loop (docs/serve.md).
// Exit 0 after Ctrl-C / SIGTERM; 2 for bad input (scenario, host, port in use, web root), one line.

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "safeteleop/core/error.hpp"
#include "server.hpp"

#ifndef SAFETELEOP_WEB_ROOT
#define SAFETELEOP_WEB_ROOT ""
#endif

namespace safeteleop::cli {

namespace {

namespace fs = std::filesystem;

struct ServeArgs {
  std::string scenario;
  std::string host = "127.0.0.1";
  unsigned port = 8080;
  std::string web_root;
  std::string out = "runs/serve";
  bool log_requests = false;
  bool foxglove = false;
  std::vector<std::string> allow_hosts;
};

/// --web-root, else <dir of the executable>/../web (the build tree), else the build-time path.
fs::path default_web_root() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path beside = exe.parent_path().parent_path() / "web";
    if (fs::exists(beside / "index.html", ec)) return beside;
  }
  return fs::path(SAFETELEOP_WEB_ROOT);
}

int run_serve(const ServeArgs& args) {
  std::error_code ec;
  if (!fs::is_regular_file(args.scenario, ec))
    throw InvalidArgument(args.scenario + ": no such scenario file");
  serve::ServerOptions options;
  options.host = args.host;
  options.port = static_cast<unsigned short>(args.port);
  options.web_root = args.web_root.empty() ? default_web_root() : fs::path(args.web_root);
  options.handle_signals = true;
  options.log_requests = args.log_requests;
  options.foxglove = args.foxglove;
  options.allowed_hosts = args.allow_hosts;
  if (!fs::exists(options.web_root / "vendor" / "three" / "three.module.js", ec)) {
    throw InvalidArgument("--web-root: " + options.web_root.string() +
                          " lacks vendor/three/three.module.js (three.js from npm): run scripts/web-deps.sh "
                          "<build dir> and rebuild");
  }
  serve::LiveOptions live;
  live.scenario_path = args.scenario;
  live.out_dir = args.out;
  serve::Server server(options, live);
  const std::string host =
      options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host;
  if (server.exposed()) {
    std::string names;
    for (const std::string& n : server.allowed_hosts()) names += (names.empty() ? "" : ", ") + n;
    std::cerr << "warning: --host " << options.host
              << " serves the network: anyone who can reach this machine can fly the vehicle (there is no "
                 "authentication). Pages must address it as one of: "
              << names << " (add a name with --allow-host)\n";
  }
  std::cout << "serving http://" << host << ":" << server.port() << "/  (scenario " << args.scenario
            << "; web root " << options.web_root.string() << "; Ctrl-C stops)" << std::endl;
  if (options.foxglove) {
    std::cout << "Foxglove / Lichtblick (read-only): open a connection to ws://" << host << ":"
              << server.port() << "/foxglove" << std::endl;
  }
  server.run();
  return kExitOk;
}

}  // namespace

void add_serve_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* serve =
      app.add_subcommand("serve", "fly a scenario yourself in the browser, assistant in the loop");
  serve
      ->add_option("scenario", args->scenario, "scenario file (YAML); the page can load the others beside it")
      ->required();
  serve->add_option("--port", args->port, "TCP port (0 = any free port)")->check(CLI::Range(0, 65535));
  serve->add_option("--host", args->host,
                    "address to bind (127.0.0.1: this machine only; 0.0.0.0: the network)");
  serve
      ->add_option("--allow-host", args->allow_hosts,
                   "a further Host name pages may use, e.g. pilot.lan (repeatable; the Host check stays on)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->default_str("");
  serve->add_option("--web-root", args->web_root, "directory of the page (default: the build tree's web/)");
  serve->add_option("--out", args->out, "where the page's \"save\" writes runs (default runs/serve)");
  serve->add_flag("--log-requests", args->log_requests, "one stderr line per HTTP request");
  serve->add_flag(
      "--foxglove", args->foxglove,
      "also serve the live flight to Foxglove / Lichtblick at ws://HOST:PORT/foxglove (read-only)");
  serve->callback([args, &exit_code] { exit_code = run_serve(*args); });
}

}  // namespace safeteleop::cli
