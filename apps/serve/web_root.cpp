// The web root's path resolution: see web_root.hpp.
#include "web_root.hpp"

#include <system_error>
#include <vector>

#include "safeteleop/core/error.hpp"

namespace safeteleop::serve {

namespace fs = std::filesystem;

namespace {

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/// `inner` lies inside `root` (both canonical): root's components are a prefix of inner's.
bool inside(const fs::path& root, const fs::path& inner) {
  auto r = root.begin();
  auto i = inner.begin();
  for (; r != root.end(); ++r, ++i) {
    if (i == inner.end() || *r != *i) return false;
  }
  return true;
}

}  // namespace

bool percent_decode(std::string_view text, std::string& out) {
  out.clear();
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out.push_back(text[i]);
      continue;
    }
    if (i + 2 >= text.size()) return false;
    const int hi = hex_value(text[i + 1]);
    const int lo = hex_value(text[i + 2]);
    if (hi < 0 || lo < 0) return false;
    out.push_back(static_cast<char>(hi * 16 + lo));
    i += 2;
  }
  return true;
}

WebRoot::WebRoot(const fs::path& root) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(root, ec);
  if (ec || !fs::is_directory(canonical, ec)) {
    throw InvalidArgument("--web-root: not a directory: " + root.string());
  }
  root_ = canonical;
}

Resolved WebRoot::resolve(std::string_view target) const {
  Resolved r;
  const std::size_t cut = target.find_first_of("?#");
  const std::string_view raw = target.substr(0, cut);
  if (raw.empty() || raw.front() != '/') {
    r.status = ResolveStatus::bad_request;
    r.reason = "target does not start with '/'";
    return r;
  }
  std::string decoded;
  if (!percent_decode(raw, decoded)) {
    r.status = ResolveStatus::bad_request;
    r.reason = "malformed percent escape";
    return r;
  }
  for (const char c : decoded) {
    if (c == '\0' || c == '\\' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      r.status = ResolveStatus::bad_request;
      r.reason = "NUL, backslash or control character in the path";
      return r;
    }
  }
  std::vector<std::string> segments;
  std::size_t start = 1;
  while (start <= decoded.size()) {
    const std::size_t end = decoded.find('/', start);
    const std::string segment =
        decoded.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (segment == "." || segment == "..") {
      r.status = ResolveStatus::forbidden;
      r.reason = "'.' or '..' segment";
      return r;
    }
    if (!segment.empty()) segments.push_back(segment);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  fs::path file = root_;
  for (const std::string& s : segments) file /= s;
  if (segments.empty()) file /= "index.html";
  std::error_code ec;
  const fs::path canonical = fs::canonical(file, ec);
  if (ec) {
    r.status = ResolveStatus::not_found;
    r.reason = "no such file";
    return r;
  }
  if (!inside(root_, canonical)) {
    r.status = ResolveStatus::forbidden;
    r.reason = "resolves outside the web root (symlink)";
    return r;
  }
  if (!fs::is_regular_file(canonical, ec)) {
    r.status = ResolveStatus::not_found;
    r.reason = "not a regular file";
    return r;
  }
  r.status = ResolveStatus::ok;
  r.file = canonical;
  return r;
}

std::string_view content_type(const fs::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".csv") return "text/csv; charset=utf-8";
  if (ext == ".txt" || ext == ".md") return "text/plain; charset=utf-8";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

}  // namespace safeteleop::serve
