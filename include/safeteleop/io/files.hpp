#pragma once
// Whole-file text I/O of the tools (run reports, campaign outputs): binary mode, no newline
// translation. Failures throw InvalidArgument naming the path.

#include <string>

namespace safeteleop::io {

/// Writes `text` to `path`, replacing it (throws InvalidArgument naming the path on failure).
void write_text_file(const std::string& path, const std::string& text);
/// The bytes of `path` (throws InvalidArgument "<path>: cannot be read").
[[nodiscard]] std::string read_text_file(const std::string& path);

}  // namespace safeteleop::io
