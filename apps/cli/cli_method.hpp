#pragma once
// Parsing of a --method / --methods entry (names of io::method_name, plus "default" = guarded).

#include <string>
#include <string_view>

#include "safeteleop/core/error.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::cli {

inline assist::Method parse_method_arg(std::string_view text, std::string_view field) {
  if (text == "default") return assist::Method::guarded;
  std::string names;
  for (int m = 0; m <= static_cast<int>(assist::Method::guarded); ++m) {
    const auto method = static_cast<assist::Method>(m);
    if (text == io::method_name(method)) return method;
    names += std::string(names.empty() ? "" : ", ") + io::method_name(method);
  }
  throw InvalidArgument(std::string(field) + ": unknown method '" + std::string(text) +
                        "' (expected one of " + names + ", default)");
}

}  // namespace safeteleop::cli
