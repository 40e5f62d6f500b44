// The web root never serves a file outside itself: '..' plain and percent-encoded (any case, mixed,
// double-encoded), absolute-looking targets, backslashes, NUL, malformed escapes, and symlinks that
// lead out of the root. Files inside (also through a symlink that stays inside) are served.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "safeteleop/core/error.hpp"
#include "web_root.hpp"

namespace safeteleop::serve {
namespace {

namespace fs = std::filesystem;

class WebRootTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("safeteleop-webroot-" + std::to_string(::getpid()));
    fs::remove_all(base_);
    fs::create_directories(base_ / "root" / "sub");
    write(base_ / "root" / "index.html", "index");
    write(base_ / "root" / "sub" / "a.js", "a");
    write(base_ / "secret.txt", "secret");  // beside the root, must never be served
    fs::create_symlink(base_ / "secret.txt", base_ / "root" / "leak.txt");
    fs::create_directory_symlink(base_, base_ / "root" / "up");
    fs::create_symlink(base_ / "root" / "sub" / "a.js", base_ / "root" / "alias.js");
  }
  void TearDown() override { fs::remove_all(base_); }
  static void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  [[nodiscard]] Resolved resolve(std::string_view target) const {
    return WebRoot(base_ / "root").resolve(target);
  }

  fs::path base_;
};

TEST_F(WebRootTest, ServesFilesInside) {
  EXPECT_EQ(resolve("/").status, ResolveStatus::ok);
  EXPECT_EQ(resolve("/").file.filename(), "index.html");
  EXPECT_EQ(resolve("/sub/a.js").status, ResolveStatus::ok);
  EXPECT_EQ(resolve("/sub/a.js?v=3#top").status, ResolveStatus::ok);
  EXPECT_EQ(resolve("//sub//a.js").status, ResolveStatus::ok);
  EXPECT_EQ(resolve("/%73ub/a.js").status, ResolveStatus::ok);  // %73 = 's'
  EXPECT_EQ(resolve("/alias.js").status, ResolveStatus::ok);    // a symlink that stays inside
  EXPECT_EQ(resolve("/missing.js").status, ResolveStatus::not_found);
  EXPECT_EQ(resolve("/sub").status, ResolveStatus::not_found);  // a directory is not a file
}

TEST_F(WebRootTest, RefusesDotDotInEverySpelling) {
  for (const char* target : {"/../secret.txt", "/sub/../../secret.txt", "/%2e%2e/secret.txt",
                             "/%2E%2E/secret.txt", "/.%2e/secret.txt", "/%2e./secret.txt",
                             "/sub/%2e%2e%2f%2e%2e%2fsecret.txt", "/./index.html", "/..", "/sub/.."}) {
    const Resolved r = resolve(target);
    EXPECT_EQ(r.status, ResolveStatus::forbidden) << target;
    EXPECT_TRUE(r.file.empty()) << target;
  }
  // Decoded once only: "%252e" is the literal name "%2e", which does not exist.
  EXPECT_EQ(resolve("/%252e%252e/secret.txt").status, ResolveStatus::not_found);
}

TEST_F(WebRootTest, AbsoluteTargetsStayInsideTheRoot) {
  const std::string secret = (base_ / "secret.txt").string();  // "/tmp/.../secret.txt"
  const Resolved r = resolve(secret);
  EXPECT_EQ(r.status, ResolveStatus::not_found);  // looked up as root/tmp/.../secret.txt
  EXPECT_EQ(resolve("/etc/passwd").status, ResolveStatus::not_found);
  EXPECT_EQ(resolve("etc/passwd").status, ResolveStatus::bad_request);  // no leading '/'
  EXPECT_EQ(resolve("http://example.org/").status, ResolveStatus::bad_request);
}

TEST_F(WebRootTest, RefusesSymlinksOutOfTheRoot) {
  EXPECT_EQ(resolve("/leak.txt").status, ResolveStatus::forbidden);
  EXPECT_EQ(resolve("/up/secret.txt").status, ResolveStatus::forbidden);
  EXPECT_EQ(resolve("/up/root/index.html").status, ResolveStatus::ok);  // leaves and re-enters: inside
}

TEST_F(WebRootTest, RefusesMalformedAndControlCharacters) {
  for (const char* target : {"/%", "/%2", "/%zz", "/a%00.js", "/sub%5ca.js", "/sub\\a.js", "/a%0a.js"}) {
    EXPECT_EQ(resolve(target).status, ResolveStatus::bad_request) << target;
  }
  EXPECT_EQ(resolve("").status, ResolveStatus::bad_request);
}

TEST_F(WebRootTest, RootMustBeADirectory) {
  EXPECT_THROW(WebRoot(base_ / "nope"), InvalidArgument);
  EXPECT_THROW(WebRoot(base_ / "secret.txt"), InvalidArgument);
}

TEST(PercentDecode, DecodesAndRejects) {
  std::string out;
  EXPECT_TRUE(percent_decode("/a%20b%2F", out));
  EXPECT_EQ(out, "/a b/");
  EXPECT_FALSE(percent_decode("%", out));
  EXPECT_FALSE(percent_decode("%4", out));
  EXPECT_FALSE(percent_decode("%g0", out));
  EXPECT_TRUE(percent_decode("+", out));
  EXPECT_EQ(out, "+");
}

TEST(ContentType, ByExtension) {
  EXPECT_EQ(content_type("a/index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(content_type("three.module.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(content_type("x.bin"), "application/octet-stream");
}

}  // namespace
}  // namespace safeteleop::serve
