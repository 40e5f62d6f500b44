#pragma once
// Which file an HTTP request target names inside the server's web root, or why none.
//
// The target "/a/b.js?x#y" is split at '?' / '#', percent-decoded once (malformed escapes, NUL,
// backslashes and control characters are refused), split into segments; "." and ".." segments are
// refused outright (also when they arrive encoded, "%2e%2e"), "/" maps to "/index.html". The
// resulting path is canonicalised (symlinks resolved) and must still lie inside the canonical root,
// so a symlink in the root that points outside is refused too. An absolute-looking target
// ("/etc/passwd") is always taken relative to the root.

#include <filesystem>
#include <string>
#include <string_view>

namespace safeteleop::serve {

enum class ResolveStatus { ok, bad_request, forbidden, not_found };

struct Resolved {
  ResolveStatus status = ResolveStatus::not_found;
  std::filesystem::path file;  ///< canonical, inside the root (status ok)
  std::string reason;          ///< why not (for the log), empty when ok
};

/// Percent-decodes `text` ("%41" → "A"); false for a malformed escape. '+' is kept as is.
[[nodiscard]] bool percent_decode(std::string_view text, std::string& out);

class WebRoot {
 public:
  /// Throws InvalidArgument if `root` is not an existing directory.
  explicit WebRoot(const std::filesystem::path& root);
  [[nodiscard]] Resolved resolve(std::string_view target) const;
  [[nodiscard]] const std::filesystem::path& root() const noexcept { return root_; }

 private:
  std::filesystem::path root_;  // canonical
};

/// Content-Type for a file name by its extension ("application/octet-stream" if unknown).
[[nodiscard]] std::string_view content_type(const std::filesystem::path& file);

}  // namespace safeteleop::serve
