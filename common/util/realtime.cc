#include "common/util/realtime.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>

namespace rfdi {
namespace {

// Touches this much stack below the caller, so the pages the loop will use are mapped (and,
// memory locked, stay mapped) before the first step.
constexpr size_t kPrefaultStackBytes = 512 * 1024;

__attribute__((noinline)) void prefault_stack() {
  volatile unsigned char stack[kPrefaultStackBytes];
  for (size_t i = 0; i < sizeof(stack); i += 4096) stack[i] = 0;
}

std::string reason(int err) { return std::strerror(err); }

}  // namespace

std::string RealtimeOutcome::describe() const {
  std::string out;
  if (fifo) {
    out = "SCHED_FIFO " + std::to_string(priority);
  } else {
    out = "normal class (nice " + std::to_string(getpriority(PRIO_PROCESS, 0)) + ")";
  }
  out += memory_locked ? (locked_on_fault ? ", memory locked as touched" : ", memory locked")
                       : ", memory not locked";
  if (thread_stack_kib > 0) out += ", thread stacks " + std::to_string(thread_stack_kib) + " KiB";
  if (pinned) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof(set), &set) == 0) {
      out += ", CPUs";
      for (int c = 0; c < CPU_SETSIZE; ++c) {
        if (CPU_ISSET(c, &set)) out += " " + std::to_string(c);
      }
    }
  }
  return out;
}

RealtimeOutcome apply_realtime(const RealtimeParams& p) {
  RealtimeOutcome o;
  if (!p.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (const int c : p.cpus) {
      if (c >= 0 && c < CPU_SETSIZE) CPU_SET(c, &set);
    }
    if (sched_setaffinity(0, sizeof(set), &set) == 0) {
      o.pinned = true;
    } else {
      o.refused.push_back("CPU affinity (" + reason(errno) + ")");
    }
  }
  if (p.lock_memory) {
#if defined(__SANITIZE_ADDRESS__)
    // AddressSanitizer maps terabytes of shadow memory: locking it would exhaust the machine.
    o.refused.push_back("mlockall (not under AddressSanitizer)");
#else
    // Before the lock: threads made from here on (Fast DDS's) get stacks of this size, and
    // locking them costs that much each, not glibc's 8 MiB.
    if (p.thread_stack_kib > 0) {
      pthread_attr_t a;
      pthread_attr_init(&a);
      const int err = pthread_attr_setstacksize(&a, static_cast<size_t>(p.thread_stack_kib) * 1024);
      if (err != 0 || pthread_setattr_default_np(&a) != 0) {
        o.refused.push_back("thread stacks of " + std::to_string(p.thread_stack_kib) + " KiB (" +
                            reason(err != 0 ? err : EINVAL) + ")");
      } else {
        o.thread_stack_kib = p.thread_stack_kib;
      }
      pthread_attr_destroy(&a);
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE | (p.lock_on_fault ? MCL_ONFAULT : 0)) == 0) {
      o.memory_locked = true;
      o.locked_on_fault = p.lock_on_fault;
    } else {
      o.refused.push_back("mlockall (" + reason(errno) + "; raise RLIMIT_MEMLOCK, LimitMEMLOCK= in a unit)");
    }
#endif
  }
  if (p.lock_memory || p.fifo) prefault_stack();
  if (p.fifo) {
    sched_param sp{};
    sp.sched_priority = p.priority;
    // Not SCHED_RESET_ON_FORK: the kernel applies it to every new task, threads included, and
    // the threads Fast DDS makes later must run under the policy too (the test checks).
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      o.fifo = true;
      o.priority = p.priority;
    } else {
      o.refused.push_back("SCHED_FIFO " + std::to_string(p.priority) + " (" + reason(errno) +
                          "; needs CAP_SYS_NICE or RLIMIT_RTPRIO >= " + std::to_string(p.priority) + ")");
    }
  }
  return o;
}

std::string raise_this_thread(int priority) {
  int policy = 0;
  sched_param sp{};
  if (const int err = pthread_getschedparam(pthread_self(), &policy, &sp); err != 0) return reason(err);
  if (policy != SCHED_FIFO) return "the thread is not at SCHED_FIFO";
  sp.sched_priority = priority;
  if (const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); err != 0) {
    return "SCHED_FIFO " + std::to_string(priority) + " (" + reason(err) + ")";
  }
  return "";
}

}  // namespace rfdi
