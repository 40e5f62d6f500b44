#pragma once
// Whole-file text I/O of the tools (run reports, campaign outputs): binary mode, no newline
// translation. Failures throw InvalidArgument naming the path.

#include <cstddef>
#include <string>

namespace safeteleop::io {

/// Writes `text` to `path`, replacing it (throws InvalidArgument naming the path on failure).
void write_text_file(const std::string& path, const std::string& text);
/// The bytes of `path` (throws InvalidArgument "<path>: cannot be read").
[[nodiscard]] std::string read_text_file(const std::string& path);
/// The bytes of an input file of kind `what` ("scenario", "bridge configuration") that may hold at most
/// `max_bytes`: at most max_bytes + 1 bytes are read whatever size the file claims (a device or a FIFO such
/// as /dev/zero has none and never ends). Throws InvalidArgument naming the path for a directory, a file that
/// cannot be opened or read, or one longer than max_bytes.
[[nodiscard]] std::string read_input_file(const std::string& path, std::size_t max_bytes,
                                          const std::string& what);

}  // namespace safeteleop::io
