// Heartbeats on rfdi/health: every service publishes one every dds.heartbeat_period_ms from its
// loop (so a stuck loop falls silent too), and anyone can watch them. Time is an argument.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

#include "common/dds/node.h"
#include "common/dds/outbox.h"
#include "idl/rfdi.h"

namespace rfdi::dds {

using Clock = std::chrono::steady_clock;

class HealthWriter {
 public:
  HealthWriter(Node& node, const std::string& name, double period_s);

  // What the next heartbeat says; change freely, it is sent by tick().
  msg::Heartbeat& beat() { return beat_; }
  // Publishes if a period has passed since the last one, or now if `force`.
  void tick(Clock::time_point now, bool force = false);
  // From now on, heartbeats are written through `outbox` (nullptr: directly).
  void send_through(Outbox* outbox) { outbox_ = outbox; }
  // Time until the next heartbeat is due (for the loop's wait).
  [[nodiscard]] std::chrono::nanoseconds until_due(Clock::time_point now) const;

 private:
  fdds::DataWriter* writer_;
  Outbox* outbox_ = nullptr;
  msg::Heartbeat beat_;
  std::chrono::nanoseconds period_;
  Clock::time_point last_{};
};

// Watches the heartbeats of other services.
class HealthMonitor {
 public:
  struct Peer {
    msg::Heartbeat last;
    Clock::time_point seen{};
  };
  explicit HealthMonitor(Node& node);
  // Takes the waiting heartbeats. If the watcher woke more than 5 ms after the time it gave
  // waiting_until(), that stall was its own (the machine or the VM paused it): the peers'
  // silence over it is not counted against them. Returns the time so discounted.
  Clock::duration update(Clock::time_point now);
  // The watcher is about to wait until at most `t`.
  void waiting_until(Clock::time_point t) { wake_by_ = t; }
  [[nodiscard]] const Peer* peer(const std::string& name) const;
  // True if the peer runs on this host and its process no longer exists: a crash seen at once,
  // without waiting for its heartbeat to time out.
  [[nodiscard]] static bool process_gone(const Peer& p);

 private:
  fdds::DataReader* reader_;
  msg::Heartbeat buf_;
  std::map<std::string, Peer> peers_;
  Clock::time_point wake_by_{};
};

}  // namespace rfdi::dds
