// Scheduling a 1 kHz loop's process as robot controllers do (libfranka, ros2_control): a
// real-time policy (SCHED_FIFO), memory locked so no page of the loop is paged out (as it is
// touched, or all at once), the stack prefaulted, threads' stacks sized, optionally pinned to CPUs. Applied by the process to itself before it creates any
// thread: threads inherit the policy and the affinity of the thread that creates them, so Fast
// DDS's threads, made later, run under the same policy (the controller answers each state in
// Fast DDS's receive thread). What the process may not do is said and skipped, never fatal: the
// loop then runs in the normal class.
#pragma once

#include <string>
#include <vector>

#include "common/config/system_params.h"

namespace rfdi {

struct RealtimeOutcome {
  bool fifo = false;           // SCHED_FIFO in effect
  int priority = 0;            // its priority, if so
  bool memory_locked = false;  // mlockall done
  bool locked_on_fault = false;  // with MCL_ONFAULT
  int thread_stack_kib = 0;    // the default stack of threads made afterwards, if set
  bool pinned = false;         // the affinity set
  std::vector<std::string> refused;  // what was asked and not allowed, with the reason

  // "SCHED_FIFO 80, memory locked, CPUs 1" or "normal class (nice -10), ..."
  [[nodiscard]] std::string describe() const;
};

// Applies `p` to the calling process (its calling thread and every thread made after).
[[nodiscard]] RealtimeOutcome apply_realtime(const RealtimeParams& p);

// Raises the calling thread alone to SCHED_FIFO `priority` (a loop above the process's other
// threads), if it runs at SCHED_FIFO already; "" if done, else why not.
[[nodiscard]] std::string raise_this_thread(int priority);

}  // namespace rfdi
