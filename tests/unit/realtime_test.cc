// apply_realtime (common/util/realtime.h) against what the kernel reports afterwards, in a child
// process of its own (the test process keeps its scheduling): what it says it got is what the
// process has, and what it could not get it says, with the process left in the normal class.
#include "common/util/realtime.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <pthread.h>
#include <unistd.h>

#include <cstdio>
#include <functional>
#include <string>
#include <thread>

#include "common/config/config.h"

namespace {

// Runs `check` in a forked child; its exit status (0: every expectation held).
int in_child(const std::function<int()>& check) {
  const pid_t pid = fork();
  if (pid == 0) _exit(check());
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 100;
}

// A "Name: N kB" field of /proc/self/status (VmLck, VmRSS), kB (-1 if not found).
long status_kb(const char* field) {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return -1;
  const std::string format = std::string(field) + ": %ld kB";
  char line[256];
  long kb = -1;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::sscanf(line, format.c_str(), &kb) == 1) break;
  }
  std::fclose(f);
  return kb;
}
long locked_kb() { return status_kb("VmLck"); }
long resident_kb() { return status_kb("VmRSS"); }

// How much of a fresh 64 MiB anonymous mapping, never touched, is resident after
// apply_realtime(p) (kB), or -1 if memory could not be locked.
long resident_of_untouched_mapping(rfdi::RealtimeParams p) {
  const rfdi::RealtimeOutcome o = rfdi::apply_realtime(p);
  if (!o.memory_locked) return -1;
  const long before = resident_kb();
  constexpr size_t kBytes = 64u << 20;
  void* m = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (m == MAP_FAILED) return -1;
  const long grown = resident_kb() - before;
  munmap(m, kBytes);
  return grown;
}

bool may_use_fifo() {
  sched_param sp{};
  sp.sched_priority = 1;
  const pid_t pid = fork();
  if (pid == 0) _exit(sched_setscheduler(0, SCHED_FIFO, &sp) == 0 ? 0 : 1);
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

TEST(Realtime, TheDefaultsAskForFifo80And70PinnedAndLockedMemory) {
  const rfdi::RealtimeParams p = rfdi::default_params().realtime;
  EXPECT_TRUE(p.fifo);
  EXPECT_EQ(p.priority, 80);
  EXPECT_TRUE(p.lock_memory);
  EXPECT_TRUE(p.lock_on_fault);
  EXPECT_EQ(p.thread_stack_kib, 256);
  EXPECT_EQ(p.loop_priority, 81);
  EXPECT_EQ(p.watch_priority, 70);
  EXPECT_EQ(p.cpus, (std::vector<int>{1}));
  EXPECT_EQ(p.watch_cpus, (std::vector<int>{0}));
  rfdi::ConfigBuilder b;
  b.set("realtime.policy=fifo");
  b.set("realtime.cpus=1,3");
  b.set("realtime.watch_cpus=any");
  const rfdi::RealtimeParams q = b.build().realtime;
  EXPECT_TRUE(q.fifo);
  EXPECT_EQ(q.cpus, (std::vector<int>{1, 3}));
  EXPECT_TRUE(q.watch_cpus.empty());
  for (const char* bad : {"realtime.loop_priority=79", "realtime.watch_priority=81", "realtime.policy=rr",
                          "realtime.cpus=1,", "realtime.cpus=1,1", "realtime.cpus=1024", "realtime.cpus=a",
                          "realtime.watch_cpus=0,x"}) {
    rfdi::ConfigBuilder c;
    c.set(bad);
    EXPECT_THROW((void)c.build(), rfdi::ConfigError) << bad;
  }
}

TEST(Realtime, WhatItReportsIsWhatTheKernelSays) {
  const bool allowed = may_use_fifo();
  EXPECT_EQ(in_child([&] {
              rfdi::RealtimeParams p;
              p.fifo = true;
              p.priority = 7;
              p.cpus = {0};
              p.lock_memory = true;
              const rfdi::RealtimeOutcome o = rfdi::apply_realtime(p);
              const int policy = sched_getscheduler(0) & ~SCHED_RESET_ON_FORK;
              sched_param sp{};
              sched_getparam(0, &sp);
              cpu_set_t set;
              CPU_ZERO(&set);
              sched_getaffinity(0, sizeof(set), &set);
              if (o.fifo != allowed) return 1;
              if (o.fifo && (policy != SCHED_FIFO || sp.sched_priority != 7)) return 2;
              if (!o.fifo && (policy != SCHED_OTHER || o.refused.empty())) return 3;
              if (!o.pinned || CPU_COUNT(&set) != 1 || !CPU_ISSET(0, &set)) return 4;
              if (o.memory_locked && locked_kb() <= 0) return 6;  // every page locked: VmLck > 0
              if (!o.memory_locked && o.refused.empty()) return 7;
              if (o.describe().find(o.fifo ? "SCHED_FIFO 7" : "normal class") != 0) return 5;
              return 0;
            }),
            0)
      << (allowed ? "SCHED_FIFO allowed here" : "SCHED_FIFO not allowed here");
}

// Locked all at once, a new mapping is populated whole; locked as touched, nothing of it until
// it is used (the difference is the services' memory, README "Memory").
TEST(Realtime, LockedOnFaultPagesComeInOnlyWhenTouched) {
  rfdi::RealtimeParams p;
  p.lock_memory = true;
  p.lock_on_fault = false;
  const long whole = in_child([&] {
    const long kb = resident_of_untouched_mapping(p);
    return kb < 0 ? 99 : (kb >= 60 * 1024 ? 0 : 1);
  });
  if (whole == 99) GTEST_SKIP() << "mlockall is not permitted here (RLIMIT_MEMLOCK, or AddressSanitizer)";
  EXPECT_EQ(whole, 0) << "mlockall(MCL_CURRENT | MCL_FUTURE) left a new 64 MiB mapping unpopulated";
  p.lock_on_fault = true;
  EXPECT_EQ(in_child([&] {
              const long kb = resident_of_untouched_mapping(p);
              return kb < 0 ? 99 : (kb < 4 * 1024 ? 0 : 1);
            }),
            0)
      << "with MCL_ONFAULT an untouched 64 MiB mapping became resident";
}

// Threads made after apply_realtime have the configured stack, and locking them costs that.
// Where memory cannot be locked (AddressSanitizer, whose stacks need room) stacks are left alone.
TEST(Realtime, ThreadsMadeAfterwardsGetTheConfiguredStack) {
  const int status = in_child([] {
              rfdi::RealtimeParams p;
              p.lock_memory = true;
              p.lock_on_fault = true;
              p.thread_stack_kib = 192;
              const rfdi::RealtimeOutcome o = rfdi::apply_realtime(p);
              if (o.thread_stack_kib == 0 && !o.memory_locked) return 99;  // nothing applied
              if (o.thread_stack_kib != 192) return 1;
              if (o.describe().find("thread stacks 192 KiB") == std::string::npos) return 2;
              size_t size = 0;
              std::thread t([&] {
                pthread_attr_t a;
                pthread_getattr_np(pthread_self(), &a);
                pthread_attr_getstacksize(&a, &size);
                pthread_attr_destroy(&a);
              });
              t.join();
              return size == 192u * 1024 ? 0 : 3;
            });
  if (status == 99) GTEST_SKIP() << "mlockall is not permitted here (RLIMIT_MEMLOCK, or AddressSanitizer)";
  EXPECT_EQ(status, 0);
}

TEST(Realtime, ThreadsMadeAfterwardsInheritThePolicy) {
  if (!may_use_fifo()) GTEST_SKIP() << "SCHED_FIFO is not allowed to this process";
  EXPECT_EQ(in_child([] {
              rfdi::RealtimeParams p;
              p.fifo = true;
              p.priority = 5;
              if (!rfdi::apply_realtime(p).fifo) return 1;
              int policy = -1;
              std::thread t([&] {
                sched_param sp{};
                pthread_getschedparam(pthread_self(), &policy, &sp);
                if (sp.sched_priority != 5) policy = -2;
              });
              t.join();
              return policy == SCHED_FIFO ? 0 : 2;
            }),
            0);
}

// The plant's loop thread above the rest: only the calling thread moves; a thread not at
// SCHED_FIFO is left as it is and says so.
TEST(Realtime, OneThreadRaisedAboveTheProcess) {
  EXPECT_EQ(in_child([] { return rfdi::raise_this_thread(6).empty() ? 1 : 0; }), 0)
      << "a normal-class thread was raised";
  if (!may_use_fifo()) GTEST_SKIP() << "SCHED_FIFO is not allowed to this process";
  EXPECT_EQ(in_child([] {
              rfdi::RealtimeParams p;
              p.fifo = true;
              p.priority = 5;
              if (!rfdi::apply_realtime(p).fifo) return 1;
              int other = -1;
              std::thread t([&] {  // made before the raise: stays at the process's 5
                sched_param sp{};
                int policy = 0;
                pthread_getschedparam(pthread_self(), &policy, &sp);
                other = sp.sched_priority;
              });
              t.join();
              if (!rfdi::raise_this_thread(6).empty()) return 2;
              sched_param sp{};
              int policy = 0;
              pthread_getschedparam(pthread_self(), &policy, &sp);
              if (policy != SCHED_FIFO || sp.sched_priority != 6) return 3;
              return other == 5 ? 0 : 4;
            }),
            0);
}

TEST(Realtime, NothingAskedNothingChanged) {
  EXPECT_EQ(in_child([] {
              const int before = sched_getscheduler(0);
              const rfdi::RealtimeOutcome o = rfdi::apply_realtime(rfdi::RealtimeParams{});
              if (o.fifo || o.memory_locked || o.pinned || !o.refused.empty()) return 1;
              return sched_getscheduler(0) == before ? 0 : 2;
            }),
            0);
}

}  // namespace
