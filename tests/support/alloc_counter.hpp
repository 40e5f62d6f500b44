#pragma once
// Counts heap allocations made by the current thread while a scope is alive.
//
//   safeteleop::testing::AllocationScope scope;
//   solver.solve(...);
//   EXPECT_EQ(scope.allocations(), 0);
//
// The global operator new/delete are replaced in alloc_counter.cpp (linked into every test).

#include <cstddef>

namespace safeteleop::testing {

class AllocationScope {
 public:
  AllocationScope() noexcept;
  ~AllocationScope();
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;

  /// Number of operator new calls made by this thread since construction.
  [[nodiscard]] std::size_t allocations() const noexcept;

 private:
  std::size_t start_;
  bool was_enabled_;
};

/// Total operator new calls by this thread while counting was enabled.
[[nodiscard]] std::size_t thread_allocation_count() noexcept;

}  // namespace safeteleop::testing
