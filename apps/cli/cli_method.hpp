#pragma once
// Parsing of a --method / --methods entry: assist::parse_method (the names of assist::kAllMethods, plus
// "default" = assist::kDefaultMethod), with the option's name in the error.

#include <charconv>
#include <cmath>
#include <iostream>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::cli {

inline assist::Method parse_method_arg(std::string_view text, std::string_view field) {
  return assist::parse_method(text, field);
}

/// Runs at least this long [simulated s] get progress lines also off a terminal.
inline constexpr double kLongRun = 60.0;

/// The loader's warnings (Scenario::warnings), one line each on stderr.
inline void print_warnings(const io::Scenario& scenario, const std::string& file) {
  for (const std::string& w : scenario.warnings) std::cerr << "warning: " << file << ": " << w << '\n';
}

/// --seed: digits only (CLI11 would wrap "-1" to 2^64 - 1).
inline const CLI::Validator non_negative_integer(
    [](const std::string& text) -> std::string {
      std::uint64_t v = 0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size())
        return "must be an integer in [0, 2^64) (got '" + text.substr(0, 40) + "')";
      return {};
    },
    "UINT64", "non-negative integer");

/// --duration: a number in (0, io::kMaxDuration] s.
inline const CLI::Validator duration_check(
    [](const std::string& text) -> std::string {
      double v = 0.0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(v) ||
          !(v > 0.0) || v > io::kMaxDuration) {
        return "must be a number of seconds in (0, " + std::to_string(static_cast<int>(io::kMaxDuration)) +
               "] (got '" + text.substr(0, 40) + "')";
      }
      return {};
    },
    "SECONDS", "duration");

}  // namespace safeteleop::cli
