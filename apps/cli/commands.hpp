#pragma once
// Subcommand groups of the `safeteleop` CLI. Each group lives in its own <name>_command.cpp and
// registers itself on the root app; its callbacks set `exit_code` (0 ok, 1 failure, 2 bad input)
// and throw safeteleop::InvalidArgument for bad input (main prints it on one line, exits 2).

#include <CLI/CLI.hpp>

namespace safeteleop::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

/// `safeteleop qp solve PROBLEM.json [--repeat K]`, `safeteleop qp mpc ... --out PROBLEM.json`.
void add_qp_command(CLI::App& app, int& exit_code);

}  // namespace safeteleop::cli
