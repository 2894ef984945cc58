// Heartbeats on rfdi/health: every service publishes one every dds.heartbeat_period_ms from its
// loop (so a stuck loop falls silent too), and anyone can watch them. A service whose watcher
// reads its per-step stream (the plant's state, the detector's residual and the identifier's
// signature, read by the supervisor) beats only every dds.streaming_heartbeat_period_ms while
// that stream flows: each sample of it is a sign of life to that watcher (PeerWatch::heard_from),
// and every heartbeat is a wake-up of five processes. (In lockstep every service beats at that
// period: heartbeat_period() in services/common/peers.h.) A change of state is sent at once. Time
// is an argument.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "common/dds/node.h"
#include "common/dds/outbox.h"
#include "common/dds/peer_watch.h"
#include "common/dds/translate.h"
#include "idl/rfdi.h"

namespace rfdi::dds {

// A heartbeat's state as users see it: "starting", "ready", "running", "finished", "stopping",
// "failed" (rfdi top, rfdi console).
[[nodiscard]] const char* service_state_name(msg::ServiceState s);

// Minor page faults of this process since a HealthWriter of it first sent RUNNING (-1 before):
// with memory locked, each is a page first touched by the running loop or Fast DDS's threads.
[[nodiscard]] long minor_faults_since_running();

class HealthWriter {
 public:
  // `streaming_period_s`: the period while streamed() is called (next_heartbeat, peer_watch.h).
  HealthWriter(Node& node, const std::string& name, double period_s, double streaming_period_s);

  // What the next heartbeat says; change freely, it is sent by tick().
  msg::Heartbeat& beat() { return beat_; }
  // A sample of the stream the service's watcher reads was just written.
  void streamed(Clock::time_point now) { streamed_ = now; }
  // Publishes if due (until_due), at once if the state changed since the last one or `force`.
  void tick(Clock::time_point now, bool force = false);
  // From now on, heartbeats are written through `outbox` (nullptr: directly).
  void send_through(Outbox* outbox) { outbox_ = outbox; }
  // Time until the next heartbeat is due (for the loop's wait).
  [[nodiscard]] std::chrono::nanoseconds until_due(Clock::time_point now) const;

 private:
  fdds::DataWriter* writer_;
  Outbox* outbox_ = nullptr;
  msg::Heartbeat beat_;
  std::chrono::nanoseconds period_, streaming_period_;
  Clock::time_point last_{}, streamed_{};
  msg::ServiceState sent_state_ = msg::STARTING;
  Clock::time_point rss_read_{};
};

// Watches the heartbeats of other services: rfdi/health read into a PeerWatch (peer_watch.h).
class HealthMonitor {
 public:
  using Peer = PeerWatch::Peer;
  // `timeout`: how long a peer may be silent before it is lost; `bounds`: the run's (for the
  // heartbeat's step counts).
  HealthMonitor(Node& node, Clock::duration timeout, const WireBounds& bounds);
  // Takes the waiting heartbeats (the watcher's loop calls it every time round: see
  // PeerWatch::begin). Returns the time discounted as the watcher's own stall.
  // Rejected heartbeats (malformed, or naming a service from a process that is not it) are
  // passed to on_reject with the reason.
  Clock::duration update(Clock::time_point now,
                         const std::function<void(const std::string&)>& on_reject = {});
  [[nodiscard]] const Peer* peer(const std::string& name) const { return watch_.peer(name); }
  [[nodiscard]] PeerWatch& watch() { return watch_; }
  [[nodiscard]] const PeerWatch& watch() const { return watch_; }
  // Heartbeats rejected: malformed, or naming a service from a process that is not it.
  [[nodiscard]] uint64_t rejected() const { return watch_.rejected() + malformed_; }
  // True if process `pid` no longer exists on this host.
  [[nodiscard]] static bool process_gone(uint32_t pid);
  [[nodiscard]] static const std::string& this_host();

 private:
  fdds::DataReader* reader_;
  msg::Heartbeat buf_;
  PeerWatch watch_;
  WireBounds bounds_;
  uint64_t malformed_ = 0;
};

}  // namespace rfdi::dds
