#pragma once
// Counts malloc / calloc / realloc calls of the current thread while a scope is alive: what
// alloc_counter.hpp's operator new counting does not see (Eigen's heap storage uses std::malloc).
// Not part of safeteleop_test_support (it interposes malloc): a test executable that wants it adds
// tests/support/malloc_counter.cpp to its sources (tests/<module>/CMakeLists.txt). Without AddressSanitizer
// malloc, calloc and realloc are interposed (forwarded to glibc's __libc_*); under AddressSanitizer its
// allocator hooks count every malloc instead.
//
//   safeteleop::testing::MallocScope scope;
//   sensor.update(points, p);
//   EXPECT_EQ(scope.mallocs(), 0);

#include <cstddef>

namespace safeteleop::testing {

class MallocScope {
 public:
  MallocScope() noexcept;
  ~MallocScope();
  MallocScope(const MallocScope&) = delete;
  MallocScope& operator=(const MallocScope&) = delete;
  /// malloc-family calls by this thread since construction.
  [[nodiscard]] std::size_t mallocs() const noexcept;

 private:
  std::size_t start_;
  bool was_enabled_;
};

}  // namespace safeteleop::testing
