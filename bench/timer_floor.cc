// rfdi_timer_floor: what this machine allows a 1 kHz loop before any DDS is involved.
//   1. a thread sleeping to absolute 1 ms deadlines (clock_nanosleep, CLOCK_MONOTONIC, at the
//      process's own priority): how late it wakes;
//   2. a thread spinning on clock_gettime: the gaps in which it did not run at all (the kernel or,
//      in a virtual machine, the hypervisor had its CPU).
// A wake-up later than 1 ms, or a gap longer than 1 ms, is a deadline the plant's loop would
// miss whatever the rest of the system did.
// With --fifo PRIO (and --lock-memory) the sleeping loop runs as the plant and the controller do
// in realtime mode (realtime { } of the configuration, common/util/realtime.h), so the floor and
// the system are measured under the same scheduling. The spinning thread always runs in the
// normal class: spinning at SCHED_FIFO would take a whole CPU from everything else.
//   rfdi_timer_floor [--seconds S] [--fifo PRIO] [--lock-memory]
#include <sched.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "common/util/realtime.h"

namespace {

int64_t now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

void sleeper(double seconds) {
  const int n = static_cast<int>(seconds * 1000);
  std::vector<int64_t> late;
  late.reserve(static_cast<size_t>(n));
  int64_t next = now_ns();
  for (int i = 0; i < n; ++i) {
    next += 1000000;
    const timespec t{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr);
    late.push_back(now_ns() - next);
  }
  const auto over = [&](int64_t ns) { return std::count_if(late.begin(), late.end(), [&](int64_t l) { return l > ns; }); };
  std::sort(late.begin(), late.end());
  const auto q = [&](double p) { return late[static_cast<size_t>(p * (late.size() - 1))] * 1e-3; };
  std::printf("sleeping 1 kHz loop, %d wake-ups: late p50 %.1f us p99 %.1f us max %.1f us; "
              "later than 1 ms: %ld\n",
              n, q(0.5), q(0.99), late.back() * 1e-3, static_cast<long>(over(1000000)));
}

void spinner(double seconds) {
  const int64_t end = now_ns() + static_cast<int64_t>(seconds * 1e9);
  int64_t prev = now_ns(), worst = 0;
  long over_100us = 0, over_1ms = 0;
  for (int64_t t = prev; t < end; prev = t) {
    t = now_ns();
    const int64_t gap = t - prev;
    over_100us += gap > 100000;
    over_1ms += gap > 1000000;
    worst = std::max(worst, gap);
  }
  std::printf("spinning thread, %.0f s: gaps over 100 us %ld, over 1 ms %ld, longest %.1f us\n",
              seconds, over_100us, over_1ms, worst * 1e-3);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"How late a 1 kHz loop runs on this machine without DDS"};
  double seconds = 60;
  app.add_option("--seconds", seconds, "Length of each measurement")->check(CLI::PositiveNumber);
  int fifo = 0;
  bool lock_memory = false;
  app.add_option("--fifo", fifo, "Run the sleeping loop at SCHED_FIFO with this priority")
      ->check(CLI::Range(1, 98));
  app.add_flag("--lock-memory", lock_memory, "mlockall before the sleeping loop");
  CLI11_PARSE(app, argc, argv);
  rfdi::RealtimeParams rt;
  rt.fifo = fifo > 0;
  rt.priority = fifo;
  rt.lock_memory = lock_memory;
  rt.lock_on_fault = true;  // as the services lock it (realtime.lock_on_fault of the defaults)
  const rfdi::RealtimeOutcome o = rfdi::apply_realtime(rt);
  for (const auto& r : o.refused) std::fprintf(stderr, "rfdi_timer_floor: not permitted: %s\n", r.c_str());
  std::printf("scheduling: %s\n", o.describe().c_str());
  sleeper(seconds);
  const sched_param normal{};
  sched_setscheduler(0, SCHED_OTHER, &normal);
  spinner(seconds);
  return 0;
}
