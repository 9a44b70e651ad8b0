#pragma once
// Counts the global operator new while a test asks it to. It replaces operator new and delete, so
// include it in one translation unit of a test binary only. Single-threaded use: the count is
// of every thread's allocations while counting is on.
#include <atomic>
#include <cstdlib>
#include <new>

namespace exc::test {
inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_counting{false};

// How many allocations f() made.
template <class F>
long allocations_in(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}

// The counter works: an allocation while counting is seen. A call through a volatile pointer,
// not a new-expression: clang elides a new/delete pair.
inline bool counter_sees_an_allocation() {
  void* (*volatile allocate)(std::size_t) = ::operator new;
  void* probe = nullptr;
  const long n = allocations_in([&] { probe = allocate(sizeof(int)); });
  ::operator delete(probe);
  return n == 1;
}
}  // namespace exc::test

// GCC cannot see that the replaced new and delete below pair malloc with free.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (exc::test::g_counting) ++exc::test::g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
