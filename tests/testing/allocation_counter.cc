#include "mocap/testing/allocation_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define MOCAP_ALLOCATIONS_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define MOCAP_ALLOCATIONS_SANITIZED 1
#endif
#endif

namespace {
// Every allocation of the process; a counter reads the difference, so
// counters may nest and overlap.
std::atomic<std::int64_t> g_allocations{0};
}  // namespace

#ifndef MOCAP_ALLOCATIONS_SANITIZED
// GCC sees free() meet operator new once both are inlined; the pair is
// consistent here (new is malloc).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif

namespace mocap::testing {

bool AllocationCountingAvailable() {
#ifdef MOCAP_ALLOCATIONS_SANITIZED
  return false;
#else
  return true;
#endif
}

ScopedAllocationCounter::ScopedAllocationCounter()
    : start_(g_allocations.load(std::memory_order_relaxed)) {}

std::int64_t ScopedAllocationCounter::count() const {
  return g_allocations.load(std::memory_order_relaxed) - start_;
}

}  // namespace mocap::testing
