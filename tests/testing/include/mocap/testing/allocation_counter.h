// Counting heap allocations, to check that real-time paths allocate nothing in
// steady state. Link mocap_testing_allocations: it replaces the global
// operator new (once per executable) unless a sanitizer brings its own.
#pragma once

#include <cstdint>

namespace mocap::testing {

// False under AddressSanitizer or MemorySanitizer, which bring their own
// operator new: nothing is counted there, and tests of counts skip.
bool AllocationCountingAvailable();

// Counts the allocations (operator new, any thread) made while it lives.
class ScopedAllocationCounter {
 public:
  ScopedAllocationCounter();
  ScopedAllocationCounter(const ScopedAllocationCounter&) = delete;
  ScopedAllocationCounter& operator=(const ScopedAllocationCounter&) = delete;

  // Allocations since construction.
  std::int64_t count() const;

 private:
  std::int64_t start_;
};

}  // namespace mocap::testing
