// Counts heap allocations made by the current thread, to prove that real-time paths
// allocate nothing. Linking alloc_counter.cpp replaces the global operator new.
#pragma once

#include <cstddef>

namespace ankle::test {

/// Allocations by this thread since program start (operator new and new[] of any kind).
std::size_t allocation_count() noexcept;

/// Measures the allocations made by this thread during its lifetime.
class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_count()) {}
  [[nodiscard]] std::size_t allocations() const noexcept { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace ankle::test
