// The per-step path allocates nothing: every malloc of this process is counted while a window of
// steps runs (glibc's malloc is interposed; operator new goes through it).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "common/config/config.h"
#include "common/sim/simulation.h"

extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace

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
  allocations = 0;
  counting = true;
  void* p = std::malloc(16);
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
