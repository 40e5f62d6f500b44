#pragma once
// Parsing of a --method / --methods entry: assist::parse_method (the names of assist::kAllMethods, plus
// "default" = assist::kDefaultMethod), with the option's name in the error.

#include <string_view>

#include "safeteleop/assist/assistant.hpp"

namespace safeteleop::cli {

inline assist::Method parse_method_arg(std::string_view text, std::string_view field) {
  return assist::parse_method(text, field);
}

}  // namespace safeteleop::cli
