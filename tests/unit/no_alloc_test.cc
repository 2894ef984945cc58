// The per-step path allocates nothing: every malloc of this process is counted while a window of
// steps runs (glibc's malloc is interposed; operator new goes through it). Under AddressSanitizer
// the sanitizer's allocator is malloc and operator new does not go through it, so there its
// allocation hook counts instead, every malloc and every operator new alike.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "common/config/config.h"
#include "common/sim/simulation.h"

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace

#if defined(__SANITIZE_ADDRESS__)
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*, size_t),
                                                         void (*)(const volatile void*));
namespace {
void count_allocation(const volatile void*, size_t) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
}
void ignore_free(const volatile void*) {}
// Nonzero once installed (the sanitizer takes a pair of hooks or none).
const int hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(count_allocation, ignore_free);
}  // namespace
#else
extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);

extern "C" void* malloc(size_t n) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
  return __libc_malloc(n);
}
extern "C" void* calloc(size_t a, size_t b) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, size_t n) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
  return __libc_realloc(p, n);
}
#endif

namespace rfdi {
namespace {

long allocations_between(Simulation& sim, double from_s, double to_s) {
  const double dt = sim.params().dt;
  while (sim.steps_done() * dt < from_s) sim.step();
  allocations = 0;
  counting = true;
  while (sim.steps_done() * dt < to_s) sim.step();
  counting = false;
  return allocations.load();
}

TEST(NoAllocation, CountingWorks) {
#if defined(__SANITIZE_ADDRESS__)
  ASSERT_NE(hooks_installed, 0) << "the sanitizer took no allocation hook";
#endif
  allocations = 0;
  counting = true;
  void* volatile p = std::malloc(16);  // volatile: the pair may not be optimized away
  counting = false;
  std::free(p);
  EXPECT_EQ(allocations.load(), 1);
}

TEST(NoAllocation, FaultFreeSteps) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/paper_saturated.pbtxt");
  Simulation sim(b.build());
  EXPECT_EQ(allocations_between(sim, 1.0, 29.0), 0);
}

// After both faults are diagnosed the identifier and the classifier (re-run every 50 ms over a
// window of up to 30 s) are all active; still nothing is allocated.
TEST(NoAllocation, StepsWithEveryComponentActive) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/paper_saturated.pbtxt");
  Simulation sim(b.build());
  EXPECT_EQ(allocations_between(sim, 50.0, 60.0), 0);
}

}  // namespace
}  // namespace rfdi
