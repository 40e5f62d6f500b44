#include "safeteleop/core/version.hpp"

#ifndef SAFETELEOP_VERSION_STRING
#define SAFETELEOP_VERSION_STRING "unknown"
#endif

namespace safeteleop {
const char* version() noexcept { return SAFETELEOP_VERSION_STRING; }
}  // namespace safeteleop
