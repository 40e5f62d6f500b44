#pragma once

namespace safeteleop {
/// Library version string, "major.minor.patch" (from the CMake project version).
[[nodiscard]] const char* version() noexcept;
}  // namespace safeteleop
