// The watch on peers, in one place for the controller (watching the supervisor) and the
// supervisor (watching everyone else): their heartbeats (rfdi/health) in, losses and recoveries
// out. No DDS entity here: time and the host's process table are arguments, so it is tested
// without a participant (tests/unit/rules_test.cc).
//
// Identity: the first heartbeat of a name binds it to that process (pid, host and participant).
// A heartbeat naming it from another process or participant is rejected and counted (a second
// run on the domain, or a forgery: its pid is never trusted) unless the bound process is gone from this host or has been
// silent for longer than the timeout: then it is the service restarted, and the name is bound to
// the new process.
//
// Loss: a watched peer is lost once its process is gone from this host, or it has been silent (no
// heartbeat and no sample of its stream the watcher reads: heard_from) for longer than the timeout while other services were heard (unless its last heartbeat said
// FINISHED or SHUTTING_DOWN). A silence every service shares is a stall of the delivery to this
// watcher, not a failure of each: a writer to the port of a process that died holding its lock
// waits for Fast DDS's shared-memory watchdog (1 s), and every service writes its heartbeat to
// every other; such a silence counts only beyond kSharedSilenceLimit. Silence is counted only while the watcher itself was attentive: if the
// watcher's own loop stalled (the machine paused it, a write blocked), the stall is not held
// against the peers. A lost peer that beats again, READY or RUNNING, has recovered.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "idl/rfdi.h"

namespace rfdi::dds {

using Clock = std::chrono::steady_clock;

// The participant a sample came from: the GUID prefix of its writer (SampleInfo's
// publication_handle). Every topic but the operators' has one owner service; a sample from
// another participant is not that service's, whatever it says.
using ParticipantId = std::array<uint8_t, 12>;

// The writer's side of the same rule (HealthWriter): when the next heartbeat is due, given the
// last one, the last sample of the stream the service's watcher reads, the period and the period
// while that stream flows. A period after the last sign of life of either kind, and no later than
// a streaming period after the last heartbeat (what the heartbeat says beyond "alive" is kept at
// least that fresh).
[[nodiscard]] inline Clock::time_point next_heartbeat(Clock::time_point last_beat, Clock::time_point last_streamed,
                                                      Clock::duration period, Clock::duration streaming_period) {
  return std::min(std::max(last_beat, last_streamed) + period, last_beat + std::max(period, streaming_period));
}

class PeerWatch {
 public:
  struct Peer {
    msg::Heartbeat last;
    ParticipantId participant{};
    Clock::time_point seen{};   // its last heartbeat (what `last` says is as of then)
    Clock::time_point alive{};  // its last sign of life: a heartbeat or a sample of its stream
    bool lost = false;
  };
  struct Event {
    enum Kind { kLost, kRecovered, kRestarted } kind;
    std::string name;
    std::string why;
  };
  // True if process `pid` no longer exists on this host (kill(pid, 0) == ESRCH).
  using ProcessGone = std::function<bool(uint32_t pid)>;

  PeerWatch(std::string host, Clock::duration timeout, ProcessGone gone);

  // The watcher's loop is about to look at its peers; `now` is the time. A gap since the last call
  // longer than stall_limit() is the watcher's own stall, not the peers' silence.
  void begin(Clock::time_point now);
  // A heartbeat off the wire (checked by the translator). "" if taken, else why it is rejected.
  std::string beat(const msg::Heartbeat& h, const ParticipantId& from, Clock::time_point now);
  // Whether a sample from participant `from` may be `owner`'s: "" if so (or if the owner has not
  // been seen yet: nothing to hold it against), else why not.
  [[nodiscard]] std::string check_source(const char* owner, const ParticipantId& from) const;
  // check_source, and a sample that is the owner's counts as its sign of life at `now`: a service
  // whose stream its watcher reads beats less often while the stream flows
  // (dds.streaming_heartbeat_period_ms), and the stream keeps it from being taken for lost.
  std::string heard_from(const char* owner, const ParticipantId& from, Clock::time_point now);
  // Checks the watched peers (from `names`); appends what changed to `events`. `check_pids`:
  // look at the process table this time (a system call per peer).
  void watch(const std::vector<std::string>& names, Clock::time_point now, bool check_pids,
             std::vector<Event>& events);
  // Declares a peer lost for a reason seen elsewhere (a stream past its deadline); false if it
  // already was.
  bool declare_lost(const std::string& name);
  // Restarts and recoveries seen by beat() since the last call.
  void take_events(std::vector<Event>& out);

  [[nodiscard]] const Peer* peer(const std::string& name) const;
  [[nodiscard]] uint64_t rejected() const { return rejected_; }
  [[nodiscard]] Clock::duration stall_limit() const { return timeout_ / 2; }
  [[nodiscard]] Clock::duration timeout() const { return timeout_; }
  // The time discounted as the watcher's own stalls, in total.
  [[nodiscard]] Clock::duration discounted() const { return discounted_; }
  [[nodiscard]] bool local(const msg::Heartbeat& h) const { return h.host().to_string() == host_; }

  // How long a watched peer may go unseen from the start of the watch before it is lost.
  static constexpr Clock::duration kFirstSightGrace = std::chrono::seconds(1);
  // How long a silence every service shares may last before it counts (longer than the
  // shared-memory watchdog's period).
  static constexpr Clock::duration kSharedSilenceLimit = std::chrono::milliseconds(1500);
  // Whether any service was heard after `t`.
  [[nodiscard]] bool heard_since(Clock::time_point t) const { return last_heard_ > t; }

 private:
  std::string host_;
  Clock::duration timeout_;
  ProcessGone gone_;
  std::map<std::string, Peer> peers_;
  std::vector<Event> pending_;
  Clock::time_point last_begin_{}, watch_start_{}, last_heard_{};
  Clock::duration discounted_{0};
  uint64_t rejected_ = 0;
};

}  // namespace rfdi::dds
